#include "unveil/io/rosbag1.hpp"

// rosbag_storage's bag.h includes pluginlib (for its encryption plugins); Debian ships that from
// ROS 2, whose include directories lib/CMakeLists.txt adds to this file alone.
#include <bzlib.h>
#include <fcntl.h>
#include <lz4frame.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <map>
#include <mutex>
#include <set>

#include "file_map_internal.hpp"
#include "unveil/core/error.hpp"

namespace unveil {
namespace {

constexpr char kMagic[] = "#ROSBAG V2.0\n";
constexpr std::size_t kMagicSize = sizeof(kMagic) - 1;
constexpr std::size_t kNone = static_cast<std::size_t>(-1);
constexpr std::uint64_t kMaxChunk = std::uint64_t{1} << 31;  // what an open chunk may decompress to
enum : std::uint8_t { kMessageData = 0x02, kBagHeader = 0x03, kIndexData = 0x04, kChunk = 0x05, kChunkInfo = 0x06,
                      kConnection = 0x07 };

/// One record: its header fields (name -> value) and where its data is, within [base, base+size).
struct Record {
  std::map<std::string, std::string> fields;
  std::uint64_t data_pos = 0, data_len = 0, end = 0;
  std::uint8_t op = 0;
  bool cut = false;  ///< its header is whole but its data runs past the end (then end = the end)
};

std::uint32_t le32(const unsigned char* p) {
  std::uint32_t v;
  std::memcpy(&v, p, 4);
  return v;
}

/// A header's fields (u32 length, "name=value"); an error message when they do not fit.
std::string parse_fields(const unsigned char* p, std::uint64_t n, std::map<std::string, std::string>& fields) {
  std::uint64_t at = 0;
  while (at < n) {
    if (n - at < 4) return "a header field's length is cut short";
    const std::uint32_t len = le32(p + at);
    at += 4;
    if (len > n - at) return "a header field of " + std::to_string(len) + " bytes runs past its header";
    const char* f = reinterpret_cast<const char*>(p + at);
    const void* eq = std::memchr(f, '=', len);
    if (!eq) return "a header field has no '='";
    const auto k = static_cast<std::size_t>(static_cast<const char*>(eq) - f);
    fields[std::string(f, k)] = std::string(f + k + 1, len - k - 1);
    at += len;
  }
  return {};
}

/// The record at `pos` of [base, base+size); an error message (the record's sizes do not fit) or "".
/// A record whose header is whole but whose data runs past the end comes back with `cut` set.
std::string read_record(const unsigned char* base, std::uint64_t size, std::uint64_t pos, Record& r) {
  r.cut = false;
  if (pos > size || size - pos < 4) return "its header length is cut short";
  const std::uint32_t hlen = le32(base + pos);
  if (hlen > size - pos - 4) return "its header of " + std::to_string(hlen) + " bytes runs past the end";
  r.fields.clear();
  std::string err = parse_fields(base + pos + 4, hlen, r.fields);
  if (!err.empty()) return err;
  const auto op = r.fields.find("op");
  if (op == r.fields.end() || op->second.size() != 1) return "it has no op field";
  r.op = static_cast<std::uint8_t>(op->second[0]);
  const std::uint64_t dpos = pos + 4 + hlen;
  if (size - dpos < 4) return "its data length is cut short";
  r.data_len = le32(base + dpos);
  r.data_pos = dpos + 4;
  r.end = r.data_pos + r.data_len;
  if (r.data_len > size - r.data_pos) {
    r.cut = true;
    r.end = size;
    return "its data of " + std::to_string(r.data_len) + " bytes runs past the end";
  }
  return {};
}

/// A fixed-size little-endian field of a record; throws Error naming it when missing or mis-sized.
template <typename T>
T field(const Record& r, const char* name) {
  const auto it = r.fields.find(name);
  if (it == r.fields.end() || it->second.size() != sizeof(T))
    throw Error(std::string("field '") + name + "' is missing or not " + std::to_string(sizeof(T)) + " bytes");
  T v;
  std::memcpy(&v, it->second.data(), sizeof(T));
  return v;
}

std::string text_field(const Record& r, const char* name) {
  const auto it = r.fields.find(name);
  if (it == r.fields.end()) throw Error(std::string("field '") + name + "' is missing");
  return it->second;
}

/// A record time (u32 sec, u32 nsec) in ns.
std::uint64_t time_ns(const Record& r, const char* name) {
  const auto t = field<std::uint64_t>(r, name);
  return (t & 0xffffffffu) * 1000000000u + (t >> 32);
}

/// Decompresses a chunk, as far as its bytes go: at most `size` bytes; `error` says why it stopped
/// short (a cut-short or damaged stream), empty when the stream was whole (whatever its length).
std::string inflate(const std::string& compression, const unsigned char* src, std::uint64_t n, std::uint64_t size,
                    std::string& error) {
  error.clear();
  std::string out;
  constexpr std::size_t kStep = std::size_t{1} << 20;  // grown as the stream gives bytes, never `size` up front
  if (compression == "lz4") {
    LZ4F_dctx* ctx = nullptr;
    if (LZ4F_isError(LZ4F_createDecompressionContext(&ctx, LZ4F_VERSION))) throw Error("lz4: cannot create a context");
    std::size_t in_pos = 0, ret = 1;
    while (ret != 0 && in_pos < n && out.size() < size) {
      const std::size_t have = out.size();
      out.resize(static_cast<std::size_t>(std::min<std::uint64_t>(size, have + kStep)));
      std::size_t in_len = static_cast<std::size_t>(n) - in_pos, out_len = out.size() - have;
      ret = LZ4F_decompress(ctx, &out[have], &out_len, src + in_pos, &in_len, nullptr);
      out.resize(have + (LZ4F_isError(ret) ? 0 : out_len));
      if (LZ4F_isError(ret)) {
        error = std::string("lz4: ") + LZ4F_getErrorName(ret);
        break;
      }
      in_pos += in_len;
      if (in_len == 0 && out_len == 0) break;
    }
    LZ4F_freeDecompressionContext(ctx);
    if (error.empty() && ret != 0) error = "the lz4 stream is cut short";
  } else if (compression == "bz2") {
    bz_stream s{};
    if (BZ2_bzDecompressInit(&s, 0, 0) != BZ_OK) throw Error("bz2: cannot create a stream");
    s.next_in = const_cast<char*>(reinterpret_cast<const char*>(src));
    s.avail_in = static_cast<unsigned>(n);
    int ret = BZ_OK;
    while (ret == BZ_OK && out.size() < size) {
      const std::size_t have = out.size();
      out.resize(static_cast<std::size_t>(std::min<std::uint64_t>(size, have + kStep)));
      s.next_out = &out[have];
      s.avail_out = static_cast<unsigned>(out.size() - have);
      ret = BZ2_bzDecompress(&s);
      out.resize(out.size() - s.avail_out);
      if (ret == BZ_OK && s.avail_in == 0 && s.avail_out != 0) break;  // all input used, stream not ended
    }
    BZ2_bzDecompressEnd(&s);
    if (ret != BZ_STREAM_END && ret != BZ_OK) error = "bz2: damaged stream (" + std::to_string(ret) + ")";
    else if (ret != BZ_STREAM_END) error = "the bz2 stream is cut short";
  } else if (compression == "none") {
    out.assign(reinterpret_cast<const char*>(src), static_cast<std::size_t>(std::min(n, size)));
  } else {
    throw Error("chunk compression '" + quote_for_message(compression) + "' is not supported (none, bz2 or lz4)");
  }
  return out;
}

std::atomic<std::uint64_t> g_next_id{1};

struct ChunkCache {
  std::uint64_t owner = 0;
  std::size_t chunk = 0;
  std::string data;
};
thread_local ChunkCache t_cache;

}  // namespace

struct Ros1Bag::Impl {
  /// A chunk record of the file.
  struct Chunk {
    std::uint64_t pos = 0, data_pos = 0, data_len = 0, size = 0;
    std::string compression;
  };
  /// Where a message's data is: in a chunk's decompressed bytes (or the file when chunk = kNone).
  struct Where {
    std::size_t chunk = kNone;
    std::uint64_t offset = 0, length = 0;
    std::uint32_t conn = 0;
  };

  std::string path;
  std::string owned;
  bool mapped = false;
  const unsigned char* data = nullptr;
  std::uint64_t size = 0;
  std::uint64_t id = g_next_id.fetch_add(1);

  std::vector<Ros1Connection> connections;
  std::vector<Ros1Message> messages;
  std::string truncation;

  // The scan.
  std::vector<Chunk> chunks;
  std::vector<Where> where;  ///< by message, before sorting: then in the order of `messages`
  std::uint64_t index_pos = 0;
  std::uint32_t conn_count = 0, chunk_count = 0;
  bool consistent = false;  ///< the index, checked against every record, agrees (rosbag_storage may read it)

  // rosbag_storage.
  std::unique_ptr<rosbag::Bag> bag;
  std::vector<rosbag::MessageInstance> instances;  ///< in the order of `messages`
  mutable std::mutex bag_mutex;  ///< rosbag::Bag reads through one file handle

  ~Impl() {
    instances.clear();
    bag.reset();
    if (mapped) io_detail::unmap_file({data, static_cast<std::size_t>(size)});
  }

  std::size_t connection_index(std::uint32_t conn) const {
    for (std::size_t i = 0; i < connections.size(); ++i)
      if (connections[i].id == conn) return i;
    return kNone;
  }

  void add_connection(const Record& r) {
    const auto conn = field<std::uint32_t>(r, "conn");
    if (connection_index(conn) != kNone) return;
    Ros1Connection c;
    c.id = conn;
    c.topic = text_field(r, "topic");
    std::map<std::string, std::string> header;
    const std::string err = parse_fields(data_of(r), r.data_len, header);
    if (!err.empty()) throw Error("connection " + std::to_string(conn) + ": " + err);
    c.type = header["type"];
    c.md5sum = header["md5sum"];
    connections.push_back(c);
  }
  const unsigned char* data_of(const Record& r) const { return current_base + r.data_pos; }
  const unsigned char* current_base = nullptr;  ///< the bytes the record being read lies in

  /// The records of one chunk's decompressed bytes, up to the first that does not fit: an error
  /// message then, else "".
  std::string scan_chunk(std::size_t ci, const std::string& bytes,
                         std::map<std::uint64_t, std::pair<std::uint32_t, std::uint64_t>>& at) {
    const auto* base = reinterpret_cast<const unsigned char*>(bytes.data());
    std::uint64_t pos = 0;
    Record r;
    while (pos < bytes.size()) {
      const std::string err = read_record(base, bytes.size(), pos, r);
      if (!err.empty()) return "its record at byte " + std::to_string(pos) + " of " + std::to_string(bytes.size()) + ": " + err;
      current_base = base;
      if (r.op == kConnection) {
        add_connection(r);
      } else if (r.op == kMessageData) {
        const auto conn = field<std::uint32_t>(r, "conn");
        const std::uint64_t t = time_ns(r, "time");
        messages.push_back({conn, t});  // `connection` holds the id until finish()
        where.push_back({ci, r.data_pos, r.data_len, conn});
        at[pos] = {conn, t};
      }
      pos = r.end;
    }
    return {};
  }

  void fail_at(std::uint64_t pos, const std::string& why) {
    if (truncation.empty()) truncation = path + ": ends at byte " + std::to_string(pos) + " of " + std::to_string(size) + ": " + why;
  }

  void scan();
  bool check_index_entry(const Record& r, std::size_t chunk,
                         const std::map<std::uint64_t, std::pair<std::uint32_t, std::uint64_t>>& at) const;
  void open_with_rosbag();
  void finish();
};

bool Ros1Bag::Impl::check_index_entry(const Record& r, std::size_t chunk,
                                      const std::map<std::uint64_t, std::pair<std::uint32_t, std::uint64_t>>& at) const {
  if (chunk == kNone || field<std::uint32_t>(r, "ver") != 1) return false;
  const auto conn = field<std::uint32_t>(r, "conn");
  const auto count = field<std::uint32_t>(r, "count");
  if (r.data_len != std::uint64_t{count} * 12) return false;
  for (std::uint32_t k = 0; k < count; ++k) {
    const unsigned char* e = data + r.data_pos + 12 * std::uint64_t{k};
    const std::uint64_t t = std::uint64_t{le32(e)} * 1000000000u + le32(e + 4);
    const auto it = at.find(le32(e + 8));
    if (it == at.end() || it->second.first != conn || it->second.second != t) return false;
  }
  return true;
}

void Ros1Bag::Impl::scan() {
  if (size < kMagicSize || std::memcmp(data, kMagic, kMagicSize) != 0) {
    if (size >= 9 && std::memcmp(data, "#ROSBAG V", 9) == 0)
      throw Error(path + ": a ROS 1 bag of a version other than 2.0 (only 2.0 is read)");
    throw Error(path + ": not a ROS 1 bag (no \"#ROSBAG V2.0\" at its start)");
  }
  std::uint64_t pos = kMagicSize;
  Record r;
  bool index_ok = true, in_index = false;
  std::size_t indexed = 0, last_chunk = kNone;
  std::uint32_t index_conns = 0, index_chunks = 0;
  std::set<std::uint64_t> chunk_positions;
  std::vector<std::uint64_t> info_positions;
  std::map<std::uint64_t, std::pair<std::uint32_t, std::uint64_t>> at;  // the last chunk's messages by offset
  while (pos < size) {
    const std::string err = read_record(data, size, pos, r);
    // A chunk cut short still gives the records its bytes hold.
    if (!err.empty() && !(r.cut && r.op == kChunk && pos != kMagicSize))
      return fail_at(pos, "the record there: " + err);
    current_base = data;
    try {
      if (pos == kMagicSize) {
        if (r.op != kBagHeader) return fail_at(pos, "the first record is not the bag header");
        index_pos = field<std::uint64_t>(r, "index_pos");
        conn_count = field<std::uint32_t>(r, "conn_count");
        chunk_count = field<std::uint32_t>(r, "chunk_count");
      } else if (pos == index_pos) {
        in_index = true;
      }
      if (in_index && r.op != kConnection && r.op != kChunkInfo) index_ok = false;
      if (r.op == kChunk) {
        Chunk c{pos, r.data_pos, r.cut ? size - r.data_pos : r.data_len, field<std::uint32_t>(r, "size"),
                text_field(r, "compression")};
        // The chunk a recorder was writing when it stopped: its sizes are still 0, its compressed
        // records run to the end of the file (uncompressed ones are read as records of their own).
        const bool open = index_pos == 0 && c.data_len == 0 && c.size == 0 && c.compression != "none";
        if (open) {
          c.data_len = size - r.data_pos;
          c.size = kMaxChunk;
          r.end = size;
        }
        std::string why;
        std::string bytes = inflate(c.compression, data + c.data_pos, c.data_len, c.size, why);
        if (open) c.size = bytes.size();
        else if (why.empty() && bytes.size() != c.size)
          why = "decompressed to " + std::to_string(bytes.size()) + " bytes, not the stored " + std::to_string(c.size);
        chunks.push_back(c);
        chunk_positions.insert(pos);
        at.clear();
        last_chunk = chunks.size() - 1;
        const std::string inner = scan_chunk(last_chunk, bytes, at);
        if (r.cut || open || !why.empty() || !inner.empty())
          return fail_at(r.end, std::string(open ? "no index (its recorder did not close the bag); the chunk being written"
                                                : "the chunk") + " at byte " + std::to_string(pos) +
                                    (r.cut ? " is cut short" : "") + (why.empty() ? "" : ": " + why) +
                                    (inner.empty() ? "" : "; " + inner));
      } else if (r.op == kIndexData) {
        index_ok = index_ok && check_index_entry(r, last_chunk, at);
        indexed += field<std::uint32_t>(r, "count");
      } else if (r.op == kConnection) {
        add_connection(r);
        index_conns += in_index;
      } else if (r.op == kChunkInfo) {
        info_positions.push_back(field<std::uint64_t>(r, "chunk_pos"));
        index_ok = index_ok && field<std::uint32_t>(r, "ver") == 1 &&
                   r.data_len == std::uint64_t{field<std::uint32_t>(r, "count")} * 8;
        index_chunks += in_index;
      } else if (r.op == kMessageData) {
        messages.push_back({field<std::uint32_t>(r, "conn"), time_ns(r, "time")});
        where.push_back({kNone, r.data_pos, r.data_len, field<std::uint32_t>(r, "conn")});
      } else if (r.op != kBagHeader) {
        return fail_at(pos, "a record of unknown op " + std::to_string(r.op));
      }
    } catch (const Error& e) {
      return fail_at(pos, e.what());
    }
    pos = r.end;
  }
  if (index_pos == 0) return fail_at(size, "the bag has no index (its recorder did not close it)");
  if (!in_index) return fail_at(size, "its index (at byte " + std::to_string(index_pos) + ") is missing");
  for (const auto p : info_positions) index_ok = index_ok && chunk_positions.count(p) == 1;
  consistent = index_ok && index_conns == conn_count && index_chunks == chunk_count && chunks.size() == chunk_count &&
               indexed == messages.size();
}

void Ros1Bag::Impl::open_with_rosbag() {
  try {
    auto b = std::make_unique<rosbag::Bag>();
    b->open(path, rosbag::bagmode::Read);
    rosbag::View view(*b);
    std::vector<Ros1Message> msgs;
    std::vector<rosbag::MessageInstance> inst;
    for (const rosbag::MessageInstance& m : view) {
      std::size_t c = kNone;
      for (std::size_t i = 0; i < connections.size(); ++i)
        if (connections[i].topic == m.getTopic() && connections[i].type == m.getDataType()) c = i;
      if (c == kNone) return;  // the scan did not see this connection: keep the scan
      msgs.push_back({c, m.getTime().toNSec()});
      inst.push_back(m);
    }
    if (msgs.size() != messages.size()) return;
    messages = std::move(msgs);
    instances = std::move(inst);
    bag = std::move(b);
  } catch (const std::exception&) {
    // rosbag_storage refused what the scan accepted: the scan's reading stands.
  }
}

void Ros1Bag::Impl::finish() {
  // Connection ids become indexes into `connections`, ordered by id.
  std::sort(connections.begin(), connections.end(), [](const auto& a, const auto& b) { return a.id < b.id; });
  std::vector<std::size_t> order(messages.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return messages[a].time_ns < messages[b].time_ns; });
  std::vector<Ros1Message> msgs;
  std::vector<Where> w;
  for (const std::size_t i : order) {
    const std::size_t c = connection_index(static_cast<std::uint32_t>(messages[i].connection));
    if (c == kNone) {  // a message whose connection record was lost
      if (truncation.empty()) truncation = path + ": a message names connection " + std::to_string(messages[i].connection) + ", which the bag does not hold";
      continue;
    }
    msgs.push_back({c, messages[i].time_ns});
    w.push_back(where[i]);
  }
  messages = std::move(msgs);
  where = std::move(w);
}

Ros1Bag::Ros1Bag(const std::string& path) : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.path = path;
  const io_detail::FileMap map = io_detail::map_file(path);
  m.data = map.data;
  m.size = map.size;
  m.mapped = map.data != nullptr;
  m.scan();
  m.finish();
  // Only a bag whose index the scan checked entry by entry goes to rosbag_storage, which trusts it.
  if (m.consistent && m.truncation.empty()) m.open_with_rosbag();
}

Ros1Bag::Ros1Bag(std::string bytes, const std::string& name) : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.path = name;
  m.owned = std::move(bytes);
  m.data = reinterpret_cast<const unsigned char*>(m.owned.data());
  m.size = m.owned.size();
  m.scan();
  m.finish();
}

Ros1Bag::~Ros1Bag() = default;

const std::string& Ros1Bag::path() const { return impl_->path; }
const std::vector<Ros1Connection>& Ros1Bag::connections() const { return impl_->connections; }
const std::vector<Ros1Message>& Ros1Bag::messages() const { return impl_->messages; }
const std::string& Ros1Bag::truncation() const { return impl_->truncation; }
bool Ros1Bag::used_index() const { return impl_->bag != nullptr; }

std::string Ros1Bag::message_data(std::size_t i) const {
  const Impl& m = *impl_;
  if (i >= m.messages.size()) throw Error(m.path + ": no message " + std::to_string(i));
  if (m.bag) {
    const std::lock_guard<std::mutex> lock(m.bag_mutex);
    try {
      const rosbag::MessageInstance& inst = m.instances[i];
      std::string out(inst.size(), '\0');
      ros::serialization::OStream s(reinterpret_cast<std::uint8_t*>(&out[0]), static_cast<std::uint32_t>(out.size()));
      inst.write(s);
      return out;
    } catch (const std::exception& e) {
      throw Error(m.path + ": message " + std::to_string(i) + ": " + e.what());
    }
  }
  const Impl::Where& w = m.where[i];
  const unsigned char* base = m.data;
  std::uint64_t size = m.size;
  if (w.chunk != kNone) {
    if (t_cache.owner != m.id || t_cache.chunk != w.chunk) {
      t_cache.owner = 0;
      const Impl::Chunk& c = m.chunks[w.chunk];
      std::string why;
      t_cache.data = inflate(c.compression, m.data + c.data_pos, c.data_len, c.size, why);
      t_cache.owner = m.id;
      t_cache.chunk = w.chunk;
    }
    base = reinterpret_cast<const unsigned char*>(t_cache.data.data());
    size = t_cache.data.size();
  }
  if (w.offset > size || w.length > size - w.offset) throw Error(m.path + ": message " + std::to_string(i) + " runs past its chunk");
  return std::string(reinterpret_cast<const char*>(base + w.offset), static_cast<std::size_t>(w.length));
}

bool looks_like_ros1_bag(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  char head[9] = {};
  return f.read(head, sizeof head) && std::memcmp(head, "#ROSBAG V", 9) == 0;
}

}  // namespace unveil

#include "unveil/io/mcap.hpp"

#include <fcntl.h>
#include <lz4frame.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zstd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstring>
#include <map>
#include <memory>

#include "file_map_internal.hpp"
#include "unveil/core/error.hpp"

namespace unveil {
namespace {

constexpr char kMagic[] = "\x89MCAP0\r\n";
constexpr std::uint64_t kMaxChunk = std::uint64_t{1} << 31;  // 2 GiB: larger stored sizes are lies
enum : std::uint8_t { kFooter = 0x02, kSchema = 0x03, kChannel = 0x04, kMessage = 0x05, kChunk = 0x06,
                      kMessageIndex = 0x07, kChunkIndex = 0x08, kDataEnd = 0x0F };

/// Checked little-endian reads from [p, end); throws Error("... runs past ...") when short.
struct Cursor {
  const unsigned char* p;
  const unsigned char* end;
  std::size_t left() const { return static_cast<std::size_t>(end - p); }
  void need(std::uint64_t n) const {
    if (n > left()) throw Error("a field runs past the end of its record");
  }
  template <typename T>
  T get() {
    need(sizeof(T));
    T v;
    std::memcpy(&v, p, sizeof(T));
    p += sizeof(T);
    return v;
  }
  std::string string() {
    const auto n = get<std::uint32_t>();
    need(n);
    std::string s(reinterpret_cast<const char*>(p), n);
    p += n;
    return s;
  }
  Cursor sub(std::uint64_t n) {  // the next n bytes as their own cursor
    need(n);
    Cursor c{p, p + n};
    p += n;
    return c;
  }
};

struct Record {
  std::uint8_t op = 0;
  Cursor body{nullptr, nullptr};
};

/// The record at `c`; throws Error when its stored length runs past the end.
Record next_record(Cursor& c) {
  if (c.left() < 9) throw Error("a record header is cut short");
  Record r;
  r.op = c.get<std::uint8_t>();
  const auto len = c.get<std::uint64_t>();
  if (len > c.left()) throw Error("a record of " + std::to_string(len) + " bytes runs past the end");
  r.body = c.sub(len);
  return r;
}

std::atomic<std::uint64_t> g_next_id{1};

struct ChunkCache {
  std::uint64_t owner = 0;
  std::size_t chunk = 0;
  std::string data;       ///< the decompressed records (the buffer is kept from chunk to chunk)
  std::string_view view;  ///< of `data`
};
thread_local ChunkCache t_cache;

}  // namespace

McapReader::McapReader(const std::string& path) : path_(path), id_(g_next_id.fetch_add(1)) {
  const io_detail::FileMap map = io_detail::map_file(path, true);
  data_ = map.data;
  size_ = map.size;
  fd_ = map.fd;
  mapped_ = data_ != nullptr;
  try {
    index();
  } catch (...) {
    io_detail::unmap_file(map);
    throw;
  }
}

McapReader::McapReader(std::string bytes, const std::string& name)
    : path_(name), owned_(std::move(bytes)), id_(g_next_id.fetch_add(1)) {
  data_ = reinterpret_cast<const unsigned char*>(owned_.data());
  size_ = owned_.size();
  index();
}

void McapReader::index() {
  if (size_ < 8 || std::memcmp(data_, kMagic, 8) != 0) throw Error(path_ + ": not an MCAP file (no MCAP magic at its start)");
  if (!read_summary()) scan();
  std::stable_sort(messages_.begin(), messages_.end(),
                   [](const McapMessageRef& a, const McapMessageRef& b) { return a.log_time < b.log_time; });
}

McapReader::~McapReader() { io_detail::unmap_file({mapped_ ? data_ : nullptr, size_, fd_}); }

const McapChannel* McapReader::channel(std::uint16_t id) const {
  for (const auto& c : channels_)
    if (c.id == id) return &c;
  return nullptr;
}

namespace {

using SchemaMap = std::map<std::uint16_t, std::pair<std::string, std::string>>;

void parse_schema(Cursor c, SchemaMap& schemas) {
  const auto id = c.get<std::uint16_t>();
  std::string name = c.string();
  std::string encoding = c.string();
  schemas[id] = {std::move(name), std::move(encoding)};
}

McapChannel parse_channel(Cursor c, const SchemaMap& schemas) {
  McapChannel ch;
  ch.id = c.get<std::uint16_t>();
  const auto schema_id = c.get<std::uint16_t>();
  ch.topic = c.string();
  ch.message_encoding = c.string();
  const auto it = schemas.find(schema_id);
  if (it != schemas.end()) std::tie(ch.schema_name, ch.schema_encoding) = it->second;
  return ch;
}

void add_channel(std::vector<McapChannel>& channels, McapChannel ch) {
  for (const auto& c : channels)
    if (c.id == ch.id) return;
  channels.push_back(std::move(ch));
}

McapReader::Chunk parse_chunk(Cursor c, const unsigned char* base) {
  McapReader::Chunk k;
  c.get<std::uint64_t>();  // message_start_time
  c.get<std::uint64_t>();  // message_end_time
  k.uncompressed_size = c.get<std::uint64_t>();
  c.get<std::uint32_t>();  // uncompressed_crc
  k.compression = c.string();
  const auto len = c.get<std::uint64_t>();
  c.need(len);
  k.records_offset = static_cast<std::uint64_t>(c.p - base);
  k.records_length = len;
  return k;
}

}  // namespace

bool McapReader::read_summary() {
  constexpr std::size_t kFooterRecord = 1 + 8 + 20;
  if (size_ < 8 + kFooterRecord + 8 || std::memcmp(data_ + size_ - 8, kMagic, 8) != 0) return false;
  try {
    Cursor f{data_ + size_ - 8 - kFooterRecord, data_ + size_ - 8};
    const Record footer = next_record(f);
    if (footer.op != kFooter) return false;
    Cursor fb = footer.body;
    const auto summary_start = fb.get<std::uint64_t>();
    const std::size_t footer_pos = size_ - 8 - kFooterRecord;
    if (summary_start == 0 || summary_start < 8 || summary_start > footer_pos) return false;
    SchemaMap schemas;
    std::vector<McapChannel> channels;
    std::vector<Cursor> chunk_indexes;
    for (Cursor c{data_ + summary_start, data_ + footer_pos}; c.left() > 0;) {
      const Record r = next_record(c);
      if (r.op == kSchema) parse_schema(r.body, schemas);
      else if (r.op == kChannel) add_channel(channels, parse_channel(r.body, schemas));
      else if (r.op == kChunkIndex) chunk_indexes.push_back(r.body);
    }
    if (chunk_indexes.empty()) return false;  // messages outside chunks are found by the scan only
    std::vector<Chunk> chunks;
    std::vector<McapMessageRef> messages;
    for (Cursor ci : chunk_indexes) {
      ci.get<std::uint64_t>();
      ci.get<std::uint64_t>();
      const auto start = ci.get<std::uint64_t>();
      const auto length = ci.get<std::uint64_t>();
      if (start < 8 || start > size_ || length > size_ - start) return false;
      Cursor at{data_ + start, data_ + start + length};
      const Record chunk = next_record(at);
      if (chunk.op != kChunk) return false;
      chunks.push_back(parse_chunk(chunk.body, data_));
      Cursor offsets = ci.sub(ci.get<std::uint32_t>());
      if (offsets.left() == 0) return false;  // no message index: scan
      while (offsets.left() > 0) {
        const auto channel = offsets.get<std::uint16_t>();
        const auto mi_offset = offsets.get<std::uint64_t>();
        if (mi_offset < 8 || mi_offset > size_) return false;
        Cursor m{data_ + mi_offset, data_ + size_};
        const Record mi = next_record(m);
        if (mi.op != kMessageIndex) return false;
        Cursor mb = mi.body;
        if (mb.get<std::uint16_t>() != channel) return false;
        for (Cursor entries = mb.sub(mb.get<std::uint32_t>()); entries.left() > 0;) {
          McapMessageRef ref;
          ref.channel = channel;
          ref.log_time = entries.get<std::uint64_t>();
          ref.offset = entries.get<std::uint64_t>();
          ref.chunk = chunks.size() - 1;
          messages.push_back(ref);
        }
      }
    }
    channels_ = std::move(channels);
    chunks_ = std::move(chunks);
    messages_ = std::move(messages);
    used_summary_ = true;
    return true;
  } catch (const Error&) {
    return false;  // a broken summary: the scan reads what the data section holds
  }
}

namespace {

/// The Schema, Channel and Message records of [c.p, c.end) (the records of one chunk, or the data
/// section). Stops at DataEnd or Footer (returns true) or at a broken record (throws).
struct RecordSink {
  SchemaMap& schemas;
  std::vector<McapChannel>& channels;
  std::vector<McapMessageRef>& messages;
  std::size_t chunk;
  const unsigned char* base;
};

void take_message(const Record& r, const unsigned char* record_start, RecordSink& s) {
  Cursor b = r.body;
  McapMessageRef ref;
  ref.channel = b.get<std::uint16_t>();
  b.get<std::uint32_t>();  // sequence
  ref.log_time = b.get<std::uint64_t>();
  b.get<std::uint64_t>();  // publish_time
  ref.chunk = s.chunk;
  ref.offset = static_cast<std::uint64_t>(record_start - s.base);
  s.messages.push_back(ref);
}

}  // namespace

void McapReader::scan() {
  SchemaMap schemas;
  Cursor c{data_ + 8, data_ + size_};
  RecordSink top{schemas, channels_, messages_, static_cast<std::size_t>(-1), data_};
  while (true) {
    const std::size_t at = static_cast<std::size_t>(c.p - data_);
    if (c.left() == 0) {
      truncation_ = path_ + ": ends at byte " + std::to_string(size_) + " without the end of its data section (cut short?)";
      return;
    }
    Record r;
    try {
      r = next_record(c);
    } catch (const Error& e) {
      truncation_ = path_ + ": cut short at byte " + std::to_string(at) + " of " + std::to_string(size_) + ": " + e.what();
      return;
    }
    try {
      if (r.op == kDataEnd || r.op == kFooter) {
        if (std::memcmp(data_ + size_ - 8, kMagic, 8) != 0)
          truncation_ = path_ + ": cut short after its data section (byte " + std::to_string(size_) + ", no footer)";
        return;
      }
      if (r.op == kSchema) parse_schema(r.body, schemas);
      else if (r.op == kChannel) add_channel(channels_, parse_channel(r.body, schemas));
      else if (r.op == kMessage) take_message(r, data_ + at, top);
      if (r.op != kChunk) continue;
      chunks_.push_back(parse_chunk(r.body, data_));
      std::string buffer;
      const std::string_view records = chunk_records(chunks_.back(), buffer);
      const auto* base = reinterpret_cast<const unsigned char*>(records.data());
      RecordSink inner{schemas, channels_, messages_, chunks_.size() - 1, base};
      for (Cursor k{base, base + records.size()}; k.left() > 0;) {
        const unsigned char* start = k.p;
        const Record ir = next_record(k);
        if (ir.op == kSchema) parse_schema(ir.body, schemas);
        else if (ir.op == kChannel) add_channel(channels_, parse_channel(ir.body, schemas));
        else if (ir.op == kMessage) take_message(ir, start, inner);
      }
    } catch (const Error& e) {
      if (truncation_.empty()) truncation_ = path_ + ": record at byte " + std::to_string(at) + ": " + e.what();
    }
  }
}

namespace {

/// Streams a chunk's records out of a decompressor into `out`, which grows with what comes out (up
/// to `stored`, the chunk's uncompressed size) instead of being sized from the stored size first:
/// a chunk that claims 2 GiB and holds 1 KiB costs 1 KiB. `step(dst, room, &written, &read)`
/// writes up to `room` bytes, says how many input bytes it took, and returns whether the stream
/// has ended. Throws Error when the output is not `stored` bytes long.
template <typename Step>
void inflate(std::string& out, std::uint64_t stored, const char* what, Step&& step) {
  constexpr std::size_t kFirst = 1 << 20;
  const auto target = static_cast<std::size_t>(stored);
  std::size_t produced = 0;
  out.resize(std::min(target, kFirst));  // keeps the capacity of earlier chunks
  for (;;) {
    if (produced == out.size() && out.size() < target) out.resize(std::min(target, 2 * out.size()));
    std::size_t written = 0, read = 0;
    const bool ended = step(out.data() + produced, out.size() - produced, &written, &read);
    produced += written;
    if (ended) break;
    if (written == 0 && produced == target && read == 0)  // full, and the stream still going
      throw Error(std::string(what) + " chunk: decompresses to more than the stored uncompressed size");
    if (written == 0 && read == 0) throw Error(std::string(what) + " chunk: the stream is cut short");
  }
  if (produced != target) throw Error(std::string(what) + " chunk: decompressed to a size other than the stored one");
  out.resize(produced);
}

}  // namespace

std::string_view McapReader::chunk_records(const Chunk& c, std::string& out) const {
  const char* src = reinterpret_cast<const char*>(data_ + c.records_offset);
  const std::size_t n = static_cast<std::size_t>(c.records_length);
  if (c.compression.empty()) return std::string_view(src, n);  // as they are in the file: no copy
  if (c.uncompressed_size > kMaxChunk)
    throw Error("chunk claims " + std::to_string(c.uncompressed_size) + " uncompressed bytes (more than 2 GiB)");
  if (c.compression == "zstd") {
    const unsigned long long content = ZSTD_getFrameContentSize(src, n);
    if (content != ZSTD_CONTENTSIZE_UNKNOWN && content != ZSTD_CONTENTSIZE_ERROR && content != c.uncompressed_size)
      throw Error("zstd chunk: the stored uncompressed size does not match the frame's");
    std::unique_ptr<ZSTD_DCtx, std::size_t (*)(ZSTD_DCtx*)> ctx(ZSTD_createDCtx(), ZSTD_freeDCtx);
    if (!ctx) throw Error("zstd: cannot create a context");
    ZSTD_inBuffer in{src, n, 0};
    inflate(out, c.uncompressed_size, "zstd", [&](char* dst, std::size_t room, std::size_t* written, std::size_t* read) {
      ZSTD_outBuffer ob{dst, room, 0};
      const std::size_t before = in.pos;
      const std::size_t ret = ZSTD_decompressStream(ctx.get(), &ob, &in);
      if (ZSTD_isError(ret)) throw Error(std::string("zstd chunk: ") + ZSTD_getErrorName(ret));
      *written = ob.pos;
      *read = in.pos - before;
      return ret == 0 && in.pos == in.size;  // the last frame decoded and flushed
    });
    return out;
  }
  if (c.compression == "lz4") {
    LZ4F_dctx* raw = nullptr;
    if (LZ4F_isError(LZ4F_createDecompressionContext(&raw, LZ4F_VERSION))) throw Error("lz4: cannot create a context");
    std::unique_ptr<LZ4F_dctx, LZ4F_errorCode_t (*)(LZ4F_dctx*)> ctx(raw, LZ4F_freeDecompressionContext);
    std::size_t in_pos = 0;
    inflate(out, c.uncompressed_size, "lz4", [&](char* dst, std::size_t room, std::size_t* written, std::size_t* read) {
      std::size_t in_len = n - in_pos, out_len = room;
      const std::size_t ret = LZ4F_decompress(ctx.get(), dst, &out_len, src + in_pos, &in_len, nullptr);
      if (LZ4F_isError(ret)) throw Error(std::string("lz4 chunk: ") + LZ4F_getErrorName(ret));
      in_pos += in_len;
      *written = out_len;
      *read = in_len;
      return ret == 0 || (in_pos == n && out_len == 0);  // the frame ended, or the input ran out
    });
    return out;
  }
  throw Error("chunk compression '" + quote_for_message(c.compression) + "' is not supported (zstd, lz4 or none)");
}

std::string McapReader::message_data(const McapMessageRef& ref) const { return std::string(message_view(ref)); }

std::string_view McapReader::locate(const McapMessageRef& ref, bool* in_file) const {
  std::string_view bytes(reinterpret_cast<const char*>(data_), size_);
  if (ref.chunk != static_cast<std::size_t>(-1)) {
    if (ref.chunk >= chunks_.size()) throw Error(path_ + ": a message names a chunk that does not exist");
    const Chunk& c = chunks_[ref.chunk];
    if (c.compression.empty()) {
      bytes = chunk_records(c, t_cache.data);
    } else {
      if (t_cache.owner != id_ || t_cache.chunk != ref.chunk) {
        t_cache.owner = 0;
        t_cache.view = chunk_records(c, t_cache.data);
        t_cache.owner = id_;
        t_cache.chunk = ref.chunk;
      }
      bytes = t_cache.view;
    }
  }
  const auto* base = reinterpret_cast<const unsigned char*>(bytes.data());
  const std::size_t size = bytes.size();
  if (ref.offset > size) throw Error(path_ + ": a message index points past its chunk");
  Cursor c{base + ref.offset, base + size};
  const Record r = next_record(c);
  if (r.op != kMessage || r.body.left() < 22) throw Error(path_ + ": a message index points at no message");
  *in_file = base >= data_ && base < data_ + size_;
  return {reinterpret_cast<const char*>(r.body.p + 22), r.body.left() - 22};
}

std::string_view McapReader::locate_prefaulted(const McapMessageRef& ref, bool* in_file) const {
  const std::string_view out = locate(ref, in_file);
  if (mapped_ && *in_file) prefault(out);
  return out;
}

std::string_view McapReader::message_view(const McapMessageRef& ref) const {
  bool in_file = false;
  return locate_prefaulted(ref, &in_file);
}

std::optional<std::string_view> McapReader::message_copy(const McapMessageRef& ref, ReadBuffer& buf) const {
  bool in_file = false;
  const std::string_view v = locate(ref, &in_file);
  if (!in_file) return std::nullopt;
  if (!mapped_ || fd_ < 0) return v;  // held in memory: already the process's own bytes
  unsigned char* dst = buf.reserve(v.size());
  const auto at = static_cast<std::size_t>(reinterpret_cast<const unsigned char*>(v.data()) - data_);
  for (std::size_t done = 0; done < v.size();) {
    const ssize_t got = ::pread(fd_, dst + done, v.size() - done, static_cast<off_t>(at + done));
    if (got < 0 && errno == EINTR) continue;
    if (got < 0) throw Error(path_ + ": cannot read a message at byte " + std::to_string(at + done) + ": " + std::strerror(errno));
    if (got == 0) throw Error(path_ + ": the file ends at byte " + std::to_string(at + done) + ", inside a message it held when opened");
    done += static_cast<std::size_t>(got);
  }
  return std::string_view(reinterpret_cast<const char*>(dst), v.size());
}

std::optional<std::string_view> McapReader::message_in_place(const McapMessageRef& ref) const {
  bool in_file = false;
  const std::string_view v = locate_prefaulted(ref, &in_file);
  if (!in_file) return std::nullopt;
  return v;
}

void McapReader::prefault(std::string_view bytes) const {
  // A large message read from the map would otherwise take a page fault every 16 pages or so
  // (the kernel's fault-around): one call maps them all. Best effort: an older kernel without
  // MADV_POPULATE_READ refuses it, and the reads then fault as before.
  constexpr std::size_t kLarge = 1 << 20;
#ifdef MADV_POPULATE_READ
  if (bytes.size() < kLarge) return;
  const auto page = static_cast<std::uintptr_t>(::sysconf(_SC_PAGESIZE));
  const auto begin = reinterpret_cast<std::uintptr_t>(bytes.data()) / page * page;
  const auto end = reinterpret_cast<std::uintptr_t>(bytes.data() + bytes.size());
  (void)::madvise(reinterpret_cast<void*>(begin), end - begin, MADV_POPULATE_READ);
#else
  (void)bytes;
  (void)kLarge;
#endif
}

}  // namespace unveil

#include "mcap_writer.hpp"

#include <lz4frame.h>
#include <zstd.h>

#include <map>
#include <stdexcept>

namespace test {
namespace {

template <typename T>
void put(std::string& s, T v) {
  s.append(reinterpret_cast<const char*>(&v), sizeof(T));
}
void put_str(std::string& s, const std::string& v) {
  put(s, static_cast<std::uint32_t>(v.size()));
  s += v;
}
void record(std::string& out, std::uint8_t op, const std::string& body) {
  put(out, op);
  put(out, static_cast<std::uint64_t>(body.size()));
  out += body;
}

std::string compress(const std::string& raw, const std::string& how) {
  if (how.empty()) return raw;
  std::string out;
  if (how == "zstd") {
    out.resize(ZSTD_compressBound(raw.size()));
    out.resize(ZSTD_compress(out.data(), out.size(), raw.data(), raw.size(), 3));
  } else {
    out.resize(LZ4F_compressFrameBound(raw.size(), nullptr));
    out.resize(LZ4F_compressFrame(out.data(), out.size(), raw.data(), raw.size(), nullptr));
  }
  return out;
}

std::string message_body(const McapOut& m, std::uint32_t seq) {
  std::string b;
  put(b, m.channel);
  put(b, seq);
  put(b, m.log_time);
  put(b, m.log_time);
  return b + m.data;
}

}  // namespace

std::string write_mcap(const std::vector<McapChannelSpec>& channels, const std::vector<McapOut>& messages,
                       const McapWriteOptions& opt) {
  std::string out("\x89MCAP0\r\n", 8);
  std::string h;
  put_str(h, "ros2");
  put_str(h, "unveil tests");
  record(out, 0x01, h);
  std::string defs;  // schemas and channels
  for (const auto& c : channels) {
    std::string s;
    put(s, c.id);
    put_str(s, c.schema_name);
    put_str(s, "ros2msg");
    put_str(s, "");
    record(defs, 0x03, s);
    std::string ch;
    put(ch, c.id);
    put(ch, c.id);
    put_str(ch, c.topic);
    put_str(ch, "cdr");
    put(ch, std::uint32_t{0});
    record(defs, 0x04, ch);
  }
  out += defs;
  std::string indexes;
  for (std::size_t first = 0; first < messages.size(); first += opt.chunked ? opt.per_chunk : messages.size()) {
    const std::size_t last = opt.chunked ? std::min(messages.size(), first + opt.per_chunk) : messages.size();
    if (!opt.chunked) {
      for (std::size_t i = first; i < last; ++i) record(out, 0x05, message_body(messages[i], static_cast<std::uint32_t>(i)));
      continue;
    }
    std::string raw;
    std::map<std::uint16_t, std::string> per_channel;  // message index entries
    for (std::size_t i = first; i < last; ++i) {
      put(per_channel[messages[i].channel], messages[i].log_time);
      put(per_channel[messages[i].channel], static_cast<std::uint64_t>(raw.size()));
      record(raw, 0x05, message_body(messages[i], static_cast<std::uint32_t>(i)));
    }
    const std::string packed = compress(raw, opt.compression);
    std::string c;
    put(c, messages[first].log_time);
    put(c, messages[last - 1].log_time);
    put(c, static_cast<std::uint64_t>(raw.size()));
    put(c, std::uint32_t{0});
    put_str(c, opt.compression);
    put(c, static_cast<std::uint64_t>(packed.size()));
    c += packed;
    const std::uint64_t chunk_start = out.size();
    record(out, 0x06, c);
    const std::uint64_t chunk_length = out.size() - chunk_start;
    std::string offsets;
    const std::uint64_t mi_start = out.size();
    for (const auto& [ch, entries] : per_channel) {
      put(offsets, ch);
      put(offsets, static_cast<std::uint64_t>(out.size()));
      std::string mi;
      put(mi, ch);
      put(mi, static_cast<std::uint32_t>(entries.size()));
      mi += entries;
      record(out, 0x07, mi);
    }
    std::string ci;
    put(ci, messages[first].log_time);
    put(ci, messages[last - 1].log_time);
    put(ci, chunk_start);
    put(ci, chunk_length);
    put(ci, static_cast<std::uint32_t>(offsets.size()));
    ci += offsets;
    put(ci, static_cast<std::uint64_t>(out.size() - mi_start));
    put_str(ci, opt.compression);
    put(ci, static_cast<std::uint64_t>(packed.size()));
    put(ci, static_cast<std::uint64_t>(raw.size()));
    record(indexes, 0x08, ci);
  }
  record(out, 0x0F, std::string(4, '\0'));  // DataEnd
  std::uint64_t summary_start = 0;
  if (opt.summary) {
    summary_start = out.size();
    out += defs + indexes;
  }
  std::string f;
  put(f, summary_start);
  put(f, std::uint64_t{0});
  put(f, std::uint32_t{0});
  record(out, 0x02, f);
  out.append("\x89MCAP0\r\n", 8);
  return out;
}

}  // namespace test

// A small MCAP writer for the tests (the fixtures' regeneration uses the official one, see
// data/recordings/): records, chunks compressed with none, zstd or lz4, and optionally the summary
// section with chunk and message indexes, so the reader's summary path and its linear scan both
// get exercised, and broken files can be made on purpose.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

namespace test {

struct McapOut {
  std::uint16_t channel = 0;
  std::uint64_t log_time = 0;
  std::string data;
};

struct McapChannelSpec {
  std::uint16_t id = 0;
  std::string topic, schema_name;
};

struct McapWriteOptions {
  std::string compression;      ///< "", "zstd" or "lz4"
  bool chunked = true;
  bool summary = true;          ///< chunk and message indexes after DataEnd
  std::size_t per_chunk = 2;    ///< messages per chunk
};

std::string write_mcap(const std::vector<McapChannelSpec>& channels, const std::vector<McapOut>& messages,
                       const McapWriteOptions& opt);

}  // namespace test

// A reader of MCAP files (https://mcap.dev/spec, version 0): the ROS 2 bag format. It maps the
// file, takes the channels and the message offsets from the summary section (chunk and message
// indexes) when the file has a complete one, and otherwise scans the data section record by
// record, so that a file cut short (a crashed recorder) still gives every complete message before
// the cut. Chunks may be uncompressed, zstd or lz4 (frame format). Every size read from the file
// is checked against the file before it is used.
#pragma once
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "unveil/io/read_buffer.hpp"

namespace unveil {

/// One channel (a topic) of an MCAP file.
struct McapChannel {
  std::uint16_t id = 0;  ///< channel id, as the messages name it
  /// The topic and its message encoding ("cdr" for ROS 2).
  ///@{
  std::string topic, message_encoding;
  ///@}
  /// The schema's name and encoding, e.g. "sensor_msgs/msg/PointCloud2", "ros2msg".
  ///@{
  std::string schema_name, schema_encoding;
  ///@}
};

/// Where one message's bytes are: in the file (chunk = npos) or in a chunk's decompressed records.
struct McapMessageRef {
  std::uint16_t channel = 0;  ///< id of the message's channel
  std::uint64_t log_time = 0;  ///< [ns]
  std::size_t chunk = static_cast<std::size_t>(-1);  ///< index of its chunk, or npos if in the file
  std::uint64_t offset = 0;  ///< of the Message record (opcode byte), in the file or the chunk
};

/// An indexed MCAP file, mapped or held in memory.
class McapReader {
 public:
  /// Opens and indexes `path`; throws Error with a one-line message when it is not an MCAP file or
  /// its first record is already broken.
  explicit McapReader(const std::string& path);
  /// Reads MCAP bytes held in memory; `name` stands for the file in messages.
  McapReader(std::string bytes, const std::string& name);
  ~McapReader();
  McapReader(const McapReader&) = delete;
  McapReader& operator=(const McapReader&) = delete;

  /// The file's path (or the name given for bytes in memory).
  const std::string& path() const { return path_; }
  /// Every channel of the file.
  const std::vector<McapChannel>& channels() const { return channels_; }
  /// The channel with `id`; nullptr when there is none.
  const McapChannel* channel(std::uint16_t id) const;
  /// Every message, ordered by log time (file order among equal times).
  const std::vector<McapMessageRef>& messages() const { return messages_; }
  /// The bytes of one message. Thread-safe (each thread keeps its last decompressed chunk).
  std::string message_data(const McapMessageRef& ref) const;
  /// The same without a copy: a view into the mapped file (a message outside a chunk or in an
  /// uncompressed one), or into this thread's last decompressed chunk, valid until this thread's
  /// next message_view of another chunk of a compressed file, and while the reader lives.
  std::string_view message_view(const McapMessageRef& ref) const;
  /// The bytes of one message in `buf` (read from the file with pread, for a caller that wants
  /// its own copy; replay reads them in place, message_in_place), or in the file's own bytes when
  /// it was read from memory; valid while `buf` and the reader live. Empty when the message is in
  /// a compressed chunk (message_view gives it).
  std::optional<std::string_view> message_copy(const McapMessageRef& ref, ReadBuffer& buf) const;
  /// The bytes of one message where they lie in the file (a message outside a chunk or in an
  /// uncompressed one), valid while the reader lives, with the pages of a large one mapped at once
  /// (madvise MADV_POPULATE_READ): a reader of its points then takes no page fault. Empty when the
  /// message is in a compressed chunk (message_view gives it).
  std::optional<std::string_view> message_in_place(const McapMessageRef& ref) const;
  /// Non-empty when the file does not end properly or a chunk cannot be read: where and why.
  const std::string& truncation() const { return truncation_; }
  /// Whether the index came from the summary section (rather than a scan of the data section).
  bool used_summary() const { return used_summary_; }

  /// One Chunk record of the file.
  struct Chunk {
    /// Offset and length of its (compressed) records in the file, and their size decompressed.
    ///@{
    std::uint64_t records_offset = 0, records_length = 0, uncompressed_size = 0;
    ///@}
    std::string compression;  ///< "zstd", "lz4" or empty (none)
  };

 private:
  void index();
  bool read_summary();
  void scan();
  /// The records of chunk `c`: a view into the file when uncompressed, else decompressed into `out`.
  std::string_view chunk_records(const Chunk& c, std::string& out) const;
  /// The message's bytes (in the map, the held bytes or this thread's decompressed chunk), and
  /// whether they lie in the file's own bytes.
  std::string_view locate(const McapMessageRef& ref, bool* in_file) const;
  /// Maps the pages of a large message read from the file at once (madvise MADV_POPULATE_READ).
  void prefault(std::string_view bytes) const;
  /// locate(), the message's pages mapped at once when it lies in the mapped file (prefault).
  std::string_view locate_prefaulted(const McapMessageRef& ref, bool* in_file) const;

  std::string path_;
  std::string owned_;  ///< the bytes when read from memory (data_ points into them), else empty
  bool mapped_ = false;
  int fd_ = -1;  ///< the mapped file, open for message_copy()
  const unsigned char* data_ = nullptr;
  std::size_t size_ = 0;
  std::vector<McapChannel> channels_;
  std::vector<Chunk> chunks_;
  std::vector<McapMessageRef> messages_;
  std::string truncation_;
  bool used_summary_ = false;
  std::uint64_t id_ = 0;  ///< tells the per-thread chunk caches apart
};

}  // namespace unveil

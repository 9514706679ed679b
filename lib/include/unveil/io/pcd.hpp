/// @file
/// PCD in and out, for files and pipes ("-" is stdin / stdout). Reading validates the header and
/// the data size before PCL sees the bytes: PCL 1.13's reader crashes on empty files, random
/// bytes and truncated binary_compressed data.
#pragma once
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "unveil/perception/cloud.hpp"

namespace unveil {

/// A cloud read from a PCD, with which of the optional fields the file had.
struct PcdCloud {
  Cloud cloud;          ///< x y z always; rgb and label zero when the file lacks them
  /// The file has an rgb (or rgba) field.
  bool has_rgb = false;
  /// The file has a label field.
  bool has_label = false;
};

/// Reads a PCD (ascii, binary or binary_compressed) from `path`, or stdin for "-". Throws Error
/// with a one-line message naming the file and the problem when it is missing, unreadable,
/// malformed, truncated or has no x y z fields. Field types are converted (label may be any
/// integer or float type; rgb may be packed as F 4 or U 4, "rgb" or "rgba").
PcdCloud read_pcd(const std::string& path);

/// Parses an in-memory PCD; `name` is used in error messages. Same checks as read_pcd.
PcdCloud parse_pcd(const std::string& bytes, const std::string& name);

/// The DATA kinds of a PCD file.
enum class PcdFormat { ascii, binary, binary_compressed };

/// "ascii", "binary" or "binary_compressed"; throws Error naming `what` and the text otherwise.
PcdFormat parse_pcd_format(const std::string& text, const std::string& what = "--format");

/// Writes the fields x y z [rgb] [label] to `path`, or stdout for "-". A file is written under a
/// temporary name in the same directory and renamed into place, so a crash never leaves half of
/// it. Throws Error on failure.
void write_pcd(const std::string& path, const Cloud& cloud, bool with_rgb, bool with_label,
               PcdFormat format = PcdFormat::binary);

/// One field of the points of write_pcd_fields(): PCL's (and ROS's) PointField.
struct PcdField {
  std::string name;           ///< e.g. "x", "rgb", "intensity"
  std::uint32_t offset = 0;    ///< [bytes] from the start of a point
  std::uint8_t datatype = 0;   ///< 1 INT8 2 UINT8 3 INT16 4 UINT16 5 INT32 6 UINT32 7 FLOAT32 8 FLOAT64
  std::uint32_t count = 1;     ///< elements in the field
};

/// Writes points of any fields as they are (e.g. a PointCloud2's), `width` x `height` of
/// `point_step` bytes each, rows packed (`data` holds width * height * point_step bytes, little
/// endian), through a temporary file and a rename. Bytes between the fields are dropped. Throws
/// Error on a layout that does not fit the data.
void write_pcd_fields(const std::string& path, std::uint32_t width, std::uint32_t height,
                      const std::vector<PcdField>& fields, std::uint32_t point_step, std::string_view data,
                      bool is_dense, PcdFormat format);

/// Writes `bytes` to `path` (stdout for "-") through a temporary file and a rename.
void write_file_atomic(const std::string& path, const std::string& bytes);

/// Reads a whole file, or stdin for "-"; throws Error naming the file when it cannot.
std::string read_file_bytes(const std::string& path);

}  // namespace unveil

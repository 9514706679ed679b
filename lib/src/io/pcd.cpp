#include "unveil/io/pcd.hpp"

#include <pcl/PCLPointCloud2.h>
#include <pcl/conversions.h>
#include <pcl/console/print.h>
#include <pcl/io/pcd_io.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iostream>
#include <iterator>
#include <sstream>

#include "unveil/core/error.hpp"

namespace unveil {

namespace {

std::string display_name(const std::string& path) { return path == "-" ? "<stdin>" : path; }

std::vector<std::string> split_ws(const std::string& line) {
  std::istringstream is(line);
  return {std::istream_iterator<std::string>(is), std::istream_iterator<std::string>()};
}

bool parse_uint(const std::string& s, std::uint64_t& v) {
  if (s.empty() || s.size() > 12) return false;
  v = 0;
  for (char c : s) {
    if (c < '0' || c > '9') return false;
    v = v * 10 + static_cast<std::uint64_t>(c - '0');
  }
  return true;
}

struct Header {
  std::vector<std::string> fields;
  std::vector<std::uint64_t> sizes, counts;
  std::vector<char> types;
  std::uint64_t width = 0, height = 1, points = 0;
  bool has_points = false;
  std::string data;
  std::size_t data_offset = 0;
};

[[noreturn]] void fail_pcd(const std::string& name, const std::string& what) {
  throw Error(name + ": not a valid PCD file: " + what);
}

// Which of the required header lines were seen.
struct HeaderLinesSeen {
  bool fields = false, size = false, type = false, width = false;
};

// One header line KEY VALUE... into h. True at the DATA line, which ends the header; `pos` is the
// offset just after that line.
bool read_header_line(const std::string& key, const std::vector<std::string>& rest, std::size_t pos, std::size_t n_bytes,
                      Header& h, HeaderLinesSeen& seen, const std::string& name) {
  if (key == "VERSION" || key == "VIEWPOINT") return false;
  if (key == "FIELDS" || key == "COLUMNS") {
    h.fields = rest; seen.fields = true;
  } else if (key == "SIZE" || key == "COUNT") {
    auto& dst = key == "SIZE" ? h.sizes : h.counts;
    for (const auto& t : rest) {
      std::uint64_t v = 0;
      if (!parse_uint(t, v) || v == 0 || v > 1024) fail_pcd(name, key + " has a bad value '" + quote_for_message(t) + "'");
      dst.push_back(v);
    }
    if (key == "SIZE") seen.size = true;
  } else if (key == "TYPE") {
    for (const auto& t : rest) {
      if (t.size() != 1 || (t[0] != 'F' && t[0] != 'I' && t[0] != 'U')) fail_pcd(name, "TYPE has a bad value '" + quote_for_message(t) + "'");
      h.types.push_back(t[0]);
    }
    seen.type = true;
  } else if (key == "WIDTH" || key == "HEIGHT" || key == "POINTS") {
    std::uint64_t v = 0;
    if (rest.size() != 1 || !parse_uint(rest[0], v)) fail_pcd(name, key + " is not a non-negative integer");
    if (key == "WIDTH") { h.width = v; seen.width = true; }
    if (key == "HEIGHT") h.height = v;
    if (key == "POINTS") { h.points = v; h.has_points = true; }
  } else if (key == "DATA") {
    if (rest.size() != 1) fail_pcd(name, "DATA needs one of ascii, binary, binary_compressed");
    h.data = rest[0];
    h.data_offset = std::min(pos, n_bytes);
    return true;
  } else {
    fail_pcd(name, "unknown header line '" + quote_for_message(key) + "'");
  }
  return false;
}

// The header's lines up to DATA (at most 64) into h: text only, every key known.
HeaderLinesSeen read_header_lines(const std::string& bytes, Header& h, const std::string& name) {
  HeaderLinesSeen seen;
  std::size_t pos = 0;
  for (int line_no = 0; pos < bytes.size() && line_no < 64; ++line_no) {
    std::size_t eol = bytes.find('\n', pos);
    if (eol == std::string::npos) eol = bytes.size();
    std::string line = bytes.substr(pos, eol - pos);
    pos = eol + 1;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    for (char c : line)
      if (static_cast<unsigned char>(c) < 9 || (static_cast<unsigned char>(c) > 13 && static_cast<unsigned char>(c) < 32))
        fail_pcd(name, "binary bytes in the header");
    if (line.empty() || line[0] == '#') continue;
    const auto tok = split_ws(line);
    if (tok.empty()) continue;
    const std::vector<std::string> rest(tok.begin() + 1, tok.end());
    if (read_header_line(tok[0], rest, pos, bytes.size(), h, seen, name)) break;
  }
  return seen;
}

// The header's lines agree with each other: FIELDS, SIZE, TYPE and COUNT, WIDTH x HEIGHT = POINTS.
void check_header_layout(Header& h, const HeaderLinesSeen& seen, const std::string& name) {
  if (h.data.empty()) fail_pcd(name, "no DATA line");
  if (h.data != "ascii" && h.data != "binary" && h.data != "binary_compressed")
    fail_pcd(name, "DATA '" + quote_for_message(h.data) + "' is not ascii, binary or binary_compressed");
  if (!seen.fields || h.fields.empty()) fail_pcd(name, "no FIELDS line");
  if (h.fields.size() > 1024) fail_pcd(name, "more than 1024 FIELDS");
  if (!seen.size || !seen.type) fail_pcd(name, "no SIZE or TYPE line");
  if (!seen.width) fail_pcd(name, "no WIDTH line");
  const std::size_t nf = h.fields.size();
  if (h.counts.empty()) h.counts.assign(nf, 1);
  if (h.sizes.size() != nf || h.types.size() != nf || h.counts.size() != nf)
    fail_pcd(name, "FIELDS, SIZE, TYPE and COUNT have different lengths");
  for (std::size_t i = 0; i < nf; ++i) {
    const auto s = h.sizes[i];
    const bool ok = (h.types[i] == 'F' && (s == 4 || s == 8)) || (h.types[i] != 'F' && (s == 1 || s == 2 || s == 4 || s == 8));
    if (!ok) fail_pcd(name, "field '" + quote_for_message(h.fields[i]) + "' has an unsupported TYPE/SIZE pair");
  }
  if (h.height == 0 && h.width != 0) fail_pcd(name, "HEIGHT is 0");
  if (h.width > 100000000 || h.height > 100000000 || h.width * h.height > 200000000ULL)
    fail_pcd(name, "WIDTH x HEIGHT is too large");
  if (!h.has_points) fail_pcd(name, "no POINTS line");  // PCL's reader requires it
  if (h.points != h.width * h.height) fail_pcd(name, "POINTS differs from WIDTH x HEIGHT");
}

// The body after DATA can hold the points the header claims.
void check_header_body(const Header& h, const std::string& bytes, const std::string& name) {
  std::uint64_t point_step = 0, elements = 0;
  for (std::size_t i = 0; i < h.fields.size(); ++i) {
    point_step += h.sizes[i] * h.counts[i];
    elements += h.counts[i];
  }
  if (point_step > (1u << 20)) fail_pcd(name, "a point is larger than 1 MiB");
  const std::uint64_t body = bytes.size() - h.data_offset;
  const std::uint64_t need = point_step * h.points;
  // ascii: every value is at least one character and one separator. PCL allocates the whole cloud
  // from the header before it reads a value, so a tiny file must not claim a huge cloud.
  if (h.data == "ascii" && h.points > 0 && body + 1 < 2 * elements * h.points)
    fail_pcd(name, "truncated ascii data (" + std::to_string(body) + " bytes cannot hold " + std::to_string(h.points) + " points)");
  // A cut in the middle of the last number would silently change its value: PCL's writer ends
  // every point with a newline, so a body that does not is taken as truncated.
  if (h.data == "ascii" && h.points > 0 && bytes.back() != '\n' && bytes.back() != '\r')
    fail_pcd(name, "truncated ascii data (no newline after the last point)");
  if (h.data == "binary" && body < need)
    fail_pcd(name, "truncated binary data (" + std::to_string(body) + " of " + std::to_string(need) + " bytes)");
  if (h.data == "binary_compressed" && h.points > 0) {
    if (body < 8) fail_pcd(name, "truncated binary_compressed data (no size words)");
    std::uint32_t sizes[2];
    std::memcpy(sizes, bytes.data() + h.data_offset, 8);
    if (sizes[0] > body - 8) fail_pcd(name, "truncated binary_compressed data");
    if (sizes[1] != need) fail_pcd(name, "binary_compressed data decompresses to the wrong size");
    // LZF expands at most ~132x; anything claiming more is corrupt.
    if (static_cast<std::uint64_t>(sizes[1]) > 200ULL * sizes[0] + 1024) fail_pcd(name, "corrupt binary_compressed sizes");
  }
}

// Our own reading of the header: every check PCL skips before it trusts the numbers.
Header check_header(const std::string& bytes, const std::string& name) {
  if (bytes.empty()) fail_pcd(name, "the file is empty");
  Header h;
  const HeaderLinesSeen seen = read_header_lines(bytes, h, name);
  check_header_layout(h, seen, name);
  check_header_body(h, bytes, name);
  return h;
}

// PCL's ascii reader takes what it can from each token ("abc" reads as 0, "1,5" as 1, "-1" in a
// U field wraps, a line with too many values loses the extras, lines after POINTS are ignored),
// so a garbled ascii body would load as a different cloud without a word. Every value is checked
// here against its field's TYPE and SIZE, and the number of points and values against the header.
bool ascii_value_ok(const std::string& tok, char type, std::uint64_t size) {
  if (tok.empty()) return false;
  if (type == 'F') {
    for (char c : tok)
      if (c == 'x' || c == 'X' || c == ',') return false;  // hex floats, decimal commas
    const char* b = tok.c_str();
    char* end = nullptr;
    errno = 0;
    const double v = std::strtod(b, &end);
    if (end != b + tok.size()) return false;
    // Overflow of a finite-looking number ("1e999") would silently become inf.
    const bool literal = std::isnan(v) || (std::isinf(v) && errno != ERANGE);
    if (!literal && (!std::isfinite(v) || (size == 4 && std::abs(v) > 3.4028234663852886e38))) return false;
    return true;
  }
  std::size_t i = 0;
  bool neg = false;
  if (tok[0] == '+' || tok[0] == '-') { neg = tok[0] == '-'; i = 1; }
  if (i == tok.size() || tok.size() - i > 20) return false;
  std::uint64_t mag = 0;
  for (; i < tok.size(); ++i) {
    if (tok[i] < '0' || tok[i] > '9') return false;
    const auto d = static_cast<std::uint64_t>(tok[i] - '0');
    if (mag > (UINT64_MAX - d) / 10) return false;
    mag = mag * 10 + d;
  }
  const unsigned bits = static_cast<unsigned>(8 * size);
  if (type == 'U') return (!neg || mag == 0) && (bits == 64 || mag <= (std::uint64_t{1} << bits) - 1);
  const std::uint64_t lim = std::uint64_t{1} << (bits - 1);  // I: -lim .. lim-1
  return neg ? mag <= lim : mag < lim;
}

void check_ascii_body(const std::string& bytes, const Header& h, const std::string& name) {
  auto fail = [&](const std::string& what) { throw Error(name + ": not a valid PCD file: " + what); };
  std::vector<std::size_t> field_of;  // value index -> field index
  for (std::size_t f = 0; f < h.fields.size(); ++f)
    for (std::uint64_t c = 0; c < h.counts[f]; ++c) field_of.push_back(f);
  std::uint64_t point = 0, line_no = 0;
  std::size_t pos = h.data_offset;
  std::vector<std::string> tok;
  while (pos < bytes.size()) {
    std::size_t eol = bytes.find('\n', pos);
    if (eol == std::string::npos) eol = bytes.size();
    ++line_no;
    tok.clear();
    for (std::size_t i = pos; i < eol;) {  // PCL splits on space, tab and carriage return
      while (i < eol && (bytes[i] == ' ' || bytes[i] == '\t' || bytes[i] == '\r')) ++i;
      std::size_t j = i;
      while (j < eol && bytes[j] != ' ' && bytes[j] != '\t' && bytes[j] != '\r') ++j;
      if (j > i) tok.emplace_back(bytes, i, j - i);
      i = j;
    }
    pos = eol + 1;
    if (tok.empty()) continue;  // PCL skips empty lines
    const std::string where = "ascii data line " + std::to_string(line_no);
    if (point == h.points) fail(where + ": more points than POINTS " + std::to_string(h.points));
    if (tok.size() != field_of.size())
      fail(where + " has " + std::to_string(tok.size()) + " values, the header says " + std::to_string(field_of.size()));
    for (std::size_t v = 0; v < tok.size(); ++v) {
      const std::size_t f = field_of[v];
      if (h.fields[f] == "_") continue;  // padding: PCL skips it
      if (!ascii_value_ok(tok[v], h.types[f], h.sizes[f]))
        fail(where + ": field " + quote_for_message(h.fields[f]) + " = '" + quote_for_message(tok[v]) +
             "' is not a " + (h.types[f] == 'F' ? "number" : "TYPE " + std::string(1, h.types[f]) + " SIZE " + std::to_string(h.sizes[f]) + " integer"));
    }
    ++point;
  }
  if (point != h.points) fail("truncated ascii data (" + std::to_string(point) + " of " + std::to_string(h.points) + " points)");
}

int field_index(const pcl::PCLPointCloud2& c, const char* name) {
  for (std::size_t i = 0; i < c.fields.size(); ++i)
    if (c.fields[i].name == name) return static_cast<int>(i);
  return -1;
}

double read_as_double(const std::uint8_t* p, std::uint8_t datatype) {
  switch (datatype) {
    case pcl::PCLPointField::INT8: { std::int8_t v; std::memcpy(&v, p, 1); return v; }
    case pcl::PCLPointField::UINT8: { std::uint8_t v; std::memcpy(&v, p, 1); return v; }
    case pcl::PCLPointField::INT16: { std::int16_t v; std::memcpy(&v, p, 2); return v; }
    case pcl::PCLPointField::UINT16: { std::uint16_t v; std::memcpy(&v, p, 2); return v; }
    case pcl::PCLPointField::INT32: { std::int32_t v; std::memcpy(&v, p, 4); return v; }
    case pcl::PCLPointField::UINT32: { std::uint32_t v; std::memcpy(&v, p, 4); return v; }
    case pcl::PCLPointField::FLOAT32: { float v; std::memcpy(&v, p, 4); return v; }
    case pcl::PCLPointField::FLOAT64: { double v; std::memcpy(&v, p, 8); return v; }
#if defined(PCL_VERSION_COMPARE)
#if PCL_VERSION_COMPARE(>=, 1, 12, 0)
    case pcl::PCLPointField::INT64: { std::int64_t v; std::memcpy(&v, p, 8); return static_cast<double>(v); }
    case pcl::PCLPointField::UINT64: { std::uint64_t v; std::memcpy(&v, p, 8); return static_cast<double>(v); }
#endif
#endif
    default: return 0.0;
  }
}

}  // namespace

std::string read_file_bytes(const std::string& path) {
  if (path == "-") {
    std::ostringstream os;
    os << std::cin.rdbuf();
    return os.str();
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path + ": cannot open (" + std::strerror(errno) + ")");
  std::ostringstream os;
  os << in.rdbuf();
  if (in.bad()) throw Error(path + ": read error");
  return os.str();
}

PcdCloud parse_pcd(const std::string& bytes, const std::string& name) {
  // PCL prints its own diagnostics to stderr; ours are the one line of the Error.
  static const bool quiet = [] { pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS); return true; }();
  (void)quiet;
  const Header h = check_header(bytes, name);
  if (h.data == "ascii") check_ascii_body(bytes, h, name);
  pcl::PCLPointCloud2 c2;
  pcl::PCDReader reader;
  Eigen::Vector4f origin;
  Eigen::Quaternionf orientation;
  int version = 0, data_type = 0;
  unsigned int data_idx = 0;
  try {
    std::istringstream hs(bytes.substr(0, h.data_offset));
    if (reader.readHeader(hs, c2, origin, orientation, version, data_type, data_idx) < 0)
      throw Error(name + ": not a valid PCD file: PCL cannot read the header");
    const int expected_type = h.data == "ascii" ? 0 : h.data == "binary" ? 1 : 2;
    if (data_type != expected_type || (h.points > 0 && data_idx != h.data_offset))
      throw Error(name + ": not a valid PCD file: PCL reads the header differently");
    if (static_cast<std::uint64_t>(c2.width) * c2.height != h.points)
      throw Error(name + ": not a valid PCD file: PCL reads a different point count");
    if (c2.width * c2.height > 0) {
      int rc = 0;
      if (data_type == 0) {
        std::istringstream body(bytes.substr(h.data_offset));
        rc = reader.readBodyASCII(body, c2, version);
      } else {
        rc = reader.readBodyBinary(reinterpret_cast<const unsigned char*>(bytes.data()), c2, version,
                                   data_type == 2, data_idx);
      }
      if (rc < 0) throw Error(name + ": not a valid PCD file: PCL cannot read the data");
    }
  } catch (const Error&) {
    throw;
  } catch (const std::exception& e) {
    throw Error(name + ": not a valid PCD file: " + e.what());
  }
  const int ix = field_index(c2, "x"), iy = field_index(c2, "y"), iz = field_index(c2, "z");
  if (ix < 0 || iy < 0 || iz < 0) throw Error(name + ": the PCD has no x y z fields");
  int irgb = field_index(c2, "rgb");
  if (irgb < 0) irgb = field_index(c2, "rgba");
  const int ilabel = field_index(c2, "label");
  PcdCloud out;
  out.has_rgb = irgb >= 0;
  out.has_label = ilabel >= 0;
  if (out.has_rgb && c2.fields[irgb].datatype != pcl::PCLPointField::FLOAT32 &&
      c2.fields[irgb].datatype != pcl::PCLPointField::UINT32 && c2.fields[irgb].datatype != pcl::PCLPointField::INT32)
    throw Error(name + ": field rgb must be a 4-byte field");
  const std::size_t n = static_cast<std::size_t>(c2.width) * c2.height;
  if (c2.data.size() < n * c2.point_step) throw Error(name + ": not a valid PCD file: data shorter than the header says");
  out.cloud.resize(n);
  out.cloud.width = c2.width;
  out.cloud.height = c2.height;
  out.cloud.is_dense = c2.is_dense != 0;
  for (std::size_t k = 0; k < n; ++k) {
    const std::uint8_t* base = c2.data.data() + k * c2.point_step;
    Point& p = out.cloud.points[k];
    p.x = static_cast<float>(read_as_double(base + c2.fields[ix].offset, c2.fields[ix].datatype));
    p.y = static_cast<float>(read_as_double(base + c2.fields[iy].offset, c2.fields[iy].datatype));
    p.z = static_cast<float>(read_as_double(base + c2.fields[iz].offset, c2.fields[iz].datatype));
    p.rgba = 0;
    if (out.has_rgb) std::memcpy(&p.rgba, base + c2.fields[irgb].offset, 4);
    p.label = 0;
    if (out.has_label) {
      const double l = read_as_double(base + c2.fields[ilabel].offset, c2.fields[ilabel].datatype);
      p.label = (l >= 0.0 && l < 4294967296.0) ? static_cast<std::uint32_t>(l) : 0u;
    }
  }
  return out;
}

PcdFormat parse_pcd_format(const std::string& text, const std::string& what) {
  if (text == "ascii") return PcdFormat::ascii;
  if (text == "binary") return PcdFormat::binary;
  if (text == "binary_compressed") return PcdFormat::binary_compressed;
  throw Error(what + ": '" + quote_for_message(text) + "' is not one of ascii, binary, binary_compressed");
}

PcdCloud read_pcd(const std::string& path) { return parse_pcd(read_file_bytes(path), display_name(path)); }

void write_file_atomic(const std::string& path, const std::string& bytes) {
  if (path == "-") {
    std::cout.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    std::cout.flush();
    if (!std::cout) throw Error("<stdout>: write failed");
    return;
  }
  const std::string tmp = path + ".tmp." + std::to_string(::getpid());
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw Error(path + ": cannot write (" + std::strerror(errno) + ")");
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    out.flush();
    if (!out) { std::remove(tmp.c_str()); throw Error(path + ": write failed"); }
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    std::remove(tmp.c_str());
    throw Error(path + ": cannot rename into place (" + std::strerror(errno) + ")");
  }
}

namespace {
template <typename PointT>
pcl::PCLPointCloud2 to_blob(const Cloud& cloud) {
  pcl::PointCloud<PointT> typed;
  pcl::copyPointCloud(cloud, typed);
  pcl::PCLPointCloud2 blob;
  pcl::toPCLPointCloud2(typed, blob);
  return blob;
}

/// Writes the PCD of `blob` to `path` (stdout for "-"), atomically.
void write_blob(const std::string& path, const pcl::PCLPointCloud2& blob, PcdFormat format);
}  // namespace

void write_pcd(const std::string& path, const Cloud& cloud, bool with_rgb, bool with_label, PcdFormat format) {
  pcl::PCLPointCloud2 blob;
  if (with_rgb && with_label) blob = to_blob<pcl::PointXYZRGBL>(cloud);
  else if (with_rgb) blob = to_blob<pcl::PointXYZRGB>(cloud);
  else if (with_label) blob = to_blob<pcl::PointXYZL>(cloud);
  else blob = to_blob<pcl::PointXYZ>(cloud);
  write_blob(path, blob, format);
}

void write_pcd_fields(const std::string& path, std::uint32_t width, std::uint32_t height,
                      const std::vector<PcdField>& fields, std::uint32_t point_step, std::string_view data,
                      bool is_dense, PcdFormat format) {
  const std::uint64_t n = static_cast<std::uint64_t>(width) * height;
  if (n * point_step != data.size())
    throw Error(display_name(path) + ": " + std::to_string(n) + " points of " + std::to_string(point_step) +
                " bytes but " + std::to_string(data.size()) + " bytes of data");
  pcl::PCLPointCloud2 blob;
  blob.width = width;
  blob.height = height;
  blob.point_step = point_step;
  blob.row_step = static_cast<std::uint32_t>(static_cast<std::uint64_t>(width) * point_step);
  blob.is_dense = is_dense;
  blob.is_bigendian = false;
  for (const PcdField& f : fields) {
    static const std::uint32_t kSize[] = {0, 1, 1, 2, 2, 4, 4, 4, 8};
    if (f.datatype < 1 || f.datatype > 8)
      throw Error(display_name(path) + ": field " + quote_for_message(f.name) + " has unknown datatype " +
                  std::to_string(f.datatype));
    if (f.name.empty() || f.name.find_first_of(" \t\n") != std::string::npos)
      throw Error(display_name(path) + ": a field name PCD cannot hold: " + quote_for_message(f.name));
    if (static_cast<std::uint64_t>(f.offset) + static_cast<std::uint64_t>(kSize[f.datatype]) * f.count > point_step)
      throw Error(display_name(path) + ": field " + quote_for_message(f.name) + " does not fit in point_step " +
                  std::to_string(point_step));
    pcl::PCLPointField pf;
    pf.name = f.name;
    pf.offset = f.offset;
    pf.datatype = f.datatype;
    pf.count = f.count;
    blob.fields.push_back(pf);
  }
  blob.data.assign(reinterpret_cast<const std::uint8_t*>(data.data()),
                   reinterpret_cast<const std::uint8_t*>(data.data()) + data.size());
  write_blob(path, blob, format);
}

namespace {
void write_blob(const std::string& path, const pcl::PCLPointCloud2& blob, PcdFormat format) {
  std::ostringstream os;
  pcl::PCDWriter writer;
  const Eigen::Vector4f origin = Eigen::Vector4f::Zero();
  const Eigen::Quaternionf orientation = Eigen::Quaternionf::Identity();
  if (format == PcdFormat::binary_compressed) {
    if (writer.writeBinaryCompressed(os, blob, origin, orientation) < 0)
      throw Error(display_name(path) + ": PCL could not compress the cloud");
  } else if (format == PcdFormat::binary) {
    os << writer.generateHeaderBinary(blob, origin, orientation) << "DATA binary\n";
    os.write(reinterpret_cast<const char*>(blob.data.data()), static_cast<std::streamsize>(blob.data.size()));
  } else {
    // PCL's own ascii writer (it prints the packed rgb float as an integer, as its reader expects).
    const std::string tmp = (path == "-" ? std::string("/tmp/unveil-ascii") : path) + ".tmp." + std::to_string(::getpid());
    if (writer.writeASCII(tmp, blob, origin, orientation, 9) < 0) {
      std::remove(tmp.c_str());
      throw Error(display_name(path) + ": cannot write");
    }
    if (path != "-") {
      if (std::rename(tmp.c_str(), path.c_str()) != 0) {
        std::remove(tmp.c_str());
        throw Error(path + ": cannot rename into place (" + std::strerror(errno) + ")");
      }
      return;
    }
    const std::string bytes = read_file_bytes(tmp);
    std::remove(tmp.c_str());
    write_file_atomic("-", bytes);
    return;
  }
  write_file_atomic(path, os.str());
}
}  // namespace

}  // namespace unveil

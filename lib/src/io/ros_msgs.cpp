#include "unveil/io/ros_msgs.hpp"

#include <cmath>
#include <cstring>
#include <limits>

#include "unveil/core/error.hpp"

namespace unveil {
namespace {

/// Reads CDR (aligned to the field size, relative to the end of the encapsulation header) or
/// ROS 1 serialization (packed, little endian). Every read checks the remaining size.
class Reader {
 public:
  Reader(std::string_view bytes, RosEncoding enc, const char* what) : b_(bytes), what_(what) {
    if (enc == RosEncoding::ros1) return;
    aligned_ = true;
    need(4);
    if (b_[0] != 0 || (b_[1] != 0 && b_[1] != 1))
      throw Error(std::string(what_) + ": not plain CDR (encapsulation " + std::to_string(static_cast<int>(b_[0])) + "," +
                  std::to_string(static_cast<int>(b_[1])) + ")");
    big_ = b_[1] == 0;
    pos_ = origin_ = 4;
  }
  template <typename T>
  T get() {
    if (aligned_) align(sizeof(T));
    need(sizeof(T));
    unsigned char raw[sizeof(T)];
    std::memcpy(raw, b_.data() + pos_, sizeof(T));
    if (big_)
      for (std::size_t i = 0; i < sizeof(T) / 2; ++i) std::swap(raw[i], raw[sizeof(T) - 1 - i]);
    T v;
    std::memcpy(&v, raw, sizeof(T));
    pos_ += sizeof(T);
    return v;
  }
  std::string string() {
    const std::uint32_t n = get<std::uint32_t>();
    need(n);
    std::string s(b_.substr(pos_, n));
    pos_ += n;
    if (aligned_ && !s.empty() && s.back() == '\0') s.pop_back();  // CDR counts the terminating NUL
    return s;
  }
  /// A byte sequence, as a view into the message's bytes.
  std::string_view bytes() {
    const std::uint32_t n = get<std::uint32_t>();
    need(n);
    const std::string_view s = b_.substr(pos_, n);
    pos_ += n;
    return s;
  }
  /// A sequence length, refused when even one-byte elements could not fit in what is left.
  std::uint32_t count() {
    const std::uint32_t n = get<std::uint32_t>();
    if (n > b_.size() - pos_) fail();
    return n;
  }
  RosStamp header(bool ros1) {
    if (ros1) get<std::uint32_t>();  // seq
    RosStamp s;
    s.sec = ros1 ? static_cast<std::int64_t>(get<std::uint32_t>()) : static_cast<std::int64_t>(get<std::int32_t>());
    s.nsec = get<std::uint32_t>();
    return s;
  }

 private:
  void align(std::size_t n) {
    const std::size_t rel = pos_ - origin_;
    pos_ = origin_ + (rel + n - 1) / n * n;
  }
  void need(std::size_t n) {
    if (pos_ > b_.size() || n > b_.size() - pos_) fail();
  }
  [[noreturn]] void fail() const {
    throw Error(std::string(what_) + ": the message (" + std::to_string(b_.size()) + " bytes) is shorter than its fields say");
  }
  std::string_view b_;
  const char* what_;
  std::size_t pos_ = 0, origin_ = 0;
  bool aligned_ = false, big_ = false;
};

/// CDR writer (little endian), the mirror of Reader.
class Writer {
 public:
  Writer() { out_.assign("\0\1\0\0", 4); }
  template <typename T>
  void put(T v) {
    while ((out_.size() - 4) % sizeof(T) != 0) out_.push_back('\0');
    out_.append(reinterpret_cast<const char*>(&v), sizeof(T));
  }
  void string(const std::string& s) {
    put(static_cast<std::uint32_t>(s.size() + 1));
    out_ += s;
    out_.push_back('\0');
  }
  void bytes(const std::string& s) {
    put(static_cast<std::uint32_t>(s.size()));
    out_ += s;
  }
  void header(const RosStamp& s, const std::string& frame) {
    put(static_cast<std::int32_t>(s.sec));
    put(s.nsec);
    string(frame);
  }
  std::string out_;
};

std::size_t type_size(std::uint8_t t) {
  switch (t) {
    case 1: case 2: return 1;
    case 3: case 4: return 2;
    case 5: case 6: case 7: return 4;
    case 8: return 8;
    default: return 0;
  }
}

double read_scalar(const char* p, std::uint8_t t) {
  switch (t) {
    case 1: { std::int8_t v; std::memcpy(&v, p, 1); return v; }
    case 2: { std::uint8_t v; std::memcpy(&v, p, 1); return v; }
    case 3: { std::int16_t v; std::memcpy(&v, p, 2); return v; }
    case 4: { std::uint16_t v; std::memcpy(&v, p, 2); return v; }
    case 5: { std::int32_t v; std::memcpy(&v, p, 4); return v; }
    case 6: { std::uint32_t v; std::memcpy(&v, p, 4); return v; }
    case 7: { float v; std::memcpy(&v, p, 4); return static_cast<double>(v); }
    default: { double v; std::memcpy(&v, p, 8); return v; }
  }
}

}  // namespace

PointCloud2 decode_pointcloud2(std::string_view bytes, RosEncoding encoding, std::string_view* points) {
  Reader r(bytes, encoding, "PointCloud2");
  const bool ros1 = encoding == RosEncoding::ros1;
  PointCloud2 m;
  m.stamp = r.header(ros1);
  m.frame_id = r.string();
  m.height = r.get<std::uint32_t>();
  m.width = r.get<std::uint32_t>();
  const std::uint32_t n_fields = r.count();
  for (std::uint32_t i = 0; i < n_fields; ++i) {
    PointField f;
    f.name = r.string();
    f.offset = r.get<std::uint32_t>();
    f.datatype = r.get<std::uint8_t>();
    f.count = r.get<std::uint32_t>();
    m.fields.push_back(f);
  }
  m.is_bigendian = r.get<std::uint8_t>() != 0;
  m.point_step = r.get<std::uint32_t>();
  m.row_step = r.get<std::uint32_t>();
  const std::string_view data = r.bytes();
  if (points) *points = data;
  else m.data.assign(data);
  m.is_dense = r.get<std::uint8_t>() != 0;
  return m;
}

std::vector<TransformStamped> decode_tf_message(std::string_view bytes, RosEncoding encoding) {
  Reader r(bytes, encoding, "TFMessage");
  const bool ros1 = encoding == RosEncoding::ros1;
  std::vector<TransformStamped> out(r.count());
  for (auto& t : out) {
    t.stamp = r.header(ros1);
    t.parent = r.string();
    t.child = r.string();
    double v[7];
    for (double& x : v) x = r.get<double>();
    const Eigen::Quaterniond q(v[6], v[3], v[4], v[5]);
    if (!(q.norm() > 1e-9) || !std::isfinite(q.norm()) || !std::isfinite(v[0] + v[1] + v[2]))
      throw Error("TFMessage: transform " + quote_for_message(t.parent) + " -> " + quote_for_message(t.child) +
                  " has a zero or non-finite rotation or translation");
    t.T.linear() = q.normalized().toRotationMatrix();
    t.T.translation() = Eigen::Vector3d(v[0], v[1], v[2]);
  }
  return out;
}

std::string encode_pointcloud2_cdr(const PointCloud2& m) {
  Writer w;
  w.header(m.stamp, m.frame_id);
  w.put(m.height);
  w.put(m.width);
  w.put(static_cast<std::uint32_t>(m.fields.size()));
  for (const auto& f : m.fields) {
    w.string(f.name);
    w.put(f.offset);
    w.put(f.datatype);
    w.put(f.count);
  }
  w.put(static_cast<std::uint8_t>(m.is_bigendian));
  w.put(m.point_step);
  w.put(m.row_step);
  w.bytes(m.data);
  w.put(static_cast<std::uint8_t>(m.is_dense));
  return w.out_;
}

std::string encode_tf_message_cdr(const std::vector<TransformStamped>& tfs) {
  Writer w;
  w.put(static_cast<std::uint32_t>(tfs.size()));
  for (const auto& t : tfs) {
    w.header(t.stamp, t.parent);
    w.string(t.child);
    const Eigen::Quaterniond q(t.T.rotation());
    for (double x : {t.T.translation().x(), t.T.translation().y(), t.T.translation().z(), q.x(), q.y(), q.z(), q.w()}) w.put(x);
  }
  return w.out_;
}

namespace {

const PointField* find_field(const PointCloud2& m, std::initializer_list<const char*> names) {
  for (const char* name : names)
    for (const auto& f : m.fields)
      if (f.name == name) return &f;
  return nullptr;
}

/// The fields unveil reads from a PointCloud2 (rgb and label may be absent).
struct Layout {
  const PointField* xyz[3] = {nullptr, nullptr, nullptr};
  const PointField* rgb = nullptr;
  const PointField* label = nullptr;
};

/// Checks the layout of `m` (sizes, offsets, types); throws Error naming what is wrong.
void check_layout(const PointCloud2& m, std::size_t data_size, const PointField* const xyz[3], const PointField* rgb,
                  const PointField* label) {
  if (m.is_bigendian)
    throw Error("PointCloud2: big-endian point data (is_bigendian = true) is not supported; convert it to little endian");
  for (const auto* f : {xyz[0], xyz[1], xyz[2], rgb, label}) {
    if (!f) continue;
    const std::size_t size = type_size(f->datatype);
    if (size == 0) throw Error("PointCloud2: field " + quote_for_message(f->name) + " has unknown datatype " + std::to_string(f->datatype));
    if (static_cast<std::uint64_t>(f->offset) + size > m.point_step)
      throw Error("PointCloud2: field " + quote_for_message(f->name) + " (offset " + std::to_string(f->offset) +
                  ") does not fit in point_step " + std::to_string(m.point_step));
  }
  for (int i = 0; i < 3; ++i)
    if (xyz[i]->datatype != 7 && xyz[i]->datatype != 8)
      throw Error("PointCloud2: field " + xyz[i]->name + " must be FLOAT32 or FLOAT64");
  if (rgb && rgb->datatype != 7 && rgb->datatype != 6 && rgb->datatype != 5)
    throw Error("PointCloud2: field " + rgb->name + " must be FLOAT32 (packed) or UINT32");
  const std::uint64_t row = static_cast<std::uint64_t>(m.width) * m.point_step;
  if (m.row_step < row)
    throw Error("PointCloud2: row_step " + std::to_string(m.row_step) + " is less than width * point_step = " + std::to_string(row));
  if (static_cast<std::uint64_t>(m.row_step) * m.height != data_size)
    throw Error("PointCloud2: row_step * height = " + std::to_string(static_cast<std::uint64_t>(m.row_step) * m.height) +
                " but the data holds " + std::to_string(data_size) + " bytes");
}

/// The fields of `m` with `data_size` bytes of points, checked (check_layout); throws Error on a
/// cloud without x, y and z or with a layout that does not fit.
Layout checked_layout(const PointCloud2& m, std::size_t data_size) {
  Layout l;
  l.xyz[0] = find_field(m, {"x"});
  l.xyz[1] = find_field(m, {"y"});
  l.xyz[2] = find_field(m, {"z"});
  if (!l.xyz[0] || !l.xyz[1] || !l.xyz[2]) throw Error("PointCloud2: no x, y and z fields");
  l.rgb = find_field(m, {"rgb", "rgba"});
  l.label = find_field(m, {"label"});
  check_layout(m, data_size, l.xyz, l.rgb, l.label);
  return l;
}

}  // namespace

PcdCloud pointcloud2_to_cloud(const PointCloud2& m) { return pointcloud2_to_cloud(m, m.data, 1); }

PcdCloud pointcloud2_to_cloud(const PointCloud2& m, std::string_view data, int every) {
  PcdCloud out;
  pointcloud2_to_cloud(m, data, every, out);
  return out;
}

void pointcloud2_to_cloud(const PointCloud2& m, std::string_view data, int every, PcdCloud& out) {
  if (every < 1) throw Error("--every = " + std::to_string(every) + ": must be an integer >= 1");
  const Layout layout = checked_layout(m, data.size());
  const PointField* const* xyz = layout.xyz;
  const PointField* rgb = layout.rgb;
  const PointField* label = layout.label;
  out.has_rgb = rgb != nullptr;
  out.has_label = label != nullptr;
  Cloud& c = out.cloud;
  c.is_dense = false;
  const std::size_t total = static_cast<std::size_t>(m.width) * m.height, step = static_cast<std::size_t>(every);
  c.resize((total + step - 1) / step);  // points 0, K, 2K, ... of the row-major grid
  if (every == 1 || (m.height > 1 && m.width % static_cast<std::uint32_t>(every) == 0)) {
    // The K-th points of the grid are then its columns 0, K, 2K, ... of every row.
    c.width = m.width / static_cast<std::uint32_t>(every);
    c.height = m.height;
  } else {
    c.width = static_cast<std::uint32_t>(c.size());
    c.height = 1;
  }
  const bool plain_xyz = xyz[0]->datatype == 7 && xyz[1]->datatype == 7 && xyz[2]->datatype == 7;
  const std::size_t ox = xyz[0]->offset, oy = xyz[1]->offset, oz = xyz[2]->offset;
  const std::size_t o_rgb = rgb ? rgb->offset : 0, o_label = label ? label->offset : 0;
  const std::uint8_t t_label = label ? label->datatype : 0;
  const std::size_t row_step = m.row_step, point_step = m.point_step, width = m.width;
  // A strided read of memory just mapped: ask for the point kPrefetch ahead (same row, else skip).
  constexpr std::size_t kPrefetch = 16;
  const std::size_t ahead = kPrefetch * step * point_step;
  std::size_t r = 0, col = 0;  // of point i = r width + col, stepped without a division
  for (std::size_t i = 0, k = 0; i < total; i += step, ++k) {
    const char* p = data.data() + r * row_step + col * point_step;
    if (col * point_step + ahead < row_step) __builtin_prefetch(p + ahead);
    for (col += step; col >= width;) col -= width, ++r;
    Point& q = c[k];
    if (plain_xyz) {  // the common layout, without the per-field type switch
      std::memcpy(&q.x, p + ox, 4);
      std::memcpy(&q.y, p + oy, 4);
      std::memcpy(&q.z, p + oz, 4);
    } else {
      q.x = static_cast<float>(read_scalar(p + ox, xyz[0]->datatype));
      q.y = static_cast<float>(read_scalar(p + oy, xyz[1]->datatype));
      q.z = static_cast<float>(read_scalar(p + oz, xyz[2]->datatype));
    }
    q.rgba = 0;
    if (rgb) std::memcpy(&q.rgba, p + o_rgb, 4);
    q.label = 0;
    if (label) {
      const double v = read_scalar(p + o_label, t_label);
      q.label = v >= 0.0 && v <= 4294967295.0 ? static_cast<std::uint32_t>(v) : 0u;
    }
  }
}

std::optional<PackedPoints> packed_points(const PointCloud2& m, std::string_view data) {
  const Layout l = checked_layout(m, data.size());
  const auto f32 = [](const PointField* f) { return f->datatype == 7 && f->count == 1; };
  if (!f32(l.xyz[0]) || !f32(l.xyz[1]) || !f32(l.xyz[2]) || !l.rgb || l.label) return std::nullopt;
  if (!(l.rgb->datatype == 7 || l.rgb->datatype == 6)) return std::nullopt;
  if (m.height > 1 && m.row_step != static_cast<std::uint64_t>(m.width) * m.point_step) return std::nullopt;
  PackedPoints p;
  p.data = reinterpret_cast<const unsigned char*>(data.data());
  p.count = static_cast<std::size_t>(m.width) * m.height;
  p.stride = m.point_step;
  p.x = l.xyz[0]->offset, p.y = l.xyz[1]->offset, p.z = l.xyz[2]->offset, p.rgb = l.rgb->offset;
  return p;
}

void write_pointcloud2_pcd(const std::string& path, const PointCloud2& m, std::string_view data, PcdFormat format) {
  (void)checked_layout(m, data.size());  // refuses what pointcloud2_to_cloud refuses, with its messages
  const std::uint64_t row = static_cast<std::uint64_t>(m.width) * m.point_step;
  std::vector<PcdField> fields;
  for (const PointField& f : m.fields) fields.push_back({f.name, f.offset, f.datatype, f.count});
  std::string packed;
  if (m.row_step != row) {  // rows padded: PCD has no row_step
    packed.reserve(static_cast<std::size_t>(row * m.height));
    for (std::uint32_t r = 0; r < m.height; ++r) packed.append(data.substr(static_cast<std::size_t>(r) * m.row_step, row));
    data = packed;
  }
  write_pcd_fields(path, m.width, m.height, fields, m.point_step, data, m.is_dense, format);
}

PointCloud2 cloud_to_pointcloud2(const Cloud& cloud, bool with_rgb, bool with_label) {
  PointCloud2 m;
  const bool organized = static_cast<std::size_t>(cloud.width) * cloud.height == cloud.size();
  m.height = organized ? cloud.height : 1;
  m.width = organized ? cloud.width : static_cast<std::uint32_t>(cloud.size());
  m.fields = {{"x", 0, 7, 1}, {"y", 4, 7, 1}, {"z", 8, 7, 1}};
  std::uint32_t step = 12;
  if (with_rgb) m.fields.push_back({"rgb", step, 7, 1}), step += 4;
  if (with_label) m.fields.push_back({"label", step, 6, 1}), step += 4;
  m.point_step = step;
  m.row_step = step * m.width;
  m.data.resize(static_cast<std::size_t>(m.row_step) * m.height);
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    char* p = m.data.data() + i * step;
    std::memcpy(p, &cloud[i].x, 4);
    std::memcpy(p + 4, &cloud[i].y, 4);
    std::memcpy(p + 8, &cloud[i].z, 4);
    if (with_rgb) std::memcpy(p + 12, &cloud[i].rgba, 4);
    if (with_label) std::memcpy(p + (with_rgb ? 16 : 12), &cloud[i].label, 4);
  }
  m.is_dense = cloud.is_dense;
  return m;
}

}  // namespace unveil

// PointCloud2 and TFMessage: CDR round trips, every layout the decoder takes against the cloud it
// was made from, the layouts it refuses, short messages, and tf chains against closed forms.
#include <catch2/catch.hpp>
#include <cmath>
#include <cstring>
#include <random>

#include "support.hpp"
#include "unveil/core/error.hpp"
#include "unveil/io/ros_msgs.hpp"
#include "unveil/io/bag.hpp"
#include "unveil/perception/stages.hpp"

using namespace unveil;

namespace {

Cloud random_cloud(std::mt19937& rng, std::uint32_t width, std::uint32_t height) {
  std::uniform_real_distribution<float> u(-2.0f, 2.0f);
  Cloud c;
  c.width = width;
  c.height = height;
  c.resize(static_cast<std::size_t>(width) * height);
  for (auto& p : c) {
    p.x = u(rng);
    p.y = u(rng);
    p.z = u(rng);
    p.rgba = static_cast<std::uint32_t>(rng());
    p.label = static_cast<std::uint32_t>(rng() % 2);
  }
  c[0].x = std::nanf("");
  c[1].x = c[1].y = c[1].z = 0.0f;
  return c;
}

// A layout of its own: fields in the given order with `pad` bytes after each, xyz as `xyz_type`;
// without `with_label`, the label's bytes stay but the field is not declared.
PointCloud2 layout(const Cloud& c, std::uint8_t xyz_type, std::uint8_t rgb_type, std::uint32_t pad, std::uint32_t row_pad,
                   bool with_label = true) {
  PointCloud2 m;
  m.width = c.width;
  m.height = c.height;
  const std::uint32_t xs = xyz_type == 8 ? 8 : 4;
  std::uint32_t off = 0;
  const auto add = [&](const char* name, std::uint8_t t, std::uint32_t size) {
    m.fields.push_back({name, off, t, 1});
    off += size + pad;
  };
  add("label", 4, 2);  // UINT16 label first
  add("z", xyz_type, xs);
  add("rgb", rgb_type, 4);
  add("x", xyz_type, xs);
  add("y", xyz_type, xs);
  m.point_step = off;
  m.row_step = m.point_step * m.width + row_pad;
  m.data.assign(static_cast<std::size_t>(m.row_step) * m.height, '\x55');
  for (std::uint32_t r = 0; r < c.height; ++r)
    for (std::uint32_t k = 0; k < c.width; ++k) {
      const Point& p = c[static_cast<std::size_t>(r) * c.width + k];
      char* at = m.data.data() + static_cast<std::size_t>(r) * m.row_step + static_cast<std::size_t>(k) * m.point_step;
      const std::uint16_t label = static_cast<std::uint16_t>(p.label);
      std::memcpy(at + m.fields[0].offset, &label, 2);
      std::memcpy(at + m.fields[2].offset, &p.rgba, 4);
      const float xyz[3] = {p.x, p.y, p.z};
      const std::uint32_t offs[3] = {m.fields[3].offset, m.fields[4].offset, m.fields[1].offset};
      for (int i = 0; i < 3; ++i) {
        if (xyz_type == 8) {
          const double d = xyz[i];
          std::memcpy(at + offs[i], &d, 8);
        } else {
          std::memcpy(at + offs[i], &xyz[i], 4);
        }
      }
    }
  if (!with_label) m.fields.erase(m.fields.begin());
  return m;
}

void check_same(const Cloud& a, const Cloud& b) {
  REQUIRE(a.size() == b.size());
  CHECK(a.width == b.width);
  CHECK(a.height == b.height);
  for (std::size_t i = 0; i < a.size(); ++i) {
    const bool both_nan = std::isnan(a[i].x) && std::isnan(b[i].x);
    if (!both_nan) CHECK(a[i].x == b[i].x);
    CHECK(a[i].y == b[i].y);
    CHECK(a[i].z == b[i].z);
    CHECK(a[i].rgba == b[i].rgba);
    CHECK(a[i].label == b[i].label);
  }
}

}  // namespace

TEST_CASE("PointCloud2: every layout decodes to the cloud it was made from", "[io][ros]") {
  std::mt19937 rng(7);
  for (const auto& [w, h] : {std::pair<std::uint32_t, std::uint32_t>{17, 1}, {6, 4}}) {
    const Cloud c = random_cloud(rng, w, h);
    for (std::uint8_t xyz : {std::uint8_t{7}, std::uint8_t{8}})
      for (std::uint8_t rgb : {std::uint8_t{7}, std::uint8_t{6}})
        for (std::uint32_t pad : {0u, 3u}) {
          INFO("w " << w << " h " << h << " xyz " << int(xyz) << " rgb " << int(rgb) << " pad " << pad);
          const PointCloud2 m = layout(c, xyz, rgb, pad, h > 1 ? 5u : 0u);
          const PointCloud2 back = decode_pointcloud2(encode_pointcloud2_cdr(m), RosEncoding::cdr);
          CHECK(back.data == m.data);
          CHECK(back.row_step == m.row_step);
          const PcdCloud pc = pointcloud2_to_cloud(back);
          CHECK(pc.has_rgb);
          CHECK(pc.has_label);
          check_same(pc.cloud, c);
        }
  }
  // The project's own layout back and forth, with the header.
  const Cloud c = random_cloud(rng, 9, 3);
  PointCloud2 m = cloud_to_pointcloud2(c, true, false);
  m.stamp = {1700000000, 123456789};
  m.frame_id = "camera_color_optical_frame";
  const PointCloud2 back = decode_pointcloud2(encode_pointcloud2_cdr(m), RosEncoding::cdr);
  CHECK(back.stamp.sec == 1700000000);
  CHECK(back.stamp.nsec == 123456789u);
  CHECK(back.frame_id == m.frame_id);
  const PcdCloud pc = pointcloud2_to_cloud(back);
  CHECK_FALSE(pc.has_label);
  CHECK(pc.cloud[5].rgba == c[5].rgba);
}

TEST_CASE("PointCloud2: the K-th points read in place are the points undersample() takes", "[io][ros]") {
  std::mt19937 rng(11);
  for (const auto& [w, h] : {std::pair<std::uint32_t, std::uint32_t>{17, 1}, {6, 4}, {13, 5}}) {
    const Cloud c = random_cloud(rng, w, h);
    for (std::uint8_t xyz : {std::uint8_t{7}, std::uint8_t{8}}) {
      const PointCloud2 m = layout(c, xyz, 7, 1, h > 1 ? 3u : 0u);
      const std::string bytes = encode_pointcloud2_cdr(m);
      std::string_view points;
      const PointCloud2 meta = decode_pointcloud2(bytes, RosEncoding::cdr, &points);
      CHECK(meta.data.empty());
      CHECK(points == m.data);
      CHECK(points.data() >= bytes.data());  // a view into the message, not a copy
      CHECK(points.data() + points.size() <= bytes.data() + bytes.size());
      const Cloud full = pointcloud2_to_cloud(m).cloud;
      for (int k = 1; k <= 7; ++k) {
        INFO("w " << w << " h " << h << " xyz " << int(xyz) << " every " << k);
        const PcdCloud sampled = pointcloud2_to_cloud(meta, points, k);
        CHECK(sampled.has_rgb);
        CHECK(sampled.has_label);
        Cloud want;
        for (std::size_t i = 0; i < full.size(); i += static_cast<std::size_t>(k)) want.push_back(full[i]);
        if (k == 1 || (h > 1 && w % static_cast<std::uint32_t>(k) == 0)) {  // organized: the K-th columns
          want.width = w / static_cast<std::uint32_t>(k);
          want.height = h;
        }
        check_same(sampled.cloud, want);
        check_same(undersample(sampled.cloud, 1), undersample(full, k));
      }
    }
  }
  PointCloud2 m = layout(random_cloud(rng, 4, 2), 7, 7, 0, 0);
  CHECK_THROWS_WITH(pointcloud2_to_cloud(m, m.data, 0), Catch::Contains("--every"));
  CHECK_THROWS_WITH(pointcloud2_to_cloud(m, std::string_view(m.data).substr(1), 2), Catch::Contains("row_step * height"));
}

TEST_CASE("PointCloud2: classify_frame of the records in place equals it of the converted cloud", "[io][ros][segment]") {
  std::mt19937 rng(13);
  SegmentParams sp;
  sp.ooi_range_m = 2.0;
  for (const auto& [w, h] : {std::pair<std::uint32_t, std::uint32_t>{20001, 1}, {320, 240}}) {
    Cloud c = random_cloud(rng, w, h);  // a NaN and a (0,0,0) among them
    for (std::size_t i = 0; i < c.size(); i += 3) c[i].rgba = 0xc01010u + static_cast<std::uint32_t>(rng() % 32);  // red
    for (std::uint8_t rgb : {std::uint8_t{7}, std::uint8_t{6}})
      for (std::uint32_t pad : {0u, 3u}) {
        INFO("w " << w << " h " << h << " rgb " << int(rgb) << " pad " << pad);
        const PointCloud2 m = layout(c, 7, rgb, pad, 0, false);
        const std::optional<PackedPoints> packed = packed_points(m, m.data);
        REQUIRE(packed);
        CHECK(packed->data == reinterpret_cast<const unsigned char*>(m.data.data()));  // in place
        CHECK(packed->count == c.size());
        const Cloud converted = pointcloud2_to_cloud(m).cloud;
        for (int every : {1, 5, 7}) {
          INFO("every " << every);
          SegmentStats sa, sb;
          const LabeledPoints a = classify_frame(*packed, every, sp, &sa);
          const LabeledPoints b = classify_frame(converted, every, sp, &sb);
          CHECK(a.ooi.size() > 100);
          CHECK(a.obstacles.size() > 100);
          CHECK(sa.dropped_beyond_range > 0);
          CHECK(a.ooi == b.ooi);
          CHECK(a.obstacles == b.obstacles);
          CHECK(sa.dropped_beyond_range == sb.dropped_beyond_range);
        }
      }
  }
  // Layouts the pipeline does not read in place: converted instead.
  const Cloud c = random_cloud(rng, 6, 4);
  const PointCloud2 labeled = layout(c, 7, 7, 0, 0);
  CHECK_FALSE(packed_points(labeled, labeled.data));  // a label field
  const PointCloud2 f64 = layout(c, 8, 7, 0, 0, false);
  CHECK_FALSE(packed_points(f64, f64.data));
  const PointCloud2 padded_rows = layout(c, 7, 7, 0, 5, false);
  CHECK_FALSE(packed_points(padded_rows, padded_rows.data));
  const PointCloud2 plain = layout(c, 7, 7, 0, 0, false);
  CHECK_THROWS_WITH(packed_points(plain, std::string_view(plain.data).substr(1)), Catch::Contains("row_step * height"));
  PackedPoints bad = *packed_points(plain, plain.data);
  bad.rgb = bad.stride - 2;
  CHECK_THROWS_WITH(classify_frame(bad, 1), Catch::Contains("stride"));
}

TEST_CASE("PointCloud2 as PCD: every field kept, padding dropped, read back as the message", "[io][ros]") {
  std::mt19937 rng(12);
  for (const auto& [w, h] : {std::pair<std::uint32_t, std::uint32_t>{17, 1}, {6, 4}})
    for (std::uint8_t xyz : {std::uint8_t{7}, std::uint8_t{8}}) {
      INFO("w " << w << " h " << h << " xyz " << int(xyz));
      const Cloud c = random_cloud(rng, w, h);
      const PointCloud2 m = layout(c, xyz, 6, 2, h > 1 ? 7u : 0u);
      const std::string path = test::temp_dir() + "/m.pcd";
      write_pointcloud2_pcd(path, m, m.data, PcdFormat::binary_compressed);
      const std::string text = read_file_bytes(path);
      const std::string header = text.substr(0, text.find("DATA"));
      CHECK(header.find("FIELDS label z rgb x y\n") != std::string::npos);
      CHECK(header.find(xyz == 8 ? "SIZE 2 8 4 8 8\n" : "SIZE 2 4 4 4 4\n") != std::string::npos);
      CHECK(header.find(xyz == 8 ? "TYPE U F U F F\n" : "TYPE U F U F F\n") != std::string::npos);
      CHECK(header.find("WIDTH " + std::to_string(w) + "\n") != std::string::npos);
      CHECK(header.find("HEIGHT " + std::to_string(h) + "\n") != std::string::npos);
      check_same(read_pcd(path).cloud, pointcloud2_to_cloud(m).cloud);
    }
  PointCloud2 big = layout(random_cloud(rng, 3, 1), 7, 7, 0, 0);
  big.is_bigendian = true;
  CHECK_THROWS_WITH(write_pointcloud2_pcd(test::temp_dir() + "/b.pcd", big, big.data, PcdFormat::binary),
                    Catch::Contains("big-endian"));
  PointCloud2 past = layout(random_cloud(rng, 3, 1), 7, 7, 0, 0);
  past.fields[1].offset = past.point_step;
  CHECK_THROWS_WITH(write_pointcloud2_pcd(test::temp_dir() + "/p.pcd", past, past.data, PcdFormat::binary),
                    Catch::Contains("point_step"));
}

TEST_CASE("PointCloud2: refused layouts and short messages give one-line errors", "[io][ros]") {
  std::mt19937 rng(8);
  const Cloud c = random_cloud(rng, 5, 2);
  PointCloud2 m = cloud_to_pointcloud2(c, true, true);
  PointCloud2 big = m;
  big.is_bigendian = true;
  CHECK_THROWS_WITH(pointcloud2_to_cloud(big), Catch::Contains("big-endian"));
  PointCloud2 rows = m;
  rows.row_step += 1;
  CHECK_THROWS_WITH(pointcloud2_to_cloud(rows), Catch::Contains("row_step * height"));
  PointCloud2 past = m;
  past.fields[3].offset = past.point_step - 2;
  CHECK_THROWS_WITH(pointcloud2_to_cloud(past), Catch::Contains("point_step"));
  PointCloud2 noz = m;
  noz.fields[2].name = "w";
  CHECK_THROWS_WITH(pointcloud2_to_cloud(noz), Catch::Contains("x, y and z"));
  PointCloud2 intx = m;
  intx.fields[0].datatype = 5;
  CHECK_THROWS_WITH(pointcloud2_to_cloud(intx), Catch::Contains("FLOAT32 or FLOAT64"));
  // Every cut of the CDR bytes is refused by a bounds check, not read past its end.
  const std::string bytes = encode_pointcloud2_cdr(m);
  for (std::size_t n = 0; n < bytes.size(); ++n)
    CHECK_THROWS_AS(decode_pointcloud2(bytes.substr(0, n), RosEncoding::cdr), Error);
  std::string lying = bytes;
  lying[4 + 8 + 4 + 27] = '\x7f';  // inside the frame_id length or after: some length now lies
  CHECK_NOTHROW([&] { try { decode_pointcloud2(lying, RosEncoding::cdr); } catch (const Error&) {} }());
}

TEST_CASE("TFMessage round trip and tf chains: static and interpolated links against closed forms", "[io][ros]") {
  const auto iso = [](double angle, const Eigen::Vector3d& axis, const Eigen::Vector3d& t) {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix();
    T.translation() = t;
    return T;
  };
  const Eigen::Isometry3d T_wb = iso(0.3, {0, 0, 1}, {1, 2, 0.5});
  const Eigen::Isometry3d T_co = iso(2.0, {1, -1, 1}, {0, 0.015, 0});
  std::vector<TransformStamped> stat = {{{10, 0}, "world", "base", T_wb}, {{10, 0}, "cam_link", "optical", T_co}};
  std::vector<TransformStamped> dyn;
  for (int i = 0; i < 3; ++i) dyn.push_back({{11 + i, 0}, "base", "cam_link", iso(0.2 * i, {0, 1, 0}, {0.1 * i, 0, 0.3})});
  const auto stat_back = decode_tf_message(encode_tf_message_cdr(stat), RosEncoding::cdr);
  REQUIRE(stat_back.size() == 2);
  CHECK(stat_back[1].parent == "cam_link");
  CHECK(stat_back[1].child == "optical");
  CHECK((stat_back[1].T.matrix() - T_co.matrix()).norm() < 1e-12);
  TfBuffer tf;
  for (const auto& t : stat_back) tf.add(t, true);
  for (const auto& t : decode_tf_message(encode_tf_message_cdr(dyn), RosEncoding::cdr)) tf.add(t, false);
  for (double s : {11.0, 11.5, 12.25, 13.0}) {
    const double u = s - 11.0;
    const auto ns = static_cast<std::int64_t>(std::llround(s * 1e9));  // rotation about y at 0.2 rad/s, translation 0.1 m/s: exact under slerp + lerp
    const Eigen::Isometry3d want = T_wb * iso(0.2 * u, {0, 1, 0}, {0.1 * u, 0, 0.3}) * T_co;
    CHECK((tf.lookup("world", "optical", ns).matrix() - want.matrix()).norm() < 1e-12);
    CHECK((tf.lookup("optical", "world", ns).matrix() - want.inverse().matrix()).norm() < 1e-12);
    CHECK((tf.lookup("base", "cam_link", ns).matrix() - iso(0.2 * u, {0, 1, 0}, {0.1 * u, 0, 0.3}).matrix()).norm() < 1e-12);
  }
  CHECK_THROWS_WITH(tf.lookup("world", "optical", 13500000000), Catch::Contains("base -> cam_link"));
  tf.add({{10, 0}, "map", "odom", Eigen::Isometry3d::Identity()}, true);
  CHECK_THROWS_WITH(tf.lookup("map", "optical", 12000000000), Catch::Contains("'optical'") && Catch::Contains("'map'"));
  const std::string bytes = encode_tf_message_cdr(dyn);
  for (std::size_t n = 0; n < bytes.size(); n += 3) CHECK_THROWS_AS(decode_tf_message(bytes.substr(0, n), RosEncoding::cdr), Error);
}

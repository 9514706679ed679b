// PCD sequences and TUM trajectories: natural name order, stamps from names, the TUM parser and
// pose interpolation against closed forms.
#include <catch2/catch.hpp>
#include <algorithm>
#include <cmath>

#include "support.hpp"
#include "unveil/core/error.hpp"
#include "unveil/io/sequence.hpp"

using namespace unveil;

TEST_CASE("natural_less orders digit runs by value", "[io][sequence]") {
  std::vector<std::string> names = {"f10.pcd", "f2.pcd", "f1.pcd", "g0.pcd", "f02.pcd", "f.pcd", "f100.pcd"};
  std::sort(names.begin(), names.end(), natural_less);
  const std::vector<std::string> expect = {"f.pcd", "f1.pcd", "f02.pcd", "f2.pcd", "f10.pcd", "f100.pcd", "g0.pcd"};
  CHECK(names == expect);
  CHECK(natural_less("1700000000.033333333.pcd", "1700000000.066666666.pcd"));
  CHECK(natural_less("9.5.pcd", "10.1.pcd"));
  CHECK_FALSE(natural_less("a", "a"));
}

TEST_CASE("stamp_from_name reads <sec>.<nsec> and plain seconds only", "[io][sequence]") {
  REQUIRE(stamp_from_name("1700000000.033333333.pcd"));
  CHECK(*stamp_from_name("1700000000.033333333.pcd") == Approx(1700000000.033333333).epsilon(1e-15));
  CHECK(*stamp_from_name("12.pcd") == 12.0);
  CHECK(*stamp_from_name("12.5.pcd") == 12.5);
  CHECK_FALSE(stamp_from_name("frame_0001.pcd"));
  CHECK_FALSE(stamp_from_name("1.2.3.pcd"));
  CHECK_FALSE(stamp_from_name("-1.pcd"));
  CHECK_FALSE(stamp_from_name("1e3.pcd"));
  CHECK_FALSE(stamp_from_name(".5.pcd"));
  CHECK_FALSE(stamp_from_name(".pcd"));
}

TEST_CASE("list_pcd_sequence keeps only .pcd files, in natural order", "[io][sequence]") {
  const std::string d = test::temp_dir();
  for (const char* n : {"b10.pcd", "b9.pcd", "notes.txt", "b9.pcd.tmp"}) test::write_text(d + "/" + n, "x");
  const auto frames = list_pcd_sequence(d);
  REQUIRE(frames.size() == 2);
  CHECK(frames[0].name == "b9.pcd");
  CHECK(frames[1].name == "b10.pcd");
  CHECK_FALSE(frames[0].stamp);
  CHECK_THROWS_AS(list_pcd_sequence(d + "/missing"), Error);
  const std::string empty = test::temp_dir();
  CHECK_THROWS_WITH(list_pcd_sequence(empty), Catch::Contains("no .pcd file"));
}

TEST_CASE("TUM: parse, format and parse again round-trips, bad lines name file and line", "[io][sequence]") {
  const std::string text = "# comment\n\n1.0 1 2 3 0 0 0 1\n2.5 -1 0.5 2 0 0 0.7071067811865476 0.7071067811865476\n";
  const auto poses = parse_tum(text, "t.tum");
  REQUIRE(poses.size() == 2);
  CHECK(poses[1].stamp == 2.5);
  CHECK((poses[1].T.rotation() * Eigen::Vector3d::UnitX() - Eigen::Vector3d::UnitY()).norm() < 1e-12);
  const auto again = parse_tum(format_tum(poses), "again");
  REQUIRE(again.size() == 2);
  for (std::size_t i = 0; i < 2; ++i) {
    CHECK(again[i].stamp == poses[i].stamp);
    CHECK((again[i].T.matrix() - poses[i].T.matrix()).norm() < 1e-15);
  }
  CHECK_THROWS_WITH(parse_tum("1 2 3\n", "a.tum"), Catch::Contains("a.tum:1") && Catch::Contains("8 numbers"));
  CHECK_THROWS_WITH(parse_tum("1 0 0 0 0 0 0 1\n1 0 0 0 0 0 0 1\n", "b.tum"), Catch::Contains("b.tum:2"));
  CHECK_THROWS_WITH(parse_tum("1 0 0 0 0 0 0 0\n", "c.tum"), Catch::Contains("zero"));
  CHECK_THROWS_WITH(parse_tum("1 0 0 x 0 0 0 1\n", "d.tum"), Catch::Contains("d.tum:1"));
  CHECK_THROWS_AS(parse_tum("# nothing\n", "e.tum"), Error);
}

TEST_CASE("pose_at_stamp: exact at the samples, closed form in between, none outside", "[io][sequence]") {
  // A rotation about z at a constant rate and a straight line: interpolation is exact for both.
  std::vector<StampedPose> poses;
  for (int i = 0; i < 4; ++i) {
    StampedPose p;
    p.stamp = 10.0 + i;
    p.T.linear() = Eigen::AngleAxisd(0.3 * i, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    p.T.translation() = Eigen::Vector3d(i, 2.0 * i, -i);
    poses.push_back(p);
  }
  for (double s : {10.0, 10.25, 11.0, 12.7, 13.0}) {
    const auto T = pose_at_stamp(poses, s);
    REQUIRE(T);
    const double u = s - 10.0;
    const Eigen::Matrix3d R = Eigen::AngleAxisd(0.3 * u, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    CHECK((T->rotation() - R).norm() < 1e-12);
    CHECK((T->translation() - Eigen::Vector3d(u, 2.0 * u, -u)).norm() < 1e-12);
  }
  CHECK_FALSE(pose_at_stamp(poses, 9.999));
  CHECK_FALSE(pose_at_stamp(poses, 13.001));
  CHECK_FALSE(pose_at_stamp(poses, std::nan("")));
}

// The fk and step subcommands: output shape, hand-checked values, stdin twists, malformed input.
#include <Eigen/Dense>
#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "support.hpp"
#include "unveil/robot/stepper.hpp"

namespace {

Eigen::Matrix4d mat4(const nlohmann::json& j) {
  REQUIRE(j.is_array());
  REQUIRE(j.size() == 4);
  Eigen::Matrix4d m;
  for (int r = 0; r < 4; ++r) {
    REQUIRE(j[r].size() == 4);
    for (int c = 0; c < 4; ++c) m(r, c) = j[r][c].get<double>();
  }
  return m;
}
unveil::JointVector vec6(const nlohmann::json& j) {
  REQUIRE(j.is_array());
  REQUIRE(j.size() == 6);
  unveil::JointVector v;
  for (int i = 0; i < 6; ++i) v(i) = j[i].get<double>();
  return v;
}
std::size_t lines(const std::string& s) { return static_cast<std::size_t>(std::count(s.begin(), s.end(), '\n')); }

// Malformed input: non-zero exit, one line on stderr, nothing on stdout.
void check_rejected(const std::string& args, const std::string& in = "") {
  const test::RunResult r = test::run_unveil(args, in);
  INFO("unveil " << args << "\nstdout: " << r.out << "\nstderr: " << r.err);
  CHECK(r.exit_code != 0);
  CHECK(r.out.empty());
  CHECK(lines(r.err) == 1);
}
}  // namespace

TEST_CASE("robot cli: fk prints the flange and camera poses", "[robot][cli]") {
  // q = 0 worked by hand from the DH table (see test_robot_ur5e.cpp).
  Eigen::Matrix4d flange;
  flange << 1, 0, 0, -0.8172, 0, 0, -1, -0.2329, 0, 1, 0, 0.0628, 0, 0, 0, 1;
  SECTION("--mount 0,0,0,0,0,0 makes the camera the flange") {
    const test::RunResult r = test::run_unveil("fk --q 0,0,0,0,0,0 --mount 0,0,0,0,0,0");
    REQUIRE(r.exit_code == 0);
    const auto j = nlohmann::json::parse(r.out);
    CHECK(j.size() == 2);
    CHECK(mat4(j["T_base_flange"]).isApprox(flange, 1e-12));
    CHECK(mat4(j["T_base_cam"]).isApprox(flange, 1e-12));
  }
  SECTION("the default mount: 6.5 cm along flange -y and 3 cm along flange z") {
    const test::RunResult r = test::run_unveil("fk --q 0,0,0,0,0,0");
    REQUIRE(r.exit_code == 0);
    const auto j = nlohmann::json::parse(r.out);
    Eigen::Matrix4d cam = flange;
    cam.topRightCorner<3, 1>() = Eigen::Vector3d(-0.8172, -0.2629, -0.0022);
    CHECK(mat4(j["T_base_cam"]).isApprox(cam, 1e-12));
  }
  SECTION("a mount with a rotation vector: a quarter turn about the flange z") {
    const test::RunResult r = test::run_unveil("fk --q 0,0,0,0,0,0 --mount 0,0,0.1,0,0,1.5707963267948966");
    REQUIRE(r.exit_code == 0);
    const auto j = nlohmann::json::parse(r.out);
    // Camera x = flange y = base z; camera y = -flange x = -base x; camera z = flange z = -base y.
    Eigen::Matrix4d cam;
    cam << 0, -1, 0, -0.8172, 0, 0, -1, -0.3329, 1, 0, 0, 0.0628, 0, 0, 0, 1;
    CHECK(mat4(j["T_base_cam"]).isApprox(cam, 1e-12));
  }
}

TEST_CASE("robot cli: fk and step --help show every default", "[robot][cli]") {
  const test::RunResult fk = test::run_unveil("fk --help");
  CHECK(fk.exit_code == 0);
  CHECK_THAT(fk.out, Catch::Contains("--mount") && Catch::Contains("0,-0.065,0.03,0,0,0"));
  const test::RunResult st = test::run_unveil("step --help");
  CHECK(st.exit_code == 0);
  CHECK_THAT(st.out, Catch::Contains("0,-0.065,0.03,0,0,0") && Catch::Contains("default 180") &&
                         Catch::Contains("default 0.02") && Catch::Contains("default 0.04") &&
                         Catch::Contains("-6.283185307,") && Catch::Contains("-3.141592654,"));
}

TEST_CASE("robot cli: step moves the joints by qdot dt with J qdot = u", "[robot][cli]") {
  const std::string q = "0.3,-1.9,1.8,-1.5,-1.57,0.2";
  const unveil::JointVector q0 = (unveil::JointVector() << 0.3, -1.9, 1.8, -1.5, -1.57, 0.2).finished();
  const unveil::Twist u = (unveil::Twist() << 0.02, -0.01, 0.03, 0.1, 0.0, -0.05).finished();
  const test::RunResult r = test::run_unveil("step --q " + q + " --twist 0.02,-0.01,0.03,0.1,0,-0.05 --dt 0.002");
  REQUIRE(r.exit_code == 0);
  const auto j = nlohmann::json::parse(r.out);
  CHECK(j.size() == 4);
  CHECK(j["status"] == "ok");
  CHECK(j["scale"].get<double>() == 1.0);
  const unveil::JointVector qdot = vec6(j["qdot"]);
  CHECK((vec6(j["q"]) - (q0 + qdot * 0.002)).norm() < 1e-15);
  CHECK((unveil::Ur5e().jacobian_cam(q0) * qdot - u).norm() < 1e-12);

  SECTION("--twist - reads u_c from the JSON object on stdin, as unveil velocity prints it") {
    const std::string json = R"({"v_c1":[0,0,0,0,0,0],"v_c2":[0,0,0,0,0,0],"u_c":[0.02,-0.01,0.03,0.1,0,-0.05],"n":0})";
    const test::RunResult s = test::run_unveil("step --q " + q + " --twist - --dt 0.002", json);
    REQUIRE(s.exit_code == 0);
    CHECK(nlohmann::json::parse(s.out) == j);
    const test::RunResult p =
        test::run_shell("echo '" + json + "' | \"$UNVEIL\" step --q " + q + " --twist - --dt 0.002");
    REQUIRE(p.exit_code == 0);
    CHECK(nlohmann::json::parse(p.out) == j);
  }
  SECTION("a fast twist is scaled, and a lower speed limit is honoured") {
    const test::RunResult s =
        test::run_unveil("step --q " + q + " --twist 2,0,0,0,0,0 --dt 0.002 --max-joint-speed 30");
    REQUIRE(s.exit_code == 0);
    const auto js = nlohmann::json::parse(s.out);
    CHECK(js["status"] == "scaled");
    CHECK(js["scale"].get<double>() < 1.0);
    CHECK(vec6(js["qdot"]).cwiseAbs().maxCoeff() == Approx(30.0 * 3.14159265358979323846 / 180.0).epsilon(1e-12));
  }
  SECTION("a wrist singularity is reported") {
    const test::RunResult s = test::run_unveil("step --q 0.3,-1.9,1.8,-1.5,0,0.2 --twist 0,0,0,0,0.1,0 --dt 0.002");
    REQUIRE(s.exit_code == 0);
    CHECK(nlohmann::json::parse(s.out)["status"] == "near_singularity");
  }
  SECTION("a null (non-finite) entry in u_c: status invalid, the arm holds") {
    const test::RunResult s =
        test::run_unveil("step --q " + q + " --twist - --dt 0.002", R"({"u_c":[null,0,0,0,0,0]})");
    REQUIRE(s.exit_code == 0);
    const auto js = nlohmann::json::parse(s.out);
    CHECK(js["status"] == "invalid");
    CHECK(vec6(js["q"]) == q0);
    CHECK(vec6(js["qdot"]) == unveil::JointVector::Zero());
  }
}

TEST_CASE("robot cli: fk and step reject malformed numbers", "[robot][cli]") {
  check_rejected("fk --q 0,0,0");
  check_rejected("fk --q 0,0,0,0,0,0,0");
  check_rejected("fk --q 0,0,a,0,0,0");
  check_rejected("fk --q nan,0,0,0,0,0");
  check_rejected("fk --q 0,0,0,0,0,0 --mount 1,2");
  check_rejected("fk --q 0,0,0,0,0,0 --mount 0,0,0,0,0,inf");
  const std::string q = "--q 0.3,-1.9,1.8,-1.5,-1.57,0.2";
  check_rejected("step " + q + " --twist 1,2,3 --dt 0.002");
  check_rejected("step " + q + " --twist 0,0,0,0,0,x --dt 0.002");
  check_rejected("step " + q + " --twist 0,0,0,0,0,0 --dt abc");
  check_rejected("step " + q + " --twist 0,0,0,0,0,0 --dt nan");
  check_rejected("step " + q + " --twist 0,0,0,0,0,0 --dt 0");
  check_rejected("step " + q + " --twist 0,0,0,0,0,0 --dt -1");
  check_rejected("step --q 1,2,3,4,5 --twist 0,0,0,0,0,0 --dt 0.002");
  check_rejected("step " + q + " --twist 0,0,0,0,0,0 --dt 0.002 --max-joint-speed -5");
  check_rejected("step " + q + " --twist 0,0,0,0,0,0 --dt 0.002 --limit-margin 1e400");
  // --twist - with bad stdin
  check_rejected("step " + q + " --twist - --dt 0.002", "not json");
  check_rejected("step " + q + " --twist - --dt 0.002", "");
  check_rejected("step " + q + " --twist - --dt 0.002", "[1,2,3,4,5,6]");
  check_rejected("step " + q + " --twist - --dt 0.002", R"({"v_c1":[0,0,0,0,0,0]})");
  check_rejected("step " + q + " --twist - --dt 0.002", R"({"u_c":[0,0,0]})");
  check_rejected("step " + q + " --twist - --dt 0.002", R"({"u_c":[0,0,0,0,0,"1"]})");
  check_rejected("step " + q + " --twist - --dt 0.002", R"({"u_c":7})");
}

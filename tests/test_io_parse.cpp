#include <catch2/catch.hpp>
#include <Eigen/Core>

#include "support.hpp"
#include "unveil/io/cli_parse.hpp"
#include "unveil/io/config.hpp"
#include "unveil/core/error.hpp"

TEST_CASE("number lists parse strictly", "[io][cli]") {
  const auto v = unveil::parse_number_list("0.1,-2,3e-3", 3, "--roi");
  CHECK(v == std::vector<double>{0.1, -2.0, 3e-3});
  for (const char* bad : {"", "1,2", "1,2,3,4", "1,,3", "1,2,x", "1, 2,3", "nan,1,2", "inf,1,2", "1e999,1,2",
                          "0x10,1,2", "1,2,3,", ",1,2,3"}) {
    INFO(bad);
    CHECK_THROWS_AS(unveil::parse_number_list(bad, 3, "--roi"), unveil::Error);
  }
  try {
    unveil::parse_number_list("1,2", 3, "--roi");
  } catch (const unveil::Error& e) {
    CHECK(std::string(e.what()).find("--roi") != std::string::npos);
  }
  CHECK(unveil::parse_number("-4.5e-1", "--dc") == -0.45);
  CHECK_THROWS_AS(unveil::parse_number("4.5m", "--dc"), unveil::Error);
}

TEST_CASE("a YAML config maps onto ControlParams and the ROI centre", "[io][config]") {
  unveil::ControlParams p;
  std::optional<Eigen::Vector3d> roi;
  unveil::apply_control_yaml_text("d_c: 0.1\nd_0: 0.3\nk: 0.04\nk_p: 5\nk_o: 200\nroi_radius: 3.262\n"
                                  "r_hat_min: 0.001\nlever_min: 0.002\nroi: [3, 0, 1]\n",
                                  "cfg.yaml", p, &roi);
  CHECK(p.d_c == 0.1);
  CHECK(p.d_0 == 0.3);
  CHECK(p.k == 0.04);
  CHECK(p.k_o == 200);
  CHECK(p.roi_radius == 3.262);
  CHECK(p.r_hat_min == 0.001);
  CHECK(p.lever_min == 0.002);
  REQUIRE(roi);
  CHECK(*roi == Eigen::Vector3d(3, 0, 1));
}

TEST_CASE("bad YAML configs name the file and the key", "[io][config]") {
  struct Case { const char* text; const char* needle; };
  const Case cases[] = {{"d_x: 1\n", "unknown key 'd_x'"},
                        {"d_c: abc\n", "d_c"},
                        {"roi: [1, 2]\n", "roi"},
                        {"[1, 2, 3]\n", "mapping"},
                        {"d_c: [1\n", "malformed"},
                        {"k: .nan\n", "k must be finite"}};
  for (const Case& c : cases) {
    unveil::ControlParams p;
    std::optional<Eigen::Vector3d> roi;
    INFO(c.text);
    try {
      unveil::apply_control_yaml_text(c.text, "cfg.yaml", p, &roi);
      FAIL("no error");
    } catch (const unveil::Error& e) {
      const std::string msg = e.what();
      CHECK(msg.rfind("cfg.yaml: ", 0) == 0);
      CHECK(msg.find(c.needle) != std::string::npos);
    }
  }
  unveil::ControlParams p;
  CHECK_THROWS_AS(unveil::apply_control_yaml("/nonexistent/cfg.yaml", p, nullptr), unveil::Error);
}

#include <catch2/catch.hpp>
#include <cmath>

#include "unveil/control/params.hpp"

TEST_CASE("the defaults are the paper's experimental values and valid", "[control][params]") {
  const unveil::ControlParams p;
  CHECK(p.d_c == 1e-3);
  CHECK(p.d_0 == 0.01);
  CHECK(p.k == 0.05);
  CHECK(p.k_p == 5.0);
  CHECK(p.k_o == 5.0);
  CHECK(p.roi_radius == 0.4);
  CHECK(p.r_hat_min <= 0.05 * p.d_0);
  CHECK(p.lever_min <= 1e-3);
  CHECK(p.validate().empty());
}

TEST_CASE("validate() names the field and the bad value", "[control][params]") {
  struct Case { double unveil::ControlParams::*field; const char* name; double value; const char* word; };
  const Case cases[] = {
      {&unveil::ControlParams::d_c, "d_c", -1.0, "positive"},
      {&unveil::ControlParams::d_0, "d_0", 0.0, "positive"},
      {&unveil::ControlParams::d_0, "d_0", -0.5, "positive"},
      {&unveil::ControlParams::k, "k", NAN, "finite"},
      {&unveil::ControlParams::k_p, "k_p", INFINITY, "finite"},
      {&unveil::ControlParams::k_o, "k_o", 0.0, "positive"},
      {&unveil::ControlParams::roi_radius, "roi_radius", -0.4, "positive"},
      {&unveil::ControlParams::r_hat_min, "r_hat_min", 0.0, "positive"},
      {&unveil::ControlParams::r_hat_min, "r_hat_min", 0.02, "smaller than d_0"},
      {&unveil::ControlParams::lever_min, "lever_min", -1e-3, "positive"},
  };
  for (const Case& c : cases) {
    unveil::ControlParams p;
    p.*(c.field) = c.value;
    const std::string msg = p.validate();
    INFO(msg);
    CHECK(msg.rfind(std::string(c.name) + " = ", 0) == 0);
    CHECK(msg.find(c.word) != std::string::npos);
  }
}

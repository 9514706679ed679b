// A short soak: `unveil soak` on 2 random vine scenes x 3 s with wind and a
// camera outage in each, starting 0.45 m from the ROI centre so that the stalk is seen (and v_c2 is
// non-zero, in one run at least) before and after the outage: no crash, v_c2 dropped after the stepper's timeout during the outage and
// picked up again after it, joint limits respected, memory reported.
#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "support.hpp"

TEST_CASE("soak: 2 scenes x 3 s with an outage each: dropped, resumed, within limits", "[soak][cli]") {
  const auto r = test::run_unveil("soak --minutes 0.1 --run-seconds 3 --outage 0.4,0.8 --seed 3 --start-distance 0.45 --json");
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  const auto j = nlohmann::json::parse(r.out);
  CHECK(j["ok"].get<bool>());
  REQUIRE(j["runs"].get<int>() == 2);
  CHECK(j["simulated_minutes"].get<double>() == Approx(0.1));
  CHECK(j["limit_failures"].get<int>() == 0);
  CHECK(j["max_joint_speed_ratio"].get<double>() <= 1.0 + 1e-9);
  CHECK(j["min_limit_margin_rad"].get<double>() >= 0.0);
  CHECK(j["runs_dropped"].get<int>() == 2);
  // Whether v_c2 is non-zero as the outage begins and when it ends depends on the trajectory (it
  // differs with the compiler's optimisation level: -O1 in the sanitizer build), so the test asks
  // for it in one run of the two at least, which makes "dropped" and "resumed" observable there.
  CHECK(j["runs_v_c2_in_use_at_outage"].get<int>() >= 1);
  CHECK(j["runs_resumed_nonzero"].get<int>() >= 1);
  CHECK(j["rss_kb_after_first_run"].get<long>() > 0);
  CHECK(j["rss_kb_end"].get<long>() > 0);
  for (const auto& run : j["per_run"]) {
    INFO("run " << run["run"].get<int>());
    // 0.8 s outage from 1.2 s: the 12 frames due in it never come.
    CHECK(run["frames_dropped"].get<int>() == 12);
    CHECK(run["frames"].get<int>() + run["frames_dropped"].get<int>() == 45);
    // The held v_c2 is used up to the 0.2 s timeout, then dropped (0) for the rest of the outage.
    const long after = run["outage_cycles_after_timeout"].get<long>();
    CHECK(after > 250);  // (0.8 - 0.2 - one frame period) / 2 ms
    CHECK(run["outage_cycles_v_c2_zero"].get<long>() == after);
    CHECK(run["stale_cycles"].get<long>() >= after);
    CHECK(run["dropped"].get<bool>());
    CHECK(run["resumed"].get<bool>());  // the first frame after the outage is used again
    if (run["resume_v_c2_nonzero"].get<bool>()) CHECK(run["cycles_v_c2_nonzero_after"].get<long>() > 0);
    CHECK(run["limits_ok"].get<bool>());
  }
}

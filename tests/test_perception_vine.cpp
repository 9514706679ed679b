// Segmentation of rendered vine frames against the renderer's ground-truth labels.
#include <catch2/catch.hpp>
#include <filesystem>

#include "support.hpp"
#include "unveil/io/pcd.hpp"
#include "unveil/bench/bench.hpp"
#include "unveil/perception/stages.hpp"

namespace {

struct Score {
  std::size_t tp = 0, fp = 0, fn = 0;
  double precision() const { return tp + fp ? double(tp) / double(tp + fp) : 0.0; }
  double recall() const { return tp + fn ? double(tp) / double(tp + fn) : 0.0; }
};

/// Segments with no range limit (so that every valid point survives, in order) and compares.
Score score(const unveil::Cloud& truth_labeled) {
  const unveil::Cloud valid = unveil::drop_invalid(truth_labeled);
  unveil::SegmentParams p;
  p.ooi_range_m = std::numeric_limits<double>::infinity();
  const unveil::Cloud seg = unveil::segment(valid, p);
  REQUIRE(seg.size() == valid.size());
  Score s;
  for (std::size_t k = 0; k < seg.size(); ++k) {
    const bool truth = valid[k].label == unveil::kOoiLabel, pred = seg[k].label == unveil::kOoiLabel;
    s.tp += truth && pred;
    s.fp += !truth && pred;
    s.fn += truth && !pred;
  }
  return s;
}

}  // namespace

TEST_CASE("segment: rendered vine frames against ground truth, precision and recall >= 0.95",
          "[perception][segment][vine]") {
  for (std::uint64_t seed : {0u, 1u, 2u, 3u}) {
    for (double distance : {0.3, 0.5}) {
      const unveil::BenchFrame f = unveil::render_bench_frame(seed, distance);
      const Score s = score(unveil::undersample(f.full, 5));
      INFO("seed " << seed << " at " << distance << " m: tp " << s.tp << " fp " << s.fp << " fn " << s.fn);
      if (s.tp + s.fn == 0) continue;  // stalk hidden from this pose
      CHECK(s.precision() >= 0.95);
      CHECK(s.recall() >= 0.95);
    }
  }
}

TEST_CASE("segment: the vine fixtures in data/vine against their truth labels", "[perception][segment][vine]") {
  const std::string dir = test::source_path("data/vine");
  if (!std::filesystem::exists(dir)) return;
  std::size_t files = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    const std::string name = e.path().filename().string();
    if (name.rfind("frame_", 0) != 0 || e.path().extension() != ".pcd") continue;
    const unveil::PcdCloud c = unveil::read_pcd(e.path().string());
    if (!c.has_rgb || !c.has_label) continue;
    ++files;
    const Score s = score(c.cloud);
    INFO(name << ": tp " << s.tp << " fp " << s.fp << " fn " << s.fn);
    if (s.tp + s.fn == 0) continue;
    CHECK(s.precision() >= 0.95);
    CHECK(s.recall() >= 0.95);
  }
  WARN("vine fixtures scored: " << files);
}

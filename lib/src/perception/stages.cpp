#include "unveil/control/params.hpp"
#include "unveil/perception/stages.hpp"

#include <omp.h>
#include <pcl/filters/voxel_grid.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "../core/parallel_internal.hpp"
#include "unveil/core/error.hpp"

namespace unveil {

namespace {

/// The undersampling step K of undersample(), classify_frame() and Pipeline::then_undersample().
void require_every(int every) {
  if (every < 1) throw Error("--every = " + std::to_string(every) + ": must be an integer >= 1");
}

/// The thresholds of segment(), classify_frame() and Pipeline::then_segment().
void require_valid(const SegmentParams& params) {
  const std::string err = params.validate();
  if (!err.empty()) throw Error("bad threshold: " + err);
}

/// Blocks per thread of the compacting stages: the blocks are shared as they come
/// (parallel_internal.hpp), so that beside a busy process the caller takes the blocks of a thread
/// that has not started instead of waiting for it; more blocks would move more points when the
/// blocks are closed up.
constexpr int kBlocksPerThread = 2;

// Parallel order-preserving compaction. `produce(k, dst)` fills dst from candidate k in [0, count)
// and returns whether to keep it. `out` must hold `count` points on entry; dst for candidate k is
// out[b + c] with b the start of k's block and c <= k - b, so produce may read the input at an
// index >= its write index (in-place stages). The blocks are then closed up in order, and `out`
// is resized to the number kept.
template <typename F>
void parallel_compact(std::size_t count, Cloud& out, F&& produce) {
  const int max_threads = std::max(1, omp_get_max_threads());
  // Small clouds are not worth waking a second thread.
  const int threads = count < 8192 ? 1 : max_threads;
  const int blocks = threads == 1 ? 1 : kBlocksPerThread * threads;
  std::vector<std::size_t> begin(blocks + 1, 0), kept(blocks, 0);
  for (int t = 0; t <= blocks; ++t) begin[t] = count * static_cast<std::size_t>(t) / static_cast<std::size_t>(blocks);
  Point* base = out.points.data();
  parallel_detail::parallel_chunks(blocks, 1, threads, [&](long t0, long t1) {
    for (long t = t0; t < t1; ++t) {
      std::size_t c = 0;
      Point* dst = base + begin[t];
      for (std::size_t k = begin[t]; k < begin[t + 1]; ++k)
        if (produce(k, dst[c])) ++c;
      kept[t] = c;
    }
  });
  std::size_t total = kept[0];
  for (int t = 1; t < blocks; ++t) {
    if (kept[t] > 0 && total != begin[t]) std::memmove(base + total, base + begin[t], kept[t] * sizeof(Point));
    total += kept[t];
  }
  out.points.resize(total);
  out.width = static_cast<std::uint32_t>(total);
  out.height = 1;
  out.is_dense = true;
}

Cloud empty_like(const Cloud& in) {
  Cloud out;
  out.header = in.header;
  out.sensor_origin_ = in.sensor_origin_;
  out.sensor_orientation_ = in.sensor_orientation_;
  return out;
}

}  // namespace

Cloud drop_invalid(Cloud in) {
  const std::size_t n = in.points.size();
  parallel_compact(n, in, [&](std::size_t k, Point& dst) {
    const Point& p = in.points[k];
    if (!is_valid(p)) return false;
    dst = p;
    return true;
  });
  return in;
}

Cloud undersample(const Cloud& in, int every) {
  require_every(every);
  const std::size_t step = static_cast<std::size_t>(every);
  const std::size_t count = (in.points.size() + step - 1) / step;  // indices 0, K, 2K, ...
  Cloud out = empty_like(in);
  out.points.resize(count);
  const Point* src = in.points.data();
  parallel_compact(count, out, [&](std::size_t k, Point& dst) {
    const Point& p = src[k * step];
    if (!is_valid(p)) return false;
    dst = p;
    return true;
  });
  return out;
}

Cloud voxel(const Cloud& in, double leaf_m) {
  if (!std::isfinite(leaf_m) || leaf_m <= 0.0) throw Error(invalid_field("--leaf", leaf_m, "finite and positive [m]"));
  Cloud::Ptr valid(new Cloud(drop_invalid(in)));
  Cloud out = empty_like(in);
  if (valid->empty()) return out;
  // PCL's voxel indices are 32-bit; when they would overflow it warns and returns the input
  // unchanged. Refuse instead, naming the parameter.
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
  for (const Point& p : valid->points) {
    const Eigen::Vector3d q(p.x, p.y, p.z);
    lo = lo.cwiseMin(q);
    hi = hi.cwiseMax(q);
  }
  const Eigen::Vector3d cells = ((hi - lo) / leaf_m).array().floor() + 1.0;
  if (cells.prod() > static_cast<double>(std::numeric_limits<std::int32_t>::max()))
    throw Error(invalid_field("--leaf", leaf_m, "larger: the cloud spans too many voxels for PCL's 32-bit indices"));
  pcl::VoxelGrid<Point> grid;
  grid.setInputCloud(valid);
  const float leaf = static_cast<float>(leaf_m);
  grid.setLeafSize(leaf, leaf, leaf);
  grid.setDownsampleAllData(true);  // mean rgb, majority label (pcl::CentroidPoint)
  grid.filter(out);
  // Centroids of valid points are valid except when they average to exactly (0,0,0).
  out = drop_invalid(std::move(out));
  out.header = in.header;
  return out;
}

Cloud crop(Cloud in, double max_range_m) {
  if (!std::isfinite(max_range_m) || max_range_m <= 0.0)
    throw Error(invalid_field("--max-range", max_range_m, "finite and positive [m]"));
  const double max_range_sq = max_range_m * max_range_m;  // squared distance
  const std::size_t n = in.points.size();
  parallel_compact(n, in, [&](std::size_t k, Point& dst) {
    const Point& p = in.points[k];
    if (!is_valid(p)) return false;
    const double range_sq = double(p.x) * p.x + double(p.y) * p.y + double(p.z) * p.z;
    if (range_sq > max_range_sq) return false;
    dst = p;
    return true;
  });
  return in;
}

std::string HsvThresholds::validate() const {
  struct F { const char* name; int v; int hi; };
  const F fields[] = {{"hue_lo", hue_lo, 180}, {"hue_hi", hue_hi, 180}, {"sat_lo", sat_lo, 255},
                      {"sat_hi", sat_hi, 255}, {"val_lo", val_lo, 255}, {"val_hi", val_hi, 255}};
  for (const F& f : fields)
    if (f.v < 0 || f.v > f.hi) return field_message(f.name, std::to_string(f.v), "must be in [0, " + std::to_string(f.hi) + "]");
  // The two ends compared: the value is "LO > sat_hi = HI".
  if (sat_lo > sat_hi) return field_message("sat_lo", std::to_string(sat_lo) + " > sat_hi = " + std::to_string(sat_hi), "the range is empty");
  if (val_lo > val_hi) return field_message("val_lo", std::to_string(val_lo) + " > val_hi = " + std::to_string(val_hi), "the range is empty");
  return {};
}

std::string SegmentParams::validate() const {
  const std::string e = hsv.validate();
  if (!e.empty()) return e;
  if (std::isnan(ooi_range_m) || ooi_range_m <= 0.0) return invalid_field("ooi_range", ooi_range_m, "positive [m]");
  return {};
}

void rgb_to_hsv(std::uint8_t r, std::uint8_t g, std::uint8_t b, int& h, int& s, int& v) {
  cv::Mat bgr(1, 1, CV_8UC3), hsv;
  bgr.at<cv::Vec3b>(0, 0) = cv::Vec3b(b, g, r);
  cv::cvtColor(bgr, hsv, cv::COLOR_BGR2HSV);
  const cv::Vec3b o = hsv.at<cv::Vec3b>(0, 0);
  h = o[0];
  s = o[1];
  v = o[2];
}

Cloud segment(Cloud in, const SegmentParams& params, SegmentStats* stats) {
  require_valid(params);
  // Per thread, per chunk of kChunk points: gather BGR bytes, one cvtColor call, then threshold.
  const HsvThresholds th = params.hsv;
  const bool limited = std::isfinite(params.ooi_range_m);
  const double range_sq = params.ooi_range_m * params.ooi_range_m;  // squared distance
  const std::size_t n = in.points.size();
  const int max_threads = std::max(1, omp_get_max_threads());
  const int threads = n < 8192 ? 1 : max_threads;
  const int blocks = threads == 1 ? 1 : kBlocksPerThread * threads;  // as in parallel_compact
  std::vector<std::size_t> begin(blocks + 1, 0), kept(blocks, 0), n_ooi(blocks, 0), n_far(blocks, 0);
  for (int t = 0; t <= blocks; ++t) begin[t] = n * static_cast<std::size_t>(t) / static_cast<std::size_t>(blocks);
  Point* base = in.points.data();
  constexpr std::size_t kChunk = 4096;
  parallel_detail::parallel_chunks(blocks, 1, threads, [&](long t0, long t1) {
    for (long t = t0; t < t1; ++t) {
      cv::Mat bgr(1, static_cast<int>(kChunk), CV_8UC3), hsv(1, static_cast<int>(kChunk), CV_8UC3);
      std::size_t c = 0, ooi = 0, far = 0;
      Point* dst = base + begin[t];
      for (std::size_t k0 = begin[t]; k0 < begin[t + 1]; k0 += kChunk) {
        const std::size_t len = std::min(kChunk, begin[t + 1] - k0);
        std::uint8_t* px = bgr.ptr<std::uint8_t>();
        for (std::size_t q = 0; q < len; ++q) {
          const Point& p = base[k0 + q];
          px[3 * q] = p.b;
          px[3 * q + 1] = p.g;
          px[3 * q + 2] = p.r;
        }
        const cv::Mat in_view = bgr.colRange(0, static_cast<int>(len));
        cv::Mat out_view = hsv.colRange(0, static_cast<int>(len));
        cv::cvtColor(in_view, out_view, cv::COLOR_BGR2HSV);  // 8-bit: H in [0, 180)
        const std::uint8_t* h = out_view.ptr<std::uint8_t>();
        for (std::size_t q = 0; q < len; ++q) {
          const Point& p = base[k0 + q];
          if (!is_valid(p)) continue;
          const bool sel = th.selects(h[3 * q], h[3 * q + 1], h[3 * q + 2]);
          if (sel && limited) {
            const double r_sq = double(p.x) * p.x + double(p.y) * p.y + double(p.z) * p.z;
            if (r_sq > range_sq) { ++far; continue; }  // beyond the detection range: dropped
          }
          Point& o = dst[c++];  // index <= k0 + q: in place is safe
          o = p;
          o.label = sel ? kOoiLabel : 0u;
          ooi += sel ? 1 : 0;
        }
      }
      kept[t] = c;
      n_ooi[t] = ooi;
      n_far[t] = far;
    }
  });
  std::size_t total = kept[0];
  for (int t = 1; t < blocks; ++t) {
    if (kept[t] > 0 && total != begin[t]) std::memmove(base + total, base + begin[t], kept[t] * sizeof(Point));
    total += kept[t];
  }
  in.points.resize(total);
  in.width = static_cast<std::uint32_t>(total);
  in.height = 1;
  in.is_dense = true;
  if (stats) {
    stats->ooi = 0;
    stats->dropped_beyond_range = 0;
    for (int t = 0; t < blocks; ++t) { stats->ooi += n_ooi[t]; stats->dropped_beyond_range += n_far[t]; }
    stats->obstacles = total - stats->ooi;
  }
  return in;
}

namespace {

/// OpenCV's 8-bit BGR -> HSV (cvtColor COLOR_BGR2HSV, H in [0, 180], 12-bit fixed-point divisions
/// through the tables below), pixel by pixel with OpenCV's own integer arithmetic (imgproc's
/// RGB2HSV_b), so that classify_frame() needs neither a colour buffer nor a cvtColor call per
/// chunk. Equal to cvtColor on all 2^24 colours (the stages tests compare classify_frame with
/// segment(), which calls cvtColor, over every colour).
struct HsvDivTables {
  static constexpr int kShift = 12;
  int sdiv[256], hdiv[256];  ///< round(255 2^12 / v), round(180 2^12 / (6 diff)); 0 at 0
  HsvDivTables() {
    sdiv[0] = hdiv[0] = 0;
    for (int i = 1; i < 256; ++i) {
      sdiv[i] = cv::saturate_cast<int>((255 << kShift) / (1.0 * i));
      hdiv[i] = cv::saturate_cast<int>((180 << kShift) / (6.0 * i));
    }
  }
};

/// th.selects() of the OpenCV HSV of (r, g, b), V and S tested first (cheapest).
inline bool selects_rgb(const HsvDivTables& t, const HsvThresholds& th, int r, int g, int b) {
  const int v = std::max(b, std::max(g, r));
  if (v < th.val_lo || v > th.val_hi) return false;
  const int diff = v - std::min(b, std::min(g, r));
  constexpr int half = 1 << (HsvDivTables::kShift - 1);
  const int s = (diff * t.sdiv[v] + half) >> HsvDivTables::kShift;
  if (s < th.sat_lo || s > th.sat_hi) return false;
  const int vr = v == r ? -1 : 0, vg = v == g ? -1 : 0;
  int h = (vr & (g - b)) + (~vr & ((vg & (b - r + 2 * diff)) + (~vg & (r - g + 4 * diff))));
  h = (h * t.hdiv[diff] + half) >> HsvDivTables::kShift;
  h += h < 0 ? 180 : 0;
  return th.selects(h, s, v);
}

/// The one pass of classify_frame() over `total` records of `frame` (FrameReader: prefetch(at) asks
/// for record `at` early; read(at, x, y, z, r, g, b) gives it).
template <class FrameReader>
LabeledPoints classify_records(const FrameReader& frame, std::size_t total, int every, const SegmentParams& params,
                               SegmentStats* stats) {
  constexpr std::size_t kPrefetch = 16;  ///< points ahead
  require_every(every);
  require_valid(params);
  static const HsvDivTables tables;
  const HsvThresholds th = params.hsv;
  const bool limited = std::isfinite(params.ooi_range_m);
  const double range_sq = params.ooi_range_m * params.ooi_range_m;  // squared distance
  const std::size_t step = static_cast<std::size_t>(every);
  const std::size_t count = (total + step - 1) / step;  // indices 0, K, 2K, ...
  const int max_threads = std::max(1, omp_get_max_threads());
  const int threads = count < 8192 ? 1 : max_threads;
  // Chunks of the sampled indices, shared by the threads as they come (parallel_internal.hpp:
  // beside a busy process the caller does them alone instead of waiting for a late thread). Each
  // writes its points into its own range [k0, k1) of a scratch array, the obstacles from k0 up and
  // the OOI points from k1 down (together at most k1 - k0), and the chunks are then closed up in
  // order into the outputs. The scratch is the calling thread's, kept from frame to frame (one
  // point per sampled index: 4.4 MB for a 5x-undersampled 1280x720 frame), so that a frame's
  // pass writes to memory already mapped.
  constexpr std::size_t kChunk = 8192;
  const std::size_t chunks = (count + kChunk - 1) / kChunk;
  static thread_local Points scratch;
  if (scratch.size() < count) scratch.resize(count);
  struct Part {
    std::size_t ooi = 0, obs = 0, far = 0;
  };
  std::vector<Part> part(chunks);
  Eigen::Vector3d* base = scratch.data();
  parallel_detail::parallel_chunks(static_cast<long>(chunks), 1, threads, [&](long c0, long c1) {
    for (long c = c0; c < c1; ++c) {
      const std::size_t k0 = static_cast<std::size_t>(c) * kChunk, k1 = std::min(count, k0 + kChunk);
      Eigen::Vector3d* obs = base + k0;      // obs[0], obs[1], ...
      Eigen::Vector3d* ooi = base + k1 - 1;  // ooi[0], ooi[-1], ...
      Part pc;  // counted in locals: the threads' neighbouring parts share cache lines
      for (std::size_t k = k0; k < k1; ++k) {
        const std::size_t at = k * step;
        frame.prefetch(at + kPrefetch * step);  // a strided read: ask for the line early
        float x, y, z;
        int r, g, b;
        frame.read(at, x, y, z, r, g, b);
        if (!is_valid_xyz(x, y, z)) continue;  // undersample drops it
        const bool sel = selects_rgb(tables, th, r, g, b);
        if (sel && limited) {
          const double r_sq = double(x) * x + double(y) * y + double(z) * z;
          if (r_sq > range_sq) { ++pc.far; continue; }  // beyond the detection range: dropped
        }
        if (sel) *(ooi - static_cast<std::ptrdiff_t>(pc.ooi++)) = Eigen::Vector3d(x, y, z);
        else obs[pc.obs++] = Eigen::Vector3d(x, y, z);
      }
      part[static_cast<std::size_t>(c)] = pc;
    }
  });
  std::vector<std::size_t> at_ooi(chunks + 1, 0), at_obs(chunks + 1, 0);
  std::size_t far = 0;
  for (std::size_t c = 0; c < chunks; ++c) {
    at_ooi[c + 1] = at_ooi[c] + part[c].ooi;
    at_obs[c + 1] = at_obs[c] + part[c].obs;
    far += part[c].far;
  }
  LabeledPoints out;
  out.ooi.resize(at_ooi[chunks]);
  out.obstacles.resize(at_obs[chunks]);
  parallel_detail::parallel_chunks(static_cast<long>(chunks), 1, threads, [&](long c0, long c1) {
    for (long c = c0; c < c1; ++c) {
      const std::size_t u = static_cast<std::size_t>(c), k0 = u * kChunk, k1 = std::min(count, k0 + kChunk);
      std::copy(base + k0, base + k0 + part[u].obs, out.obstacles.begin() + static_cast<std::ptrdiff_t>(at_obs[u]));
      std::reverse_copy(base + k1 - part[u].ooi, base + k1, out.ooi.begin() + static_cast<std::ptrdiff_t>(at_ooi[u]));
    }
  });
  if (stats) *stats = {out.ooi.size(), out.obstacles.size(), far};
  return out;
}

/// A cloud's points.
struct CloudReader {
  const Point* src;
  void prefetch(std::size_t at) const { __builtin_prefetch(src + at); }
  void read(std::size_t at, float& x, float& y, float& z, int& r, int& g, int& b) const {
    const Point& p = src[at];
    x = p.x, y = p.y, z = p.z;
    r = p.r, g = p.g, b = p.b;
  }
};

/// Records of a PointCloud2-like buffer.
struct PackedReader {
  const PackedPoints& f;
  void prefetch(std::size_t at) const { __builtin_prefetch(f.data + at * f.stride); }
  void read(std::size_t at, float& x, float& y, float& z, int& r, int& g, int& b) const {
    const unsigned char* p = f.data + at * f.stride;
    std::memcpy(&x, p + f.x, 4);
    std::memcpy(&y, p + f.y, 4);
    std::memcpy(&z, p + f.z, 4);
    std::uint32_t c;
    std::memcpy(&c, p + f.rgb, 4);
    r = static_cast<int>((c >> 16) & 0xffu), g = static_cast<int>((c >> 8) & 0xffu), b = static_cast<int>(c & 0xffu);
  }
};

}  // namespace

LabeledPoints classify_frame(const Cloud& frame, int every, const SegmentParams& params, SegmentStats* stats) {
  return classify_records(CloudReader{frame.points.data()}, frame.points.size(), every, params, stats);
}

LabeledPoints classify_frame(const PackedPoints& frame, int every, const SegmentParams& params, SegmentStats* stats) {
  if (frame.count > 0 && (frame.data == nullptr || frame.stride == 0 ||
                          std::max({frame.x, frame.y, frame.z, frame.rgb}) + 4 > frame.stride))
    throw Error("classify_frame: a packed record's fields do not fit in its stride");
  return classify_records(PackedReader{frame}, frame.count, every, params, stats);
}

Pipeline& Pipeline::then_undersample(int every) {
  require_every(every);
  return then("undersample", [every](Cloud c) { return undersample(c, every); });
}
Pipeline& Pipeline::then_voxel(double leaf_m) {
  return then("voxel", [leaf_m](Cloud c) { return voxel(c, leaf_m); });
}
Pipeline& Pipeline::then_crop(double max_range_m) {
  return then("crop", [max_range_m](Cloud c) { return crop(std::move(c), max_range_m); });
}
Pipeline& Pipeline::then_segment(const SegmentParams& params) {
  require_valid(params);
  return then("segment", [params](Cloud c) { return segment(std::move(c), params); });
}

Cloud Pipeline::run(Cloud in) const {
  for (const Stage& s : stages_) in = s.run(std::move(in));
  return in;
}

}  // namespace unveil

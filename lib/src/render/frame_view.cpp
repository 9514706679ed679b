#include "unveil/render/frame_view.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "unveil/control/barrier.hpp"
#include "unveil/core/error.hpp"
#include "unveil/io/pcd.hpp"

namespace unveil {
namespace {

/// What a point of the frame is to the controller.
enum class Role : std::uint8_t { invalid, plain, ooi, obstacle };

/// Each frame point's role, and for obstacles their index in `obstacles`; the frame points
/// are matched in order to the next OOI or obstacle point with the same coordinates.
void match_roles(const Cloud& frame, const Points& ooi, const Points& obstacles, std::vector<Role>& role,
                 std::vector<std::size_t>& obstacle_index) {
  role.assign(frame.points.size(), Role::invalid);
  obstacle_index.assign(frame.points.size(), 0);
  std::size_t io = 0, jo = 0;
  for (std::size_t k = 0; k < frame.points.size(); ++k) {
    const Point& p = frame.points[k];
    if (!is_valid(p)) continue;
    const Eigen::Vector3d q(p.x, p.y, p.z);
    if (io < ooi.size() && ooi[io] == q) {
      role[k] = Role::ooi;
      ++io;
    } else if (jo < obstacles.size() && obstacles[jo] == q) {
      role[k] = Role::obstacle;
      obstacle_index[k] = jo++;
    } else {
      role[k] = Role::plain;
    }
  }
}

cv::Vec3b bgr(const Rgb& c) { return cv::Vec3b(c[2], c[1], c[0]); }
cv::Scalar scalar(const Rgb& c) { return cv::Scalar(c[2], c[1], c[0]); }

/// The colour a point is drawn with.
cv::Vec3b point_colour(const Point& p, Role role, double r_hat_min, double d_0) {
  if (role == Role::ooi) return bgr(kOoiColour);
  if (role == Role::obstacle && std::isfinite(r_hat_min)) return bgr(push_colour(1.0 - std::max(0.0, r_hat_min) / d_0));
  return cv::Vec3b(p.b, p.g, p.r);
}

/// The image and the masks of OOI and pushing pixels, filled from the frame.
struct Canvas {
  cv::Mat image, ooi, pushing;
  void init(int w, int h) {
    image = cv::Mat(h, w, CV_8UC3, cv::Scalar(0, 0, 0));
    ooi = cv::Mat(h, w, CV_8U, cv::Scalar(0));
    pushing = cv::Mat(h, w, CV_8U, cv::Scalar(0));
  }
  void put(int u, int v, const cv::Vec3b& c, Role role, bool pushes) {
    image.at<cv::Vec3b>(v, u) = c;
    ooi.at<std::uint8_t>(v, u) = role == Role::ooi ? 255 : 0;
    pushing.at<std::uint8_t>(v, u) = pushes ? 255 : 0;
  }
};

/// Fills the canvas from the frame's points: pixel for pixel (organized) or projected with a
/// z-buffer (unorganized), each point covering its footprint.
void fill(const Cloud& frame, const std::vector<Role>& role, const std::vector<std::size_t>& obstacle_index,
          const std::vector<double>& r_hat_min, const FrameViewParams& params, int every, Canvas& cv) {
  const bool organized = frame.height > 1;
  const sim::Intrinsics& K = params.intrinsics;
  const int w = organized ? static_cast<int>(frame.width) * every : K.width;
  const int h = organized ? static_cast<int>(frame.height) : K.height;
  cv.init(w, h);
  cv::Mat depth(h, w, CV_32F, cv::Scalar(std::numeric_limits<float>::infinity()));
  const int lo = -(every - 1) / 2, hi = every / 2;  // the footprint around the projected pixel
  for (std::size_t k = 0; k < frame.points.size(); ++k) {
    if (role[k] == Role::invalid) continue;
    const Point& p = frame.points[k];
    const double r_min = role[k] == Role::obstacle ? r_hat_min[obstacle_index[k]] : std::numeric_limits<double>::infinity();
    const cv::Vec3b c = point_colour(p, role[k], r_min, params.control.d_0);
    const bool pushes = role[k] == Role::obstacle && std::isfinite(r_min);
    if (organized) {
      const int v = static_cast<int>(k / frame.width), u0 = static_cast<int>(k % frame.width) * every;
      for (int u = u0; u < u0 + every; ++u) cv.put(u, v, c, role[k], pushes);
      continue;
    }
    if (!(p.z > 0.0f)) continue;
    const Eigen::Vector2d uv = K.project(Eigen::Vector3d(p.x, p.y, p.z));
    if (!(std::abs(uv.x()) < 1e6 && std::abs(uv.y()) < 1e6)) continue;
    const int u0 = static_cast<int>(std::lround(uv.x())), v0 = static_cast<int>(std::lround(uv.y()));
    for (int v = std::max(0, v0 + lo); v <= std::min(h - 1, v0 + hi); ++v)
      for (int u = std::max(0, u0 + lo); u <= std::min(w - 1, u0 + hi); ++u) {
        float& z = depth.at<float>(v, u);
        if (p.z >= z) continue;
        z = p.z;
        cv.put(u, v, c, role[k], pushes);
      }
  }
}

/// The one-pixel outline around the OOI pixels, over every pixel but OOI and pushing ones.
void outline_ooi(Canvas& cv) {
  cv::Mat grown;
  cv::dilate(cv.ooi, grown, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(3, 3)));
  cv::Mat ring = grown & ~cv.ooi & ~cv.pushing;
  cv.image.setTo(scalar(kOutlineColour), ring);
}

void text(cv::Mat& image, const std::string& s, int line, double scale) {
  const cv::Point at(6, static_cast<int>(std::lround((line + 1) * 24 * scale)));
  const int thick = std::max(1, static_cast<int>(std::lround(scale)));
  cv::putText(image, s, at, cv::FONT_HERSHEY_SIMPLEX, 0.6 * scale, cv::Scalar(0, 0, 0), thick + 2, cv::LINE_AA);
  cv::putText(image, s, at, cv::FONT_HERSHEY_SIMPLEX, 0.6 * scale, cv::Scalar(255, 255, 255), thick, cv::LINE_AA);
}

/// The v_c2 arrow from the image centre, the ROI cross and the legend.
void annotate(Canvas& cv, const ControlOutput& out, const std::optional<Eigen::Vector3d>& roi,
              const FrameViewParams& params, int every) {
  cv::Mat& img = cv.image;
  const cv::Point2d centre(0.5 * img.cols, 0.5 * img.rows);
  const Eigen::Vector2d v_xy = out.v_c2.head<2>();
  const double len = arrow_length(v_xy.norm(), img.cols, img.rows);
  if (len >= 1.0) {
    const cv::Point2d tip = centre + cv::Point2d(v_xy.x(), v_xy.y()) * (len / v_xy.norm());
    cv::arrowedLine(img, centre, tip, scalar(kArrowColour), 3, cv::LINE_8, 0, std::min(0.3, 12.0 / len));
  } else {
    cv::circle(img, centre, 3, scalar(kArrowColour), cv::FILLED);
  }
  // The ROI cross only where the intrinsics describe the image.
  const bool has_roi = roi && roi->z() > 0.0 && roi->allFinite() && img.cols == params.intrinsics.width &&
                       img.rows == params.intrinsics.height;
  if (has_roi) {
    const Eigen::Vector2d uv = params.intrinsics.project(*roi);
    if (std::abs(uv.x()) < 1e6 && std::abs(uv.y()) < 1e6)
      cv::drawMarker(img, cv::Point(static_cast<int>(std::lround(uv.x())), static_cast<int>(std::lround(uv.y()))),
                     scalar(kRoiColour), cv::MARKER_CROSS, 21, 2);
  }
  if (!params.legend) return;
  const double scale = std::max(0.5, img.rows / 720.0);
  char buf[256];
  std::snprintf(buf, sizeof buf, "v_c2 |v| %.4g m/s |w| %.4g rad/s  n %zu m %zu pairs %zu", out.v_c2.head<3>().norm(),
                out.v_c2.tail<3>().norm(), out.n, out.m, out.pairs);
  text(img, buf, 0, scale);
  std::snprintf(buf, sizeof buf, "arrow: (v_x, v_y) of v_c2, length log10(1 + |v_xy| / %g m/s) / %g of %.0f px; every %d",
                kArrowRefMps, kArrowDecades, arrow_length(1e300, img.cols, img.rows), every);
  text(img, buf, 1, scale);
  std::snprintf(buf, sizeof buf, "magenta OOI, yellow->red obstacle push (1 - r_hat/d_0, d_0 %.3g m)%s",
                params.control.d_0, has_roi ? "; + ROI centre" : "");
  text(img, buf, 2, scale);
  if (roi) {
    std::snprintf(buf, sizeof buf, "v_c1 |v| %.4g m/s |w| %.4g rad/s", out.v_c1.head<3>().norm(), out.v_c1.tail<3>().norm());
    text(img, buf, 3, scale);
  }
}

}  // namespace

double arrow_length(double speed, int width, int height) {
  const double full = 0.45 * std::min(width, height);
  if (!(speed > 0.0)) return 0.0;
  return full * std::min(1.0, std::log10(1.0 + speed / kArrowRefMps) / kArrowDecades);
}

Rgb push_colour(double strength) {
  const double s = std::isfinite(strength) ? std::clamp(strength, 0.0, 1.0) : 1.0;
  return Rgb{255, static_cast<std::uint8_t>(std::lround(230.0 * (1.0 - s))), 0};
}

int auto_every(const Cloud& cloud, const sim::Intrinsics& intrinsics) {
  if (cloud.height <= 1) return 5;
  const auto w = static_cast<std::uint32_t>(intrinsics.width);
  if (cloud.height == static_cast<std::uint32_t>(intrinsics.height) && cloud.width > 0 && w % cloud.width == 0)
    return static_cast<int>(w / cloud.width);
  return 1;
}

Rgb FrameImage::at(int u, int v) const {
  const std::size_t k = 3 * (static_cast<std::size_t>(v) * static_cast<std::size_t>(width) + static_cast<std::size_t>(u));
  return Rgb{rgb.at(k), rgb.at(k + 1), rgb.at(k + 2)};
}

std::vector<double> obstacle_min_r_hat(const Points& ooi, const Points& obstacles, const ControlParams& control) {
  std::vector<double> r_min(obstacles.size(), std::numeric_limits<double>::infinity());
  // A contributing obstacle lies within d_c + d_0 of a segment camera -> p_i, so inside the box
  // around the camera and the OOI points grown by that much (and a little for rounding): the
  // obstacles outside it skip pair_terms, which decides for the others.
  Eigen::Vector3d lo = Eigen::Vector3d::Zero(), hi = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& p_i : ooi)
    if (is_valid_point(p_i)) {
      lo = lo.cwiseMin(p_i);
      hi = hi.cwiseMax(p_i);
    }
  const double grow = 1.01 * (control.d_c + control.d_0) + 1e-9;
  lo.array() -= grow;
  hi.array() += grow;
  const long m = static_cast<long>(obstacles.size());
#pragma omp parallel for schedule(dynamic, 256)
  for (long j = 0; j < m; ++j) {
    const Eigen::Vector3d& p_o = obstacles[static_cast<std::size_t>(j)];
    if (!is_valid_point(p_o) || (p_o.array() < lo.array()).any() || (p_o.array() > hi.array()).any()) continue;
    double best = std::numeric_limits<double>::infinity();
    for (const Eigen::Vector3d& p_i : ooi) {
      const PairTerms t = pair_terms(p_i, p_o, control);
      if (t.contributes) best = std::min(best, t.r_hat);
    }
    r_min[static_cast<std::size_t>(j)] = best;
  }
  return r_min;
}

FrameImage draw_frame_view(const Cloud& frame, const Points& ooi, const Points& obstacles, const ControlOutput& out,
                           const std::optional<Eigen::Vector3d>& roi, const FrameViewParams& params) {
  if (const std::string e = params.intrinsics.validate(); !e.empty()) throw Error("intrinsics: " + e);
  if (const std::string e = params.control.validate(); !e.empty()) throw Error("bad parameter: " + e);
  if (params.every < 0 || params.every > 64) throw Error("every = " + std::to_string(params.every) + ": must be in [0, 64]");
  if (frame.points.empty()) throw Error("the cloud is empty");
  if (frame.height > 1 && static_cast<std::size_t>(frame.width) * frame.height != frame.points.size())
    throw Error("the organized cloud's width x height is not its number of points");
  const int every = params.every > 0 ? params.every : auto_every(frame, params.intrinsics);
  if (frame.height > 1 && static_cast<long>(frame.width) * every > 16384) throw Error("the image would be wider than 16384 px");
  std::vector<Role> role;
  std::vector<std::size_t> obstacle_index;
  match_roles(frame, ooi, obstacles, role, obstacle_index);
  const std::vector<double> r_hat_min = obstacle_min_r_hat(ooi, obstacles, params.control);
  Canvas cv;
  fill(frame, role, obstacle_index, r_hat_min, params, every, cv);
  outline_ooi(cv);
  annotate(cv, out, roi, params, every);
  FrameImage img;
  img.width = cv.image.cols;
  img.height = cv.image.rows;
  img.every = every;
  img.pushing = static_cast<std::size_t>(std::count_if(r_hat_min.begin(), r_hat_min.end(), [](double r) { return std::isfinite(r); }));
  cv::Mat rgb;
  cv::cvtColor(cv.image, rgb, cv::COLOR_BGR2RGB);
  img.rgb.assign(rgb.data, rgb.data + rgb.total() * 3);
  return img;
}

void write_png(const std::string& path, const FrameImage& image) {
  if (image.width <= 0 || image.height <= 0) throw Error(path + ": empty image");
  cv::Mat rgb(image.height, image.width, CV_8UC3, const_cast<std::uint8_t*>(image.rgb.data()));
  cv::Mat bgr_img;
  cv::cvtColor(rgb, bgr_img, cv::COLOR_RGB2BGR);
  std::vector<std::uint8_t> bytes;
  if (!cv::imencode(".png", bgr_img, bytes)) throw Error(path + ": PNG encoding failed");
  write_file_atomic(path, std::string(bytes.begin(), bytes.end()));
}

}  // namespace unveil

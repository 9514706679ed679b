#include "unveil/io/sequence.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <sstream>

#include "unveil/core/error.hpp"
#include "unveil/io/cli_parse.hpp"
#include "unveil/io/pcd.hpp"

namespace fs = std::filesystem;

namespace unveil {

namespace {
bool is_digit(char c) { return std::isdigit(static_cast<unsigned char>(c)) != 0; }
}  // namespace

bool natural_less(const std::string& a, const std::string& b) {
  std::size_t i = 0, j = 0;
  while (i < a.size() && j < b.size()) {
    if (is_digit(a[i]) && is_digit(b[j])) {
      std::size_t ie = i, je = j;
      while (ie < a.size() && is_digit(a[ie])) ++ie;
      while (je < b.size() && is_digit(b[je])) ++je;
      // Compare the digit runs by value: strip leading zeros, then by length, then digit by digit.
      std::size_t i0 = i, j0 = j;
      while (i0 + 1 < ie && a[i0] == '0') ++i0;
      while (j0 + 1 < je && b[j0] == '0') ++j0;
      if (ie - i0 != je - j0) return ie - i0 < je - j0;
      const int c = a.compare(i0, ie - i0, b, j0, je - j0);
      if (c != 0) return c < 0;
      i = ie;
      j = je;
    } else {
      if (a[i] != b[j]) return static_cast<unsigned char>(a[i]) < static_cast<unsigned char>(b[j]);
      ++i;
      ++j;
    }
  }
  if ((a.size() - i) != (b.size() - j)) return a.size() - i < b.size() - j;
  return a < b;
}

std::optional<double> stamp_from_name(const std::string& file_name) {
  std::string stem = file_name;
  if (stem.size() > 4 && stem.compare(stem.size() - 4, 4, ".pcd") == 0) stem.resize(stem.size() - 4);
  // Digits, at most one '.', digits: no sign, exponent or other text.
  const auto dot = stem.find('.');
  if (stem.empty() || stem.find('.', dot == std::string::npos ? stem.size() : dot + 1) != std::string::npos)
    return std::nullopt;
  std::size_t digits = 0;
  for (char c : stem) {
    if (c == '.') continue;
    if (!is_digit(c)) return std::nullopt;
    ++digits;
  }
  if (digits == 0 || stem.front() == '.' || stem.back() == '.') return std::nullopt;
  return std::stod(stem);
}

std::vector<SequenceFrame> list_pcd_sequence(const std::string& dir) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) throw Error(dir + ": not a directory");
  std::vector<SequenceFrame> frames;
  for (const auto& entry : fs::directory_iterator(dir, ec)) {
    const std::string name = entry.path().filename().string();
    if (name.size() <= 4 || name.compare(name.size() - 4, 4, ".pcd") != 0 || !entry.is_regular_file(ec)) continue;
    frames.push_back({entry.path().string(), name, stamp_from_name(name)});
  }
  if (ec) throw Error(dir + ": cannot list: " + ec.message());
  if (frames.empty()) throw Error(dir + ": no .pcd file in the directory");
  std::sort(frames.begin(), frames.end(),
            [](const SequenceFrame& a, const SequenceFrame& b) { return natural_less(a.name, b.name); });
  return frames;
}

std::vector<StampedPose> parse_tum(const std::string& text, const std::string& name) {
  std::vector<StampedPose> poses;
  std::istringstream in(text);
  std::string line;
  for (int lineno = 1; std::getline(in, line); ++lineno) {
    const auto first = line.find_first_not_of(" \t\r");
    if (first == std::string::npos || line[first] == '#') continue;
    std::istringstream fields(line);
    std::vector<double> v;
    for (std::string tok; fields >> tok;) v.push_back(parse_number(tok, name + ":" + std::to_string(lineno)));
    const std::string where = name + ":" + std::to_string(lineno) + ": ";
    if (v.size() != 8) throw Error(where + "expected 8 numbers (timestamp tx ty tz qx qy qz qw), got " + std::to_string(v.size()));
    Eigen::Quaterniond q(v[7], v[4], v[5], v[6]);
    if (!(q.norm() > 1e-9)) throw Error(where + "the quaternion is zero");
    StampedPose p;
    p.stamp = v[0];
    p.T.linear() = q.normalized().toRotationMatrix();
    p.T.translation() = Eigen::Vector3d(v[1], v[2], v[3]);
    if (!poses.empty() && !(p.stamp > poses.back().stamp)) throw Error(where + "the timestamps must increase");
    poses.push_back(p);
  }
  if (poses.empty()) throw Error(name + ": no pose in the trajectory");
  return poses;
}

std::vector<StampedPose> read_tum(const std::string& path) { return parse_tum(read_file_bytes(path), path); }

std::string format_tum(const std::vector<StampedPose>& poses) {
  std::ostringstream out;
  out << "# timestamp tx ty tz qx qy qz qw (the camera in the world frame)\n";
  for (const auto& p : poses) {
    const Eigen::Quaterniond q(p.T.rotation());
    const Eigen::Vector3d t = p.T.translation();
    out << std::fixed << std::setprecision(9) << p.stamp << std::defaultfloat << std::setprecision(17);
    out << ' ' << t.x() << ' ' << t.y() << ' ' << t.z() << ' ' << q.x() << ' ' << q.y() << ' ' << q.z() << ' ' << q.w() << '\n';
  }
  return out.str();
}

Eigen::Isometry3d interpolate_pose(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b, double t) {
  const Eigen::Quaterniond qa(a.rotation()), qb(b.rotation());
  Eigen::Isometry3d out = Eigen::Isometry3d::Identity();
  out.linear() = qa.slerp(t, qb).toRotationMatrix();
  out.translation() = (1.0 - t) * a.translation() + t * b.translation();
  return out;
}

std::optional<Eigen::Isometry3d> pose_at_stamp(const std::vector<StampedPose>& poses, double stamp) {
  if (poses.empty() || !(stamp >= poses.front().stamp) || !(stamp <= poses.back().stamp)) return std::nullopt;
  const auto it = std::lower_bound(poses.begin(), poses.end(), stamp,
                                   [](const StampedPose& p, double s) { return p.stamp < s; });
  if (it->stamp == stamp) return it->T;
  const auto prev = it - 1;
  return interpolate_pose(prev->T, it->T, (stamp - prev->stamp) / (it->stamp - prev->stamp));
}

}  // namespace unveil

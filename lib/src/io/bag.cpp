#include "unveil/io/bag.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <set>
#include <sstream>

#include "unveil/core/error.hpp"
#include "unveil/io/sequence.hpp"

namespace fs = std::filesystem;

namespace unveil {

void TfBuffer::add(const TransformStamped& t, bool is_static) {
  Link& l = links_[t.child];
  if (!l.samples.empty() && l.parent != t.parent)
    l.samples.clear();  // re-parented: the newest parent wins
  l.parent = t.parent;
  l.is_static = l.is_static || is_static;
  const std::int64_t s = t.stamp.nanoseconds();
  const auto it = std::lower_bound(l.samples.begin(), l.samples.end(), s,
                                   [](const auto& a, std::int64_t v) { return a.first < v; });
  if (it != l.samples.end() && it->first == s) it->second = t.T;
  else l.samples.insert(it, {s, t.T});
}

Eigen::Isometry3d TfBuffer::link_at(const std::string& child, const Link& l, std::int64_t stamp_ns) const {
  if (l.is_static) return l.samples.back().second;
  const auto& v = l.samples;
  if (stamp_ns < v.front().first || stamp_ns > v.back().first) {
    const auto sec = [](std::int64_t ns) {
      char buf[40];
      std::snprintf(buf, sizeof buf, "%lld.%09lld", static_cast<long long>(ns / 1000000000),
                    static_cast<long long>(ns % 1000000000));
      return std::string(buf);
    };
    throw Error("tf " + l.parent + " -> " + child + " has no transform at stamp " + sec(stamp_ns) + " (samples from " +
                sec(v.front().first) + " to " + sec(v.back().first) + ")");
  }
  const auto it = std::lower_bound(v.begin(), v.end(), stamp_ns, [](const auto& a, std::int64_t s) { return a.first < s; });
  if (it->first == stamp_ns) return it->second;
  const auto prev = it - 1;
  const double t = static_cast<double>(stamp_ns - prev->first) / static_cast<double>(it->first - prev->first);
  return interpolate_pose(prev->second, it->second, t);
}

Eigen::Isometry3d TfBuffer::lookup(const std::string& target, const std::string& source, std::int64_t stamp) const {
  // Each frame's chain up to its root: T_frame_in_ancestor for every ancestor.
  const auto chain = [&](const std::string& start) {
    std::vector<std::pair<std::string, Eigen::Isometry3d>> up{{start, Eigen::Isometry3d::Identity()}};
    std::set<std::string> seen{start};
    for (auto it = links_.find(start); it != links_.end(); it = links_.find(it->second.parent)) {
      if (!seen.insert(it->second.parent).second) break;  // a loop in the tree
      up.push_back({it->second.parent, link_at(it->first, it->second, stamp) * up.back().second});
    }
    return up;
  };
  const auto from_target = chain(target), from_source = chain(source);
  for (const auto& [frame, T_anc_source] : from_source)
    for (const auto& [frame2, T_anc_target] : from_target)
      if (frame == frame2) return T_anc_target.inverse() * T_anc_source;
  throw Error("tf: no chain of transforms connects the frame '" + quote_for_message(source) + "' to the frame '" +
              quote_for_message(target) + "'");
}

bool RosBag::is_bag(const std::string& input) {
  std::error_code ec;
  if (fs::is_directory(input, ec)) return fs::exists(fs::path(input) / "metadata.yaml", ec);
  const auto ext = fs::path(input).extension();
  return ext == ".mcap" || ext == ".bag";
}

namespace {

std::vector<std::string> bag_files(const std::string& dir) {
  std::vector<std::string> files;
  const std::string meta = (fs::path(dir) / "metadata.yaml").string();
  try {
    const YAML::Node info = YAML::LoadFile(meta)["rosbag2_bagfile_information"];
    const std::string storage = info["storage_identifier"] ? info["storage_identifier"].as<std::string>() : "mcap";
    if (storage != "mcap")
      throw Error(meta + ": storage '" + quote_for_message(storage) + "' is not supported (only mcap)");
    for (const auto& f : info["relative_file_paths"]) files.push_back((fs::path(dir) / f.as<std::string>()).string());
  } catch (const YAML::Exception& e) {
    throw Error(meta + ": " + e.what());
  }
  if (files.empty()) {
    for (const auto& e : fs::directory_iterator(dir))
      if (e.path().extension() == ".mcap") files.push_back(e.path().string());
    std::sort(files.begin(), files.end(), natural_less);
  }
  if (files.empty()) throw Error(dir + ": the rosbag2 directory holds no .mcap file");
  return files;
}

}  // namespace

RosBag::RosBag(const std::string& input) : input_(input) {
  std::error_code ec;
  if (!fs::exists(input, ec)) throw Error(input + ": no such file or directory");
  if (!fs::is_directory(input, ec) && (fs::path(input).extension() == ".bag" || looks_like_ros1_bag(input))) {
    ros1_ = std::make_unique<Ros1Bag>(input);
    return;
  }
  const std::vector<std::string> paths = fs::is_directory(input, ec) ? bag_files(input) : std::vector<std::string>{input};
  for (const auto& p : paths) files_.push_back(std::make_unique<McapReader>(p));
}

std::string RosBag::data(const Message& m) const {
  if (ros1_) return ros1_->message_data(m.index);
  return files_[m.file]->message_data(files_[m.file]->messages()[m.index]);
}

std::string_view RosBag::data_view(const Message& m) const {
  if (ros1_) {
    static thread_local std::string bytes;
    bytes = ros1_->message_data(m.index);
    return bytes;
  }
  return files_[m.file]->message_view(files_[m.file]->messages()[m.index]);
}

std::optional<std::string_view> RosBag::data_copy(const Message& m, ReadBuffer& buf) const {
  if (ros1_) return std::nullopt;
  return files_[m.file]->message_copy(files_[m.file]->messages()[m.index], buf);
}

std::optional<std::string_view> RosBag::data_in_place(const Message& m) const {
  if (ros1_) return std::nullopt;
  return files_[m.file]->message_in_place(files_[m.file]->messages()[m.index]);
}

std::vector<BagTopic> RosBag::topics() const {
  std::map<std::string, BagTopic> by_name;
  const auto count = [&](const std::string& topic, std::uint64_t time) {
    BagTopic& t = by_name[topic];
    t.first_ns = t.count == 0 ? time : std::min(t.first_ns, time);
    t.last_ns = t.count == 0 ? time : std::max(t.last_ns, time);
    ++t.count;
  };
  if (ros1_) {
    for (const auto& c : ros1_->connections()) {
      by_name[c.topic].name = c.topic;
      by_name[c.topic].type = c.type;
    }
    for (const auto& m : ros1_->messages()) count(ros1_->connections()[m.connection].topic, m.time_ns);
  }
  for (const auto& f : files_) {
    for (const auto& c : f->channels()) {
      BagTopic& t = by_name[c.topic];
      t.name = c.topic;
      t.type = c.schema_name;
    }
    for (const auto& m : f->messages()) {
      const McapChannel* c = f->channel(m.channel);
      if (c) count(c->topic, m.log_time);
    }
  }
  std::vector<BagTopic> out;
  for (auto& [name, t] : by_name) out.push_back(t);
  return out;
}

std::string RosBag::cloud_topic(const std::string& requested) const {
  std::vector<std::string> clouds;
  for (const auto& t : topics())
    if (t.type == "sensor_msgs/msg/PointCloud2" || t.type == "sensor_msgs/PointCloud2") clouds.push_back(t.name);
  std::string list;
  for (const auto& c : clouds) list += (list.empty() ? "" : ", ") + c;
  if (list.empty()) list = "none";
  if (requested.empty()) {
    if (clouds.size() == 1) return clouds[0];
    throw Error(input_ + ": " + (clouds.empty() ? "no PointCloud2 topic" : "several PointCloud2 topics, choose one with --topic") +
                " (PointCloud2 topics: " + list + ")");
  }
  if (std::find(clouds.begin(), clouds.end(), requested) == clouds.end())
    throw Error(input_ + ": no PointCloud2 topic '" + quote_for_message(requested) + "' (PointCloud2 topics: " + list + ")");
  return requested;
}

std::vector<RosBag::Message> RosBag::messages(const std::string& topic) const {
  std::vector<std::pair<std::uint64_t, Message>> all;
  if (ros1_)
    for (std::size_t k = 0; k < ros1_->messages().size(); ++k) {
      const Ros1Message& m = ros1_->messages()[k];
      if (ros1_->connections()[m.connection].topic == topic) all.push_back({m.time_ns, Message{0, k}});
    }
  for (std::size_t i = 0; i < files_.size(); ++i)
    for (std::size_t k = 0; k < files_[i]->messages().size(); ++k) {
      const McapMessageRef& m = files_[i]->messages()[k];
      const McapChannel* c = files_[i]->channel(m.channel);
      if (c && c->topic == topic) all.push_back({m.log_time, Message{i, k}});
    }
  std::stable_sort(all.begin(), all.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  std::vector<Message> out;
  for (const auto& a : all) out.push_back(a.second);
  return out;
}

TfBuffer RosBag::tf() const {
  TfBuffer buf;
  for (const char* topic : {"/tf_static", "/tf"})
    for (const auto& m : messages(topic)) {
      if (!ros1_) {
        const McapChannel* c = files_[m.file]->channel(files_[m.file]->messages()[m.index].channel);
        if (c->message_encoding != "cdr") throw Error(input_ + ": " + topic + " is not CDR-encoded");
      }
      for (const auto& t : decode_tf_message(data(m), encoding())) buf.add(t, topic[3] == '_');
    }
  return buf;
}

std::string RosBag::problems() const {
  std::string out = ros1_ ? ros1_->truncation() : std::string();
  for (const auto& f : files_)
    if (!f->truncation().empty()) out += (out.empty() ? "" : "; ") + f->truncation();
  return out;
}

}  // namespace unveil

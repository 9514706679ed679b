// unveil info INPUT: what a ROS recording holds (as `ros2 bag info` / `rosbag info`): topics, message types,
// counts and time span, as JSON on stdout.
#include <iostream>
#include <nlohmann/json.hpp>

#include "registry.hpp"
#include "unveil/io/bag.hpp"

namespace unveil::app {
namespace {

int run(const std::string& input) {
  const RosBag bag(input);
  nlohmann::json j;
  j["input"] = input;
  j["topics"] = nlohmann::json::array();
  std::size_t total = 0;
  std::uint64_t first = 0, last = 0;
  for (const auto& t : bag.topics()) {
    const double t0 = 1e-9 * static_cast<double>(t.first_ns), t1 = 1e-9 * static_cast<double>(t.last_ns);
    j["topics"].push_back({{"name", t.name}, {"type", t.type}, {"count", t.count}, {"start", t0}, {"end", t1}});
    if (t.count == 0) continue;
    first = total == 0 ? t.first_ns : std::min(first, t.first_ns);
    last = total == 0 ? t.last_ns : std::max(last, t.last_ns);
    total += t.count;
  }
  j["messages"] = total;
  j["start"] = 1e-9 * static_cast<double>(first);
  j["end"] = 1e-9 * static_cast<double>(last);
  j["duration"] = 1e-9 * static_cast<double>(last - first);
  const std::string problems = bag.problems();
  if (!problems.empty()) j["problems"] = problems;
  std::cout << j.dump(2) << std::endl;
  if (!problems.empty()) {
    std::cerr << "unveil info: " << problems << std::endl;
    return 1;
  }
  return 0;
}

const Registrar reg("info", "What a ROS recording (.mcap, rosbag2 directory or ROS 1 .bag) holds: topics, types, counts, time span (JSON)",
                    [](CLI::App& sub) -> std::function<int()> {
                      auto input = std::make_shared<std::string>();
                      sub.add_option("input", *input, "the recording: FILE.mcap, a rosbag2 directory or FILE.bag (ROS 1)")->required();
                      return [input] { return run(*input); };
                    });

}  // namespace
}  // namespace unveil::app

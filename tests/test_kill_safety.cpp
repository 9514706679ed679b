// Recordings are never lost: `unveil vine --out DIR` killed with SIGKILL mid-run
// leaves every frame it reported (a row in frames.csv) complete and readable, `unveil replay DIR`
// processes them all, and an existing non-empty output directory is refused unless --force.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <catch2/catch.hpp>
#include <chrono>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "support.hpp"
#include "unveil/io/pcd.hpp"
#include "unveil/sim/recording.hpp"

using namespace unveil;
using namespace unveil::sim;
namespace fs = std::filesystem;

namespace {

/// Complete lines ('\n'-terminated) of a file, 0 if it does not exist.
long complete_lines(const std::string& path) {
  if (!fs::exists(path)) return 0;
  const std::string t = test::read_file(path);
  return static_cast<long>(std::count(t.begin(), t.end(), '\n'));
}

/// Starts `unveil ARGS...` as a child with stdout and stderr to files; returns its pid.
pid_t spawn_unveil(const std::vector<std::string>& args, const std::string& log) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    const std::string out = log + ".out", err = log + ".err";
    if (!std::freopen(out.c_str(), "w", stdout) || !std::freopen(err.c_str(), "w", stderr)) ::_exit(126);
    std::vector<char*> argv;
    std::string exe = UNVEIL_EXE;
    argv.push_back(exe.data());
    std::vector<std::string> copy = args;
    for (auto& a : copy) argv.push_back(a.data());
    argv.push_back(nullptr);
    ::execv(exe.c_str(), argv.data());
    ::_exit(127);
  }
  return pid;
}

}  // namespace

TEST_CASE("kill safety: vine --out killed mid-run leaves every reported frame complete, and replay processes them",
          "[kill][vine]") {
  const std::string dir = test::temp_dir() + "/killed";
  const std::string log = test::temp_dir() + "/vine";
  const pid_t pid = spawn_unveil({"vine", "--duration", "5", "--out", dir, "--no-figures", "--latency", "40"}, log);
  REQUIRE(pid > 0);
  // Wait until it has reported a few frames (rows of frames.csv after the header), then kill it.
  const std::string fc = dir + "/frames.csv";
  const long want = 1 + 6;
  const auto t0 = std::chrono::steady_clock::now();
  bool exited = false;
  int status = 0;
  while (complete_lines(fc) < want) {
    if (::waitpid(pid, &status, WNOHANG) == pid) { exited = true; break; }
    REQUIRE(std::chrono::steady_clock::now() - t0 < std::chrono::seconds(120));
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  INFO(test::read_file(log + ".err"));
  REQUIRE_FALSE(exited);  // still running: the kill lands mid-run
  const long seen = complete_lines(fc) - 1;
  REQUIRE(::kill(pid, SIGKILL) == 0);
  REQUIRE(::waitpid(pid, &status, 0) == pid);
  REQUIRE(WIFSIGNALED(status));
  CHECK(WTERMSIG(status) == SIGKILL);
  // 5 s at 15 fps would be 75 frames: the run did stop part-way.
  const long rows = complete_lines(fc) - 1;
  CHECK(rows >= seen);
  CHECK(rows < 75);

  const Recording rec = read_recording(dir);  // no throw on a killed run
  CHECK_FALSE(rec.complete);
  REQUIRE(static_cast<long>(rec.frames.size()) == rows);
  for (std::size_t k = 0; k < rec.frames.size(); ++k) {
    const FrameRow& f = rec.frames[k];
    INFO("frame " << f.index);
    CHECK(f.index == static_cast<int>(k));
    REQUIRE(f.file == frame_file_name(f.index));
    const PcdCloud pc = read_pcd(dir + "/" + f.file);  // complete: the reader validates sizes
    CHECK(pc.cloud.width == 256);
    CHECK(pc.cloud.height == 720);
    CHECK(pc.cloud.points.size() == 256u * 720u);
    CHECK(pc.has_label);
  }
  // joints.csv reached at least the last frame but one (its rows go out before each frame row).
  REQUIRE(!rec.joints.empty());
  CHECK(rec.joints.back().t >= rec.frames[rec.frames.size() - 2].t_capture);
  // No half-written file under a final name; at most temporaries of the interrupted write.
  for (const auto& e : fs::directory_iterator(dir + "/frames")) {
    const std::string name = e.path().filename().string();
    if (name.find(".tmp.") != std::string::npos) continue;
    CHECK_NOTHROW(read_pcd(e.path().string()));
  }

  const auto rp = test::run_unveil("replay '" + dir + "'");
  INFO(rp.err);
  REQUIRE(rp.exit_code == 0);
  CHECK(rp.err.find("did not finish") != std::string::npos);
  const auto lines = test::json_lines(rp.out);
  REQUIRE(lines.size() == rec.frames.size());
  for (std::size_t k = 0; k < lines.size(); ++k) {
    CHECK(lines[k].at("frame").get<int>() == rec.frames[k].index);
    CHECK(lines[k].at("n").get<long>() == rec.frames[k].n);
    CHECK(lines[k].at("pairs").get<long>() == rec.frames[k].pairs);
  }
}

TEST_CASE("kill safety: a CSV line cut short by a kill is dropped, the rest reads", "[kill][recording]") {
  const std::string dir = test::temp_dir() + "/torn";
  RecordingSetup setup;
  Cloud c;
  c.width = 2;
  c.height = 1;
  c.points.resize(2);
  c.points[0].x = 0.1f;
  c.points[0].z = 0.5f;
  c.points[1].z = 0.7f;
  PipelineResult pr;
  {
    RecordingWriter w(dir, setup);
    for (int k = 0; k < 4; ++k) {
      CycleRecord cy;
      cy.t = k * 0.002;
      cy.capture = true;
      FrameRecord f;
      f.index = k;
      f.t_capture = cy.t;
      f.frame = &c;
      f.pipeline = &pr;
      w.on_frame(f);
      w.on_cycle(cy);
    }
    CHECK(w.frames_written() == 4);
    CHECK(w.frames_recorded() == 4);
  }
  // A kill in the middle of appending: half a row at the end of frames.csv and joints.csv.
  for (const char* name : {"frames.csv", "joints.csv"}) {
    const std::string p = dir + "/" + name;
    const std::string t = test::read_file(p);
    const std::size_t last_row = t.rfind('\n', t.size() - 2) + 1;
    test::write_text(p, t + t.substr(last_row, (t.size() - last_row) / 2));
  }
  const Recording rec = read_recording(dir);
  CHECK(rec.torn_lines == 2);
  CHECK(rec.frames.size() == 4);
  CHECK(rec.joints.size() == 4);
  CHECK(rec.twists.size() == 4);
  // A whole line that is malformed is still an error (only an unterminated tail is forgiven).
  test::write_text(dir + "/frames.csv", test::read_file(dir + "/frames.csv") + "\n1,2,3\n");
  CHECK_THROWS(read_recording(dir));
}

TEST_CASE("kill safety: vine --out refuses a non-empty directory unless --force, which replaces the old recording",
          "[kill][vine]") {
  const std::string dir = test::temp_dir() + "/out";
  fs::create_directories(dir + "/frames");
  test::write_text(dir + "/frames/000099.pcd", "old");
  test::write_text(dir + "/frames.csv", "old");
  const auto refused = test::run_unveil("vine --duration 0.2 --out '" + dir + "' --no-figures --quiet");
  CHECK(refused.exit_code != 0);
  CHECK(refused.err.find("not empty") != std::string::npos);
  CHECK(refused.err.find("--force") != std::string::npos);
  CHECK(test::read_file(dir + "/frames.csv") == "old");  // untouched
  CHECK(fs::exists(dir + "/frames/000099.pcd"));

  const auto forced = test::run_unveil("vine --duration 0.2 --out '" + dir + "' --no-figures --quiet --force");
  INFO(forced.err);
  REQUIRE(forced.exit_code == 0);
  const Recording rec = read_recording(dir);
  CHECK(rec.complete);
  CHECK(rec.frames.size() == 3);  // 0.2 s at 15 fps: frames at 0, 1/15, 2/15 s
  CHECK_FALSE(fs::exists(dir + "/frames/000099.pcd"));
  const auto rp = test::run_unveil("replay '" + dir + "'");
  CHECK(rp.exit_code == 0);
  CHECK(test::json_lines(rp.out).size() == 3);
  CHECK(rp.err.find("did not finish") == std::string::npos);
}

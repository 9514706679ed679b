// PCD reading and writing: round trips of every DATA kind, and bad input that must give an
// unveil::Error (never a crash): empty files, random bytes, truncations at every length, garbled
// headers, mutated files.
#include <catch2/catch.hpp>
#include <cmath>
#include <filesystem>
#include <random>

#include "support.hpp"
#include "unveil/core/error.hpp"
#include "unveil/io/pcd.hpp"

using unveil::Cloud;
using unveil::PcdFormat;

namespace {

Cloud sample_cloud(std::size_t n, std::uint32_t seed = 7) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  Cloud c;
  for (std::size_t i = 0; i < n; ++i) {
    unveil::Point p;
    p.x = u(rng);
    p.y = u(rng);
    p.z = 0.5f + std::abs(u(rng));
    p.r = static_cast<std::uint8_t>(rng() % 256);
    p.g = static_cast<std::uint8_t>(rng() % 256);
    p.b = static_cast<std::uint8_t>(rng() % 256);
    p.a = 255;
    p.label = static_cast<std::uint32_t>(rng() % 3);
    c.push_back(p);
  }
  return c;
}

std::string bytes_of(const Cloud& c, PcdFormat f, bool rgb = true, bool label = true) {
  const std::string path = test::temp_dir() + "/c.pcd";
  unveil::write_pcd(path, c, rgb, label, f);
  return unveil::read_file_bytes(path);
}

/// Parses; returns true when it parsed, false when it threw unveil::Error. Anything else fails.
bool parses(const std::string& bytes) {
  try {
    unveil::parse_pcd(bytes, "fuzz.pcd");
    return true;
  } catch (const unveil::Error& e) {
    const std::string msg = e.what();
    CHECK(msg.find("fuzz.pcd") != std::string::npos);
    CHECK(msg.find('\n') == std::string::npos);
    return false;
  }
}

const PcdFormat kFormats[] = {PcdFormat::ascii, PcdFormat::binary, PcdFormat::binary_compressed};
const char* name(PcdFormat f) { return f == PcdFormat::ascii ? "ascii" : f == PcdFormat::binary ? "binary" : "binary_compressed"; }

}  // namespace

TEST_CASE("pcd: every DATA kind round-trips x y z rgb label", "[pcd]") {
  const Cloud c = sample_cloud(300);
  for (PcdFormat f : kFormats) {
    INFO(name(f));
    const unveil::PcdCloud back = unveil::parse_pcd(bytes_of(c, f), "x.pcd");
    REQUIRE(back.has_rgb);
    REQUIRE(back.has_label);
    REQUIRE(back.cloud.size() == c.size());
    for (std::size_t i = 0; i < c.size(); ++i) {
      CHECK(back.cloud[i].x == Approx(c[i].x).margin(1e-6));
      CHECK(back.cloud[i].z == Approx(c[i].z).margin(1e-6));
      CHECK(back.cloud[i].rgba == c[i].rgba);
      CHECK(back.cloud[i].label == c[i].label);
    }
  }
}

TEST_CASE("pcd: optional fields are reported and zero when absent", "[pcd]") {
  const Cloud c = sample_cloud(10);
  const unveil::PcdCloud xyz = unveil::parse_pcd(bytes_of(c, PcdFormat::binary, false, false), "x.pcd");
  CHECK(!xyz.has_rgb);
  CHECK(!xyz.has_label);
  CHECK(xyz.cloud[3].label == 0u);
  const unveil::PcdCloud l = unveil::parse_pcd(bytes_of(c, PcdFormat::ascii, false, true), "x.pcd");
  CHECK(!l.has_rgb);
  CHECK(l.has_label);
  CHECK(l.cloud[3].label == c[3].label);
}

TEST_CASE("pcd: an empty cloud is valid in every DATA kind", "[pcd]") {
  for (PcdFormat f : kFormats) {
    INFO(name(f));
    const unveil::PcdCloud e = unveil::parse_pcd(bytes_of(Cloud(), f), "e.pcd");
    CHECK(e.cloud.empty());
  }
}

TEST_CASE("pcd: empty file and random bytes are errors, not crashes", "[pcd]") {
  CHECK_FALSE(parses(""));
  std::mt19937 rng(11);
  for (int trial = 0; trial < 300; ++trial) {
    std::string b(1 + rng() % 4096, '\0');
    for (char& ch : b) ch = static_cast<char>(rng() % 256);
    CHECK_FALSE(parses(b));
  }
  // Printable garbage too (passes the binary-bytes check of the header).
  for (int trial = 0; trial < 100; ++trial) {
    std::string b(1 + rng() % 512, ' ');
    for (char& ch : b) ch = static_cast<char>(32 + rng() % 95);
    CHECK_FALSE(parses(b));
  }
}

TEST_CASE("pcd: random bytes after a valid header of each DATA kind", "[pcd]") {
  std::mt19937 rng(12);
  for (PcdFormat f : kFormats) {
    INFO(name(f));
    const std::string good = bytes_of(sample_cloud(50), f);
    const std::size_t header_end = good.find("DATA ");
    const std::size_t body = good.find('\n', header_end) + 1;
    for (int trial = 0; trial < 200; ++trial) {
      std::string b = good.substr(0, body);
      const std::size_t len = rng() % (2 * (good.size() - body) + 16);
      for (std::size_t k = 0; k < len; ++k) b.push_back(static_cast<char>(rng() % 256));
      parses(b);  // may parse (binary of the right length) or throw; must not crash
    }
  }
}

TEST_CASE("pcd: truncation at any length of each DATA kind is an error", "[pcd]") {
  for (PcdFormat f : kFormats) {
    INFO(name(f));
    const std::string good = bytes_of(sample_cloud(40), f);
    REQUIRE(parses(good));
    const std::size_t step = f == PcdFormat::ascii ? 3 : 1;
    for (std::size_t len = 0; len + 1 < good.size(); len += step) {
      INFO("length " << len << " of " << good.size());
      CHECK_FALSE(parses(good.substr(0, len)));
    }
  }
}

TEST_CASE("pcd: mutated files never crash the reader", "[pcd]") {
  std::mt19937 rng(13);
  for (PcdFormat f : kFormats) {
    const std::string good = bytes_of(sample_cloud(60), f);
    for (int trial = 0; trial < 1500; ++trial) {
      std::string b = good;
      const int flips = 1 + static_cast<int>(rng() % 6);
      for (int k = 0; k < flips; ++k) b[rng() % b.size()] = static_cast<char>(rng() % 256);
      parses(b);
    }
  }
}

TEST_CASE("pcd: garbled headers name the problem", "[pcd]") {
  const std::string hdr = "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n";
  auto msg = [](const std::string& b) {
    try {
      unveil::parse_pcd(b, "h.pcd");
    } catch (const unveil::Error& e) {
      return std::string(e.what());
    }
    return std::string("(parsed)");
  };
  CHECK_THAT(msg(hdr + "WIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA binary_zip\n" + std::string(12, '\0')), Catch::Contains("DATA"));
  CHECK_THAT(msg(hdr + "WIDTH 2\nHEIGHT 1\nPOINTS 1\nDATA ascii\n1 2 3\n"), Catch::Contains("POINTS"));
  CHECK_THAT(msg(hdr + "WIDTH 100000\nHEIGHT 1000\nPOINTS 100000000\nDATA ascii\n1 2 3\n"), Catch::Contains("truncated ascii"));
  CHECK_THAT(msg(hdr + "WIDTH 3\nHEIGHT 1\nPOINTS 3\nDATA binary\n" + std::string(20, '\0')), Catch::Contains("truncated binary"));
  CHECK_THAT(msg("VERSION 0.7\nFIELDS x y z\nSIZE 4 4\nTYPE F F F\nWIDTH 1\nPOINTS 1\nDATA ascii\n1 2 3\n"),
             Catch::Contains("different lengths"));
  CHECK_THAT(msg("VERSION 0.7\nFIELDS a b c\nSIZE 4 4 4\nTYPE F F F\nWIDTH 1\nPOINTS 1\nDATA ascii\n1 2 3\n"),
             Catch::Contains("no x y z"));
  CHECK_THAT(msg(hdr + "WIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA ascii\n1 2"), Catch::Contains("h.pcd"));
  CHECK_THAT(msg(hdr + "WIDTH 1\nHEIGHT 1\nDATA ascii\n1 2 3\n"), Catch::Contains("POINTS"));
  CHECK_THAT(msg(hdr + "WIDTH x\nDATA ascii\n"), Catch::Contains("WIDTH"));
  CHECK_THAT(msg("FIELDS x y z\nSIZE 4 4 4\nTYPE F F Q\nWIDTH 1\nPOINTS 1\nDATA ascii\n1 2 3\n"), Catch::Contains("TYPE"));
  // A valid ascii file, the last line cut in the middle of a number: its value would silently
  // change, so an ascii body must end with a newline.
  CHECK_THAT(msg(hdr + "WIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA ascii\n1 2 3.25"), Catch::Contains("truncated"));
  CHECK(msg(hdr + "WIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA ascii\n1 2 3.25\n") == "(parsed)");
}

TEST_CASE("pcd: a missing file is an error naming it", "[pcd]") {
  try {
    unveil::read_pcd("/nonexistent/dir/none.pcd");
    FAIL("no error");
  } catch (const unveil::Error& e) {
    CHECK_THAT(std::string(e.what()), Catch::Contains("/nonexistent/dir/none.pcd"));
  }
}

TEST_CASE("pcd: writing is atomic and leaves no temporary file", "[pcd]") {
  const std::string dir = test::temp_dir();
  for (PcdFormat f : kFormats) {
    unveil::write_pcd(dir + "/out.pcd", sample_cloud(20), true, true, f);
    CHECK(unveil::read_pcd(dir + "/out.pcd").cloud.size() == 20);
  }
  std::size_t files = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir)) files += e.is_regular_file() ? 1 : 0;
  CHECK(files == 1);
  CHECK_THROWS_AS(unveil::write_pcd("/nonexistent/dir/x.pcd", sample_cloud(2), true, true), unveil::Error);
}

TEST_CASE("pcd: format names", "[pcd]") {
  CHECK(unveil::parse_pcd_format("ascii") == PcdFormat::ascii);
  CHECK(unveil::parse_pcd_format("binary_compressed") == PcdFormat::binary_compressed);
  CHECK_THROWS_AS(unveil::parse_pcd_format("zip"), unveil::Error);
}

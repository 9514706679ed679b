#!/usr/bin/env bash
# unveil's set-up in one command: installs the Debian packages it needs (only those missing),
# builds, and then runs the demo or the test suite. Idempotent: the second run installs nothing
# and rebuilds only what changed.
#   ./unveil.sh demo    install, build, run the main job on the default data in data/
#   ./unveil.sh test    install, build, run every test through ctest
#   ./unveil.sh build   install and build only
#   ./unveil.sh docs    install, configure, build the API reference of the public headers with
#                       Doxygen into build/docs/html/; fails on any Doxygen warning
set -euo pipefail
cd "$(dirname "$0")"

PACKAGES=(build-essential cmake pkg-config libeigen3-dev libpcl-dev libopencv-dev libflann-dev
          libboost-dev libomp-dev catch2 libcli11-dev libyaml-cpp-dev nlohmann-json3-dev python3-matplotlib)
PACKAGES+=(doxygen)  # ./unveil.sh docs
PACKAGES+=(libzstd-dev liblz4-dev)  # MCAP chunk compression (lib/src/io/mcap.cpp)
# ROS 1 bags (lib/src/io/rosbag1.cpp); bz2 for its chunks. python3-rosbag is only for
# data/recordings/make_bag.py, not the build.
PACKAGES+=(librosbag-storage-dev libsensor-msgs-dev libtf2-msgs-dev libgeometry-msgs-dev libbz2-dev)
PACKAGES+=(parallel)  # GNU parallel: the shard tests (tests/test_shards.cpp)
BUILD_DIR=${UNVEIL_BUILD_DIR:-build}
JOBS=$(nproc 2>/dev/null || echo 2)

install_missing() {
  local missing=()
  for p in "${PACKAGES[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  [[ ${#missing[@]} -eq 0 ]] && return 0
  echo "unveil.sh: installing ${missing[*]}" >&2
  local sudo=()
  if [[ $(id -u) -ne 0 ]]; then
    command -v sudo >/dev/null || { echo "unveil.sh: not root and no sudo; install: ${missing[*]}" >&2; exit 1; }
    sudo=(sudo)
  fi
  "${sudo[@]}" env DEBIAN_FRONTEND=noninteractive apt-get update -q >/dev/null
  "${sudo[@]}" env DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends "${missing[@]}" >/dev/null
}

build() {
  install_missing
  # Warnings are errors here (UNVEIL_WERROR): the test command builds warning-free. Configured when
  # there is no cache yet or the cache was made without it.
  if ! grep -qs '^UNVEIL_WERROR:BOOL=ON$' "$BUILD_DIR/CMakeCache.txt"; then
    cmake -S . -B "$BUILD_DIR" -DCMAKE_BUILD_TYPE=Release -DUNVEIL_WERROR=ON >/dev/null
  fi
  cmake --build "$BUILD_DIR" -j "$JOBS"
}

case "${1:-}" in
  build) build ;;
  test)
    build
    ctest --test-dir "$BUILD_DIR" --output-on-failure -j "$JOBS"
    ;;
  test-asan)
    # The whole suite built with AddressSanitizer + UBSan (CMakePresets.json, preset asan) in
    # build-asan/; the test preset sets ASAN_OPTIONS/UBSAN_OPTIONS so that any report fails.
    install_missing
    [[ -f build-asan/CMakeCache.txt ]] || cmake --preset asan >/dev/null
    cmake --build --preset asan -j "$JOBS"
    ctest --preset asan -j "$JOBS"
    ;;
  demo)
    # The closed loop of Section VI on the default vine scene (UR5e + D435 + pipeline), once with
    # the default persistent-unveil controller (recorded into out/demo/ with the paper's figures)
    # and once with the paper's law exactly (out/demo-paper/), then the two side by side.
    build >/dev/null
    mkdir -p out/demo out/demo-paper
    echo "unveil vine --out out/demo --force (10 s of the Section VI loop on the default scene, persistent-unveil):" >&2
    "$BUILD_DIR/bin/unveil" vine --out out/demo --force --quiet > out/demo/run.json
    echo "unveil vine --controller paper --out out/demo-paper --force (the same with the paper's law):" >&2
    "$BUILD_DIR/bin/unveil" vine --controller paper --out out/demo-paper --force --quiet > out/demo-paper/run.json
    python3 - out/demo/run.json out/demo-paper/run.json <<'PY'
import json, sys
runs = [json.load(open(p)) for p in sys.argv[1:]]
def rows(j):
    return [
        ("distance to the ROI centre [m]", "%.3f -> %.3f (r = %.2f)" % (j["start_distance_m"], j["final_distance_m"], j["roi_radius_m"])),
        ("centring angle theta [rad]", "%.3f -> %.4f" % (j["start_theta_rad"], j["final_theta_rad"])),
        ("visible stalk points", "%d (t = %.2f s) -> %d" % (j["visible_first_detection"], j["time_detection_s"], j["visible_final"])),
        ("visible fraction of the stalk", "%.3f -> %.3f" % (j["first_detection_visible_fraction"], j["final_visible_fraction"])),
        ("time to the ROI / to settle [s]", "%.2f / %.2f" % (j["time_roi_s"], j["time_settle_s"])),
        ("pipeline time median / p99 [ms]", "%.1f / %.1f" % (j["median_pipeline_ms"], j["p99_pipeline_ms"])),
        ("wall time for %.0f s simulated" % j["duration_s"], "%.1f s" % j["wall_s"]),
        ("joint limits", "respected" if j["limits_ok"] else "EXCEEDED"),
    ]
table = [rows(j) for j in runs]
w = max(len(a) for a, _ in table[0])
c = max(len(b) for b in [r[1] for r in table[0]] + [runs[0]["controller"]])
print("  %-*s  %-*s  %s" % (w, "", c, runs[0]["controller"], runs[1]["controller"]))
for (a, b0), (_, b1) in zip(table[0], table[1]):
    print("  %-*s  %-*s  %s" % (w, a, c, b0, b1))
PY
    echo "figures: out/demo/fig7_views.png fig8a_path.png fig8b_visible.png fig9_distance.png (and the same in out/demo-paper/)" >&2
    echo "summary: out/demo/summary.json; recording: out/demo/frames/, joints.csv, twists.csv (unveil replay out/demo)" >&2
    ;;
  docs)
    # The API reference of lib/include/unveil/ (Doxyfile configured by CMake from cmake/Doxyfile.in).
    # Every Doxygen warning fails it: an undocumented public name, a broken reference, a bad comment.
    install_missing
    # Configuring writes the Doxyfile; its output (PCL's notes on stderr) is shown only on failure.
    configure=(cmake -S . -B "$BUILD_DIR")
    grep -qs '^UNVEIL_WERROR:BOOL=ON$' "$BUILD_DIR/CMakeCache.txt" ||
      configure+=(-DCMAKE_BUILD_TYPE=Release -DUNVEIL_WERROR=ON)
    out=$("${configure[@]}" 2>&1) || { echo "$out" >&2; exit 1; }
    rm -rf "$BUILD_DIR/docs" && mkdir -p "$BUILD_DIR/docs"
    status=0
    doxygen "$BUILD_DIR/Doxyfile" || status=$?
    warnings=$(grep -c . "$BUILD_DIR/docs/warnings.log" || true)
    if [[ $status -ne 0 || $warnings -ne 0 ]]; then
      cat "$BUILD_DIR/docs/warnings.log" >&2
      echo "unveil.sh docs: $warnings Doxygen warnings (doxygen exit status $status)" >&2
      exit 1
    fi
    echo "API reference: $BUILD_DIR/docs/html/index.html (0 Doxygen warnings)" >&2
    ;;
  *)
    echo "usage: ./unveil.sh demo|test|test-asan|build|docs" >&2
    exit 2
    ;;
esac

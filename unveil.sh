#!/usr/bin/env bash
# unveil's set-up in one command: installs the Debian packages it needs (only those missing),
# builds, and then runs the demo or the test suite. Idempotent: the second run installs nothing
# and rebuilds only what changed.
#   ./unveil.sh demo    install, build, run the main job on the default data in data/
#   ./unveil.sh test    install, build, run every test through ctest
#   ./unveil.sh build   install and build only
set -euo pipefail
cd "$(dirname "$0")"

PACKAGES=(build-essential cmake pkg-config libeigen3-dev libpcl-dev libopencv-dev libflann-dev
          libboost-dev libomp-dev catch2 libcli11-dev libyaml-cpp-dev nlohmann-json3-dev python3-matplotlib)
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
  if [[ ! -f $BUILD_DIR/CMakeCache.txt ]]; then
    cmake -S . -B "$BUILD_DIR" -DCMAKE_BUILD_TYPE=Release >/dev/null
  fi
  cmake --build "$BUILD_DIR" -j "$JOBS"
}

case "${1:-}" in
  build) build ;;
  test)
    build
    ctest --test-dir "$BUILD_DIR" --output-on-failure -j "$JOBS"
    ;;
  demo)
    build >/dev/null
    echo "unveil velocity on data/canned/stalk_behind_leaf.pcd (config data/canned/velocity.yaml):" >&2
    "$BUILD_DIR/bin/unveil" velocity data/canned/stalk_behind_leaf.pcd --config data/canned/velocity.yaml
    ;;
  *)
    echo "usage: ./unveil.sh demo|test|build" >&2
    exit 2
    ;;
esac

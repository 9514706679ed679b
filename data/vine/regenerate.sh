#!/bin/sh
# Regenerates the fixture frames of data/vine/ from data/vine/scene.yaml: five frames of the virtual
# RealSense D435 along an approach to the grape cluster, 5x undersampled (every 5th point of the
# organized 1280x720 frame, so 256x720), binary_compressed, with the truth label (1 = stalk), each
# with a JSON sidecar (pose T_world_cam, ROI, stalk pixel counts, visible fraction; see docs/simulation.md).
#
#   data/vine/regenerate.sh [UNVEIL_EXE] [OUT_DIR]      (defaults: $UNVEIL or `unveil`; data/vine)
#
# Deterministic: noise seed 0 and fixed wind times, so a rerun reproduces the committed points
# (tests/test_render_fixtures.cpp checks it). The scene file itself is the built-in default scene,
# exported with `unveil render --save-scene data/vine/scene.yaml /tmp/x.pcd`.
set -eu
here=$(cd "$(dirname "$0")" && pwd)
exe=${1:-${UNVEIL:-unveil}}
out=${2:-$here}
case $exe in
  */*) exe=$(cd "$(dirname "$exe")" && pwd)/$(basename "$exe") ;;
esac
mkdir -p "$out"
out=$(cd "$out" && pwd)
cd "$here"
target=0.005,0,1.184   # the ROI centre (centroid of the berries), rounded to 1 mm

frame() {
  name=$1
  shift
  "$exe" render --scene scene.yaml --truth --compressed --every 5 "$@" "$out/$name.pcd" > "$out/$name.json"
}

# At the scene's approach start, 0.95 m from the stalk: beyond the 0.5 m the paper's perception sees.
frame frame_0_start --time 0
# Straight along the approach, partly occluded by the leaves in front of the stalk.
frame frame_1_d045 --look-at 0.032,-0.449,1.197 --target $target --time 2
frame frame_2_d038 --look-at 0.028,-0.379,1.195 --target $target --time 3
frame frame_3_d032 --look-at 0.073,-0.313,1.193 --target $target --time 4
# Moved round to the side at 0.36 m: the stalk well unveiled.
frame frame_4_unveiled --look-at 0.282,-0.214,1.191 --target $target --time 5

#!/usr/bin/env bash
# Regenerates the ROS recordings of three 5x-undersampled frames of data/vine (unveil undersample
# --every 5) with /tf and /tf_static:
#   vine.mcap  ROS 2, with the official MCAP writer (make_mcap.mjs). Needs node and npm (it installs
#              @mcap/core, @foxglove/cdr and zstd-codec into a temporary directory).
#   vine.bag   ROS 1, with Debian's python3-rosbag (make_bag.py; the message definitions come from
#              libsensor-msgs-dev and libtf2-msgs-dev). Nothing is downloaded.
# Usage: regenerate.sh [mcap|bag|all] (default all). Needs a built unveil (UNVEIL, default
# build/bin/unveil). The test suite only reads the results.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
UNVEIL=${UNVEIL:-$root/build/bin/unveil}
what=${1:-all}
[[ $what == mcap || $what == bag || $what == all ]] || { echo "regenerate.sh: mcap, bag or all, not '$what'" >&2; exit 2; }
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
frames=()
for f in frame_1_d045 frame_2_d038 frame_3_d032; do
  "$UNVEIL" undersample --every 5 --format binary "$root/data/vine/$f.pcd" "$work/$f.pcd"
  frames+=("$work/$f.pcd")
done
if [[ $what != bag ]]; then
  (cd "$work" && npm init -y >/dev/null && npm install --silent @mcap/core@2.2.2 @foxglove/cdr zstd-codec@0.1.5 >/dev/null)
  cp "$here/make_mcap.mjs" "$work/"
  (cd "$work" && node make_mcap.mjs "$here/vine.mcap" "${frames[@]}")
  echo "wrote $here/vine.mcap"
fi
if [[ $what != mcap ]]; then
  /usr/bin/python3 "$here/make_bag.py" "$here/vine.bag" "${frames[@]}"
  echo "wrote $here/vine.bag"
fi

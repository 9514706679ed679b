#!/usr/bin/env bash
# Regenerates vine.mcap with the official MCAP writer: three 5x-undersampled frames of data/vine
# (unveil undersample --every 5) as a ROS 2 recording with /tf and /tf_static. Needs node and npm
# (it installs @mcap/core, @foxglove/cdr and zstd-codec into a temporary directory) and a built
# unveil (UNVEIL, default build/bin/unveil). The test suite only reads the result.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
UNVEIL=${UNVEIL:-$root/build/bin/unveil}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
(cd "$work" && npm init -y >/dev/null && npm install --silent @mcap/core@2.2.2 @foxglove/cdr zstd-codec@0.1.5 >/dev/null)
frames=()
for f in frame_1_d045 frame_2_d038 frame_3_d032; do
  "$UNVEIL" undersample --every 5 --format binary "$root/data/vine/$f.pcd" "$work/$f.pcd"
  frames+=("$work/$f.pcd")
done
cp "$here/make_mcap.mjs" "$work/"
(cd "$work" && node make_mcap.mjs "$here/vine.mcap" "${frames[@]}")
echo "wrote $here/vine.mcap"

#!/usr/bin/env bash
# How much of `unveil replay`'s time goes to reading and decoding a ROS 2 recording of full
# 1280x720 clouds: renders one frame of the default vine scene (unveil render), writes it N times
# (default 300) as an MCAP file with uncompressed, zstd and lz4 chunks (build/tests/replay_read
# write), replays each (--every 5, the ROI 0.4 m ahead) and prints, per file, the medians of the
# per-frame read_ms (reading + decoding + converting the K-th points) and ms (the pipeline), the
# share of reading in their sum, and the memory floor: a plain read of every 5th point's bytes of
# each message from the map (build/tests/replay_read floor). Needs ~5 GB in $TMPDIR and ~10 GB RAM.
#   tests/bench/replay_read.sh [N]      (BUILD_DIR, default build; COMPRESSIONS, default "none zstd lz4")
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
build=${BUILD_DIR:-$root/build}
n=${1:-300}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
"$build/bin/unveil" render --look-at 0.028,-0.379,1.195 --target 0.005,0,1.184 --time 3 "$work/full.pcd" >/dev/null
for c in ${COMPRESSIONS:-none zstd lz4}; do
  "$build/tests/replay_read" write "$work/full.pcd" "$work/$c.mcap" "$n" "$([[ $c == none ]] && echo "" || echo $c)" >/dev/null
  "$build/bin/unveil" replay "$work/$c.mcap" --roi 0,0,0.4 > "$work/$c.jsonl"
  fl=$("$build/tests/replay_read" floor "$work/$c.mcap" 5)
  python3 - "$work/$c.jsonl" "$c" "$fl" <<'PY'
import json, statistics, sys
rows = [json.loads(l) for l in open(sys.argv[1])]
read = [r["read_ms"] for r in rows]
pipe = [r["ms"] for r in rows]
print("%-5s %d frames: read %.2f ms, pipeline %.2f ms (medians), reading %.1f %% of their sum; "
      "floor (plain read of every 5th point) %s ms"
      % (sys.argv[2], len(rows), statistics.median(read), statistics.median(pipe),
         100 * sum(read) / (sum(read) + sum(pipe)), sys.argv[3]))
PY
  rm -f "$work/$c.mcap"
done

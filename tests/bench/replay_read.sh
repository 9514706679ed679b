#!/usr/bin/env bash
# How much of `unveil replay`'s time goes to reading and decoding a ROS 2 recording of full
# 1280x720 clouds: renders one frame of the default vine scene (unveil render), writes it N times
# (default 300) as an MCAP file with uncompressed, zstd and lz4 chunks (build/tests/replay_read
# write), replays each (--every 5, the ROI 0.4 m ahead, one job: a thread reads the next frame while
# the pipeline works on this one) and prints, per file, the medians of the per-frame read_ms (on the
# reading thread: the message found, its pages mapped, decompressed and converted where the
# pipeline cannot read it in place), ms (the pipeline, from the message's points or the converted
# cloud) and wait_ms (the pipeline waiting for its frame), the share of the replay's wall time spent
# waiting for reading, the share of reading in the sum of read and pipeline time (the two threads'
# work), and two floors: a plain read of every 5th point's bytes of each message from the map
# (build/tests/replay_read floor) and a copy of each uncompressed message (replay_read copy).
# Needs ~5 GB in $TMPDIR and ~10 GB RAM.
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
  t0=$(date +%s.%N)
  "$build/bin/unveil" replay "$work/$c.mcap" --roi 0,0,0.4 --every "${EVERY:-5}" > "$work/$c.jsonl"
  t1=$(date +%s.%N)
  fl=$("$build/tests/replay_read" floor "$work/$c.mcap" 5)
  cp=$("$build/tests/replay_read" copy "$work/$c.mcap")
  python3 - "$work/$c.jsonl" "$c" "$fl" "$t0" "$t1" "$cp" <<'PY'
import json, statistics, sys
rows = [json.loads(l) for l in open(sys.argv[1])]
read = [r["read_ms"] for r in rows]
pipe = [r["ms"] for r in rows]
wait = [r["wait_ms"] for r in rows]
wall_ms = 1000 * (float(sys.argv[5]) - float(sys.argv[4]))
print("%-5s %d frames in %.0f ms: read %.2f ms, pipeline %.2f ms, wait %.3f ms (medians); the pipeline waited "
      "%.1f %% of its time; reading %.1f %% of read + pipeline; floors: every 5th point from the map %s ms, "
      "the message copied %s"
      % (sys.argv[2], len(rows), wall_ms, statistics.median(read), statistics.median(pipe), statistics.median(wait),
         100 * sum(wait) / (sum(wait) + sum(pipe)), 100 * sum(read) / (sum(read) + sum(pipe)), sys.argv[3],
         "(compressed: none)" if sys.argv[6] == "-1" else sys.argv[6] + " ms"))
PY
  rm -f "$work/$c.mcap"
done

#!/usr/bin/env bash
# The closed loop's pipeline time idle and beside one busy process: ROUNDS rounds (default 4) of
# `unveil vine --latency 50 --quiet [ARGS]` on the default scene, each round one run idle and one
# run beside a process that keeps a core busy (BUSY=yes: `yes > /dev/null`, the default; BUSY=spin:
# a shell loop), started before the run and stopped after it (bounded by `timeout` as well). Prints
# each run's median, p99 and maximum pipeline time [ms] and, over the rounds, the median idle p99,
# the median and largest busy p99, and how many busy runs have a p99 above twice the idle one.
#   tests/bench/vine_busy.sh [ROUNDS] [ARGS...]      (BUILD_DIR, default build; BUSY, default yes)
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
build=${BUILD_DIR:-$root/build}
rounds=${1:-4}
shift || true
if ! [[ $rounds =~ ^[1-9][0-9]*$ ]]; then echo "vine_busy.sh: ROUNDS must be a positive integer, not '$rounds'" >&2; exit 2; fi
busy_kind=${BUSY:-yes}
case "$busy_kind" in yes|spin) ;; *) echo "vine_busy.sh: BUSY must be yes or spin, not '$busy_kind'" >&2; exit 2 ;; esac
work=$(mktemp -d)
busy_pid=
stop_busy() { if [[ -n $busy_pid ]]; then kill "$busy_pid" 2>/dev/null || true; wait "$busy_pid" 2>/dev/null || true; busy_pid=; fi; }
trap 'stop_busy; rm -rf "$work"' EXIT
start_busy() {
  if [[ $busy_kind == yes ]]; then timeout 600 yes > /dev/null & else timeout 600 bash -c 'while :; do :; done' & fi
  busy_pid=$!
  sleep 0.3
}
run() {  # run TAG: one loop, its summary appended to $work/TAG.jsonl
  "$build/bin/unveil" vine --latency 50 --quiet "$@" > "$work/one.json"
  python3 -c 'import json,sys; print(json.dumps(json.load(open(sys.argv[1]))))' "$work/one.json" >> "$work/$tag.jsonl"
}
for ((r = 0; r < rounds; ++r)); do
  tag=idle run "$@"
  start_busy
  tag=busy run "$@"
  stop_busy
done
python3 - "$work" "$busy_kind" <<'PY'
import json, statistics, sys
work, kind = sys.argv[1], sys.argv[2]
runs = {t: [json.loads(l) for l in open(f"{work}/{t}.jsonl")] for t in ("idle", "busy")}
for t, rs in runs.items():
    for j in rs:
        print(f"{t:4}  median {j['median_pipeline_ms']:.3f}  p99 {j['p99_pipeline_ms']:.3f}  max {j['max_pipeline_ms']:.3f} ms")
idle = statistics.median(j["p99_pipeline_ms"] for j in runs["idle"])
busy = [j["p99_pipeline_ms"] for j in runs["busy"]]
over = sum(b > 2 * idle for b in busy)
print(f"beside {kind}: median idle p99 {idle:.3f} ms; busy p99 median {statistics.median(busy):.3f} ms, "
      f"largest {max(busy):.3f} ms ({max(busy) / idle:.2f}x); {over} of {len(busy)} busy runs above 2x")
PY

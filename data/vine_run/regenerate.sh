#!/bin/sh
# Regenerates the shipped recording data/vine_run/: 3 s of the Section VI loop (`unveil vine`) on
# the default scene with the loop's defaults, every 9th frame kept (t = 0, 0.6, 1.2, 1.8, 2.4 s) and
# every 5th joints/twists row (10 ms), no figures, so that it stays small. tests/test_cli_vine.cpp
# replays it (`unveil replay data/vine_run`) and checks the v_c2 logged in frames.csv.
#
#   data/vine_run/regenerate.sh [UNVEIL_EXE] [OUT_DIR]      (defaults: $UNVEIL or `unveil`; data/vine_run)
#
# The frames' noise is seeded (the same frames on a rerun); the pipeline times and so the v_c2
# arrival times are measured, so the trajectory after the first detection differs slightly from
# run to run. Pass --latency 67 through UNVEIL_VINE_ARGS for a run that repeats exactly.
set -eu
here=$(cd "$(dirname "$0")" && pwd)
exe=${1:-${UNVEIL:-unveil}}
out=${2:-$here}
"$exe" vine --duration 3 --frame-every 9 --joints-every 5 --no-figures --quiet --force ${UNVEIL_VINE_ARGS:-} --out "$out"

#!/usr/bin/env bash
# Builds the libFuzzer targets in build-fuzz/ (clang, ASan + UBSan) and runs each for SECONDS.
#   tests/fuzz/run.sh [SECONDS] [TARGET...]      default: 60 s each, every target
#   targets: fuzz_pcd fuzz_control_yaml fuzz_scene_yaml fuzz_cli_numbers fuzz_mcap fuzz_rosbag1
# Each target starts from its seed corpus tests/fuzz/corpus/<target>/ (never written to) and keeps
# what it finds in build-fuzz/corpus/<target>/ for the next run. A crash, sanitizer report, leak or
# timeout leaves its input in build-fuzz/artifacts/<target>/ and makes the script exit 1.
# Reproduce one with: build-fuzz/<target> <artifact>
# Environment: UNVEIL_FUZZ_BUILD_DIR (build-fuzz), UNVEIL_FUZZ_JOBS (2), UNVEIL_FUZZ_NICE (19).
# clang is a fuzz-only dependency: the script installs Debian's clang and libclang-rt-14-dev when
# run as root (or with sudo), and otherwise says what to install.
set -euo pipefail
cd "$(dirname "$0")/../.."

SECONDS_EACH=${1:-60}
shift || true
ALL_TARGETS=(fuzz_pcd fuzz_control_yaml fuzz_scene_yaml fuzz_cli_numbers fuzz_mcap fuzz_rosbag1)
TARGETS=("$@")
[[ ${#TARGETS[@]} -eq 0 ]] && TARGETS=("${ALL_TARGETS[@]}")
BUILD_DIR=${UNVEIL_FUZZ_BUILD_DIR:-build-fuzz}
JOBS=${UNVEIL_FUZZ_JOBS:-2}
NICE=${UNVEIL_FUZZ_NICE:-19}

[[ $SECONDS_EACH =~ ^[0-9]+$ && $SECONDS_EACH -gt 0 ]] || { echo "run.sh: SECONDS must be a positive integer, not '$SECONDS_EACH'" >&2; exit 2; }
for t in "${TARGETS[@]}"; do
  [[ " ${ALL_TARGETS[*]} " == *" $t "* ]] || { echo "run.sh: unknown target '$t' (one of: ${ALL_TARGETS[*]})" >&2; exit 2; }
done

# --- clang and its libFuzzer runtime (Debian 12: clang 14; the runtime is in libclang-rt-14-dev).
have_libfuzzer() {  # links an empty fuzz target
  command -v clang++ >/dev/null || return 1
  local tmp
  tmp=$(mktemp -d)
  echo 'extern "C" int LLVMFuzzerTestOneInput(const unsigned char*, unsigned long) { return 0; }' >"$tmp/t.cpp"
  local ok=0
  clang++ -fsanitize=fuzzer,address,undefined "$tmp/t.cpp" -o "$tmp/t" 2>/dev/null || ok=1
  rm -rf "$tmp"
  return $ok
}
if ! have_libfuzzer; then
  pkgs=(clang)
  ver=$(apt-cache policy clang 2>/dev/null | sed -n 's/^  Candidate: 1:\([0-9]*\).*/\1/p')
  [[ -n $ver ]] && pkgs+=("libclang-rt-$ver-dev")
  sudo=()
  if [[ $(id -u) -ne 0 ]]; then
    command -v sudo >/dev/null || { echo "run.sh: the fuzz targets need clang with libFuzzer; as root run: apt-get install ${pkgs[*]}" >&2; exit 1; }
    sudo=(sudo)
  fi
  echo "run.sh: installing ${pkgs[*]} (fuzz-only dependency)" >&2
  "${sudo[@]}" env DEBIAN_FRONTEND=noninteractive apt-get update -q >/dev/null
  "${sudo[@]}" env DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends "${pkgs[@]}" >/dev/null
  have_libfuzzer || { echo "run.sh: clang is installed but libclang_rt.fuzzer is not found" >&2; exit 1; }
fi

# --- build (the project's other dependencies are installed by ./unveil.sh build)
if [[ ! -f $BUILD_DIR/CMakeCache.txt ]]; then
  nice -n 10 cmake -S tests/fuzz -B "$BUILD_DIR" -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ >/dev/null
fi
nice -n 10 cmake --build "$BUILD_DIR" -j "$JOBS" -- --no-print-directory >/dev/null

declare -A MAX_LEN=([fuzz_pcd]=24576 [fuzz_control_yaml]=4096 [fuzz_scene_yaml]=8192 [fuzz_cli_numbers]=256 [fuzz_mcap]=8192 [fuzz_rosbag1]=16384)
declare -A DICT=([fuzz_pcd]=tests/fuzz/pcd.dict [fuzz_control_yaml]=tests/fuzz/yaml.dict [fuzz_scene_yaml]=tests/fuzz/yaml.dict [fuzz_cli_numbers]= [fuzz_mcap]= [fuzz_rosbag1]=)

export ASAN_OPTIONS=${ASAN_OPTIONS:-halt_on_error=1:detect_leaks=1:allocator_may_return_null=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-halt_on_error=1:print_stacktrace=1}
failed=()
printf '%-18s %8s %12s %9s %8s  %s\n' target seconds executions exec/s corpus result
for t in "${TARGETS[@]}"; do
  work=$BUILD_DIR/corpus/$t
  art=$BUILD_DIR/artifacts/$t
  log=$BUILD_DIR/logs/$t.log
  mkdir -p "$work" "$art" "$(dirname "$log")"
  dict=()
  [[ -n ${DICT[$t]} ]] && dict=("-dict=${DICT[$t]}")
  start=$(date +%s)
  rc=0
  nice -n "$NICE" "$BUILD_DIR/$t" -max_total_time="$SECONDS_EACH" -max_len="${MAX_LEN[$t]}" -timeout=25 \
    -rss_limit_mb=2048 -print_final_stats=1 -artifact_prefix="$art/" "${dict[@]}" "$work" "tests/fuzz/corpus/$t" \
    >"$log" 2>&1 || rc=$?
  elapsed=$(( $(date +%s) - start ))
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
  rate=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log" | tail -1)
  # corpus: the units libFuzzer holds at the end (seeds it kept plus what it found)
  corpus=$(grep -o 'corp: [0-9]*' "$log" | tail -1 | sed 's/corp: //')
  if [[ $rc -eq 0 ]]; then
    result="no crash"
  else
    crash=$(ls -t "$art" 2>/dev/null | head -1)
    result="CRASH (exit $rc): $art/${crash:-?}; log $log"
    failed+=("$t")
    grep -m3 -E '^(==[0-9]+==ERROR|SUMMARY|.*runtime error|==[0-9]+== ERROR: libFuzzer)' "$log" | sed 's/^/    /' >&2 || true
  fi
  printf '%-18s %8s %12s %9s %8s  %s\n' "$t" "$elapsed" "${execs:-?}" "${rate:-?}" "$corpus" "$result"
done
if [[ ${#failed[@]} -gt 0 ]]; then
  echo "run.sh: crashes in ${failed[*]}" >&2
  exit 1
fi

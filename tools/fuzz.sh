#!/usr/bin/env bash
# Bounded libFuzzer runs: builds the `fuzz` preset (clang, ASan+UBSan,
# build-fuzz/) and runs every fuzz target (or the ones named) for SECONDS
# each, one after the other, on a scratch copy of its seed corpus
# fuzz/corpus/<target>/ (the repository's corpus is never grown by a run).
# Fails if any target crashes, trips a sanitizer, hangs (-timeout) or runs
# out of memory, and prints where the input that did it is.
#
#   tools/fuzz.sh [--seconds 60] [--no-build] [TARGET...]    TARGET: odrive_can rig_config gains_file trajectory_csv
#
# Scratch: build-fuzz/run/<target>/{corpus,artifacts,log.txt}, replaced by
# every run. Reproduce a crash: build-fuzz/bin/fuzz_<target> <crash file>
# (docs/testing.md).
set -euo pipefail
cd "$(dirname "$0")/.."

seconds=60
build=1
targets=()
while [ $# -gt 0 ]; do
  case "$1" in
    --seconds)
      [ $# -ge 2 ] || { echo "--seconds needs a value" >&2; exit 2; }
      seconds=$2
      shift
      ;;
    --seconds=*) seconds=${1#--seconds=} ;;
    --no-build) build=0 ;;
    -h | --help) sed -n '2,14p' "$0"; exit 0 ;;
    -*) echo "unknown option $1" >&2; exit 2 ;;
    *) targets+=("$1") ;;
  esac
  shift
done
case "$seconds" in
  '' | *[!0-9]* | 0) echo "--seconds must be a positive integer (got '$seconds')" >&2; exit 2 ;;
esac
if [ ${#targets[@]} -eq 0 ]; then
  for src in fuzz/fuzz_*.cpp; do
    t=$(basename "$src" .cpp)
    targets+=("${t#fuzz_}")
  done
fi

if [ "$build" = 1 ]; then
  source tools/deps.sh
  cdpr_install_deps
  cmake --preset fuzz >/dev/null
  cmake --build --preset fuzz -j "$(nproc)"
fi

root=$PWD/build-fuzz/run
failed=()
for t in "${targets[@]}"; do
  bin=$PWD/build-fuzz/bin/fuzz_$t
  seeds=$PWD/fuzz/corpus/$t
  [ -x "$bin" ] || { echo "no fuzz target $bin (known: $(ls fuzz/fuzz_*.cpp | sed 's|fuzz/fuzz_||; s|\.cpp||' | tr '\n' ' '))" >&2; exit 2; }
  [ -d "$seeds" ] || { echo "no seed corpus $seeds" >&2; exit 2; }
  dir=$root/$t
  rm -rf "$dir"
  mkdir -p "$dir/corpus" "$dir/artifacts"
  cp "$seeds"/* "$dir/corpus/"
  dict=()
  case "$t" in
    rig_config | gains_file) dict=("-dict=$PWD/fuzz/yaml.dict") ;;
    trajectory_csv) dict=("-dict=$PWD/fuzz/csv.dict") ;;
  esac
  echo "-- fuzz_$t: ${seconds} s on a copy of fuzz/corpus/$t ($(ls "$seeds" | wc -l) seeds)"
  start=$(date +%s)
  rc=0
  # -timeout: one input taking longer than 30 s is a hang (the slowest
  # legitimate input, a trajectory spanning the full kMaxWaypointSpan_s, takes
  # about 5 s here); -rss_limit_mb: a blow-up; leaks are reported by ASan.
  # The run's new inputs stay in the scratch corpus.
  (cd "$dir" && ASAN_OPTIONS="abort_on_error=1:detect_leaks=1" UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1" \
    "$bin" -max_total_time="$seconds" -timeout=30 -rss_limit_mb=2048 -print_final_stats=1 \
    -artifact_prefix="$dir/artifacts/" "${dict[@]}" "$dir/corpus") > "$dir/log.txt" 2>&1 || rc=$?
  done_line=$(grep -E '^#[0-9]+[[:space:]]+DONE' "$dir/log.txt" | tail -1 || true)
  stats=$(grep -E '^stat::(number_of_executed_units|average_exec_per_sec)' "$dir/log.txt" | sed 's/stat:://; s/:[[:space:]]*/=/' | tr '\n' ' ' || true)
  echo "   $(( $(date +%s) - start )) s, exit $rc; ${done_line:-no DONE line}; $stats"
  # crash-, leak-, timeout-, oom-, ... (slow-unit- files are only slow, not failures)
  crashes=$(find "$dir/artifacts" -type f ! -name 'slow-unit-*' | sort)
  if [ "$rc" -ne 0 ] || [ -n "$crashes" ]; then
    failed+=("$t")
    echo "!! fuzz_$t FAILED. Log: $dir/log.txt"
    grep -E 'ERROR: |runtime error:|fuzz property violated|threw something|SUMMARY:|Test unit written' "$dir/log.txt" | head -20 | sed 's/^/   /'
    for c in $crashes; do
      echo "   input: $c"
      echo "   reproduce: $bin $c"
    done
  fi
done

if [ ${#failed[@]} -ne 0 ]; then
  echo "== fuzzing FAILED: ${failed[*]} (keep each input in fuzz/corpus/<target>/ and add a regression test: docs/testing.md)"
  exit 1
fi
echo "== fuzzing: ${#targets[@]} target(s) x ${seconds} s, no crash"

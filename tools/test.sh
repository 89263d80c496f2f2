#!/usr/bin/env bash
# The whole test suite, as CI runs it (docs/testing.md), in four phases:
#   1. release     Release build (gcc): every test except the `slow` label, plus
#                  the benchmark binary built (not timed here: benchmarks print,
#                  tests never time).
#   2. asan+ubsan  AddressSanitizer + UndefinedBehaviorSanitizer build (gcc):
#                  the unit, sim, faults and soak tests again (every test
#                  that runs the simulated rig in process). It builds only
#                  what those run (build preset asan, target asan_tests: the
#                  libraries, every gtest executable and winchctl; not
#                  winchsim, the vcan gtest binary or the benchmarks), the
#                  libraries and winchctl at -O2 -g1 (line tables: the
#                  sanitizers' reports keep file:line), the test files at -O1;
#                  the soak, the longest test, starts first.
#   3. tsan        ThreadSanitizer build (gcc, natively): the tests that run
#                  threads (tests/CMakeLists.txt: CDPR_THREADED_TESTS and
#                  sim.winchctl_cli).
#   4. fuzz        libFuzzer build (clang, ASan+UBSan): every fuzz target for a
#                  bounded time on a scratch copy of its seed corpus
#                  (tools/fuzz.sh).
# Each phase prints its name, start time and duration; the total at the end.
# Options: --slow  also run the `slow` label; --no-asan, --no-tsan, --no-fuzz
# skip that phase; --fuzz-seconds N  per fuzz target (default 60).
set -euo pipefail
cd "$(dirname "$0")/.."
source tools/deps.sh
cdpr_install_deps

run_slow=0
run_asan=1
run_tsan=1
run_fuzz=1
fuzz_seconds=60
while [ $# -gt 0 ]; do
  case "$1" in
    --slow) run_slow=1 ;;
    --no-asan) run_asan=0 ;;
    --no-tsan) run_tsan=0 ;;
    --no-fuzz) run_fuzz=0 ;;
    --fuzz-seconds)
      [ $# -ge 2 ] || { echo "--fuzz-seconds needs a value" >&2; exit 2; }
      fuzz_seconds=$2
      shift
      ;;
    --fuzz-seconds=*) fuzz_seconds=${1#--fuzz-seconds=} ;;
    *) echo "unknown option $1" >&2; exit 2 ;;
  esac
  shift
done
case "$fuzz_seconds" in
  '' | *[!0-9]* | 0) echo "--fuzz-seconds must be a positive integer (got '$fuzz_seconds')" >&2; exit 2 ;;
esac

jobs=$(nproc)
t0=$(date +%s)
summary=()
current=""
phase_start=0
step() { echo; echo "-- $1 ($(date +%T))"; }
begin_phase() {
  current=$1
  phase_start=$(date +%s)
  echo
  echo "==== phase $current: $2 (start $(date +%T))"
}
end_phase() {
  local d=$(( $(date +%s) - phase_start ))
  summary+=("$(printf '%-11s %5d s  passed' "$current" "$d")")
  echo "==== phase $current: passed in $d s"
  current=""
}
report() {
  local rc=$?
  if [ -n "$current" ]; then
    summary+=("$(printf '%-11s %5d s  FAILED' "$current" $(( $(date +%s) - phase_start )))")
  fi
  echo
  echo "== phases:"
  for line in "${summary[@]}"; do echo "   $line"; done
  if [ $rc -eq 0 ]; then
    echo "== all tests passed in $(( $(date +%s) - t0 )) s"
  else
    echo "== FAILED (exit $rc) after $(( $(date +%s) - t0 )) s"
  fi
}
trap report EXIT

begin_phase release "Release build, every test except the slow label"
step "release: configure + build"
cmake --preset release >/dev/null
cmake --build --preset release -j "$jobs"
step "release: tests (ctest, label != slow)"
ctest --preset release -j "$jobs" -LE slow
if [ "$run_slow" = 1 ]; then
  step "release: slow tests"
  ctest --preset release -j "$jobs" -L slow
fi
end_phase

if [ "$run_asan" = 1 ]; then
  begin_phase asan+ubsan "ASan+UBSan build, unit, sim, faults and soak tests"
  step "asan+ubsan: configure + build (target asan_tests)"
  cmake --preset asan >/dev/null
  cmake --build --preset asan -j "$jobs"
  step "asan+ubsan: unit, sim, faults and soak tests"
  ctest --preset asan -j "$jobs" -L 'unit|sim|faults|soak' -LE slow
  end_phase
fi

if [ "$run_tsan" = 1 ]; then
  begin_phase tsan "ThreadSanitizer build, the threaded tests"
  step "tsan: configure + build (target threaded_tests)"
  cmake --preset tsan >/dev/null
  cmake --build --preset tsan -j "$jobs"
  step "tsan: threaded tests (all the tsan build has)"
  ctest --preset tsan -j "$jobs"
  end_phase
fi

if [ "$run_fuzz" = 1 ]; then
  begin_phase fuzz "libFuzzer, every target for ${fuzz_seconds} s"
  bash tools/fuzz.sh --seconds "$fuzz_seconds"
  end_phase
fi

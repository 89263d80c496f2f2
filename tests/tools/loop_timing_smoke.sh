#!/usr/bin/env bash
# Smoke test of bench/loop_timing.sh (so the benchmark cannot rot): one round
# of 1 s, checks that the script exits 0 and prints the table (per-round row,
# median row, ratio line). It never checks a latency or the ratio: timing is
# for the benchmark to print, not for a test to assert. Exit 77 (skipped):
# SCHED_FIFO not permitted on this machine, cyclictest cannot run.
# Usage: loop_timing_smoke.sh WINCHCTL OUT_DIR
set -uo pipefail
winchctl=$1
out=$2
src=$(cd "$(dirname "$0")/../.." && pwd)
log=$(mktemp)
trap 'rm -f "$log"' EXIT
"$src/bench/loop_timing.sh" --rounds 1 --duration 1 --winchctl "$winchctl" --out "$out" >"$log" 2>&1
rc=$?
cat "$log"
[ $rc -eq 0 ] || { echo "loop_timing_smoke: bench/loop_timing.sh exited $rc"; exit $rc; }
for re in '^round +\| +cyclictest p50 +p99 +max' '^1 +\| +[0-9.]+ +[0-9.]+ +[0-9.]+ +[0-9]+ \| +[0-9.]+ +[0-9.]+ +[0-9.]+ +[0-9]+ ' \
          '^median +\|' '^p99 ratio winchctl / cyclictest, median over 1 round\(s\): [0-9.]+ -> (PASS|WARN)'; do
  grep -Eq "$re" "$log" || { echo "loop_timing_smoke: no line matching: $re"; exit 1; }
done
for f in round1_winchctl.json round1_cyclictest.txt summary.txt; do
  [ -s "$out/$f" ] || { echo "loop_timing_smoke: $out/$f missing"; exit 1; }
done
echo "loop_timing_smoke: table printed"

#!/usr/bin/env bash
# winchctl --candump / --replay end to end, and the recorded file read by
# can-utils. canplayer needs a CAN socket before it reads a line (this
# project's machines have no CAN in the kernel), so the format check is
# can-utils' log2asc -I: it parses every line with can-utils' own
# parse_canframe, exits 1 at the first malformed line and writes one ASC
# event per frame. Checks: a short --sim run records every frame (one ASC
# event per line); the other frame kinds hal/candump writes (RTR with its
# DLC, extended, zero-length; pinned by hal_test_candump) read back as such;
# --replay of the recording gives a row per period with the firmware's own
# FK estimate; a malformed log is refused naming file and line.
# Usage: candump_log2asc.sh WINCHCTL OUT_DIR
set -uo pipefail
winchctl=$1
out=$2
cd "$(dirname "$0")/../.."
rm -rf "$out"
mkdir -p "$out"
fails=0
check() {  # check NAME CONDITION...
  local name=$1
  shift
  if "$@"; then echo "ok   $name"; else echo "FAIL $name"; fails=$((fails + 1)); fi
}

"$winchctl" --config config/paper.yaml --gains config/gains/tuned.yaml --sim --scenario paper-smooth --duration 1 \
  --candump "$out/run.log" --log "$out/fw.csv" --metrics "$out/m.json" > "$out/sim.txt" 2>&1
check "--sim --candump: exit 0" test $? -eq 0
check "--sim --candump: the log is written" test -s "$out/run.log"
lines=$(wc -l < "$out/run.log")

log2asc -I "$out/run.log" -O "$out/run.asc" A B
check "log2asc reads every line of the recording (exit 0)" test $? -eq 0
events=$(grep -c ' Rx ' "$out/run.asc")
check "log2asc: one ASC event per line ($events events, $lines lines)" test "$events" -eq "$lines"

printf '%s\n' '(0000000001.000000) A 049#R8' '(0000000001.000100) B 12345678#' '(0000000001.000200) A 7FF#' \
  '(0000000001.000300) B 06E#0000C03F' > "$out/kinds.log"
log2asc -I "$out/kinds.log" -O "$out/kinds.asc" A B
check "log2asc reads RTR, extended and zero-length lines (exit 0)" test $? -eq 0
check "log2asc: 049#R8 is a remote frame of DLC 8" grep -Eq ' 1 +49 +Rx +r 8' "$out/kinds.asc"
check "log2asc: 12345678# is an extended data frame of DLC 0" grep -Eq ' 2 +12345678x +Rx +d 0' "$out/kinds.asc"
check "log2asc: 7FF# is a data frame of DLC 0" grep -Eq ' 1 +7FF +Rx +d 0' "$out/kinds.asc"
check "log2asc: 06E#0000C03F has its 4 bytes" grep -Eq ' 2 +6E +Rx +d 4 00 00 C0 3F' "$out/kinds.asc"

"$winchctl" --config config/paper.yaml --gains config/gains/tuned.yaml --replay "$out/run.log" --log "$out/replay.csv" \
  > "$out/replay.txt" 2>&1
check "--replay: exit 0" test $? -eq 0
/usr/bin/python3 - "$out" <<'PY'
import bisect, csv, sys
d = sys.argv[1]
fw = list(csv.DictReader(line for line in open(f"{d}/fw.csv") if not line.startswith("#")))
rp = list(csv.DictReader(line for line in open(f"{d}/replay.csv") if not line.startswith("#")))
problems = []
# BOOT's drive check (SDO reads beside the estimates) can delay an estimate
# by half a period, and the replay then evaluates the set without it: a few
# rows more than periods.
if not (len(fw) - 2 <= len(rp) <= len(fw) + 4):
    problems.append(f"{len(rp)} replay rows for {len(fw)} firmware periods")
ts = [float(r["t_s"]) for r in rp]
worst, n = 0.0, 0
for r in fw:
    if r["state"] != "TRACKING" or r["t_s"] == "nan":
        continue
    i = bisect.bisect_right(ts, float(r["mono_s"])) - 1
    if i < 0:
        problems.append("a TRACKING period before the first replay row")
        break
    worst = max(worst, max(abs(float(r[k]) - float(rp[i][k])) for k in ("xe_m", "ye_m", "ze_m")))
    n += 1
if n < 900:
    problems.append(f"only {n} TRACKING periods compared")
if worst > 1e-6:  # both files print %.9g
    problems.append(f"FK differs by {worst:.3g} m")
print(f"replay: {len(rp)} rows, {n} TRACKING periods, FK within {worst:.3g} m;", "; ".join(problems) or "as the firmware")
sys.exit(1 if problems else 0)
PY
check "--replay: a row per period, the firmware's FK estimate while tracking" test $? -eq 0

printf '%s\n' '(0000000001.000000) A 009#0000000000000000' '(0000000001.000135) A 12G#00' > "$out/bad.log"
"$winchctl" --config config/paper.yaml --replay "$out/bad.log" > "$out/bad.txt" 2>&1
check "--replay of a malformed log: exit 2" test $? -eq 2
check "--replay of a malformed log: names file and line" grep -q "bad.log:2: frame: not a hex digit in the id" \
  "$out/bad.txt"
"$winchctl" --config config/paper.yaml --replay "$out/run.log" --sim > "$out/both.txt" 2>&1
check "--replay with --sim: exit 2" test $? -eq 2

if [ $fails -ne 0 ]; then
  echo "$fails check(s) failed"
  exit 1
fi
echo "all passed"

#!/usr/bin/env bash
# HIL: `winchsim serve` (the simulated rig: four ODrive axes) and `winchctl`
# (the firmware) as two processes on vcan0/vcan1, through tools/vcan-vm where
# the kernel has no CAN. Checks: the firmware arms all four drives, tracks
# paper-smooth, stops cleanly (exit 0, final state STOPPED, no fault), its log
# has every period (no gap in k, nothing dropped), and the true tracking error
# (the rig's truth log joined to the firmware's log on CLOCK_MONOTONIC) stays
# within twice the error of `winchctl --sim` at the same rate on each axis.
# Under TCG the firmware runs at 100 Hz (docs/firmware.md, tools/vcan-vm.md).
# Usage: two_process_vcan.sh BIN_DIR OUT_DIR
set -euo pipefail
bin=$1
out=$2
src=$(cd "$(dirname "$0")/../.." && pwd)
rate=100
duration=8
settle=4
mkdir -p "$out"
rm -f "$out"/truth.csv "$out"/fw.* "$out"/serve.txt "$out"/sim.* "$out"/joined.csv "$out"/hil_errors.json
cd "$src"

# The bound: the same firmware against the same simulated rig in one process
# (VirtualBus, virtual clock) at the same rate.
"$bin/winchctl" --config config/paper.yaml --gains config/gains/tuned.yaml --sim --rate $rate \
    --scenario paper-smooth --duration $duration --metrics "$out/sim.json" --log "$out/sim.csv" > "$out/sim.txt"

runner=()
if ! /usr/bin/python3 -c 'import socket; socket.socket(socket.AF_CAN, socket.SOCK_RAW, socket.CAN_RAW)' 2>/dev/null \
   || ! ip link show vcan0 >/dev/null 2>&1; then
  runner=(tools/vcan-vm --timeout 240 --share "$out" --share "$src" --)
fi
"${runner[@]}" sh -c "
  '$bin/winchsim' serve --config config/paper.yaml --can vcan0,vcan1 --duration 60 --truth-log '$out/truth.csv' > '$out/serve.txt' 2>&1 &
  serve=\$!
  sleep 1
  '$bin/winchctl' --config config/paper.yaml --gains config/gains/tuned.yaml --can vcan0,vcan1 --rate $rate \
      --scenario paper-smooth --duration $duration --metrics '$out/fw.json' --log '$out/fw.csv' > '$out/fw.txt' 2>&1
  echo \$? > '$out/fw.exit'
  sleep 0.5
  kill -TERM \$serve
  wait
"
echo "--- winchctl"; grep -E '^state|load' "$out/fw.txt" || true
echo "--- winchsim serve"; cat "$out/serve.txt"
/usr/bin/python3 tools/join_logs.py "$out/fw.csv" "$out/truth.csv" --out "$out/joined.csv" --settle $settle \
    --json "$out/hil_errors.json" || true
/usr/bin/python3 - "$out" "$src/tools" $settle <<'PY'
import csv, json, sys
out, tools, settle = sys.argv[1], sys.argv[2], float(sys.argv[3])
sys.path.insert(0, tools)
import join_logs  # noqa: E402

problems = []
code = int(open(f"{out}/fw.exit").read())
fw = json.load(open(f"{out}/fw.json"))
if code != 0: problems.append(f"winchctl exit {code}")
if fw["final_state"] != "STOPPED": problems.append(f"final state {fw['final_state']} ({fw['fault']})")
if fw["fault"] != "none": problems.append(f"fault {fw['fault']}")

# The log: a row for every period, none dropped.
rows = list(csv.DictReader(open(f"{out}/fw.csv")))
ks = [int(r["k"]) for r in rows]
if ks != list(range(len(ks))): problems.append("the firmware log has gaps in k")
if fw["log"]["rows_dropped"] != 0: problems.append(f"{fw['log']['rows_dropped']} log rows dropped")
if len(rows) != fw["periods"]: problems.append(f"log has {len(rows)} rows for {fw['periods']} periods")
if not any(r["state"] == "TRACKING" for r in rows): problems.append("never TRACKING (the drives were never all armed)")

# Tracking error: truth joined on CLOCK_MONOTONIC vs the in-process run.
try:
    hil = json.load(open(f"{out}/hil_errors.json"))
except FileNotFoundError:
    hil = None
    problems.append("join_logs.py failed (see above)")
sim_rows = list(csv.DictReader(open(f"{out}/sim.csv")))
cols = {c: join_logs.np.array([float(r[c]) for r in sim_rows]) for c in ("t_s", "x_m", "y_m", "z_m", "xd_m", "yd_m", "zd_m")}
sim = join_logs.errors(cols, [r["state"] for r in sim_rows], settle)
print(f"sim (winchctl --sim, same rate): rms x {sim['rms_x_mm']:.3f} y {sim['rms_y_mm']:.3f} z {sim['rms_z_mm']:.3f} mm")
if hil:
    print(f"hil (two processes on vcan):     rms x {hil['rms_x_mm']:.3f} y {hil['rms_y_mm']:.3f} z {hil['rms_z_mm']:.3f} mm")
    for a in "xyz":
        if not hil[f"rms_{a}_mm"] <= 2.0 * sim[f"rms_{a}_mm"]:
            problems.append(f"rms {a} error {hil[f'rms_{a}_mm']:.3f} mm > 2 x {sim[f'rms_{a}_mm']:.3f} mm (winchctl --sim)")
rt = fw["rx_to_tx_us"]
print(f"receive-to-send latency (kernel vcan sockets): p50 {rt['p50']:.1f} p99 {rt['p99']:.1f} max {rt['max']:.1f} us "
      f"over {rt['samples']} periods; wake-up latency p99 {fw['wakeup_latency_us']['p99']:.0f} us")
if problems:
    print("FAILED: " + "; ".join(problems)); sys.exit(1)
print("1 passed, 0 failed")
PY

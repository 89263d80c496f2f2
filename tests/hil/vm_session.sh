#!/usr/bin/env bash
# HIL session (CTest hil.vm_session, the setup of fixture hil_vm): boots
# tools/vcan-vm ONCE and runs every vcan job inside it, in sequence
# (tests/hil/vm_jobs.sh: the SocketCanBus gtest binary, the two-process
# tracking run, the two-process fault runs), each job's outputs and exit
# codes under OUT_DIR/<job>/. Where this kernel has vcan (vcan0 and vcan1
# exist and AF_CAN sockets open) the jobs run natively, without the VM.
#
# It judges nothing: a failing job is its check's to report
# (tests/hil/check_hil.py, one CTest per behaviour, FIXTURES_REQUIRED hil_vm).
# It fails only when the session itself did not complete (VM or setup
# failure, timeout): then OUT_DIR/session.done is missing and every check
# says so.
#
# Usage: vm_session.sh BIN_DIR GTEST_BINARY OUT_DIR [JOB...]   (default: all jobs)
set -uo pipefail
bin=$(cd "$1" && pwd -P)
gtest=$2
out=$3
shift 3
jobs="$*"
src=$(cd "$(dirname "$0")/../.." && pwd -P)

mkdir -p "$out"
out=$(cd "$out" && pwd -P)
rm -rf "${out:?}"/* # no stale outputs: a check reads only this session's
cd "$src"

ip_has() { ip link show "$1" >/dev/null 2>&1; }
runner=()
if /usr/bin/python3 -c 'import socket; socket.socket(socket.AF_CAN, socket.SOCK_RAW, socket.CAN_RAW)' 2>/dev/null \
   && ip_has vcan0 && ip_has vcan1; then
  where="natively (this kernel has vcan)"
  CDPR_HIL_PAIRS="vcan0,vcan1"
  if ip_has vcan2 && ip_has vcan3; then CDPR_HIL_PAIRS="vcan0,vcan1 vcan2,vcan3"; fi
else
  where="in tools/vcan-vm (this kernel has no CAN)"
  # Two interface pairs: a job starts on one while the previous job's rig
  # finishes on the other (vm_jobs.sh).
  CDPR_HIL_PAIRS="vcan0,vcan1 vcan2,vcan3"
  # The source tree too: below /tmp (a CI clone) the VM would not see it.
  shares=(--share "$out" --share "$bin" --share "$src")
  gdir=$(cd "$(dirname "$gtest")" && pwd -P)
  [ "$gdir" = "$bin" ] || shares+=(--share "$gdir")
  runner=(tools/vcan-vm --timeout 600 --ifaces vcan0,vcan1,vcan2,vcan3 "${shares[@]}" --)
  # The emulator is the rig's and the firmware's CPU: under TCG every guest
  # wake-up is a host thread's. With the host busy (load average 7-10: other
  # builds, or one CPU-bound process per core) the guest's 100 Hz loops woke
  # p99 27-35 ms, max 45-120 ms late, and the firmware's and the drives' own
  # fixed timeouts expired (BOOT's 3 s for the first heartbeat, the drives'
  # 50 ms watchdog in config/paper.yaml), whatever the checks assert; nice -15
  # or -20 did not help (p99 46 and 11 ms for a 10 ms sleep loop in the
  # guest), SCHED_RR did (p99 3.7 ms, max 6.6 ms, as on a quiet host). So qemu
  # runs SCHED_RR at the lowest real-time priority, as the firmware's loop
  # takes SCHED_FIFO on a rig. The kernel's real-time throttling
  # (sched_rt_runtime_us, 95 % by default) still leaves the host its share if
  # the guest spins; the guest idles 60-75 % of a firmware run.
  # CDPR_HIL_RT_PRIORITY (default 1; 0: normal scheduling); where not
  # permitted, a warning and normal scheduling.
  rt=${CDPR_HIL_RT_PRIORITY:-1}
  if [ "$rt" != 0 ]; then
    if chrt -r "$rt" true 2>/dev/null; then
      runner=(chrt -r "$rt" "${runner[@]}")
      where+=", qemu SCHED_RR $rt"
    else
      echo "hil session: warning: may not run qemu SCHED_RR $rt: on a busy host the guest will wake late"
    fi
  fi
fi
export CDPR_HIL_PAIRS
echo "hil session: ${jobs:-all jobs} $where, interface pairs $CDPR_HIL_PAIRS; outputs in $out"
t0=$(date +%s.%N)
"${runner[@]}" /bin/sh tests/hil/vm_jobs.sh "$bin" "$gtest" "$out" "$jobs"
rc=$?
t1=$(date +%s.%N)
awk -v a="$t0" -v b="$t1" -v rc="$rc" 'BEGIN { printf "hil session: %.1f s, exit %d\n", b - a, rc }'
echo "$rc" >"$out/session.exit"

# A line per job (the checks judge).
for d in "$out"/*/; do
  [ -d "$d" ] || continue
  job=$(basename "$d")
  line="$job:"
  for f in "$d"/*.exit; do [ -e "$f" ] && line+=" $(basename "$f" .exit) exit $(cat "$f")"; done
  if [ -f "$d/fw.json" ]; then
    line+=" ($(/usr/bin/python3 -c 'import json,sys; j=json.load(open(sys.argv[1])); print(j["final_state"], j["fault"])' "$d/fw.json"))"
  fi
  echo "  $line"
done
if [ ! -f "$out/session.done" ]; then
  echo "FAILED: the session did not complete (exit $rc: 124 timeout, 125 VM or setup failure; see above)"
  exit 1
fi
exit 0

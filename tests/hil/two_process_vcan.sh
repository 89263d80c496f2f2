#!/usr/bin/env bash
# HIL: `winchsim serve` (the simulated rig: four ODrive axes) and `winchctl`
# (the firmware) as two processes on vcan, through tools/vcan-vm where the
# kernel has no CAN. Checks (tests/hil/check_hil.py two_process): the firmware
# arms all four drives, tracks paper-smooth, stops cleanly (exit 0, final
# state STOPPED, no fault), its log has every period (no gap in k, nothing
# dropped), and the true tracking error (the rig's truth log joined to the
# firmware's log on CLOCK_MONOTONIC) stays within twice the error of
# `winchctl --sim` at the same rate on each axis. Under TCG the firmware runs
# at 100 Hz (docs/firmware.md, tools/vcan-vm.md).
#
# CTest runs this job with all the other vcan jobs in one VM boot
# (hil.vm_session, then the check hil.two_process_vcan); this script is the
# same job and check alone, in a boot of its own.
# Usage: two_process_vcan.sh BIN_DIR OUT_DIR
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
bash "$here/vm_session.sh" "$1" "$1/hal_test_socketcan_vcan" "$2" two_process
exec /usr/bin/python3 "$here/check_hil.py" two_process "$2" --bin "$1"

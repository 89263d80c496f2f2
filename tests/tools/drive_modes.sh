#!/bin/sh
# tools/drive_modes.py end to end on the realistic rig: do-nftsmc in
# velocity mode meets issue 11's bounds in both runners (exit 0, rows "ok"),
# the paper's law in the same mode does not (exit 1, rows "MISS"), and a
# torque-mode row is printed but not judged unless asked, and the ff
# baseline is measured in velocity mode, refused in torque mode, never judged.
# Usage: drive_modes.sh PYTHON SOURCE_DIR BIN_DIR WORK_DIR
set -eu
py=$1 src=$2 bin=$3 work=$4
rm -rf "$work" && mkdir -p "$work"
modes() {
  "$py" "$src/tools/drive_modes.py" --bin "$bin" --config "$src/config/realistic.yaml" \
    --trajectory "$src/config/trajectories/realistic_loop.csv" --rates 500 --jobs 1 --check "$@"
}
modes --modes velocity,torque --laws do-nftsmc > "$work/ok.txt"
test "$(grep -c '| velocity | do-nftsmc | 500 | winch.* | ok |$' "$work/ok.txt")" = 2
grep -q '| torque | do-nftsmc | 500 | winchsim ' "$work/ok.txt"
grep -q '^0 row(s) of mode(s) velocity miss' "$work/ok.txt"
if modes --modes velocity --laws paper --runners winchsim > "$work/miss.txt"; then
  echo "a row that misses the bounds passed" >&2; exit 1
fi
grep -q '| velocity | paper | 500 | winchsim .* | MISS |$' "$work/miss.txt"
modes --modes velocity,torque --laws ff --runners winchsim > "$work/ff.txt"
grep -q '| velocity | ff | 500 | winchsim | [0-9.]* / .* | baseline |$' "$work/ff.txt"
grep -q '| torque | ff | 500 | winchsim | — | .*closes no loop on the position.* | baseline |$' "$work/ff.txt"
echo "drive_modes: ok"

#!/bin/sh
# tools/robustness_cases.py end to end on the realistic rig: the EA -30 %
# case meets its bound against the nominal run (exit 0, "ok"), a radius
# case is judged on the law's error and marked "(geometry)", a bound no
# case can meet fails (exit 1, "FAIL"), and winchctl drops the mass case
# the firmware refuses.
# Usage: robustness_cases.sh PYTHON SOURCE_DIR BIN_DIR WORK_DIR
set -eu
py=$1 src=$2 bin=$3 work=$4
rm -rf "$work" && mkdir -p "$work"
cases() {
  "$py" "$src/tools/robustness_cases.py" --config "$src/config/realistic.yaml" \
    --trajectory "$src/config/trajectories/realistic_loop.csv" --bin-dir "$bin" --work-dir "$work" \
    --rates 500 --jobs 1 "$@"
}
cases --runners winchsim --cases EA-30,radii+0.3 > "$work/ok.txt"
grep -q '^| winchsim | 500 | realistic_loop.csv | nominal | .* | 1.0 | .* | ok |$' "$work/ok.txt"
grep -q '^| winchsim | 500 | realistic_loop.csv | EA-30 | .* | ok |$' "$work/ok.txt"
grep -q '^| winchsim | 500 | realistic_loop.csv | radii+0.3 | .* | ok (geometry) |$' "$work/ok.txt"
grep -q '^3 of 3 rows meet the bounds$' "$work/ok.txt"
if cases --runners winchsim --cases EA-30 --ratio 0.5 > "$work/fail.txt"; then
  echo "a case over its bound passed" >&2; exit 1
fi
grep -q '| FAIL |$' "$work/fail.txt"
cases --runners winchctl --cases mass+20,EA-30 > "$work/ctl.txt"
grep -q '| winchctl | 500 | realistic_loop.csv | EA-30 | ' "$work/ctl.txt"
if grep -q 'mass+20' "$work/ctl.txt"; then echo "winchctl ran the refused mass case" >&2; exit 1; fi
test -z "$(ls "$work"/cases_* 2>/dev/null)"  # no per-case rig file left behind
echo "robustness_cases: ok"

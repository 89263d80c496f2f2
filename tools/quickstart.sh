#!/usr/bin/env bash
# The main job: the firmware (winchctl) against the simulated rig, in one
# process over the bit-timed virtual CAN bus on a virtual clock, with the
# same code that drives a real rig. Prints the metrics and writes the
# metrics JSON, the per-period CSV log (firmware view and true state) and the
# plots into out/RIG/.
#   tools/quickstart.sh [paper|realistic] [--mode torque|velocity|position] [extra winchctl options]
# paper (default): the paper's scenario (Section 4) on config/paper.yaml,
#   ideal plant, torque commands.
# realistic: config/realistic.yaml's pick-and-place loop on the winch plant,
#   its drives in the rig file's command mode (velocity), their own loops
#   emulated at 8 kHz; --mode runs a copy of the rig file with
#   drives.command_mode set (out/realistic-MODE/).
set -euo pipefail
cd "$(dirname "$0")/.."
rig=paper
mode=""
if [ $# -gt 0 ] && { [ "$1" = paper ] || [ "$1" = realistic ]; }; then
  rig=$1
  shift
fi
if [ $# -gt 0 ] && [ "$1" = --mode ]; then
  [ $# -ge 2 ] || { echo "quickstart: --mode needs torque, velocity or position" >&2; exit 2; }
  mode=$2
  shift 2
  case "$mode" in
    torque | velocity | position) ;;
    *) echo "quickstart: --mode must be torque, velocity or position (got '$mode')" >&2; exit 2 ;;
  esac
  [ "$rig" = realistic ] || { echo "quickstart: --mode is for the realistic rig (paper.yaml has no drives: section)" >&2; exit 2; }
fi
source tools/deps.sh
cdpr_install_deps
cmake --preset release >/dev/null
cmake --build --preset release --target winchctl
if [ "$rig" = paper ]; then
  out=out/paper
  mkdir -p "$out"
  build/bin/winchctl --config config/paper.yaml --gains config/gains/tuned.yaml --sim --scenario paper \
    --controller do-nftsmc --rate 1000 --duration 20 --metrics "$out/metrics.json" --plots "$out" "$@"
else
  config=config/realistic.yaml
  out=out/realistic
  if [ -n "$mode" ]; then
    out=out/realistic-$mode
    mkdir -p "$out"
    config=$out/rig.yaml
    sed -E "s/^(  command_mode:[[:space:]]*)[a-z]+/\1$mode/" config/realistic.yaml >"$config"
    grep -q "^  command_mode: $mode" "$config" || { echo "quickstart: no drives.command_mode line to set" >&2; exit 1; }
  fi
  mkdir -p "$out"
  build/bin/winchctl --config "$config" --sim --plant winch --trajectory config/trajectories/realistic_loop.csv \
    --controller do-nftsmc --rate 1000 --settle 2 --metrics "$out/metrics.json" --plots "$out" "$@"
fi
echo "results: $out/ (metrics.json, log.csv, ftsmc_log.csv, *.png)"

#!/usr/bin/env bash
# The main job: the firmware (winchctl) against the simulated rig, in one
# process over the bit-timed virtual CAN bus on a virtual clock: the paper's
# scenario (Section 4) with the same code that drives a real rig. Prints the
# metrics and writes the metrics JSON, the per-period CSV log (firmware view
# and true state) and the plots into out/paper/.
#   tools/quickstart.sh [extra winchctl options, e.g. --plant winch]
set -euo pipefail
cd "$(dirname "$0")/.."
source tools/deps.sh
cdpr_install_deps
cmake --preset release >/dev/null
cmake --build --preset release --target winchctl
out=out/paper
mkdir -p "$out"
build/bin/winchctl --config config/paper.yaml --gains config/gains/tuned.yaml --sim --scenario paper \
  --controller do-nftsmc --rate 1000 --duration 20 --metrics "$out/metrics.json" --plots "$out" "$@"
echo "results: $out/ (metrics.json, log.csv, ftsmc_log.csv, *.png)"

#!/usr/bin/env python3
"""Both runners, every drive command mode, law and rate, side by side.

Each row is the rig file with drives.command_mode set (torque, velocity,
position), run on the winch plant by `winchsim run` and through the firmware
by `winchctl --sim`, steady state after --settle, for each trajectory given.
Printed per row: RMS position error per axis [mm], the worst cable's tension
ripple [N] and HF share [%] of the commanded and the true tensions, and the
infeasible cycles after settling, and the force fight along the tensions'
null space (true minus commanded, RMS and max [N], docs/metrics.md). With
--check, each row is judged against issue 11's bounds for its rate
(docs/results.md, "Drive modes") and the exit status is 1 if a row of a mode
named in --check-modes misses one. The baseline `ff` (the reference's
m (a + g) and the drives' loops, no feedback of its own) is measured, never
judged; in torque mode it is refused by both runners.

  tools/drive_modes.py --bin build/bin --config config/realistic.yaml \\
      --trajectory config/trajectories/realistic_loop.csv \\
      --trajectory config/trajectories/realistic_corners.csv

Standard library only.
"""

import argparse
import itertools
import os
import re
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from robustness_grid import read_rig, run_runner  # noqa: E402

# rate -> (RMS per axis [mm], ripple [N], HF share): issue 11's targets.
BOUNDS = {1000: (0.5, 0.1, 0.01), 500: (1.0, 0.1, 0.01), 250: (2.0, 0.15, 0.02)}


def with_mode(rig_text, mode):
    """The rig file's text with drives.command_mode set."""
    out, n = re.subn(r"(?m)^(\s+command_mode:\s*)\w+", r"\g<1>" + mode, rig_text)
    if n != 1:
        raise SystemExit("drive_modes: the rig file needs exactly one drives.command_mode line")
    return out


def run(binaries, runner, rig_text, trajectory, law, rate, settle, workdir):
    m, _, note = run_runner(binaries, runner, rig_text, trajectory, law, settle, rate=rate, work_dir=workdir)
    return m if m is not None else {"error": [note or "no metrics"]}


def figures(m):
    """(rms mm per axis, ripple cmd, ripple true, hf cmd, hf true, infeasible, fight rms, fight max) or None."""
    rms = m.get("rms_position_error_m")
    if "error" in m or m.get("diverged") or rms is None or None in rms:
        return None
    s = m["tension_smoothness"]
    return ([1e3 * v for v in m["rms_position_error_m"]], s["commanded"]["tension_ripple_N"]["worst"],
            s["true"]["tension_ripple_N"]["worst"], s["commanded"]["tension_hf_share"]["worst"],
            s["true"]["tension_hf_share"]["worst"], m["tension_infeasible_cycles_after_settle"],
            m["null_space_tension"]["fight_rms_N"], m["null_space_tension"]["fight_max_N"])


def verdict(fig, rate):
    if fig is None:
        return False
    rms_mm, rip_c, rip_t, hf_c, hf_t, infeasible = fig[:6]
    rms_max, rip_max, hf_max = BOUNDS.get(rate, BOUNDS[250])
    return (max(rms_mm) <= rms_max and max(rip_c, rip_t) <= rip_max and max(hf_c, hf_t) <= hf_max
            and infeasible == 0)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bin", default="build/bin", help="folder of winchsim and winchctl")
    ap.add_argument("--config", default="config/realistic.yaml")
    ap.add_argument("--trajectory", action="append", required=True)
    ap.add_argument("--modes", default="torque,velocity,position")
    ap.add_argument("--laws", default="do-nftsmc,nftsmc,paper,ftsmc,pd,ff")
    ap.add_argument("--rates", default="1000,500,250")
    ap.add_argument("--runners", default="winchsim,winchctl")
    ap.add_argument("--settle", type=float, default=2.0)
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--check", action="store_true", help="judge rows against issue 11's bounds")
    ap.add_argument("--check-modes", default="velocity", help="modes whose rows must all pass with --check")
    args = ap.parse_args()

    rig_text = read_rig(args.config)
    modes = args.modes.split(",")
    laws = args.laws.split(",")
    rates = [int(r) for r in args.rates.split(",")]
    runners = args.runners.split(",")
    with tempfile.TemporaryDirectory(prefix="drive_modes_") as work:
        configs = {mode: with_mode(rig_text, mode) for mode in modes}
        cases = list(itertools.product(args.trajectory, modes, laws, rates, runners))
        with ThreadPoolExecutor(max_workers=max(1, args.jobs)) as pool:
            futures = [
                pool.submit(run, args.bin, runner, configs[mode], traj, law, rate, args.settle, work)
                for traj, mode, law, rate, runner in cases
            ]
            results = [f.result() for f in futures]

    failed = 0
    print("| trajectory | mode | law | rate | runner | RMS x / y / z [mm] | ripple cmd / true [N] "
          "| HF cmd / true [%] | infeasible | fight RMS / max [N] | |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for (traj, mode, law, rate, runner), m in zip(cases, results):
        fig = figures(m)
        name = os.path.splitext(os.path.basename(traj))[0]
        if fig is None:
            why = m.get("error", ["diverged" if m.get("diverged") else "ended before the steady state"])
            cells = "| — | — | — | — | %s" % " ".join(why)
        else:
            rms_mm, rip_c, rip_t, hf_c, hf_t, infeasible, fight_rms, fight_max = fig
            cells = "| %.3f / %.3f / %.3f | %.3f / %.3f | %.2f / %.2f | %d | %.3f / %.3f" % (
                rms_mm[0], rms_mm[1], rms_mm[2], rip_c, rip_t, 100 * hf_c, 100 * hf_t, infeasible, fight_rms,
                fight_max)
        ok = verdict(fig, rate)
        judged = law != "ff"
        mark = (("ok" if ok else "MISS") if judged else "baseline") if args.check else ""
        if args.check and judged and not ok and mode in args.check_modes.split(","):
            failed += 1
        print("| %s | %s | %s | %d | %s %s | %s |" % (name, mode, law, rate, runner, cells, mark))
    if args.check:
        print("\n%d row(s) of mode(s) %s miss issue 11's bounds" % (failed, args.check_modes))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())

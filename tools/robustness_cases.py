#!/usr/bin/env python3
"""Issue 11's plant errors, each alone, against the nominal plant.

For each runner (`winchsim run`, `winchctl --sim`), rate and trajectory, the
rig file as it is (nominal) and with one sim.model_error set per case:

  mass+20      plant mass +20 %        (winchsim only: the firmware refuses a
                                        grab heavier than the rig file at
                                        PRETENSION, docs/results.md)
  EA-30        cable EA -30 %
  pulleys+1cm  every pulley 1 cm further out from the frame's centre in x-y
  pulleys-1cm  every pulley 1 cm further in
  A1-up-1cm    pulley A1 alone 1 cm higher (the four lengths no longer meet
               in one point)
  radii+0.3    every drum radius +0.3 %
  radii-0.3    every drum radius -0.3 %

Printed per row: the true RMS position error per axis [mm]; the error as the
law saw it (its estimate minus the reference, rms_estimated_position_error_m)
per axis [mm]; each as a ratio of the nominal run's worst axis; the worst
cable's ripple [N] and HF share [%], commanded / true; infeasible cycles after
settling; and the tensions' null-space component (docs/metrics.md): the
distribution's mean, the plant's mean, and the fight (true - commanded) RMS
and max [N]. A case passes when the law's error is at most --ratio times
nominal on every axis and the tensions meet the rate's smoothness bounds
(tools/drive_modes.py BOUNDS); for the plant cases (mass, EA) the true error
must also be at most --ratio times nominal. The geometry cases' true error is
reported with its ratio but not judged: an encoder-fed estimate cannot see a
pulley or a radius error (docs/results.md,
"Robustness in the drive-loop mode"). Exits 1 if a case fails.

  tools/robustness_cases.py --config config/realistic.yaml \\
      --trajectory config/trajectories/realistic_loop.csv --rates 1000,500,250

Standard library only.
"""

import argparse
import math
import os
import sys
from concurrent.futures import ThreadPoolExecutor

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from drive_modes import BOUNDS  # noqa: E402
from robustness_grid import read_rig, run_runner, with_model_error  # noqa: E402

OUT_CM = 0.01 / math.sqrt(2.0)  # 1 cm along the x-y diagonal


def pulley_spread(rig_text, sign):
    """Offsets moving every pulley 1 cm away from (sign +1) or towards (-1) the centre, in x-y."""
    pulleys = read_pulleys(rig_text)
    cx = sum(p[0] for p in pulleys) / 4.0
    cy = sum(p[1] for p in pulleys) / 4.0
    out = []
    for x, y, _ in pulleys:
        dx, dy = x - cx, y - cy
        n = math.hypot(dx, dy)
        out.append([round(sign * 0.01 * dx / n, 9), round(sign * 0.01 * dy / n, 9), 0.0])
    return out


def read_pulleys(rig_text):
    """rig.pulleys_m of a rig file written as a block list of [x, y, z] (the shipped files' form)."""
    lines = rig_text.splitlines()
    i = next((k for k, l in enumerate(lines) if l.strip().startswith("pulleys_m:")), None)
    if i is None:
        raise SystemExit("robustness_cases: the rig file has no rig.pulleys_m")
    pulleys = []
    for l in lines[i + 1:]:
        s = l.split("#")[0].strip()
        if not s:
            continue
        if not s.startswith("- ["):
            break
        pulleys.append([float(v) for v in s[3:s.index("]")].split(",")])
    if len(pulleys) != 4:
        raise SystemExit("robustness_cases: rig.pulleys_m must be a block list of four [x, y, z]")
    return pulleys


def cases(rig_text):
    zero = [[0.0, 0.0, 0.0] for _ in range(4)]
    up = [list(v) for v in zero]
    up[0][2] = 0.01
    return [
        ("nominal", {}),
        ("mass+20", {"mass_fraction": 0.2}),
        ("EA-30", {"cable_stiffness_fraction": -0.3}),
        ("pulleys+1cm", {"pulley_offset_m": pulley_spread(rig_text, +1)}),
        ("pulleys-1cm", {"pulley_offset_m": pulley_spread(rig_text, -1)}),
        ("A1-up-1cm", {"pulley_offset_m": up}),
        ("radii+0.3", {"drum_radius_fraction": 0.003}),
        ("radii-0.3", {"drum_radius_fraction": -0.003}),
    ]


GEOMETRY = {"pulleys+1cm", "pulleys-1cm", "A1-up-1cm", "radii+0.3", "radii-0.3"}


def run(args, rig_text, runner, rate, trajectory, keys):
    # A run that ended in a fault still writes its figures: kept, and failed.
    m, _, note = run_runner(args.bin_dir, runner, with_model_error(rig_text, keys) if keys else rig_text, trajectory,
                            args.controller, args.settle, rate=rate, work_dir=args.work_dir)
    return m, note


def mm(v):
    """Metres (None: not measured) to millimetres (NaN)."""
    return [1e3 * x if x is not None else float("nan") for x in v]


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--config", required=True, help="rig file (YAML)")
    ap.add_argument("--trajectory", action="append", required=True, help="CSV waypoints (repeatable)")
    ap.add_argument("--runners", default="winchsim,winchctl")
    ap.add_argument("--rates", default="1000,500,250")
    ap.add_argument("--controller", default="do-nftsmc")
    ap.add_argument("--cases", default="", help="comma list of case names (default: all)")
    ap.add_argument("--ratio", type=float, default=2.0, help="bound on RMS / nominal RMS (worst axis)")
    ap.add_argument("--settle", type=float, default=2.0)
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--bin-dir", default=os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "build", "bin"))
    ap.add_argument("--work-dir", default=None)
    args = ap.parse_args()

    rig_text = read_rig(args.config)
    all_cases = cases(rig_text)
    wanted = [c for c in args.cases.split(",") if c]
    unknown = [c for c in wanted if c not in dict(all_cases)]
    if unknown:
        raise SystemExit("robustness_cases: unknown case %s (known: %s)" % (
            ", ".join(unknown), ", ".join(n for n, _ in all_cases)))
    chosen = [c for c in all_cases if c[0] == "nominal" or not wanted or c[0] in wanted]
    runners = [r for r in args.runners.split(",") if r]
    rates = [int(r) for r in args.rates.split(",") if r]
    jobs = []
    for runner in runners:
        for rate in rates:
            for traj in args.trajectory:
                for name, keys in chosen:
                    if name == "mass+20" and runner == "winchctl":
                        continue
                    jobs.append((runner, rate, traj, name, keys))
    with ThreadPoolExecutor(max(1, args.jobs)) as ex:
        results = list(ex.map(lambda j: run(args, rig_text, j[0], j[1], j[2], j[4]), jobs))

    print("%s on %s, winch plant, steady state after %g s; a case passes with the law's RMS error <= %g x "
          "nominal on every axis and smooth tensions (ripple / HF per rate: %s)" % (
              args.controller, args.config, args.settle, args.ratio,
              ", ".join("%d Hz %g N / %g %%" % (r, b[1], 100 * b[2]) for r, b in sorted(BOUNDS.items()))))
    print("| runner | rate | trajectory | case | true RMS x/y/z [mm] | x nom. | law's RMS x/y/z [mm] | x nom. | "
          "ripple cmd / true [N] | HF cmd / true [%] | infeasible | null cmd / true mean [N] | "
          "fight RMS / max [N] | |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    nominal = {}
    for job, (m, _) in zip(jobs, results):
        if job[3] == "nominal" and m is not None:
            nominal[job[:3]] = (max(mm(m["rms_position_error_m"])), max(mm(m["rms_estimated_position_error_m"])))
    failed = 0
    for (runner, rate, traj, name, _), (m, why) in zip(jobs, results):
        label = "| %s | %d | %s | %s |" % (runner, rate, os.path.basename(traj), name)
        nom = nominal.get((runner, rate, traj))
        if m is None or nom is None or m.get("rms_estimated_position_error_m", [None])[0] is None:
            failed += 1
            print("%s refused: %s | | | | | | | | | FAIL |" % (label, why or "no nominal run"))
            continue
        true_mm, law_mm = mm(m["rms_position_error_m"]), mm(m["rms_estimated_position_error_m"])
        ts = m["tension_smoothness"]
        ripple = [ts[w]["tension_ripple_N"]["worst"] for w in ("commanded", "true")]
        hf = [ts[w]["tension_hf_share"]["worst"] for w in ("commanded", "true")]
        ns = m["null_space_tension"]
        bound = BOUNDS.get(rate, BOUNDS[250])
        infeasible = m["tension_infeasible_cycles_after_settle"]
        true_ratio, law_ratio = max(true_mm) / nom[0], max(law_mm) / nom[1]
        ok = (not m["diverged"] and law_ratio <= args.ratio and infeasible == 0 and max(ripple) <= bound[1]
              and max(hf) <= bound[2])
        if name not in GEOMETRY:
            ok = ok and true_ratio <= args.ratio
        ok = ok and not why
        failed += not ok
        print("%s %s | %.1f | %s | %.1f | %.3g / %.3g | %.3g / %.3g | %d | %.2f / %.2f | %.3f / %.3f | %s |" % (
            label, " / ".join("%.3f" % v for v in true_mm), true_ratio, " / ".join("%.3f" % v for v in law_mm),
            law_ratio, ripple[0], ripple[1], 100 * hf[0], 100 * hf[1], infeasible, ns["commanded_mean_N"],
            ns["true_mean_N"], ns["fight_rms_N"], ns["fight_max_N"],
            ("ok" if ok else "FAIL") + (" (geometry)" if name in GEOMETRY else "") + (" (%s)" % why if why else "")))
    print("%d of %d rows meet the bounds" % (len(jobs) - failed, len(jobs)))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())

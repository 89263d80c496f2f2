#!/usr/bin/env python3
"""Run one law over a grid of plant errors and check issue 10's targets.

Each case is the rig file with sim.model_error.mass_fraction and
sim.model_error.cable_stiffness_fraction set (the plant, not the model the
firmware is told), run on the winch plant by `winchsim run` or through the
firmware by `winchctl --sim`, steady state after --settle. A case passes when
its tensions are smooth (ripple <= 0.1 N and HF share <= 1 % on every cable,
commanded and true), it has no infeasible cycle after settling and its RMS
position error is at most --rms-max-mm on every axis. Prints one row per case
and a summary; exits 1 if any case fails (docs/results.md, "Realistic rig").

  tools/robustness_grid.py --config config/realistic.yaml \\
      --trajectory config/trajectories/realistic_corners.csv

Through the firmware a plant heavier than the rig file says is refused at
PRETENSION (docs/results.md), so --runner winchctl skips positive masses.
Standard library only.
"""

import argparse
import itertools
import json
import os
import re
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor

RIPPLE_MAX_N = 0.1
HF_MAX = 0.01


def floats(text):
    return [float(v) for v in text.split(",") if v.strip()]


def with_plant_errors(rig_text, mass_fraction, stiffness_fraction):
    """The rig file's text with the two model_error keys set."""
    return with_model_error(rig_text, {"mass_fraction": mass_fraction, "cable_stiffness_fraction": stiffness_fraction})


def with_model_error(rig_text, keys):
    """The rig file's text with the sim.model_error keys given (name -> value; a
    list is written in flow style) set, the others as the file has them."""
    lines = rig_text.splitlines()
    try:
        sim = next(i for i, l in enumerate(lines) if re.match(r"^sim:\s*(#.*)?$", l))
    except StopIteration:
        lines += ["sim:"]
        sim = len(lines) - 1
    end = next((i for i in range(sim + 1, len(lines)) if re.match(r"^\S", lines[i])), len(lines))
    if any(re.match(r"^\s+model_error:\s*\{", lines[i]) for i in range(sim + 1, end)):
        raise SystemExit("robustness_grid: sim.model_error is written in flow style ({...}); "
                         "write it as a block map to use this tool")
    me = next((i for i in range(sim + 1, end) if re.match(r"^\s+model_error:\s*(#.*)?$", lines[i])), None)
    if me is None:
        lines[sim + 1:sim + 1] = ["  model_error:"]
        me, end = sim + 1, end + 1
    indent = re.match(r"^(\s+)", lines[me]).group(1) + "  "
    block_end = next((i for i in range(me + 1, end) if not lines[i].startswith(indent) and lines[i].strip()), end)
    for key, value in keys.items():
        hit = [i for i in range(me + 1, block_end) if re.match(r"^\s+%s:" % key, lines[i])]
        if hit:
            lines[hit[0]] = "%s%s: %r" % (indent, key, value)
        else:
            lines.insert(me + 1, "%s%s: %r" % (indent, key, value))
            block_end += 1
    return "\n".join(lines) + "\n"


def read_rig(path):
    """The rig file's text, its relative file names (can.endpoints_file)
    made absolute: the runs write the text to a rig file elsewhere."""
    with open(path) as f:
        text = f.read()
    base = os.path.dirname(os.path.abspath(path))

    def anchor(m):
        value = m.group(2)
        return m.group(1) + (value if os.path.isabs(value) else os.path.join(base, value))

    return re.sub(r"^(\s+endpoints_file:\s*)(\S+)", anchor, text, flags=re.M)


def run_runner(bin_dir, runner, rig_text, trajectory, controller, settle, rate=None, work_dir=None):
    """One closed-loop run of rig_text (written to a temporary rig file in
    work_dir, removed after): `winchsim run` (runner "winchsim") or the
    firmware's `winchctl --sim` ("winchctl"), on the winch plant. Returns
    (metrics, returncode, note): metrics is None when the run wrote none, and
    note is "" after exit 0, else the exit status with the report's "final
    state FAULT" line, or the last line of stderr when there are no metrics.
    A run that ended in a fault still writes its figures; the caller decides
    what they are worth. The one runner call of robustness_grid.py,
    robustness_cases.py and drive_modes.py."""
    fd, rig = tempfile.mkstemp(suffix=".yaml", prefix="run_", dir=work_dir)
    with os.fdopen(fd, "w") as f:
        f.write(rig_text)
    metrics = rig + ".json"
    exe = os.path.join(bin_dir, runner)
    cmd = [exe, "run"] if runner == "winchsim" else [exe, "--sim"]
    cmd += ["--config", rig, "--trajectory", trajectory, "--plant", "winch", "--controller", controller,
            "--settle", str(settle), "--metrics", metrics]
    if rate is not None:
        cmd += ["--rate", str(rate)]
    try:
        p = subprocess.run(cmd, capture_output=True, text=True)
        if not os.path.exists(metrics):
            return None, p.returncode, ((p.stderr or p.stdout).strip().splitlines() or ["exit %d" % p.returncode])[-1]
        with open(metrics) as f:
            m = json.load(f)
        if p.returncode == 0:
            return m, 0, ""
        fault = [line.strip() for line in p.stdout.splitlines() if "final state FAULT" in line]
        return m, p.returncode, "exit %d%s" % (p.returncode, ": " + fault[0] if fault else "")
    finally:
        for path in (rig, metrics):
            if os.path.exists(path):
                os.unlink(path)


def run_case(args, rig_text, trajectory, mass, stiffness):
    m, code, note = run_runner(args.bin_dir, args.runner, with_plant_errors(rig_text, mass, stiffness), trajectory,
                               args.controller, args.settle, work_dir=args.work_dir)
    return (m, "") if m is not None and code == 0 else (None, note)


def verdict(m, rms_max_m):
    ts = m["tension_smoothness"]
    ripple = [ts[w]["tension_ripple_N"]["worst"] for w in ("commanded", "true")]
    hf = [ts[w]["tension_hf_share"]["worst"] for w in ("commanded", "true")]
    rms = m["rms_position_error_m"]
    infeasible = m["tension_infeasible_cycles_after_settle"]
    ok = (not m["diverged"] and all(v is not None and v <= rms_max_m for v in rms) and infeasible == 0
          and max(ripple) <= RIPPLE_MAX_N and max(hf) <= HF_MAX)
    return ok, rms, ripple, hf, infeasible


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--config", required=True, help="rig file (YAML)")
    ap.add_argument("--trajectory", action="append", required=True, help="CSV waypoints (repeatable)")
    ap.add_argument("--runner", choices=["winchsim", "winchctl"], default="winchsim")
    ap.add_argument("--controller", default="do-nftsmc")
    ap.add_argument("--masses", default="-0.2,0,0.2", help="plant mass fractions, comma list")
    ap.add_argument("--stiffness", default="-0.45,-0.35,-0.3,-0.25,-0.15,0,0.15,0.3",
                    help="plant cable EA fractions, comma list")
    ap.add_argument("--settle", type=float, default=2.0, help="steady state from this trajectory time, s")
    ap.add_argument("--rms-max-mm", type=float, default=0.5, help="RMS position error bound per axis, mm")
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--bin-dir", default=os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "build", "bin"))
    ap.add_argument("--work-dir", default=None, help="where the per-case rig files go (default: the system's tmp)")
    args = ap.parse_args()

    rig_text = read_rig(args.config)
    masses = [m for m in floats(args.masses) if args.runner == "winchsim" or m <= 0.0]
    cases = list(itertools.product(args.trajectory, masses, floats(args.stiffness)))
    with ThreadPoolExecutor(max(1, args.jobs)) as ex:
        results = list(ex.map(lambda c: run_case(args, rig_text, *c), cases))

    print("%s %s on %s, winch plant; targets: RMS <= %g mm per axis, ripple <= %g N, HF <= %g %%, "
          "no infeasible cycle after %g s" % (args.runner, args.controller, args.config, args.rms_max_mm,
                                              RIPPLE_MAX_N, 100 * HF_MAX, args.settle))
    print("| trajectory | mass | cable EA | RMS x/y/z [mm] | infeasible | ripple cmd / true [N] | "
          "HF cmd / true [%] | |")
    print("|---|---|---|---|---|---|---|---|")
    failed = 0
    worst = {}
    for (traj, mass, ea), (m, why) in zip(cases, results):
        name = os.path.basename(traj)
        if m is None:
            failed += 1
            print("| %s | %+.0f %% | %+.0f %% | refused: %s | | | | FAIL |" % (name, 100 * mass, 100 * ea, why))
            continue
        ok, rms, ripple, hf, infeasible = verdict(m, args.rms_max_mm * 1e-3)
        failed += not ok
        w = worst.setdefault(name, [0.0, 0.0, 0.0])
        w[0] = max([w[0]] + [v * 1e3 for v in rms if v is not None])
        w[1], w[2] = max(w[1], max(ripple)), max(w[2], max(hf))
        print("| %s | %+.0f %% | %+.0f %% | %s | %d | %.3g / %.3g | %.3g / %.3g | %s |" % (
            name, 100 * mass, 100 * ea, " / ".join("%.3f" % (v * 1e3) for v in rms), infeasible, ripple[0],
            ripple[1], 100 * hf[0], 100 * hf[1], "ok" if ok else "FAIL"))
    for name, (rms, ripple, hf) in sorted(worst.items()):
        print("worst on %s: RMS %.3f mm, ripple %.3g N, HF %.3g %%" % (name, rms, ripple, 100 * hf))
    print("%d of %d cases meet the targets" % (len(cases) - failed, len(cases)))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())

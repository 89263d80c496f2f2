#!/usr/bin/python3
"""Join a firmware log from a real bus with the simulated rig's truth log.

Over a real bus the firmware logs only what it knows (`winchctl --can --log`:
references, estimates, commands), and `winchsim serve --truth-log` logs the
true state. Both carry `mono_s`, CLOCK_MONOTONIC seconds, which processes on
one host share. This script puts the true state, linearly interpolated at
each firmware period's `mono_s`, beside the firmware's row, and writes the
result in the format of `winchsim run --log` (so tools/plot_run.py plots it
and the errors mean the same). The true disturbance is not known over a real
bus: dx_N.. are nan. The true cable tensions Tt1_N.. come from the truth log
(interpolated as the state) where it has them, else they are nan.

With --settle it prints the RMS and max position error (true - reference)
over trajectory time t_s >= settle while TRACKING, per axis, in mm; with
--json it writes those figures.

Usage:
  /usr/bin/python3 tools/join_logs.py FW.csv TRUTH.csv --out JOINED.csv
      [--settle 3] [--json errors.json]
"""

import argparse
import csv
import json
import math
import sys

import numpy as np

OUT_COLUMNS = ("t_s,x_m,y_m,z_m,xd_m,yd_m,zd_m,vx_mps,vy_mps,vz_mps,vxd_mps,vyd_mps,vzd_mps,"
               "T1_N,T2_N,T3_N,T4_N,Tt1_N,Tt2_N,Tt3_N,Tt4_N,dhx_N,dhy_N,dhz_N,dx_N,dy_N,dz_N,"
               "L1_m,L2_m,L3_m,L4_m,xe_m,ye_m,ze_m").split(",")
TRUTH = ("x_m", "y_m", "z_m", "vx_mps", "vy_mps", "vz_mps")
TRUE_TENSIONS = ("Tt1_N", "Tt2_N", "Tt3_N", "Tt4_N")  # in the truth log when it has them


class JoinError(Exception):
    pass


def read_csv(path):
    try:
        with open(path, newline="") as f:
            rows = list(csv.DictReader(line for line in f if not line.startswith("#")))
    except OSError as e:
        raise JoinError(f"{path}: {e.strerror}")
    if not rows:
        raise JoinError(f"{path}: no data rows")
    return rows


def column(rows, name, path):
    if name not in rows[0]:
        raise JoinError(f"{path}: missing column {name}")
    out = np.empty(len(rows))
    for i, r in enumerate(rows):
        try:
            out[i] = float(r[name])
        except (TypeError, ValueError):
            out[i] = math.nan
    return out


def join(fw_path, truth_path):
    """Returns (columns dict of the joined log, state per row)."""
    fw = read_csv(fw_path)
    truth = read_csv(truth_path)
    t_mono = column(truth, "mono_s", truth_path)
    order = np.argsort(t_mono, kind="stable")
    t_mono = t_mono[order]
    fw_mono = column(fw, "mono_s", fw_path)
    t_s = column(fw, "t_s", fw_path)
    keep = np.isfinite(t_s) & (fw_mono >= t_mono[0]) & (fw_mono <= t_mono[-1])
    if not keep.any():
        raise JoinError(f"{fw_path} and {truth_path}: no TRACKING period of the firmware lies within the truth log "
                        f"(firmware mono_s {np.nanmin(fw_mono):.3f}..{np.nanmax(fw_mono):.3f}, "
                        f"truth {t_mono[0]:.3f}..{t_mono[-1]:.3f})")
    cols = {}
    for name in OUT_COLUMNS:
        if name in TRUTH or (name in TRUE_TENSIONS and name in truth[0]):
            cols[name] = np.interp(fw_mono[keep], t_mono, column(truth, name, truth_path)[order])
        elif name in TRUE_TENSIONS or (name.startswith("d") and name.endswith("_N") and not name.startswith("dh")):
            cols[name] = np.full(int(keep.sum()), math.nan)
        else:
            cols[name] = column(fw, name, fw_path)[keep]
    states = [r.get("state", "") for r, k in zip(fw, keep) if k]
    return cols, states


def errors(cols, states, settle_s):
    """RMS and max |true - reference| per axis [mm], TRACKING rows, t_s >= settle."""
    sel = np.array([s == "TRACKING" for s in states]) & (cols["t_s"] >= settle_s)
    if not sel.any():
        raise JoinError(f"no TRACKING rows at t_s >= {settle_s} s")
    out = {"rows": int(sel.sum()), "settle_s": settle_s}
    for a in "xyz":
        e = 1e3 * (cols[f"{a}_m"][sel] - cols[f"{a}d_m"][sel])
        out[f"rms_{a}_mm"] = float(np.sqrt(np.mean(e * e)))
        out[f"max_{a}_mm"] = float(np.max(np.abs(e)))
    return out


def write(path, cols):
    n = len(cols["t_s"])
    with open(path, "w", newline="") as f:
        f.write(",".join(OUT_COLUMNS) + "\n")
        for i in range(n):
            f.write(",".join(f"{cols[c][i]:.9g}" for c in OUT_COLUMNS) + "\n")


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("firmware_log")
    p.add_argument("truth_log")
    p.add_argument("--out", required=True, help="joined log (winchsim run format)")
    p.add_argument("--settle", type=float, help="print tracking errors over t_s >= SETTLE")
    p.add_argument("--json", help="write the tracking errors here (needs --settle)")
    a = p.parse_args(sys.argv[1:] if argv is None else argv)
    try:
        cols, states = join(a.firmware_log, a.truth_log)
        write(a.out, cols)
        print(f"{a.out}: {len(cols['t_s'])} rows")
        if a.settle is not None:
            e = errors(cols, states, a.settle)
            print("tracking error (true - reference) over t_s >= {settle_s} s, {rows} rows: "
                  "rms x {rms_x_mm:.3f} y {rms_y_mm:.3f} z {rms_z_mm:.3f} mm, "
                  "max x {max_x_mm:.3f} y {max_y_mm:.3f} z {max_z_mm:.3f} mm".format(**e))
            if a.json:
                with open(a.json, "w") as f:
                    json.dump(e, f, indent=2)
    except JoinError as e:
        print(f"join_logs.py: error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())

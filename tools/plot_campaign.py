#!/usr/bin/python3
"""Plot the fault campaign: the grab's true height through each reaction.

The campaign (ctest -L faults, tests/faults/test_fault_campaign.cpp) writes
one CSV per case when CDPR_CAMPAIGN_DIR is set: comment lines with the case
name and the detection time, then t_s,z_m,state every 10 ms. This draws
one panel per case: height over time since power-up, the detection instant
as a vertical line, and the span of each reaction state shaded.

Usage:
  CDPR_CAMPAIGN_DIR=build/campaign build/bin/faults_test_fault_campaign
  /usr/bin/python3 tools/plot_campaign.py build/campaign --out build/campaign/heights.png
"""

import argparse
import csv
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402

SHADE = {
    "FAULT_HOLD": "#fde0a6",
    "FAULT_OPEN_LOOP": "#f4b6b6",
    "LANDING": "#c8e6c9",
    "SET_DOWN": "#d1c4e9",
    "FAULT": "#e0e0e0",
}


def read_case(path):
    name, detected = os.path.basename(path), float("nan")
    rows = []
    with open(path) as f:
        lines = [line for line in f]
    for line in lines:
        if line.startswith("# detected_s="):
            detected = float(line.split("=", 1)[1])
        elif line.startswith("# "):
            name = line[2:].strip()
    reader = csv.DictReader(line for line in lines if not line.startswith("#"))
    for r in reader:
        rows.append((float(r["t_s"]), float(r["z_m"]), r["state"]))
    return name, detected, rows


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dir", help="folder of the campaign's CSV files")
    ap.add_argument("--out", required=True, help="PNG to write")
    args = ap.parse_args(argv)
    files = sorted(os.path.join(args.dir, f) for f in os.listdir(args.dir) if f.endswith(".csv"))
    if not files:
        print(f"plot_campaign: no CSV files in {args.dir} (run the campaign with CDPR_CAMPAIGN_DIR set)",
              file=sys.stderr)
        return 2
    cases = [read_case(f) for f in files]
    cols = 3
    rows = math.ceil(len(cases) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(5 * cols, 2.6 * rows), sharey=True, squeeze=False)
    for ax, (name, detected, data) in zip(axes.flat, cases):
        if not data:
            ax.set_title(f"{name} (no rows)", fontsize=9)
            continue
        t = [r[0] for r in data]
        z = [r[1] for r in data]
        start = 0
        for i in range(1, len(data) + 1):  # shade runs of one reaction state
            if i == len(data) or data[i][2] != data[start][2]:
                colour = SHADE.get(data[start][2])
                if colour:
                    ax.axvspan(t[start], t[i - 1], color=colour, lw=0)
                start = i
        ax.plot(t, z, color="#1f4e79", lw=1.2)
        if math.isfinite(detected) and detected >= 0:
            ax.axvline(detected, color="#c62828", lw=1, ls="--")
        ax.axhline(0.0, color="k", lw=0.6)
        ax.set_title(name, fontsize=9)
        ax.set_xlabel("time since power-up [s]", fontsize=8)
        ax.set_ylabel("true height z [m]", fontsize=8)
        ax.tick_params(labelsize=7)
    for ax in list(axes.flat)[len(cases):]:
        ax.axis("off")
    handles = [plt.Rectangle((0, 0), 1, 1, color=c) for c in SHADE.values()]
    fig.legend(handles + [plt.Line2D([], [], color="#c62828", ls="--")], list(SHADE) + ["fault detected"],
               loc="lower center", ncol=len(SHADE) + 1, fontsize=8)
    fig.tight_layout(rect=(0, 0.04, 1, 1))
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    fig.savefig(args.out, dpi=110)
    print(f"plot_campaign: {len(cases)} cases -> {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

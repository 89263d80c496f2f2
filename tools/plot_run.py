#!/usr/bin/python3
"""Plot a cable-driven parallel robot (CDPR) simulation log.

Reads a CSV log (one row per control period, columns found by name; extra
columns are ignored) and writes paper-style figures as PNG files:

  fig2_tracking.png        x/xd, y/yd, z/zd vs time            (paper Fig. 2)
  fig3_velocity_error.png  v - vd per axis, max |v-vd| in %     (paper Fig. 3)
  fig4_position_error.png  q - qd per axis in mm, optional
                           comparison log, zoomed steady state  (paper Fig. 4);
                           a run whose tracking ended early (a fault, cut
                           short, or before the other) is marked where and
                           why, from the log's state and fault columns
  path3d.png               3-D path: desired, actual, FK estimate
  tensions.png             T1..T4 commanded (solid) and, where the log has
                           them (Tt1_N..), the true tensions the cables carry
                           (dashed), with tension limits and the metrics'
                           smoothness figures (worst ripple and HF share)
  disturbance.png          true disturbance d vs observer estimate dh

Usage:
  /usr/bin/python3 tools/plot_run.py LOG.csv --out DIR
      [--label do-nftsmc] [--compare OTHER.csv --compare-label ftsmc]
      [--tension-min 0.1 --tension-max 1000] [--metrics metrics.json]
      [--title "paper scenario"] [--settle 5]

Requires only the standard library, numpy and matplotlib (Agg backend); run
with Debian's /usr/bin/python3.
"""

import argparse
import csv
import json
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.ticker import MaxNLocator  # noqa: E402

AXES = ("x", "y", "z")
POS = ("x_m", "y_m", "z_m")
POS_D = ("xd_m", "yd_m", "zd_m")
VEL = ("vx_mps", "vy_mps", "vz_mps")
VEL_D = ("vxd_mps", "vyd_mps", "vzd_mps")
TENSIONS = ("T1_N", "T2_N", "T3_N", "T4_N")
TENSIONS_TRUE = ("Tt1_N", "Tt2_N", "Tt3_N", "Tt4_N")
DIST_HAT = ("dhx_N", "dhy_N", "dhz_N")
DIST = ("dx_N", "dy_N", "dz_N")
LENGTHS = ("L1_m", "L2_m", "L3_m", "L4_m")
POS_FK = ("xe_m", "ye_m", "ze_m")
VEL_FK = ("vxe_mps", "vye_mps", "vze_mps")

# Columns the main log must contain (cable lengths and the FK estimate are
# used when present but are not required).
REQUIRED = ("t_s",) + POS + POS_D + VEL + VEL_D + TENSIONS + DIST_HAT + DIST
OPTIONAL = LENGTHS + POS_FK + VEL_FK + TENSIONS_TRUE
# A firmware log from a real bus (winchctl --can --log) has no true state:
# its estimates stand in for it and the true disturbance is unknown.
REQUIRED_ESTIMATE = ("t_s",) + POS_FK + VEL_FK + POS_D + VEL_D + TENSIONS \
    + DIST_HAT
# A comparison log only needs what Fig. 4 uses.
REQUIRED_COMPARE = ("t_s",) + POS + POS_D

MAX_PLOT_POINTS = 50_000
DPI = 120

# Colours: desired/reference in black, actual in a strong blue, comparison in
# orange, estimates in green -- consistent across figures.
C_ACTUAL = "#1f5fbf"
C_DESIRED = "#222222"
C_COMPARE = "#e07b00"
C_ESTIMATE = "#2a9d4b"
C_TENSION = ("#1f5fbf", "#e07b00", "#2a9d4b", "#c0392b")

STYLE = {
    "font.size": 9,
    "axes.titlesize": 10,
    "axes.labelsize": 9,
    "legend.fontsize": 8,
    "xtick.labelsize": 8,
    "ytick.labelsize": 8,
    "axes.grid": True,
    "grid.alpha": 0.35,
    "grid.linestyle": "-",
    "grid.linewidth": 0.6,
    "axes.spines.top": False,
    "axes.spines.right": False,
    "lines.linewidth": 1.3,
    "legend.framealpha": 0.9,
    "savefig.dpi": DPI,
}


class LogError(Exception):
    """A user-facing problem with an input file."""


# --------------------------------------------------------------------------
# Loading
# --------------------------------------------------------------------------

class RunEnd:
    """Where and why the plotted (TRACKING) part of a run ended.

    t_s: trajectory time of the period that left TRACKING (the row after
    the last plotted one), else of the last plotted row. From a firmware log
    (state and fault columns): next_state and fault of that row (where the
    firmware went, fault "none" when none), final_state of the log's last
    row; next_state is None when the log ends while TRACKING
    (the run was cut short). A log without states knows only t_s.
    """

    def __init__(self, t_s, next_state=None, fault=None, final_state=None,
                 has_states=False):
        self.t_s = t_s
        self.next_state = next_state
        self.fault = fault
        self.final_state = final_state
        self.has_states = has_states

    @property
    def faulted(self):
        return self.fault not in (None, "", "none")

    def short(self):
        """For a legend: 'ended at 0.250 s (tension_infeasible)'."""
        why = ""
        if self.faulted:
            why = f" ({self.fault})"
        elif self.has_states and self.next_state is None:
            why = " (log ends while TRACKING)"
        elif self.next_state:
            why = f" (\u2192 {self.next_state})"
        return f"ended at {self.t_s:.3f} s{why}"

    def long(self):
        """For an annotation and stderr: what happened, in the log's words."""
        text = f"tracking ended at t = {self.t_s:.3f} s"
        if not self.has_states:
            return text + " (the log ends there)"
        if self.next_state is None:
            return text + ": the log ends while TRACKING (run cut short)"
        if self.faulted:
            text += f": fault {self.fault} \u2192 {self.next_state}"
        else:
            text += f" \u2192 {self.next_state} (a stop, no fault)"
        if self.final_state and self.final_state != self.next_state:
            text += f"; run ended in {self.final_state}"
        return text


class Log:
    """Columns of a CSV log as float64 numpy arrays, accessed by name."""

    def __init__(self, path, cols, label, end=None):
        self.path = path
        self.cols = cols
        self.label = label
        self.end = end if end is not None else RunEnd(
            float(np.nanmax(cols["t_s"])))

    def __getitem__(self, name):
        return self.cols[name]

    def has(self, *names):
        return all(n in self.cols for n in names)

    @property
    def n(self):
        return len(self.cols["t_s"])

    def stack(self, names):
        return np.column_stack([self.cols[n] for n in names])


def _csv_lines(f):
    """The lines of a log without its leading "#" lines (winchctl's first
    line names the firmware version and the rig file's SHA-256)."""
    return (line for line in f if not line.startswith("#"))


def _comment_lines(path):
    """How many "#" lines a log starts with."""
    n = 0
    with open(path, newline="", encoding="utf-8-sig") as f:
        for line in f:
            if not line.startswith("#"):
                break
            n += 1
    return n


def _parse_rows_slow(path, idx):
    """Fallback parser tolerating blank/non-numeric cells (become NaN)."""
    rows = []
    with open(path, newline="", encoding="utf-8-sig") as f:
        reader = csv.reader(_csv_lines(f))
        next(reader, None)
        for lineno, row in enumerate(reader, start=2):
            if not row or all(not c.strip() for c in row):
                continue
            vals = []
            for i in idx:
                try:
                    vals.append(float(row[i]))
                except (IndexError, ValueError):
                    vals.append(math.nan)
            rows.append(vals)
    return np.array(rows, dtype=float).reshape(-1, len(idx))


def load_log(path, required, label):
    if not os.path.isfile(path):
        raise LogError(f"{path}: no such file")
    with open(path, newline="", encoding="utf-8-sig") as f:
        header = next(csv.reader(_csv_lines(f)), None)
    if not header or all(not h.strip() for h in header):
        raise LogError(f"{path}: file is empty (no header row)")
    names = [h.strip() for h in header]
    index = {}
    for i, name in enumerate(names):
        index.setdefault(name, i)

    missing = [c for c in required if c not in index]
    if missing:
        raise LogError(
            f"{path}: missing required column(s): {', '.join(missing)}")

    wanted = [c for c in dict.fromkeys(REQUIRED + OPTIONAL) if c in index]
    idx = [index[c] for c in wanted]
    try:
        data = np.loadtxt(path, delimiter=",", skiprows=_comment_lines(path) + 1, usecols=idx,
                          ndmin=2, dtype=float, encoding="utf-8-sig")
    except (ValueError, IndexError):
        data = _parse_rows_slow(path, idx)
    if data.size == 0 or data.shape[0] == 0:
        raise LogError(f"{path}: no data rows after the header")

    cols = {name: data[:, j].copy() for j, name in enumerate(wanted)}
    t = cols["t_s"]
    if not np.isfinite(t).any():
        raise LogError(f"{path}: column t_s has no numeric values")
    # Firmware logs have a row for every period and a state column; t_s
    # (trajectory time) is nan before TRACKING. Plot the TRACKING rows.
    keep = np.isfinite(t)
    end = None
    if "state" in index:
        states = _text_column(path, index["state"])
        faults = (_text_column(path, index["fault"]) if "fault" in index
                  else [""] * len(states))
        if len(states) == len(keep):
            keep &= np.array([s == "TRACKING" for s in states])
            if keep.any():
                end = run_end(t, keep, states, faults)
    if not keep.any():
        raise LogError(f"{path}: no TRACKING rows with a numeric t_s")
    cols = {name: c[keep] for name, c in cols.items()}
    return Log(path, cols, label, end)


def _text_column(path, i):
    """One column of every data row, as stripped text ("" where missing)."""
    with open(path, newline="", encoding="utf-8-sig") as f:
        reader = csv.reader(_csv_lines(f))
        next(reader, None)
        return [row[i].strip() if len(row) > i else ""
                for row in reader if row and any(c.strip() for c in row)]


def run_end(t, keep, states, faults):
    """The RunEnd of a firmware log: its last kept (TRACKING) row, the row
    after it and the last row."""
    last = int(np.flatnonzero(keep)[-1])
    nxt = last + 1 if last + 1 < len(states) else None
    t_end = t[nxt] if nxt is not None and np.isfinite(t[nxt]) else t[last]
    return RunEnd(float(t_end),
                  next_state=states[nxt] if nxt is not None else None,
                  fault=faults[nxt] if nxt is not None else faults[last],
                  final_state=states[-1], has_states=True)


def ended_early(logs):
    """The logs whose tracking ended early: by a fault, cut short while
    TRACKING, or more than two periods before the longest of them."""
    latest = max(lg.end.t_s for lg in logs)
    out = []
    for lg in logs:
        t = lg["t_s"]
        dt = float(np.median(np.diff(t))) if t.size > 1 else 0.0
        cut = lg.end.has_states and lg.end.next_state is None
        if lg.end.faulted or cut or lg.end.t_s < latest - 2.0 * dt:
            out.append(lg)
    return out


def is_estimate_only(path):
    """True for a firmware log without the true state (real bus)."""
    with open(path, newline="", encoding="utf-8-sig") as f:
        header = [h.strip() for h in (next(csv.reader(_csv_lines(f)), None) or [])]
    return "x_m" not in header and "xe_m" in header


def estimates_as_state(log):
    """Use the firmware's estimates in place of the true state."""
    for true, est in zip(POS + VEL, POS_FK + VEL_FK):
        log.cols[true] = log.cols[est]
    for name in DIST:
        log.cols[name] = np.full_like(log.cols["t_s"], np.nan)
    return log


def load_metrics(path):
    if path is None:
        return {}
    try:
        with open(path, encoding="utf-8") as f:
            m = json.load(f)
    except OSError as e:
        raise LogError(f"{path}: cannot read metrics file ({e.strerror})")
    except json.JSONDecodeError as e:
        raise LogError(f"{path}: invalid JSON ({e})")
    if not isinstance(m, dict):
        raise LogError(f"{path}: metrics JSON must be an object")
    return m


def _num(value):
    try:
        v = float(value)
    except (TypeError, ValueError):
        return None
    return v if math.isfinite(v) else None


# --------------------------------------------------------------------------
# Decimation
# --------------------------------------------------------------------------

def decimate(t, y, max_points=MAX_PLOT_POINTS):
    """Min/max envelope decimation: keeps spikes visible in long logs.

    Returns (t, y) unchanged when short enough, otherwise at most
    ~max_points samples containing each bucket's minimum and maximum in time
    order.
    """
    n = len(t)
    if n <= max_points:
        return t, y
    bucket = int(math.ceil(n / (max_points // 2)))
    nb = n // bucket
    head = nb * bucket
    yb = y[:head].reshape(nb, bucket)
    # nan-safe arg-min/max: replace NaN by +/-inf for the search
    base = np.arange(nb) * bucket
    finite = np.isfinite(yb)
    imin = np.argmin(np.where(finite, yb, np.inf), axis=1) + base
    imax = np.argmax(np.where(finite, yb, -np.inf), axis=1) + base
    idx = np.sort(np.concatenate([imin, imax]))
    idx = np.unique(idx)
    if head < n:
        idx = np.concatenate([idx, [n - 1]])
    return t[idx], y[idx]


def stride(n, max_points=MAX_PLOT_POINTS):
    return max(1, int(math.ceil(n / max_points)))


# --------------------------------------------------------------------------
# Helpers
# --------------------------------------------------------------------------

def _suptitle(fig, what, title):
    fig.suptitle(f"{what} \u2014 {title}" if title else what,
                 fontsize=11, fontweight="bold")


def _save(fig, outdir, name, written, bottom=0.0):
    """bottom: figure fraction kept free below the axes (a caption)."""
    path = os.path.join(outdir, name)
    fig.tight_layout(rect=(0, bottom, 1, 1))
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    written.append(path)


def _finite_absmax(a):
    a = np.abs(a[np.isfinite(a)])
    return float(a.max()) if a.size else math.nan


def _rms(a):
    a = a[np.isfinite(a)]
    return float(np.sqrt(np.mean(a * a))) if a.size else math.nan


def _time_limits(axs, *ts):
    lo = min(float(np.nanmin(t)) for t in ts)
    hi = max(float(np.nanmax(t)) for t in ts)
    if hi > lo:
        for ax in np.ravel(axs):
            ax.set_xlim(lo, hi)


def _fmt(v, unit, digits=3):
    if v is None or not math.isfinite(v):
        return "n/a"
    return f"{v:.{digits}g} {unit}"


def _headroom(ax, frac=0.32):
    """Extend the y range upwards so legends/text boxes sit above data."""
    lo, hi = ax.get_ylim()
    if hi > lo:
        ax.set_ylim(lo, hi + frac * (hi - lo))


TEXTBOX = dict(boxstyle="round,pad=0.35", facecolor="white",
               edgecolor="0.7", alpha=0.9)


# --------------------------------------------------------------------------
# Figures
# --------------------------------------------------------------------------

def fig_tracking(log, title, outdir, written):
    t = log["t_s"]
    fig, axs = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    for k, ax in enumerate(axs):
        a = AXES[k]
        ax.plot(*decimate(t, log[POS_D[k]]), color=C_DESIRED, ls="--",
                lw=1.2, label=f"${a}_d$ (desired)")
        ax.plot(*decimate(t, log[POS[k]]), color=C_ACTUAL, lw=1.3,
                label=f"${a}$ ({log.label})")
        ax.set_ylabel(f"${a}$ [m]")
        _headroom(ax, 0.22)
        ax.legend(loc="upper right", ncol=2)
        ax.yaxis.set_major_locator(MaxNLocator(5))
    axs[-1].set_xlabel("time $t$ [s]")
    _time_limits(axs, t)
    _suptitle(fig, "Position tracking", title)
    _save(fig, outdir, "fig2_tracking.png", written)


def fig_velocity_error(log, settle, title, outdir, written):
    t = log["t_s"]
    late = t >= settle
    has_late = late.sum() >= 2 and (~late).any()
    fig, axs = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    for k, ax in enumerate(axs):
        a = AXES[k]
        ev = log[VEL[k]] - log[VEL_D[k]]
        ax.plot(*decimate(t, ev), color=C_ACTUAL, lw=1.1,
                label=f"$v_{a} - v_{{{a}d}}$ ({log.label})")
        ax.axhline(0.0, color="0.4", lw=0.7)
        emax = _finite_absmax(ev)
        vpk = _finite_absmax(log[VEL_D[k]])
        lines = [f"max $|v_{a}-v_{{{a}d}}|$ = {_fmt(emax, 'm/s')}"]
        if math.isfinite(vpk) and vpk > 1e-12 and math.isfinite(emax):
            lines.append(f"= {100.0 * emax / vpk:.3g} % of peak "
                         f"$|v_{{{a}d}}|$ = {vpk:.3g} m/s")
        else:
            lines.append("(peak desired speed is zero)")
        if has_late:
            el = _finite_absmax(ev[late])
            pct = (f" ({100.0 * el / vpk:.3g} %)"
                   if math.isfinite(vpk) and vpk > 1e-12
                   and math.isfinite(el) else "")
            lines.append(f"max for $t \\geq {settle:g}$ s: "
                         f"{_fmt(el, 'm/s')}{pct}")
        _headroom(ax, 0.45 if has_late else 0.32)
        ax.text(0.01, 0.95, "\n".join(lines), transform=ax.transAxes,
                va="top", ha="left", fontsize=8, bbox=TEXTBOX)
        ax.set_ylabel(f"$e_{{v,{a}}}$ [m/s]")
        ax.legend(loc="upper right")
    axs[-1].set_xlabel("time $t$ [s]")
    _time_limits(axs, t)
    _suptitle(fig, "Velocity tracking error", title)
    _save(fig, outdir, "fig3_velocity_error.png", written)


def _pos_errors_mm(log):
    return [1000.0 * (log[POS[k]] - log[POS_D[k]]) for k in range(3)]


def fig_position_error(log, cmp_log, settle, title, outdir, written):
    logs = [log] + ([cmp_log] if cmp_log is not None else [])
    colors = [C_ACTUAL, C_COMPARE]
    errs = [_pos_errors_mm(lg) for lg in logs]

    # Two-column view (full run | zoom on t >= settle) when the transient
    # dwarfs the steady state on any axis.
    zoom = False
    for lg, e in zip(logs, errs):
        late = lg["t_s"] >= settle
        if late.sum() >= 2 and (~late).any():
            for k in range(3):
                full = _finite_absmax(e[k])
                steady = _finite_absmax(e[k][late])
                if math.isfinite(full) and (
                        not math.isfinite(steady) or steady <= 0
                        or full > 5.0 * steady):
                    zoom = True

    ncols = 2 if zoom else 1
    fig, axs = plt.subplots(3, ncols, figsize=(12 if zoom else 8, 7),
                            sharex="col", squeeze=False)
    # A run whose tracking ended early (a fault, cut short, or before the
    # other) is marked where it ended, with why: its line just stopping
    # would read as a run that was not recorded or a plotting fault.
    early = ended_early(logs)
    for k in range(3):
        a = AXES[k]
        for lg, e, c in zip(logs, errs, colors):
            t = lg["t_s"]
            late = t >= settle
            stat = ""
            if late.any():
                stat = (f"  (RMS$_{{t \\geq {settle:g}\\,s}}$ = "
                        f"{_fmt(_rms(e[k][late]), 'mm')})")
            name = lg.label
            if lg in early:
                name += f" \u2014 {lg.end.short()}"
            axs[k, 0].plot(*decimate(t, e[k]), color=c, lw=1.1,
                           label=name + ("" if zoom else stat))
            if lg in early:
                axs[k, 0].axvline(lg.end.t_s, color=c, ls=":", lw=1.2)
                axs[k, 0].plot([t[-1]], [e[k][-1]], marker="X", ms=7,
                               color=c, mec="white", mew=0.8, ls="none")
            if zoom:
                tl, el = t[late], e[k][late]
                if tl.size:
                    axs[k, 1].plot(*decimate(tl, el), color=c, lw=1.1,
                                   label=name + stat)
                else:
                    # Nothing to zoom on: the legend says why it is missing.
                    axs[k, 1].plot([], [], color=c, lw=1.1,
                                   label=f"{name}: no data at "
                                   f"$t \\geq {settle:g}$ s")
        for j, ax in enumerate(axs[k]):
            ax.axhline(0.0, color="0.4", lw=0.7)
            ax.set_ylabel(f"$e_{a} = {a} - {a}_d$ [mm]" if j == 0
                          else f"$e_{a}$ [mm]")
            _headroom(ax, 0.35 if len(logs) > 1 else 0.22)
            ax.legend(loc="upper right")
    if zoom:
        axs[0, 0].set_title("full run")
    axs[-1, 0].set_xlabel("time $t$ [s]")
    _time_limits(axs[:, 0], *[lg["t_s"] for lg in logs])
    if zoom:
        axs[0, 1].set_title(f"steady state ($t \\geq {settle:g}$ s)")
        axs[-1, 1].set_xlabel("time $t$ [s]")
        hi = max(float(np.nanmax(lg["t_s"])) for lg in logs)
        if hi > settle:
            for ax in axs[:, 1]:
                ax.set_xlim(settle, hi)
        for ax in axs[:, 0]:
            ax.axvspan(settle, hi, color="0.85", alpha=0.35, lw=0,
                       zorder=0)
    # Below the axes, as a caption: where and why each early end happened.
    for i, lg in enumerate(early):
        fig.text(0.01, 0.008 + 0.03 * (len(early) - 1 - i),
                 f"\u2715 {lg.label}: {lg.end.long()}", ha="left",
                 va="bottom", fontsize=9, color=colors[logs.index(lg)])
        print(f"plot_run.py: note: Fig. 4: {lg.path}: {lg.label}: "
              f"{lg.end.long()}", file=sys.stderr)
    what = "Position tracking error"
    if cmp_log is not None:
        what += f": {log.label} vs {cmp_log.label}"
    _suptitle(fig, what, title)
    _save(fig, outdir, "fig4_position_error.png", written,
          bottom=0.03 * len(early) + (0.01 if early else 0.0))


def fig_path3d(log, title, outdir, written):
    s = stride(log.n)
    fig = plt.figure(figsize=(7.5, 6.5))
    ax = fig.add_subplot(projection="3d")
    qd = log.stack(POS_D)[::s]
    q = log.stack(POS)[::s]
    ax.plot(qd[:, 0], qd[:, 1], qd[:, 2], color=C_DESIRED, ls="--", lw=1.2,
            label="desired")
    ax.plot(q[:, 0], q[:, 1], q[:, 2], color=C_ACTUAL, lw=1.4,
            label=f"actual ({log.label})")
    pts = [qd, q]
    if log.has(*POS_FK):
        qe = log.stack(POS_FK)[::s]
        ax.plot(qe[:, 0], qe[:, 1], qe[:, 2], color=C_ESTIMATE, lw=0.6,
                alpha=0.8, label="FK estimate")
    fin = np.isfinite(q).all(axis=1)
    if fin.any():
        i0 = np.argmax(fin)
        ax.scatter(*q[i0], color=C_ACTUAL, marker="o", s=30, label="start",
                   depthshade=False)
    allp = np.vstack(pts)
    allp = allp[np.isfinite(allp).all(axis=1)]
    if allp.size:
        span = np.ptp(allp, axis=0)
        span = np.where(span > 1e-9, span, max(span.max(), 1e-3) * 0.05)
        ax.set_box_aspect(span / span.max())
    ax.set_xlabel("$x$ [m]")
    ax.set_ylabel("$y$ [m]")
    ax.set_zlabel("$z$ [m]")
    ax.legend(loc="upper left")
    for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
        axis.set_major_locator(MaxNLocator(5))
    _suptitle(fig, "End-effector path", title)
    _save(fig, outdir, "path3d.png", written)


def smoothness_lines(metrics):
    """The metrics JSON's tension smoothness (tension_smoothness: worst
    cable's ripple and HF share, commanded and true) as lines of text;
    [] when the metrics do not have them."""
    sm = metrics.get("tension_smoothness") if metrics else None
    if not isinstance(sm, dict):
        return []
    out = []
    for key, name in (("commanded", "commanded"), ("true", "true")):
        g = sm.get(key)
        if not isinstance(g, dict):
            continue
        ripple = _num((g.get("tension_ripple_N") or {}).get("worst"))
        hf = _num((g.get("tension_hf_share") or {}).get("worst"))
        hf_text = "n/a" if hf is None else f"{100.0 * hf:.3g} %"
        out.append(f"{name}: ripple {_fmt(ripple, 'N')}, HF {hf_text} "
                   "(worst cable)")
    return out


def fig_tensions(log, tmin, tmax, title, outdir, written, metrics=None):
    t = log["t_s"]
    fig, ax = plt.subplots(figsize=(8, 4.5))
    T = log.stack(TENSIONS)
    # The true tensions (winchsim run, winchctl --sim; a joined log whose
    # truth log had none carries them as nan: not drawn).
    has_true = log.has(*TENSIONS_TRUE) and \
        bool(np.isfinite(log.stack(TENSIONS_TRUE)).any())
    for i, name in enumerate(TENSIONS):
        ax.plot(*decimate(t, T[:, i]), color=C_TENSION[i], lw=1.1,
                label=f"$T_{i + 1}$" + (" cmd" if has_true else ""))
    if has_true:
        Tt = log.stack(TENSIONS_TRUE)
        for i in range(len(TENSIONS_TRUE)):
            ax.plot(*decimate(t, Tt[:, i]), color=C_TENSION[i], lw=0.9,
                    ls="--", alpha=0.8, label=f"$T_{i + 1}$ true")
    shown = np.concatenate([T, Tt], axis=1) if has_true else T
    fin = shown[np.isfinite(shown)]
    dlo, dhi = (float(fin.min()), float(fin.max())) if fin.size else (0, 1)
    span = max(dhi - dlo, 1e-6 * max(abs(dhi), 1.0), 1e-9)
    view_lo, view_hi = dlo - 0.08 * span, dhi + 0.08 * span
    # Include limits in the view unless they are far outside the data
    # (e.g. T_max = 1000 N with tensions of a few tens of N).
    for lim in (tmin, tmax):
        if lim is not None and dlo - 1.0 * span <= lim <= dhi + 1.0 * span:
            view_lo = min(view_lo, lim - 0.05 * span)
            view_hi = max(view_hi, lim + 0.05 * span)
    view_hi += 0.3 * (view_hi - view_lo)  # headroom for legend/text box
    for lim, name in ((tmin, "min"), (tmax, "max")):
        if lim is None:
            continue
        off = ""
        if lim > view_hi:
            off = " (off-scale, above)"
        elif lim < view_lo:
            off = " (off-scale, below)"
        ax.axhline(lim, color="#c0392b" if name == "max" else "#7d3c98",
                   ls="--", lw=1.0,
                   label=f"$T_{{\\mathrm{{{name}}}}}$ = {lim:g} N{off}")
    ax.set_ylim(view_lo, view_hi)
    info = [f"range: {dlo:.4g} \u2026 {dhi:.4g} N"]
    if tmin is not None:
        info.append("samples with any $T_i < T_{\\mathrm{min}}$: "
                    f"{int((T < tmin).any(axis=1).sum())}")
    if tmax is not None:
        info.append("samples with any $T_i > T_{\\mathrm{max}}$: "
                    f"{int((T > tmax).any(axis=1).sum())}")
    info += smoothness_lines(metrics)
    ax.text(0.01, 0.97, "\n".join(info), transform=ax.transAxes, va="top",
            ha="left", fontsize=8, bbox=TEXTBOX)
    ax.set_xlabel("time $t$ [s]")
    ax.set_ylabel("cable tension [N]")
    ax.legend(loc="upper right", ncol=4 if has_true else 2)
    _time_limits(ax, t)
    what = "Cable tensions, commanded and true" if has_true \
        else "Commanded cable tensions"
    _suptitle(fig, f"{what} ({log.label})", title)
    _save(fig, outdir, "tensions.png", written)


def fig_disturbance(log, title, outdir, written):
    t = log["t_s"]
    fig, axs = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    for k, ax in enumerate(axs):
        a = AXES[k]
        d, dh = log[DIST[k]], log[DIST_HAT[k]]
        ax.plot(*decimate(t, d), color=C_DESIRED, lw=1.3,
                label=f"$d_{a}$ (true)")
        ax.plot(*decimate(t, dh), color=C_ESTIMATE, ls="--", lw=1.3,
                label=f"$\\hat d_{a}$ (observer)")
        ax.text(0.01, 0.95,
                f"RMS $|\\hat d_{a} - d_{a}|$ = {_fmt(_rms(dh - d), 'N')}",
                transform=ax.transAxes, va="top", ha="left", fontsize=8,
                bbox=TEXTBOX)
        ax.set_ylabel(f"$d_{a}$ [N]")
        _headroom(ax, 0.3)
        ax.legend(loc="upper right", ncol=2)
    axs[-1].set_xlabel("time $t$ [s]")
    _time_limits(axs, t)
    _suptitle(fig, "Disturbance and observer estimate", title)
    _save(fig, outdir, "disturbance.png", written)


# --------------------------------------------------------------------------
# CLI
# --------------------------------------------------------------------------

def parse_args(argv):
    p = argparse.ArgumentParser(
        description="Plot a CDPR simulation CSV log as paper-style PNGs.")
    p.add_argument("log", help="CSV log (one row per control period)")
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument("--label", help="label of the main log's controller "
                   "(default: metrics 'controller', else file name)")
    p.add_argument("--compare", metavar="OTHER.csv",
                   help="second log to overlay in the position-error figure")
    p.add_argument("--compare-label", help="label of the compared log "
                   "(default: its file name)")
    p.add_argument("--tension-min", type=float, help="min tension limit [N]")
    p.add_argument("--tension-max", type=float, help="max tension limit [N]")
    p.add_argument("--metrics", help="metrics JSON (controller, scenario, "
                   "plant, tension_min_limit_N, tension_max_limit_N, ...)")
    p.add_argument("--title", help="title suffix (default: metrics "
                   "'scenario')")
    p.add_argument("--settle", type=float, default=5.0,
                   help="settling time [s] for the steady-state zoom and "
                   "RMS (default: 5)")
    return p.parse_args(argv)


def _stem(path):
    return os.path.splitext(os.path.basename(path))[0]


def main(argv=None):
    args = parse_args(sys.argv[1:] if argv is None else argv)
    try:
        metrics = load_metrics(args.metrics)
        label = args.label or metrics.get("controller") or _stem(args.log)
        title = args.title
        if title is None:
            parts = [str(metrics[k]) for k in ("scenario", "plant")
                     if metrics.get(k)]
            title = ", ".join(parts) if parts else None
        tmin = args.tension_min
        if tmin is None:
            tmin = _num(metrics.get("tension_min_limit_N"))
        tmax = args.tension_max
        if tmax is None:
            tmax = _num(metrics.get("tension_max_limit_N"))

        if is_estimate_only(args.log):
            log = estimates_as_state(
                load_log(args.log, REQUIRED_ESTIMATE, str(label)))
            title = (title + ", " if title else "") + \
                "firmware estimates (no true state)"
        else:
            log = load_log(args.log, REQUIRED, str(label))
        cmp_log = None
        if args.compare:
            cmp_label = args.compare_label or _stem(args.compare)
            cmp_log = load_log(args.compare, REQUIRED_COMPARE, cmp_label)
            if cmp_log.label == log.label:
                cmp_log.label += " (compare)"
        try:
            os.makedirs(args.out, exist_ok=True)
        except OSError as e:
            raise LogError(f"{args.out}: cannot create output directory "
                           f"({e.strerror})")
    except LogError as e:
        print(f"plot_run.py: error: {e}", file=sys.stderr)
        return 2

    written = []
    with plt.rc_context(STYLE):
        fig_tracking(log, title, args.out, written)
        fig_velocity_error(log, args.settle, title, args.out, written)
        fig_position_error(log, cmp_log, args.settle, title, args.out,
                           written)
        fig_path3d(log, title, args.out, written)
        fig_tensions(log, tmin, tmax, title, args.out, written, metrics)
        fig_disturbance(log, title, args.out, written)
    for path in written:
        print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())

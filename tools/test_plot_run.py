#!/usr/bin/python3
"""Tests for tools/plot_run.py.

Run with Debian's Python (which has matplotlib):
  /usr/bin/python3 -m unittest tools/test_plot_run.py
  /usr/bin/python3 tools/test_plot_run.py
"""

import csv
import json
import math
import os
import subprocess
import sys
import tempfile
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
SCRIPT = os.path.join(HERE, "plot_run.py")
PYTHON = "/usr/bin/python3" if os.path.exists("/usr/bin/python3") \
    else sys.executable

COLUMNS = ("t_s,x_m,y_m,z_m,xd_m,yd_m,zd_m,vx_mps,vy_mps,vz_mps,"
           "vxd_mps,vyd_mps,vzd_mps,T1_N,T2_N,T3_N,T4_N,Tt1_N,Tt2_N,Tt3_N,"
           "Tt4_N,dhx_N,dhy_N,dhz_N,dx_N,dy_N,dz_N,L1_m,L2_m,L3_m,L4_m,xe_m,"
           "ye_m,ze_m").split(",")

EXPECTED_PNGS = ("fig2_tracking.png", "fig3_velocity_error.png",
                 "fig4_position_error.png", "path3d.png", "tensions.png",
                 "disturbance.png")

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"

# Anchor points of a 4-cable planar-ish frame, for plausible cable lengths.
ANCHORS = ((-2.0, -2.0, 4.0), (4.0, -2.0, 4.0), (4.0, 4.0, 4.0),
           (-2.0, 4.0, 4.0))


def synth_rows(duration=10.0, dt=0.01, err_scale=1.0, extra_col=False):
    """Paper-like sinusoid with a decaying transient and a small ripple."""
    w = 0.5 * math.pi
    n = int(round(duration / dt)) + 1
    rows = []
    for i in range(n):
        t = i * dt
        xd, yd, zd = 2 * math.sin(w * t) + 1, 2 * math.cos(w * t) + 1, \
            0.5 * math.sin(0.5 * w * t) + 1.5
        vxd, vyd, vzd = 2 * w * math.cos(w * t), -2 * w * math.sin(w * t), \
            0.25 * w * math.cos(0.5 * w * t)
        decay = math.exp(-2.0 * t)
        ripple = 2e-4 * err_scale
        ex = err_scale * 0.05 * decay + ripple * math.sin(7 * t)
        ey = -err_scale * 0.03 * decay + ripple * math.cos(5 * t)
        ez = err_scale * 0.02 * decay + ripple * math.sin(3 * t + 1)
        x, y, z = xd + ex, yd + ey, zd + ez
        dex = -2.0 * err_scale * 0.05 * decay + 7 * ripple * math.cos(7 * t)
        dey = 2.0 * err_scale * 0.03 * decay - 5 * ripple * math.sin(5 * t)
        dez = -2.0 * err_scale * 0.02 * decay + 3 * ripple * math.cos(3 * t)
        d = (2.0 * math.sin(t), 1.0 * math.cos(0.7 * t), 0.5 + 0.2 * t / 10)
        lag = 1 - math.exp(-5 * t)
        dh = tuple(v * lag for v in d)
        T = tuple(20 + 5 * math.sin(w * t + k) + 2 * k for k in range(4))
        Tt = tuple(v + 0.3 * math.sin(400 * t + k) for k, v in enumerate(T))
        L = tuple(math.dist((x, y, z), a) for a in ANCHORS)
        row = [t, x, y, z, xd, yd, zd, vxd + dex, vyd + dey, vzd + dez,
               vxd, vyd, vzd, *T, *Tt, *dh, *d, *L,
               x + 1e-4 * math.sin(11 * t), y, z - 1e-4]
        if extra_col:
            row.append("mode_a" if i % 2 else "mode_b")
        rows.append(row)
    return rows


def write_csv(path, rows, columns=COLUMNS, extra_col=False):
    header = list(columns) + (["mode"] if extra_col else [])
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(header)
        for r in rows:
            w.writerow([f"{v:.9g}" if isinstance(v, float) else v
                        for v in r])


# The metrics JSON's smoothness group (docs/metrics.md).
SMOOTHNESS = {
    "sample_rate_hz": 1000.0, "samples": 5000, "samples_over_capacity": 0,
    "commanded": {"tension_ripple_N": {"cables": [0.01, 0.02, 0.03, 0.04],
                                       "worst": 0.04},
                  "tension_hf_share": {"cables": [0.001, 0.002, 0.5, 0.004],
                                       "worst": 0.5}},
    "true": {"tension_ripple_N": {"cables": [None] * 4, "worst": None},
             "tension_hf_share": {"cables": [None] * 4, "worst": None}},
}


def run(*args):
    return subprocess.run([PYTHON, SCRIPT, *args], capture_output=True,
                          text=True, timeout=300)


class PlotRunTest(unittest.TestCase):
    def setUp(self):
        self._tmp = tempfile.TemporaryDirectory(prefix="plot_run_test_")
        self.tmp = self._tmp.name

    def tearDown(self):
        self._tmp.cleanup()

    def assert_pngs(self, outdir, stdout):
        for name in EXPECTED_PNGS:
            path = os.path.join(outdir, name)
            self.assertTrue(os.path.isfile(path), f"{name} not written")
            with open(path, "rb") as f:
                self.assertEqual(f.read(8), PNG_MAGIC, f"{name} not a PNG")
            self.assertGreater(os.path.getsize(path), 10_000,
                               f"{name} suspiciously small")
            self.assertIn(name, stdout, f"{name} not listed on stdout")

    def test_all_figures_written(self):
        log = os.path.join(self.tmp, "run.csv")
        # extra non-numeric column must be tolerated
        write_csv(log, synth_rows(extra_col=True), extra_col=True)
        metrics = os.path.join(self.tmp, "metrics.json")
        with open(metrics, "w") as f:
            json.dump({"controller": "do-nftsmc", "scenario": "paper",
                       "plant": "ideal", "rms_position_error_m": [1e-4] * 3,
                       "tension_min_limit_N": 0.1,
                       "tension_max_limit_N": 1000,
                       "tension_smoothness": SMOOTHNESS}, f)
        out = os.path.join(self.tmp, "out", "nested")
        r = run(log, "--out", out, "--metrics", metrics)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assert_pngs(out, r.stdout)

    def test_smoothness_figures_are_written_in_the_tension_plot(self):
        sys.path.insert(0, HERE)
        try:
            import plot_run
        finally:
            sys.path.pop(0)
        lines = plot_run.smoothness_lines({"tension_smoothness": SMOOTHNESS})
        self.assertEqual(lines, [
            "commanded: ripple 0.04 N, HF 50 % (worst cable)",
            "true: ripple n/a, HF n/a (worst cable)"])
        self.assertEqual(plot_run.smoothness_lines({}), [])

    def test_a_log_without_true_tensions_is_plotted(self):
        # winchsim run logs before issue 10 had no Tt1_N..
        drop = [COLUMNS.index(c) for c in ("Tt1_N", "Tt2_N", "Tt3_N",
                                           "Tt4_N")]
        cols = [c for i, c in enumerate(COLUMNS) if i not in drop]
        rows = [[v for i, v in enumerate(r) if i not in drop]
                for r in synth_rows(duration=2.0)]
        log = os.path.join(self.tmp, "old.csv")
        write_csv(log, rows, columns=cols)
        out = os.path.join(self.tmp, "out")
        r = run(log, "--out", out)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assert_pngs(out, r.stdout)

    def test_missing_column_fails(self):
        log = os.path.join(self.tmp, "bad.csv")
        cols = [c for c in COLUMNS if c != "dhy_N"]
        drop = COLUMNS.index("dhy_N")
        rows = [r[:drop] + r[drop + 1:] for r in synth_rows(duration=1.0)]
        write_csv(log, rows, columns=cols)
        out = os.path.join(self.tmp, "out")
        r = run(log, "--out", out)
        self.assertNotEqual(r.returncode, 0)
        self.assertIn("dhy_N", r.stderr)
        self.assertIn("missing", r.stderr)

    def test_empty_log_fails(self):
        log = os.path.join(self.tmp, "empty.csv")
        write_csv(log, [])
        r = run(log, "--out", os.path.join(self.tmp, "out"))
        self.assertNotEqual(r.returncode, 0)
        self.assertIn("no data rows", r.stderr)
        open(log, "w").close()
        r = run(log, "--out", os.path.join(self.tmp, "out"))
        self.assertNotEqual(r.returncode, 0)
        self.assertIn("empty", r.stderr)

    def test_compare(self):
        log = os.path.join(self.tmp, "prop.csv")
        other = os.path.join(self.tmp, "ftsmc.csv")
        write_csv(log, synth_rows())
        write_csv(other, synth_rows(err_scale=3.0))
        out = os.path.join(self.tmp, "out")
        r = run(log, "--out", out, "--label", "do-nftsmc", "--compare",
                other, "--compare-label", "ftsmc", "--tension-min", "0.1",
                "--tension-max", "1000", "--title", "paper scenario",
                "--settle", "3")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assert_pngs(out, r.stdout)

    def test_rows_before_tracking_are_skipped(self):
        # winchctl logs every period; t_s is nan before TRACKING.
        log = os.path.join(self.tmp, "fw_sim.csv")
        rows = synth_rows(duration=2.0)
        boot = [["nan"] + [1e6] * (len(COLUMNS) - 1) for _ in range(50)]
        write_csv(log, boot + rows)
        out = os.path.join(self.tmp, "out")
        r = run(log, "--out", out)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assert_pngs(out, r.stdout)

    def test_only_tracking_rows_are_plotted_when_the_log_has_states(self):
        # Rows of other states (HOLDING after the trajectory) are left out:
        # with them the figures would show a stop, not the tracking.
        log = os.path.join(self.tmp, "states.csv")
        rows = synth_rows(duration=2.0)
        holding = [[r[0] + 2.0] + [1e6] * (len(COLUMNS) - 1) for r in rows[:20]]
        write_csv(log, [r + ["TRACKING"] for r in rows] +
                  [r + ["HOLDING"] for r in holding],
                  columns=list(COLUMNS) + ["state"])
        out = os.path.join(self.tmp, "out")
        r = run(log, "--out", out)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assert_pngs(out, r.stdout)
        only_holding = os.path.join(self.tmp, "holding.csv")
        write_csv(only_holding, [r + ["HOLDING"] for r in holding],
                  columns=list(COLUMNS) + ["state"])
        r = run(only_holding, "--out", out)
        self.assertNotEqual(r.returncode, 0)
        self.assertIn("no TRACKING rows", r.stderr)

    def test_estimate_only_firmware_log_is_plotted(self):
        # A real-bus firmware log: no true state, the estimates stand in.
        est = ("t_s,xe_m,ye_m,ze_m,vxe_mps,vye_mps,vze_mps,xd_m,yd_m,zd_m,"
               "vxd_mps,vyd_mps,vzd_mps,T1_N,T2_N,T3_N,T4_N,dhx_N,dhy_N,"
               "dhz_N").split(",")
        pick = [COLUMNS.index(c) for c in
                ("t_s", "x_m", "y_m", "z_m", "vx_mps", "vy_mps", "vz_mps")]
        pick += [COLUMNS.index(c) for c in est[7:]]
        rows = [[r[i] for i in pick] for r in synth_rows(duration=2.0)]
        log = os.path.join(self.tmp, "fw_can.csv")
        write_csv(log, rows, columns=est)
        out = os.path.join(self.tmp, "out")
        r = run(log, "--out", out)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assert_pngs(out, r.stdout)

    def write_fw_log(self, name, rows, states, faults):
        path = os.path.join(self.tmp, name)
        write_csv(path, [r + [s, f] for r, s, f in zip(rows, states, faults)],
                  columns=list(COLUMNS) + ["state", "fault"])
        return path

    def complete_log(self, name, rows):
        """A run that tracked to its end and stopped: HOLDING after."""
        states = ["TRACKING"] * (len(rows) - 20) + ["HOLDING"] * 20
        return self.write_fw_log(name, rows, states, ["none"] * len(rows))

    def faulted_ftsmc_log(self, rows):
        """The FTSMC run of winchctl --plots on the paper scenario: tension
        infeasible longer than 0.25 s, a fault landing, FAULT."""
        states, faults = [], []
        for r in rows:
            t = r[0]
            states.append("TRACKING" if t < 0.245 else
                          "FAULT_HOLD" if t < 9.0 else "FAULT")
            faults.append("none" if t < 0.245 else "tension_infeasible")
        return self.write_fw_log("ftsmc_log.csv", rows, states, faults)

    def fig4_texts(self, main, other, settle=5.0):
        """Legend entries and captions of Fig. 4, drawn in this process."""
        sys.path.insert(0, HERE)
        try:
            import plot_run
        finally:
            sys.path.pop(0)
        captured = []
        save = plot_run._save
        plot_run._save = lambda fig, *a, **k: (
            captured.append([t.get_text() for t in fig.texts] +
                            [t.get_text() for ax in fig.axes
                             if ax.get_legend()
                             for t in ax.get_legend().get_texts()]),
            save(fig, *a, **k))
        try:
            logs = [plot_run.load_log(p, plot_run.REQUIRED_COMPARE, label)
                    for p, label in ((main, "do-nftsmc"), (other, "ftsmc"))]
            plot_run.fig_position_error(logs[0], logs[1], settle, "paper",
                                        self.tmp, [])
        finally:
            plot_run._save = save
        return captured[0]

    def test_a_compared_run_that_ended_on_a_fault_is_marked_where_and_why(self):
        main = self.complete_log("log.csv", synth_rows(duration=10.0,
                                                       dt=0.005))
        other = self.faulted_ftsmc_log(synth_rows(duration=10.0, dt=0.005,
                                                  err_scale=3.0))
        texts = self.fig4_texts(main, other)
        self.assertTrue(any("ftsmc \u2014 ended at 0.245 s "
                            "(tension_infeasible)" in t for t in texts), texts)
        caption = [t for t in texts if t.startswith("\u2715 ftsmc")]
        self.assertEqual(len(caption), 1, texts)
        self.assertIn("tracking ended at t = 0.245 s: fault tension_infeasible"
                      " \u2192 FAULT_HOLD; run ended in FAULT", caption[0])
        # The steady-state zoom says why ftsmc has no line there.
        self.assertTrue(any("no data at" in t for t in texts), texts)
        self.assertFalse(any("do-nftsmc \u2014" in t for t in texts), texts)
        # And the script run as winchctl runs it says so on stderr.
        out = os.path.join(self.tmp, "out")
        r = run(main, "--out", out, "--compare", other,
                "--compare-label", "ftsmc")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assert_pngs(out, r.stdout)
        self.assertIn("ftsmc: tracking ended at t = 0.245 s: fault "
                      "tension_infeasible", r.stderr)

    def test_runs_that_both_complete_are_not_marked(self):
        main = self.complete_log("a.csv", synth_rows(duration=6.0, dt=0.005))
        other = self.complete_log("b.csv", synth_rows(duration=6.0, dt=0.005,
                                                      err_scale=3.0))
        texts = self.fig4_texts(main, other)
        self.assertFalse(any("ended" in t for t in texts), texts)

    def test_a_run_stopped_before_the_other_or_cut_short_is_marked(self):
        rows = synth_rows(duration=6.0, dt=0.005)
        main = self.complete_log("a.csv", rows)
        # A stop request at 3 s: HOLDING, no fault, 3 s before the other.
        stopped = self.write_fw_log(
            "b.csv", rows, ["TRACKING" if r[0] < 3.0 else "HOLDING"
                            for r in rows], ["none"] * len(rows))
        texts = self.fig4_texts(main, stopped)
        self.assertTrue(any("ftsmc \u2014 ended at 3.000 s (\u2192 HOLDING)"
                            in t for t in texts), texts)
        # A log whose last row is TRACKING: the run was cut short there.
        cut = self.write_fw_log("c.csv", rows[:200], ["TRACKING"] * 200,
                                ["none"] * 200)
        texts = self.fig4_texts(main, cut)
        self.assertTrue(any("log ends while TRACKING" in t for t in texts),
                        texts)
        self.assertFalse(any("do-nftsmc \u2014" in t for t in texts), texts)

    def test_large_log_decimated(self):
        # 60k rows > 50k decimation threshold
        log = os.path.join(self.tmp, "big.csv")
        write_csv(log, synth_rows(duration=60.0, dt=0.001))
        out = os.path.join(self.tmp, "out")
        r = run(log, "--out", out)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assert_pngs(out, r.stdout)


if __name__ == "__main__":
    unittest.main()

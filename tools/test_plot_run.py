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
           "vxd_mps,vyd_mps,vzd_mps,T1_N,T2_N,T3_N,T4_N,dhx_N,dhy_N,dhz_N,"
           "dx_N,dy_N,dz_N,L1_m,L2_m,L3_m,L4_m,xe_m,ye_m,ze_m").split(",")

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
        L = tuple(math.dist((x, y, z), a) for a in ANCHORS)
        row = [t, x, y, z, xd, yd, zd, vxd + dex, vyd + dey, vzd + dez,
               vxd, vyd, vzd, *T, *dh, *d, *L,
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
                       "tension_max_limit_N": 1000}, f)
        out = os.path.join(self.tmp, "out", "nested")
        r = run(log, "--out", out, "--metrics", metrics)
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

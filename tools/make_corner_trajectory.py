#!/usr/bin/env python3
"""Writes a trajectory CSV that visits the eight corners of a rig's workspace
box as close to its speed and acceleration limits as the firmware's
pre-motion checks accept (config/trajectories/realistic_corners.csv).

From home to a top corner, round the top face; at each top corner down
the vertical edge to the bottom corner and back up; back home. Every leg is rest to rest along
a straight line with a smooth speed profile: the acceleration rises and falls
as sin^2 (no jerk step at its ends) to at most `accel_fraction` of
max_accel_mps2, then the speed cruises at `speed_fraction` of max_speed_mps
(legs too short to reach it peak lower). The rows sample the profile every
`step_s`; the firmware's clamped cubic spline through them reproduces it to
micrometres and its acceleration to a few per cent. Standard library only:

  tools/make_corner_trajectory.py --inset 0.05 --speed-fraction 0.95 \
      --accel-fraction 0.95 --up-speed-fraction 0.75 \
      > config/trajectories/realistic_corners.csv

The fractions shipped are the highest the checks accept (winchctl --sim
refuses a trajectory with exit code 2 before any motion); docs/results.md
states the margin.
"""
import argparse
import math
import sys

# config/realistic.yaml
WORKSPACE_MIN = (-1.2, -0.8, 0.3)
WORKSPACE_MAX = (1.2, 0.8, 2.2)
HOME = (0.0, 0.0, 1.0)
MAX_SPEED = 1.5
MAX_ACCEL = 2.0


def leg_profile(distance, v_max, a_max):
    """Time to travel `distance` from rest to rest, and s(t) along it.

    Acceleration phase of length ta: a(t) = A sin^2(pi t / ta), mean A / 2,
    reaching v = A ta / 2. A short leg scales the peak speed down so that the
    two phases meet."""
    ta = 2.0 * v_max / a_max
    d_acc = v_max * ta / 2.0  # distance covered while accelerating
    if 2.0 * d_acc > distance:  # no cruise: lower the peak speed, same accel
        v_max = math.sqrt(distance * a_max / 2.0)
        ta = 2.0 * v_max / a_max
        d_acc = distance / 2.0
    tc = (distance - 2.0 * d_acc) / v_max
    total = 2.0 * ta + tc
    amp = a_max

    def s_acc(t):  # integral of integral of A sin^2(pi t / ta)
        w = math.pi / ta
        return amp * (t * t / 4.0 - (1.0 - math.cos(2.0 * w * t)) / (8.0 * w * w))

    def s(t):
        if t <= 0.0:
            return 0.0
        if t < ta:
            return s_acc(t)
        if t < ta + tc:
            return d_acc + v_max * (t - ta)
        if t < total:
            return distance - s_acc(total - t)
        return distance

    return total, s, v_max


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--inset", type=float, default=0.05, help="corners this far inside the workspace box, m")
    ap.add_argument("--speed-fraction", type=float, default=0.95)
    ap.add_argument("--accel-fraction", type=float, default=0.95)
    ap.add_argument("--bottom-inset", type=float, default=None,
                    help="bottom face this far above the workspace floor, m (default: --inset)")
    ap.add_argument("--up-speed-fraction", type=float, default=None,
                    help="peak speed of the legs that rise, as a fraction of max_speed_mps (default: --speed-fraction):"
                    " a fault stop (safety.fault_stop_decel_mps2) from a fast rise would need the cables to push")
    ap.add_argument("--dwell", type=float, default=0.5, help="rest at each corner, s")
    ap.add_argument("--step", type=float, default=0.02, help="row spacing, s")
    args = ap.parse_args()

    lo = [m + args.inset for m in WORKSPACE_MIN]
    if args.bottom_inset is not None:
        lo[2] = WORKSPACE_MIN[2] + args.bottom_inset
    hi = [m - args.inset for m in WORKSPACE_MAX]
    # Round the top face; at each top corner down the vertical edge to the
    # bottom corner and back up. A bottom corner is left only upwards: a
    # stop from a horizontal move leaving it would need the far cables below
    # T_min (the pre-motion stop check refuses it).
    top = [(lo[0], lo[1]), (hi[0], lo[1]), (hi[0], hi[1]), (lo[0], hi[1])]
    points = [HOME]
    for x, y in top:
        points += [(x, y, hi[2]), (x, y, lo[2]), (x, y, hi[2])]
    points += [HOME]
    v_max = args.speed_fraction * MAX_SPEED
    a_max = args.accel_fraction * MAX_ACCEL

    rows = []  # (t, x, y, z)
    t0 = 0.0
    peaks = []
    for a, b in zip(points[:-1], points[1:]):
        d = math.dist(a, b)
        rises = b[2] > a[2] + 1e-9
        v_leg = args.up_speed_fraction * MAX_SPEED if rises and args.up_speed_fraction is not None else v_max
        total, s, v_peak = leg_profile(d, v_leg, a_max)
        peaks.append(v_peak)
        # Every row time a multiple of the step (exact in the CSV's decimals):
        # the leg is stretched to a whole number of steps (slightly slower).
        n = max(1, math.ceil(total / args.step - 1e-9))
        for k in range(n):
            f = s(k * total / n) / d
            rows.append((t0 + k * args.step, *(a[i] + f * (b[i] - a[i]) for i in range(3))))
        t0 += n * args.step
        n_dwell = max(1, round(args.dwell / args.step))  # rest at b
        for k in range(n_dwell):
            rows.append((t0 + k * args.step, *b))
        t0 += n_dwell * args.step
    rows.append((t0, *points[-1]))

    out = sys.stdout
    up = args.up_speed_fraction if args.up_speed_fraction is not None else args.speed_fraction
    out.write("# The eight corners of config/realistic.yaml's workspace (x in [-1.2, 1.2], y in [-0.8, 0.8],\n")
    out.write(f"# z in [0.3, 2.2] m), {args.inset:g} m inside it: home, round the top face, down and up each vertical\n")
    out.write(f"# edge, home; rest to rest, {args.dwell:g} s at each corner, {t0:.2f} s. Peak speed "
              f"{100 * args.speed_fraction:g} % of max_speed_mps (1.5 m/s),\n")
    out.write(f"# {100 * up:g} % on the legs that rise (a fault stop from a faster rise needs a cable below T_min),"
              f" peak\n")
    out.write(f"# acceleration {100 * args.accel_fraction:g} % of max_accel_mps2 (2 m/s^2): the highest the pre-motion "
              f"checks accept.\n")
    out.write(f"# Written by tools/make_corner_trajectory.py --inset {args.inset:g} --speed-fraction "
              f"{args.speed_fraction:g} --accel-fraction {args.accel_fraction:g} --up-speed-fraction {up:g}\n")
    out.write("t_s,x_m,y_m,z_m\n")
    for r in rows:
        out.write(f"{r[0]:.2f},{r[1]:.9f},{r[2]:.9f},{r[3]:.9f}\n")
    print(f"{len(rows)} rows, {t0:.2f} s, peak speeds per leg " + ", ".join(f"{v:.3f}" for v in peaks),
          file=sys.stderr)


if __name__ == "__main__":
    main()

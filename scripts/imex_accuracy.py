#!/usr/bin/env python3
"""Error of a cdpm_dyn trajectory against a reference trajectory of the same case, in units of
the reference's vibration amplitude (issue 15's measure).

    scripts/imex_accuracy.py REF_DIR RUN_DIR [RUN_DIR ...]

Pose: max |position difference| (mm) and max |Euler-angle difference| (mrad) over the record, and
both in % of the reference's vibration amplitude about its static pose (vib_trans, vib_rot columns:
the largest deviation from the discretised system's equilibrium at the same lengths). Tensions (the
twelve end tensions T1.., P1..): max |difference| (N), in % of the tensions' vibration amplitude:
the largest deviation of the reference tension from its own 1 s centred moving average (the slow
quasi-static change along the path is not vibration). Standard library only.
"""
import csv
import json
import os
import sys


def load(d):
    with open(os.path.join(d, "trajectory.csv")) as f:
        rows = list(csv.DictReader(f))
    cols = {k: [float(r[k]) for r in rows] for k in rows[0]}
    summary = {}
    p = os.path.join(d, "summary.json")
    if os.path.exists(p):
        with open(p) as f:
            summary = json.load(f)
    return cols, summary


def moving_average(x, half):
    n = len(x)
    pre = [0.0]
    for v in x:
        pre.append(pre[-1] + v)
    out = []
    for i in range(n):
        a, b = max(0, i - half), min(n, i + half + 1)
        out.append((pre[b] - pre[a]) / (b - a))
    return out


def compare(ref, run):
    t = ref["t"]
    n = min(len(t), len(run["t"]))
    dt = t[1] - t[0]
    tension_cols = [k for k in ref if (k[0] in "TP") and k[1:].isdigit()]
    vib_t = max(ref["vib_trans"][:n])
    vib_r = max(ref["vib_rot"][:n])
    dp = max(sum((ref[k][i] - run[k][i]) ** 2 for k in ("x", "y", "z")) ** 0.5 for i in range(n))
    dr = max(max(abs(ref[k][i] - run[k][i]) for k in ("alpha", "beta", "gamma")) for i in range(n))
    half = max(1, int(round(0.5 / dt)))
    amp_T = 0.0
    dT = 0.0
    for k in tension_cols:
        avg = moving_average(ref[k][:n], half)
        amp_T = max(amp_T, max(abs(a - b) for a, b in zip(ref[k][:n], avg)))
        dT = max(dT, max(abs(ref[k][i] - run[k][i]) for i in range(n)))
    return dict(pose_mm=1e3 * dp, pose_pct=100 * dp / vib_t, rot_mrad=1e3 * dr, rot_pct=100 * dr / vib_r,
                tension_N=dT, tension_pct=100 * dT / amp_T, vib_mm=1e3 * vib_t, vib_mrad=1e3 * vib_r,
                tension_amp_N=amp_T)


def main():
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    ref, _ = load(sys.argv[1])
    for d in sys.argv[2:]:
        run, s = load(d)
        c = compare(ref, run)
        print(f"{d}: pose {c['pose_mm']:.4f} mm ({c['pose_pct']:.2f} % of {c['vib_mm']:.3f} mm), "
              f"rotation {c['rot_mrad']:.4f} mrad ({c['rot_pct']:.2f} % of {c['vib_mrad']:.3f} mrad), "
              f"tensions {c['tension_N']:.3f} N ({c['tension_pct']:.2f} % of {c['tension_amp_N']:.2f} N)")


if __name__ == "__main__":
    main()

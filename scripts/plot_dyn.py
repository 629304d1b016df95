#!/usr/bin/env python3
"""Plots of a cdpm_dyn run: pose and vibration against time, cable tensions, cable profiles.

    /usr/bin/python3 scripts/plot_dyn.py OUT_DIR [--title TEXT]

Reads OUT_DIR/trajectory.csv (and OUT_DIR/profiles.csv when present) and writes
OUT_DIR/pose.png, OUT_DIR/tensions.png and OUT_DIR/profiles.png. Needs matplotlib (Debian:
python3-matplotlib, which scripts/install_deps.sh installs); on a machine whose `python3` on PATH
is another interpreter, run it with /usr/bin/python3.
"""
import argparse
import csv
import math
import os
import sys

try:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError:
    sys.exit("plot_dyn.py: matplotlib is missing (apt-get install python3-matplotlib; run with /usr/bin/python3)")


def read_csv(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    header, data = rows[0], rows[1:]
    cols = {h: [] for h in header}
    for r in data:
        for h, v in zip(header, r):
            cols[h].append(float(v) if v != "" else math.nan)
    return header, cols


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out_dir")
    ap.add_argument("--title", default="")
    a = ap.parse_args()
    header, c = read_csv(os.path.join(a.out_dir, "trajectory.csv"))
    t = c["t"]
    rigid = "alpha" in c
    ncab = sum(1 for h in header if h.startswith("T") and h[1:].isdigit())

    rows = 3 if rigid else 2
    fig, ax = plt.subplots(rows, 1, figsize=(9, 2.8 * rows), sharex=True)
    for k in ("x", "y", "z"):
        x0 = c[k][0]
        ax[0].plot(t, [v - x0 for v in c[k]], label=k + " - %.3f" % x0)
        ax[0].plot(t, [v - x0 for v in c[k + "_static"]], "--", color="gray", lw=0.8)
    ax[0].set_ylabel("displacement [m]")
    ax[0].legend(loc="best", fontsize=8)
    ax[0].set_title((a.title + ": " if a.title else "") + "pose (dashed: static pose along the path)")
    k = 1
    if rigid:
        for e in ("alpha", "beta", "gamma"):
            ax[1].plot(t, [v - s for v, s in zip(c[e], c[e + "_static"])], label="d" + e)
        ax[1].set_ylabel("angle - static [rad]")
        ax[1].legend(loc="best", fontsize=8)
        k = 2
    ax[k].plot(t, [1e3 * v for v in c["vib_trans"]], label="translation [mm]")
    if rigid:
        ax[k].plot(t, [1e3 * v for v in c["vib_rot"]], label="rotation [mrad]")
    ax[k].set_ylabel("vibration")
    ax[k].set_xlabel("t [s]")
    ax[k].legend(loc="best", fontsize=8)
    fig.tight_layout()
    fig.savefig(os.path.join(a.out_dir, "pose.png"), dpi=110)

    fig, ax = plt.subplots(figsize=(9, 4))
    for j in range(1, ncab + 1):
        (line,) = ax.plot(t, c["T%d" % j], label="T%d (anchor)" % j)
        ax.plot(t, c["P%d" % j], "--", color=line.get_color(), lw=0.8)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("tension [N]")
    ax.set_title("cable tensions (solid: anchor end, dashed: attachment end)")
    ax.legend(loc="best", fontsize=8, ncol=2)
    fig.tight_layout()
    fig.savefig(os.path.join(a.out_dir, "tensions.png"), dpi=110)

    prof = os.path.join(a.out_dir, "profiles.csv")
    if os.path.exists(prof):
        _, p = read_csv(prof)
        times = sorted(set(p["t"]))
        fig, ax = plt.subplots(figsize=(9, 5))
        cmap = plt.get_cmap("viridis")
        planar = max(p["z"]) - min(p["z"]) < 1e-9
        for n, tt in enumerate(times):
            for j in sorted(set(p["cable"])):
                sel = [k for k, (ti, cj) in enumerate(zip(p["t"], p["cable"])) if ti == tt and cj == j]
                if planar:
                    xs = [p["x"][k] for k in sel]
                    ys = [p["y"][k] for k in sel]
                else:  # side view of each cable: horizontal distance from its anchor against height
                    k0 = sel[0]
                    xs = [math.hypot(p["x"][k] - p["x"][k0], p["y"][k] - p["y"][k0]) for k in sel]
                    ys = [p["z"][k] for k in sel]
                ax.plot(xs, ys, "-", color=cmap(n / max(1, len(times) - 1)), lw=0.8,
                        label="t = %.2f s" % tt if j == 1 else None)
        ax.set_xlabel("x [m]" if planar else "horizontal distance from the anchor [m]")
        ax.set_ylabel("y [m]" if planar else "z [m]")
        if planar:
            ax.set_aspect("equal", adjustable="datalim")
        ax.set_title("cable profiles (cf. Du et al. Fig. 8)")
        if len(times) <= 12:
            ax.legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(os.path.join(a.out_dir, "profiles.png"), dpi=110)
    print("plot_dyn.py: wrote pose.png, tensions.png%s in %s" % (", profiles.png" if os.path.exists(prof) else "", a.out_dir))


if __name__ == "__main__":
    main()

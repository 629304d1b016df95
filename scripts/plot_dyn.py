#!/usr/bin/env python3
"""Plots of a cdpm_dyn run: pose and vibration against time, cable tensions, cable profiles.

    /usr/bin/python3 scripts/plot_dyn.py OUT_DIR [--title TEXT] [--instants K]

Reads OUT_DIR/trajectory.csv (and OUT_DIR/profiles.csv when present, cdpm_dyn --profiles-every)
and writes OUT_DIR/pose.png, OUT_DIR/tensions.png and OUT_DIR/profiles.png: one panel per cable,
its deviation from the chord in mm at K instants (at true scale a sagging cable looks straight).
Needs matplotlib (Debian: python3-matplotlib, which scripts/install_deps.sh installs); on a
machine whose `python3` on PATH is another interpreter, run it with /usr/bin/python3.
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


def chord_deviation(pts, up):
    """Deviation of a cable's nodes from its chord (node 0 to the last node).

    Returns (s, d, w): s the position along the chord from node 0 [m], d the deviation
    perpendicular to the chord in the chord's vertical plane (positive up, so sag is negative)
    and w the out-of-plane deviation [m]. `up` is the world's vertical (opposite to gravity).
    """
    a, b = pts[0], pts[-1]
    c = [bi - ai for ai, bi in zip(a, b)]
    cl = math.sqrt(sum(v * v for v in c))
    u = [v / cl for v in c]
    # the chord's vertical plane: the up direction without its component along the chord
    dot = sum(ui * vi for ui, vi in zip(u, up))
    n = [vi - dot * ui for ui, vi in zip(u, up)]
    nl = math.sqrt(sum(v * v for v in n))
    if nl < 1e-9:  # a vertical chord: no vertical plane, use any perpendicular
        n = [1.0, 0.0, 0.0] if abs(u[0]) < 0.9 else [0.0, 1.0, 0.0]
        dot = sum(ui * vi for ui, vi in zip(u, n))
        n = [vi - dot * ui for ui, vi in zip(u, n)]
        nl = math.sqrt(sum(v * v for v in n))
    n = [v / nl for v in n]
    m = [u[1] * n[2] - u[2] * n[1], u[2] * n[0] - u[0] * n[2], u[0] * n[1] - u[1] * n[0]]
    s, d, w = [], [], []
    for q in pts:
        r = [qi - ai for ai, qi in zip(a, q)]
        s.append(sum(ri * ui for ri, ui in zip(r, u)))
        d.append(sum(ri * ni for ri, ni in zip(r, n)))
        w.append(sum(ri * mi for ri, mi in zip(r, m)))
    return s, d, w


def plot_profiles(p, title, path, instants):
    """One panel per cable: the deviation from the chord, in mm, at a few instants.

    At true scale a 0.1 m sag on a 25 m cable is a straight line; what matters (cf. Du et al.
    Fig. 8) is the shape relative to the chord and how it changes during the motion.
    """
    times = sorted(set(p["t"]))
    if len(times) > instants:
        times = [times[round(k * (len(times) - 1) / (instants - 1))] for k in range(instants)]
    cables = sorted(set(int(j) for j in p["cable"]))
    planar = max(p["z"]) - min(p["z"]) < 1e-9
    up = [0.0, 1.0, 0.0] if planar else [0.0, 0.0, 1.0]  # the planar cases hang along -y
    rows_of = {}
    for k, (ti, cj) in enumerate(zip(p["t"], p["cable"])):
        rows_of.setdefault((ti, int(cj)), []).append(k)
    ncol = min(3, len(cables))
    nrow = (len(cables) + ncol - 1) // ncol
    fig, axes = plt.subplots(nrow, ncol, figsize=(4.2 * ncol, 3.0 * nrow + 0.6), squeeze=False)
    cmap = plt.get_cmap("viridis")
    for idx, j in enumerate(cables):
        ax = axes[idx // ncol][idx % ncol]
        worst_w = 0.0
        for n, tt in enumerate(times):
            sel = sorted(rows_of.get((tt, j), []), key=lambda k: p["node"][k])
            if len(sel) < 2:
                continue
            pts = [(p["x"][k], p["y"][k], p["z"][k]) for k in sel]
            s, d, w = chord_deviation(pts, up)
            worst_w = max(worst_w, max(abs(v) for v in w))
            ax.plot(s, [1e3 * v for v in d], "-", color=cmap(n / max(1, len(times) - 1)), lw=1.0,
                    marker=".", ms=2.5, label="t = %.2f s" % tt)
        ax.axhline(0.0, color="gray", lw=0.6)
        ax.set_title("cable %d (out of plane: max %.1f mm)" % (j, 1e3 * worst_w), fontsize=9)
        ax.tick_params(labelsize=8)
        if idx % ncol == 0:
            ax.set_ylabel("deviation from chord [mm]", fontsize=8)
        if idx // ncol == nrow - 1 or idx + ncol >= len(cables):
            ax.set_xlabel("along the chord from the anchor (node 0) [m]", fontsize=8)
    for idx in range(len(cables), nrow * ncol):
        axes[idx // ncol][idx % ncol].axis("off")
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=min(len(labels), 6), fontsize=8)
    fig.suptitle((title + ": " if title else "") + "cable profiles as deviation from the chord, in the chord's "
                 "vertical plane (+ up; cf. Du et al. Fig. 8)", fontsize=10)
    fig.tight_layout(rect=(0, 0.06, 1, 0.95))
    fig.savefig(path, dpi=110)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out_dir")
    ap.add_argument("--title", default="")
    ap.add_argument("--instants", type=int, default=6,
                    help="how many of the profile samples to draw (evenly spread; default 6)")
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
        plot_profiles(p, a.title, os.path.join(a.out_dir, "profiles.png"), a.instants)
    print("plot_dyn.py: wrote pose.png, tensions.png%s in %s" % (", profiles.png" if os.path.exists(prof) else "", a.out_dir))


if __name__ == "__main__":
    main()

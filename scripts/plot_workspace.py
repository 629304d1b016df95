#!/usr/bin/env python3
"""Plots of a cdpm_workspace output directory (docs/tools.md, cdpm_workspace).

  /usr/bin/python3 scripts/plot_workspace.py OUT_DIR [--eta0 3.0] [--format png]

Writes into OUT_DIR:
  workspace_map.<fmt>   the nominal design's samples seen from above, coloured by eta, one
                        panel per cable model; samples failing the criteria are ringed red
  eta_vs_radius.<fmt>   Yao Fig. 6(b): max eta over the samples within a horizontal radius r of
                        the region's axis, against r, per model
  sweep_<param>.<fmt>   Yao Fig. 6(a)/(c) and Table VI: max eta and the criteria radius (every
                        sample closer to the axis meets the criteria) against each swept
                        parameter, the others at the case's values, per model

Needs matplotlib and numpy (Debian: python3-matplotlib, run with /usr/bin/python3 when the
python3 on PATH is another interpreter).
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

LABEL = {
    "diameter": "tower circle diameter D [m]",
    "height": "tower height h [m]",
    "cable_diameter": "cable diameter d [mm]",
    "mass": "end-effector mass [kg]",
}


def read_csv(path):
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    return rows


def number(s):
    return float(s) if s not in ("", None) else math.nan


def read_poses(path):
    rows = read_csv(path)
    cols = {k: np.array([number(r[k]) for r in rows]) for k in rows[0].keys()} if rows else {}
    return cols


def plot_map(out, summary, models, fmt):
    n = len(models)
    fig, axes = plt.subplots(1, n, figsize=(4.8 * n, 4.4), squeeze=False)
    eta_all = []
    data = []
    for m in models:
        p = read_poses(os.path.join(out, f"poses_{m}.csv"))
        data.append(p)
        ok = (p["status"] == 0) & np.isfinite(p["eta"])
        eta_all.extend(p["eta"][ok].tolist())
    if not eta_all:
        return None
    vmin, vmax = 1.0, max(eta_all)
    for ax, m, p in zip(axes[0], models, data):
        ok = (p["status"] == 0) & np.isfinite(p["eta"])
        sc = ax.scatter(p["x"][ok], p["y"][ok], c=p["eta"][ok], s=3, cmap="viridis", vmin=vmin, vmax=vmax)
        bad = p["pass"] == 0
        ax.scatter(p["x"][bad], p["y"][bad], s=9, facecolors="none", edgecolors="red", linewidths=0.5,
                   label=f"fails the criteria ({bad.sum()})")
        st = summary["models"][m]
        ax.set_title(f"{m}\nmax eta {st['max_eta']:.3f}, {100 * st['criteria_fraction']:.1f} % pass", fontsize=9)
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_aspect("equal")
        if bad.any():
            ax.legend(loc="lower right", fontsize=7)
    fig.colorbar(sc, ax=axes[0].tolist(), label="eta = max / min tension")
    path = os.path.join(out, f"workspace_map.{fmt}")
    fig.savefig(path, dpi=150)
    plt.close(fig)
    return path


def plot_eta_radius(out, summary, models, eta0, fmt):
    fig, ax = plt.subplots(figsize=(6, 4.2))
    for m in models:
        p = read_poses(os.path.join(out, f"poses_{m}.csv"))
        ok = (p["status"] == 0) & np.isfinite(p["eta"])
        order = np.argsort(p["radius"][ok])
        r = p["radius"][ok][order]
        ax.plot(r, np.maximum.accumulate(p["eta"][ok][order]), label=m)
    if eta0:
        ax.axhline(eta0, color="k", ls="--", lw=0.8, label=f"eta0 = {eta0:g}")
    ax.axvline(summary["region_radius"], color="gray", ls=":", lw=0.8,
               label=f"region radius {summary['region_radius']:.1f} m")
    ax.set_xlabel("horizontal radius of the workspace r [m]")
    ax.set_ylabel("max eta within r")
    ax.set_title("max tension ratio against workspace size (Yao Fig. 6(b))")
    ax.legend(fontsize=8)
    path = os.path.join(out, f"eta_vs_radius.{fmt}")
    fig.tight_layout()
    fig.savefig(path, dpi=150)
    plt.close(fig)
    return path


def plot_sweeps(out, summary, eta0, fmt):
    params = summary["sweep_parameters"]
    designs = [d for d in summary["designs"] if not d["nominal"]]
    nominal = {p: summary["designs"][0]["parameters"][p] for p in params}
    paths = []
    for p in params:
        others = [q for q in params if q != p]
        picked = [d for d in designs if all(abs(d["parameters"][q] - nominal[q]) <= 1e-9 * max(1.0, abs(nominal[q]))
                                            for q in others)]
        if not picked:  # the grid does not contain the case's values: take the first of each
            firsts = {q: designs[0]["parameters"][q] for q in others}
            picked = [d for d in designs if all(d["parameters"][q] == firsts[q] for q in others)]
        fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4.2))
        for m in summary["cable_models"]:
            ds = sorted((d for d in picked if d["model"] == m), key=lambda d: d["parameters"][p])
            if not ds:
                continue
            x = np.array([d["parameters"][p] for d in ds]) * (1000.0 if p == "cable_diameter" else 1.0)
            eta = np.array([d["max_eta"] if d["max_eta"] is not None else math.nan for d in ds])
            a1.plot(x, eta, marker="o", ms=3, label=m)
            a2.plot(x, [d["criteria_radius"] for d in ds], marker="o", ms=3, label=m)
        if eta0:
            a1.axhline(eta0, color="k", ls="--", lw=0.8, label=f"eta0 = {eta0:g}")
        a2.axhline(summary["region_radius"], color="gray", ls=":", lw=0.8,
                   label=f"required {summary['region_radius']:.1f} m")
        for a in (a1, a2):
            a.set_xlabel(LABEL.get(p, p))
            a.legend(fontsize=8)
        a1.set_ylabel("max eta over the region")
        a2.set_ylabel("criteria radius [m]")
        a1.set_title(f"max tension ratio against {p}")
        a2.set_title("radius within which every sample meets the criteria")
        fig.tight_layout()
        path = os.path.join(out, f"sweep_{p}.{fmt}")
        fig.savefig(path, dpi=150)
        plt.close(fig)
        paths.append(path)
    return paths


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out", help="cdpm_workspace --out directory")
    ap.add_argument("--eta0", type=float, default=None, help="tension ratio limit to draw (default: the case's)")
    ap.add_argument("--format", default="png")
    a = ap.parse_args()
    try:
        with open(os.path.join(a.out, "summary.json")) as f:
            summary = json.load(f)
    except OSError as e:
        sys.exit(f"plot_workspace: {e}")
    eta0 = a.eta0 if a.eta0 is not None else summary["criteria"].get("max_tension_ratio")
    models = [m for m in summary["cable_models"] if os.path.exists(os.path.join(a.out, f"poses_{m}.csv"))]
    written = []
    if models:
        written.append(plot_map(a.out, summary, models, a.format))
        written.append(plot_eta_radius(a.out, summary, models, eta0, a.format))
    written += plot_sweeps(a.out, summary, eta0, a.format)
    for w in written:
        if w:
            print(w)


if __name__ == "__main__":
    main()

#!/usr/bin/env python3
"""Plot a cdpm_compare report: measured vs model before and after, residuals, the ranking.

    /usr/bin/python3 scripts/plot_compare.py OUT_DIR [--x z]

Reads OUT_DIR/report.json and writes OUT_DIR/compare.png. Needs matplotlib (Debian:
python3-matplotlib; on a machine whose `python3` on PATH lacks it, use /usr/bin/python3).
"""
import argparse
import json
import os
import sys

try:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError:
    sys.exit("plot_compare.py: matplotlib is missing (apt-get install python3-matplotlib; run with /usr/bin/python3)")

POSE = ["x", "y", "z", "alpha", "beta", "gamma"]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("out_dir")
    ap.add_argument("--x", default="z", help="pose coordinate for the horizontal axis")
    a = ap.parse_args()
    with open(os.path.join(a.out_dir, "report.json")) as f:
        r = json.load(f)
    rows = r["rows"]
    k = POSE.index(a.x)
    xs = [row["pose"][k] for row in rows]
    chans = list(r["baseline"]["channels"].keys())
    fig, ax = plt.subplots(len(chans) + 1, 1, figsize=(8, 3.2 * (len(chans) + 1)))
    step = " + ".join("%s=%.3g" % (s["effect"], s["value"]) for s in r["steps"]) or "nothing added"
    for i, ch in enumerate(chans):
        sig = r["baseline"]["channels"][ch]["sigma"]
        ax[i].errorbar(xs, [row["measured"][ch] for row in rows], yerr=[sig] * len(rows), fmt="o", label="measured")
        ax[i].plot(xs, [row["model"][ch] for row in rows], "-s", label="model (error %.2f)" % r["baseline"]["error"])
        after = r["steps"][-1]["error"] if r["steps"] else r["baseline"]["error"]
        ax[i].plot(xs, [row["model_after"][ch] for row in rows], "-^", label="after %s (error %.2f)" % (step, after))
        ax[i].set_xlabel(a.x + " [m]")
        ax[i].set_ylabel(ch)
        ax[i].legend(fontsize=8)
    rk = r["ranking"]
    ax[-1].barh([c["effect"] for c in rk][::-1], [max(c["delta_chi2"], 0.0) for c in rk][::-1],
                color=["tab:green" if c["significant"] else "tab:gray" for c in rk][::-1])
    ax[-1].axvline(r["significance_delta_chi2"], color="k", ls="--", lw=0.8)
    ax[-1].set_xlabel("chi^2 explained (dashed: significance)")
    ax[-1].set_title("ranking; verdict: %s %s" % (r["verdict"], " ".join(r["alternatives"])))
    fig.tight_layout()
    fig.savefig(os.path.join(a.out_dir, "compare.png"), dpi=110)
    print("plot_compare.py: wrote", os.path.join(a.out_dir, "compare.png"))


if __name__ == "__main__":
    main()

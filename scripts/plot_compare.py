#!/usr/bin/env python3
"""Plot a cdpm_compare report: measured vs model before and after, residuals, the ranking.

    /usr/bin/python3 scripts/plot_compare.py OUT_DIR [--x z] [--channels x,T1,...]

Reads OUT_DIR/report.json and writes OUT_DIR/compare.png. Static tables: each channel against a
pose coordinate (--x). Time series: the channels that fail most (or --channels), measured vs
model before and after the diagnosis (one legend below the panels: a stepwise label is long and
would cover the data); the whitened residuals against time, before and after,
with the forced-motion windows shaded and the evidence timeline of the leading candidate (its
cumulative chi^2 drop); the residual power per frequency band with the model's body modes; the
ranking. Needs matplotlib (Debian: python3-matplotlib; on a machine whose `python3` on PATH
lacks it, use /usr/bin/python3); it is imported only when a plot is drawn.
"""
import argparse
import json
import os
import sys
import textwrap

POSE = ["x", "y", "z", "alpha", "beta", "gamma"]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("out_dir")
    ap.add_argument("--x", default="z", help="pose coordinate for the horizontal axis")
    ap.add_argument("--channels", default="", help="time series: channels to draw (default: the 4 worst)")
    a = ap.parse_args()
    with open(os.path.join(a.out_dir, "report.json")) as f:
        r = json.load(f)
    plt = pyplot()
    if r.get("kind") == "dynamic":
        return plot_dynamic(plt, r, a)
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
    ranking(ax[-1], r)
    legend_below(fig, ax[0], 8)
    fig.savefig(os.path.join(a.out_dir, "compare.png"), dpi=110)
    print("plot_compare.py: wrote", os.path.join(a.out_dir, "compare.png"))


def pyplot():
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        sys.exit("plot_compare.py: matplotlib is missing (apt-get install python3-matplotlib; run with /usr/bin/python3)")
    return plt


def legend_below(fig, axis, fontsize):
    """One legend for the measured / model / after curves, below the panels (outside every axes),
    its long labels wrapped, and the panels laid out above it."""
    handles, labels = axis.get_legend_handles_labels()
    labels = [textwrap.fill(s, 110) for s in labels]
    lines = sum(s.count("\n") + 1 for s in labels)
    inches = (lines * fontsize * 1.5 + 12) / 72.0
    fig.legend(handles, labels, loc="lower center", fontsize=fontsize, frameon=False, ncol=1)
    fig.tight_layout(rect=(0, min(0.4, inches / fig.get_figheight()), 1, 1))


def label(c):
    return c["effect"] + ("" if c["parameter"] in ("", "relative_change", "offset") else "." + c["parameter"])


def ranking(axis, r, most=12):
    rk = r["ranking"][:most]
    axis.barh([label(c) for c in rk][::-1], [max(c["delta_chi2"], 1e-3) for c in rk][::-1],
              color=["tab:green" if c["significant"] else "tab:gray" for c in rk][::-1])
    axis.axvline(r["significance_delta_chi2"], color="k", ls="--", lw=0.8)
    if r.get("kind") == "dynamic":
        axis.set_xscale("log")
    axis.set_xlabel("chi^2 explained (dashed: significance)")
    axis.set_title("ranking; verdict: %s %s" % (r["verdict"], " ".join(r["alternatives"])))


def nan(v):
    return float("nan") if v is None else v


def plot_dynamic(plt, r, a):
    tl = r["timeline"]
    t = tl["t"]
    chans = r["baseline"]["channels"]
    if a.channels:
        shown = a.channels.split(",")
    else:
        shown = sorted(chans, key=lambda c: -nan(chans[c]["nrms"]))[:4]
    n = len(shown)
    fig, ax = plt.subplots(n + 3, 1, figsize=(9, 2.4 * (n + 3) + 1))
    step = " + ".join("%s=%.3g" % (s["effect"] + "." + s["parameter"], s["value"]) for s in r["steps"]) or "nothing added"
    err_after = r["steps"][-1]["error"] if r["steps"] else r["baseline"]["error"]
    forced = [w for w in r["baseline"]["windows"] if w["name"] == "forced"]
    for i, ch in enumerate(shown):
        m = [nan(v) for v in tl["measured"][ch]]
        ax[i].plot(t, m, ".", ms=2, color="0.5", label="measured")
        ax[i].plot(t, [nan(v) for v in tl["model"][ch]], "-", lw=1, label="model (error %.2f)" % r["baseline"]["error"])
        ax[i].plot(t, [nan(v) for v in tl["model_after"][ch]], "-", lw=1, label="after %s (error %.2f)" % (step, err_after))
        ax[i].set_ylabel("%s (nrms %.2f)" % (ch, nan(chans[ch]["nrms"])))
    axr = ax[n]
    for w in forced:
        axr.axvspan(w["t0"], w["t1"], color="tab:orange", alpha=0.12)
    for ch in shown:
        s = chans[ch]["sigma"]
        res = [(nan(m) - nan(p)) / s for m, p in zip(tl["measured"][ch], tl["model"][ch])]
        aft = [(nan(m) - nan(p)) / s for m, p in zip(tl["measured"][ch], tl["model_after"][ch])]
        axr.plot(t, res, lw=0.6, label=ch)
        axr.plot(t, aft, lw=0.6, color="k", alpha=0.3)
    axr.set_ylabel("residual / sigma")
    axr.set_xlabel("t [s] (shaded: forced motion; grey: after)")
    # Above the residual panel, outside it: a legend inside would hide residuals.
    axr.legend(fontsize=7, ncol=len(shown), loc="lower left", bbox_to_anchor=(0.0, 1.0), frameon=False,
               borderaxespad=0.1)
    ev = axr.twinx()
    ev.plot(t, tl["evidence"], color="tab:red", lw=1.2)
    ev.set_ylabel("evidence: cum. chi^2 drop\nof %s" % tl["evidence_of"], color="tab:red", fontsize=8)
    axb = ax[n + 1]
    bands = r["baseline"]["bands"]
    axb.bar(range(len(bands)), [b["fraction"] for b in bands], color="tab:blue")
    axb.set_xticks(range(len(bands)))
    axb.set_xticklabels(["%.3g-%.3g" % (b["f_lo"], b["f_hi"]) for b in bands], fontsize=7)
    axb.set_xlabel("frequency band [Hz]")
    axb.set_ylabel("share of residual power")
    modes = [m for m in r["modes"]["list"] if m["body_fraction"] >= 0.05] if r["modes"]["ok"] else []
    peaks = ", ".join("%.3g Hz" % p["frequency"] for p in r["baseline"]["peaks"])
    axb.set_title("residual spectrum peaks: %s; body modes: %s" % (
        peaks, ", ".join("%.3g" % m["frequency"] for m in modes[:6]) or "not computed"), fontsize=8)
    ranking(ax[n + 2], r)
    legend_below(fig, ax[0], 7)
    out = os.path.join(a.out_dir, "compare.png")
    fig.savefig(out, dpi=110)
    print("plot_compare.py: wrote", out)


if __name__ == "__main__":
    main()

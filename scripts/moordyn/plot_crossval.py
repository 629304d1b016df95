#!/usr/bin/env python3
"""Plots of the MoorDyn cross-validation from the committed tables (no runs):

    /usr/bin/python3 scripts/moordyn/plot_crossval.py [--out docs]     # Debian's python3-matplotlib

For each case in data/reference/moordyn/<case>_compare.csv: the distance of every run from the
reference over time (crossval.py: converged by extrapolation on single and hoist, cdpm lumped at
161 nodes on fast50m), in % of the reference's vibration amplitude, cdpm (du2012, lumped) and
MoorDyn side by side at each node count -> <out>/moordyn_<case>.png. cdpm lumped and MoorDyn at
n - 1 segments are the same discrete model, so their curves lie on top of each other.
matplotlib is imported only here, so the other scripts run on interpreters without it (on a
machine whose python3 on PATH is another interpreter, use /usr/bin/python3 or
apt install python3-matplotlib).
"""
import argparse
import csv
import os

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
DATA = os.path.join(REPO, "data", "reference", "moordyn")
RUNS = [("du21", "cdpm du2012 21", "C0", "-"), ("lu21", "cdpm lumped 21", "C1", "-"), ("md20", "MoorDyn 20 seg.", "k", "-"),
        ("du41", "cdpm du2012 41", "C0", "--"), ("lu41", "cdpm lumped 41", "C1", "--"), ("md40", "MoorDyn 40 seg.", "k", "--"),
        ("du81", "cdpm du2012 81", "C0", ":"), ("lu81", "cdpm lumped 81", "C1", ":"), ("md80", "MoorDyn 80 seg.", "k", ":")]


def read(path):
    with open(path) as f:
        rows = list(csv.reader(l for l in f if not l.startswith("#")))
    head = rows[0]
    cols = {h: [] for h in head}
    for r in rows[1:]:
        for h, v in zip(head, r):
            cols[h].append(float(v) if v not in ("", "nan") else float("nan"))
    return cols


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default=os.path.join(REPO, "docs"))
    ap.add_argument("--cases", default="single,hoist,fast50m")
    a = ap.parse_args()
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        raise SystemExit("plot_crossval.py needs matplotlib: run it with /usr/bin/python3 "
                         "(Debian's python3-matplotlib) or apt install python3-matplotlib")
    os.makedirs(a.out, exist_ok=True)
    for key in a.cases.split(","):
        d = read(os.path.join(DATA, key + "_compare.csv"))
        with open(os.path.join(DATA, "summary.csv")) as f:  # the amplitude of the full-rate reference
            vib = next(float(r["vib_amplitude_m"]) for r in csv.DictReader(l for l in f if not l.startswith("#"))
                       if r["case"] == key and r["run"] == "ref")
        fig, ax = plt.subplots(figsize=(9, 4.5))
        for label, name, colour, style in RUNS:
            col = "dist_" + label
            if col in d:
                ax.plot(d["t"], [100 * v / vib for v in d[col]], color=colour, ls=style, lw=1, label=name)
        ax.set_xlabel("t [s]")
        ax.set_ylabel("distance from the reference [% of vib. amplitude]")
        ax.set_title("%s: cdpm and MoorDyn against the reference (vibration %.3g mm)" % (key, 1e3 * vib))
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, ncol=2)
        fig.tight_layout()
        path = os.path.join(a.out, "moordyn_%s.png" % key)
        fig.savefig(path, dpi=80)
        plt.close(fig)
        print(path)


if __name__ == "__main__":
    main()

#!/usr/bin/env python3
"""Is the fitted cable damping's standard error its scatter over noise? (the FAST 50 m benchmark)

    python3 scripts/bench_compare_stderr.py BUILD_DIR BENCH_OUT_DIR [FIRST_SEED LAST_SEED]

BENCH_OUT_DIR is the OUT of scripts/bench_compare.py (its noise-free record rig/trajectory.csv
and its case fast50m_20s.yaml). For each seed in [FIRST_SEED, LAST_SEED) (default 100-108) the
record gets fresh Gaussian noise (0.2 mm, 0.2 mrad, 1 N, as the benchmark) and cdpm_compare fits
`cable_damping` alone with that noise given (`--noise`, so the standard error is against the
true noise, not the third-difference estimate) and without the numerics and modes. Prints each
fit and, at the end, the fits' mean and scatter against the mean reported standard error.
"""
import csv
import json
import math
import os
import random
import subprocess
import sys

build, bench = sys.argv[1], sys.argv[2]
first, last = (int(sys.argv[3]), int(sys.argv[4])) if len(sys.argv) > 4 else (100, 108)
case = os.path.join(bench, "fast50m_20s.yaml")
with open(os.path.join(bench, "rig", "trajectory.csv")) as f:
    rows = list(csv.DictReader(f))
cols = ["x", "y", "z", "alpha", "beta", "gamma"] + ["T%d" % j for j in range(1, 7)] + ["P%d" % j for j in range(1, 7)]
sig = {c: (2e-4 if c in ("x", "y", "z", "alpha", "beta", "gamma") else 1.0) for c in cols}
noise = ",".join("%s=%g" % (c, sig[c]) for c in cols)
fits = []
for seed in range(first, last):
    rng = random.Random(seed)
    d = os.path.join(bench, "stderr", "seed%d" % seed)
    os.makedirs(d, exist_ok=True)
    with open(os.path.join(d, "measured.csv"), "w") as f:
        f.write("t," + ",".join(cols) + "\n")
        for row in rows:
            f.write(row["t"] + "," + ",".join("%.10g" % (float(row[c]) + rng.gauss(0, sig[c])) for c in cols) + "\n")
    subprocess.run([os.path.join(build, "apps", "cdpm_compare"), case, "--measured", os.path.join(d, "measured.csv"),
                    "--candidates", "cable_damping", "--no-numerics", "--no-modes", "--noise", noise, "--out",
                    os.path.join(d, "compare")], check=True, capture_output=True)
    with open(os.path.join(d, "compare", "report.json")) as f:
        step = json.load(f)["steps"][0]
    fits.append((step["value"], step["stderr"]))
    print("seed %d: cable_damping %.4f +- %.4f N s" % (seed, step["value"], step["stderr"]), flush=True)
values = [v for v, _ in fits]
mean = sum(values) / len(values)
scatter = math.sqrt(sum((v - mean) ** 2 for v in values) / (len(values) - 1)) if len(values) > 1 else float("nan")
print("%d seeds: mean %.4f N s (truth 200), scatter %.4f, mean reported standard error %.4f, ratio %.2f"
      % (len(values), mean, scatter, sum(s for _, s in fits) / len(fits), scatter / (sum(s for _, s in fits) / len(fits))))

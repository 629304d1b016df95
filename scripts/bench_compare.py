#!/usr/bin/env python3
"""Benchmark of issue 5: a full cdpm_compare diagnosis of a 20 s FAST 50 m record, every candidate.

    python3 scripts/bench_compare.py BUILD_DIR OUT_DIR

The record: data/fast50m.yaml's line motion (q1 -> q2 in 10 s, then at rest) run for 20 s by
cdpm_dyn with a hidden cable damping of 200 N s, every measurement column (pose, T1..T6, P1..P6)
with seeded Gaussian noise (0.2 mm, 0.2 mrad, 1 N). Prints the wall time of the diagnosis and its
number of model runs; OUT/progress.log has cdpm_compare's progress lines with their times.
"""
import csv
import os
import random
import subprocess
import sys
import time

root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
build, out = sys.argv[1], sys.argv[2]
os.makedirs(out, exist_ok=True)
with open(os.path.join(root, "data", "fast50m.yaml")) as f:
    text = f.read()
base = os.path.join(out, "fast50m_20s.yaml")
with open(base, "w") as f:
    f.write(text.replace("t_end: 14.0", "t_end: 20.0"))
# the relative paths of the case stay valid: none (the drive is a pose path)
with open(os.path.join(out, "rig.yaml"), "w") as f:
    f.write(text.replace("t_end: 14.0", "t_end: 20.0").replace("effects:\n", "effects:\n  cable_damping: {coefficient: 200.0}\n", 1))
subprocess.run([os.path.join(build, "apps", "cdpm_dyn"), os.path.join(out, "rig.yaml"), "--out", os.path.join(out, "rig")],
               check=True, capture_output=True)
with open(os.path.join(out, "rig", "trajectory.csv")) as f:
    rows = list(csv.DictReader(f))
cols = ["x", "y", "z", "alpha", "beta", "gamma"] + ["T%d" % j for j in range(1, 7)] + ["P%d" % j for j in range(1, 7)]
sig = {c: (2e-4 if c in "xyz" else 2e-4 if c in ("alpha", "beta", "gamma") else 1.0) for c in cols}
rng = random.Random(20)
measured = os.path.join(out, "measured.csv")
with open(measured, "w") as f:
    f.write("t," + ",".join(cols) + "\n")
    for row in rows:
        f.write(row["t"] + "," + ",".join("%.10g" % (float(row[c]) + rng.gauss(0, sig[c])) for c in cols) + "\n")
# cdpm_compare's progress (stderr) goes to OUT/progress.log, each line with the seconds since the
# start: where a slow diagnosis spends its time, also when it is stopped before the end.
t0 = time.time()
stdout_path = os.path.join(out, "stdout.txt")
with open(stdout_path, "w") as so, open(os.path.join(out, "progress.log"), "w") as log:
    p = subprocess.Popen([os.path.join(build, "apps", "cdpm_compare"), base, "--measured", measured, "--out",
                          os.path.join(out, "compare")], stdout=so, stderr=subprocess.PIPE, text=True)
    for line in p.stderr:
        log.write("%8.1f s  %s" % (time.time() - t0, line))
        log.flush()
    p.wait()
with open(stdout_path) as f:
    stdout = f.read()
wall = time.time() - t0
print(stdout)
if p.returncode != 0:
    sys.exit("cdpm_compare failed (exit %d): see %s" % (p.returncode, os.path.join(out, "progress.log")))
import json
with open(os.path.join(out, "compare", "report.json")) as f:
    rep = json.load(f)
print("full diagnosis of a 20 s FAST 50 m record: %.1f s wall, %d model runs, verdict %s" %
      (wall, rep.get("model_evaluations", 0), rep.get("verdict")))

#!/usr/bin/env python3
"""Writes data/compare/point4_measured.csv, the cdpm_compare case study of the README and docs/tools.md.

    python3 scripts/make_compare_example.py BUILD_DIR

A "rig" that is data/compare/point4.yaml with two effects the model lacks: Kelvin-Voigt cable
damping 0.1 N s and a sensor latency of 0.3 ms. cdpm_dyn runs it (its trajectory.csv columns
are what the sensors read), then seeded Gaussian noise is added (0.2 mm on x, y, z; 0.05 N on
T1..T4) and cells are dropped: every 23rd sample of T2 and y before 0.5 s. P1..P4 are not
measured.
"""
import csv
import os
import random
import subprocess
import sys
import tempfile

root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
data = os.path.join(root, "data", "compare")
with open(os.path.join(data, "point4.yaml")) as f:
    text = f.read()
text = text.replace("lengths: point4_lengths.csv", "lengths: " + os.path.join(data, "point4_lengths.csv"))
text += "\neffects:\n  cable_damping: {coefficient: 0.1}\n  sensor_latency: {seconds: 0.0003}\n"
with tempfile.TemporaryDirectory() as tmp:
    case = os.path.join(tmp, "rig.yaml")
    with open(case, "w") as f:
        f.write(text)
    subprocess.run([os.path.join(sys.argv[1], "apps", "cdpm_dyn"), case, "--out", tmp], check=True, capture_output=True)
    with open(os.path.join(tmp, "trajectory.csv")) as f:
        rows = list(csv.DictReader(f))
cols = ["x", "y", "z", "T1", "T2", "T3", "T4"]
sigma = {"x": 2e-4, "y": 2e-4, "z": 2e-4, "T1": 0.05, "T2": 0.05, "T3": 0.05, "T4": 0.05}
rng = random.Random(2026)
with open(os.path.join(data, "point4_measured.csv"), "w") as f:
    f.write("t," + ",".join(cols) + "\n")
    for i, row in enumerate(rows):
        t = float(row["t"])
        cells = []
        for c in cols:
            v = float(row[c]) + rng.gauss(0.0, sigma[c])
            missing = (c == "T2" and i % 23 == 0) or (c == "y" and t < 0.5)
            cells.append("" if missing else "%.9g" % v)
        f.write("%.4f,%s\n" % (t, ",".join(cells)))
print("wrote", os.path.join(data, "point4_measured.csv"), len(rows), "rows")

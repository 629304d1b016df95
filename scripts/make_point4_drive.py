#!/usr/bin/env python3
"""Writes data/compare/point4_lengths.csv, the drive of data/compare/point4.yaml.

    python3 scripts/make_point4_drive.py BUILD_DIR

The lengths at t = 0 are the catenary inverse statics at the case's pose (cdpm_static), so the
run starts in equilibrium. Then two smooth (quintic) moves: 0.3-0.8 s cables 1, 2 shortened by
20 and 10 mm and 3, 4 lengthened as much (the mass moves towards +x +y and swings), 1.2-1.5 s all
four shortened by 10 mm (it rises and bounces); lengths held from 1.5 s: free vibration.
"""
import json
import os
import subprocess
import sys

root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
case = os.path.join(root, "data", "compare", "point4.yaml")
tmp = os.path.join(root, "data", "compare", ".point4_nodrive.yaml")
with open(case) as f:
    lines = f.read().split("\n")
out, skip = [], False
for line in lines:
    if line.startswith("drive:"):
        skip = True
        continue
    if skip and (line.startswith(" ") or line == ""):
        continue
    skip = False
    out.append(line)
with open(tmp, "w") as f:
    f.write("\n".join(out))
try:
    r = subprocess.run([os.path.join(sys.argv[1], "apps", "cdpm_static"), tmp, "--cable-model", "catenary", "--json"],
                       check=True, capture_output=True, text=True)
finally:
    os.remove(tmp)
L0 = [c["unstretched_length"] for c in json.loads(r.stdout)["cables"]]


def ramp(t, a, b):
    if t <= a:
        return 0.0
    if t >= b:
        return 1.0
    s = (t - a) / (b - a)
    return s * s * s * (10 - 15 * s + 6 * s * s)


with open(os.path.join(root, "data", "compare", "point4_lengths.csv"), "w") as f:
    f.write("t,L1,L2,L3,L4\n")
    for k in range(251):
        t = 0.02 * k
        r1, r2 = ramp(t, 0.3, 0.8), ramp(t, 1.2, 1.5)
        d = [-0.02 * r1, -0.01 * r1, 0.02 * r1, 0.01 * r1]
        f.write("%.2f,%s\n" % (t, ",".join("%.9f" % (L0[j] + d[j] - 0.01 * r2) for j in range(4))))
print("L0 =", L0)

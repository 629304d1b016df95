#!/usr/bin/env python3
"""Dynamic studies behind docs/papers.md and docs/testing.md (runs build/apps/cdpm_dyn; stdlib only).

    python3 scripts/dyn_studies.py [--build build] [--out out/studies] [--quick]

1. FAST 50 m line motion (Du Sec. 5.2): vibration about the static pose, both schemes.
2. FAST 50 m initial pose error: vibration amplitudes.
3. Convergence of the line-motion trajectory with 11, 21, 41, 81 nodes per cable: RMS
   differences between successive refinements and the observed order.
4. Planar 2-cable example (Du Sec. 5.1): displacement amplitudes of B against the paper's
   0.10 m (x) and 0.25 m (y) for point masses m = 0.5, 1, 2, 4 kg (the paper omits m).
"""
import argparse
import csv
import json
import math
import os
import re
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def run(exe, case, out, *args):
    cmd = [exe, case, "--out", out] + list(args)
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != 0:
        sys.exit("dyn_studies: %s failed:\n%s" % (" ".join(cmd), p.stderr))
    with open(os.path.join(out, "summary.json")) as f:
        s = json.load(f)
    with open(os.path.join(out, "trajectory.csv")) as f:
        rows = list(csv.DictReader(f))
    return s, rows


def amplitudes(rows):
    x0, y0 = float(rows[0]["x"]), float(rows[0]["y"])
    return (max(abs(float(r["x"]) - x0) for r in rows), max(abs(float(r["y"]) - y0) for r in rows))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--build", default=os.path.join(ROOT, "build"))
    ap.add_argument("--out", default=os.path.join(ROOT, "out", "studies"))
    ap.add_argument("--quick", action="store_true", help="skip the 81-node run")
    a = ap.parse_args()
    exe = os.path.join(a.build, "apps", "cdpm_dyn")
    data = os.path.join(ROOT, "data")
    os.makedirs(a.out, exist_ok=True)

    print("## FAST 50 m line motion q1 -> q2 (paper: 7.5 mm, 8.25e-3 rad)")
    print("| scheme | nodes | max translation [mm] | max rotation [1e-3 rad] | wall [s] | real-time factor |")
    print("| --- | --- | --- | --- | --- | --- |")
    for scheme in ("du2012", "lumped"):
        s, _ = run(exe, os.path.join(data, "fast50m.yaml"), os.path.join(a.out, "line_" + scheme), "--scheme", scheme)
        print("| %s | %d | %.2f | %.2f | %.2f | %.1f |" % (scheme, s["nodes"], 1e3 * s["max_vibration_translation"],
              1e3 * s["max_vibration_rotation"], s["wall_seconds"], s["real_time_factor"]))

    print("\n## FAST 50 m initial pose error q10, lengths planned q1 -> q3 (paper: 35 mm, 80e-3 rad)")
    s, _ = run(exe, os.path.join(data, "fast50m_initial_error.yaml"), os.path.join(a.out, "initial_error"))
    print("lumped, %d nodes: max translation %.1f mm, max rotation %.1f e-3 rad, tensions %.0f..%.0f N, "
          "%d samples with a slack element, %.1f s wall" % (s["nodes"], 1e3 * s["max_vibration_translation"],
          1e3 * s["max_vibration_rotation"], s["tension_min"], s["tension_max"], s["slack_samples"], s["wall_seconds"]))

    print("\n## Convergence of the line-motion trajectory (du2012)")
    print("e(n) = RMS over t of |p_n(t) - p_2n(t)| (end-effector position), observed order log2(e(n) / e(2n))")
    print("| nodes | max translation [mm] | max rotation [1e-3 rad] | e(n) [mm] | observed order |")
    print("| --- | --- | --- | --- | --- |")
    runs = []
    for n in (11, 21, 41) + (() if a.quick else (81,)):
        s, rows = run(exe, os.path.join(data, "fast50m.yaml"), os.path.join(a.out, "conv_%d" % n), "--nodes", str(n))
        runs.append((n, s, [(float(r["x"]), float(r["y"]), float(r["z"])) for r in rows]))
    errs = []
    for (n, s, p), (_, _, q) in zip(runs, runs[1:]):
        errs.append(math.sqrt(sum((a0 - b0) ** 2 + (a1 - b1) ** 2 + (a2 - b2) ** 2
                                  for (a0, a1, a2), (b0, b1, b2) in zip(p, q)) / len(p)))
    for k, (n, s, _) in enumerate(runs):
        e = "%.4f" % (1e3 * errs[k]) if k < len(errs) else ""
        order = "%.2f" % math.log2(errs[k - 1] / errs[k]) if 0 < k < len(errs) else ""
        print("| %d | %.3f | %.3f | %s | %s |" % (n, 1e3 * s["max_vibration_translation"],
              1e3 * s["max_vibration_rotation"], e, order))

    print("\n## Planar 2-cable example: amplitudes of B (paper: 0.10 m in x, 0.25 m in y)")
    print("| m [kg] | max |dx| [m] | max |dy| [m] |")
    print("| --- | --- | --- |")
    with open(os.path.join(data, "planar2.yaml")) as f:
        text = f.read()
    for m in (0.5, 1.0, 2.0, 4.0):
        case = re.sub(r"(\n  mass: )[0-9.]+", r"\g<1>%g" % m, text)
        with tempfile.NamedTemporaryFile("w", suffix=".yaml", dir=data, delete=False) as f:
            f.write(case)
            path = f.name
        try:
            _, rows = run(exe, path, os.path.join(a.out, "planar_m%g" % m))
        finally:
            os.unlink(path)
        ax, ay = amplitudes(rows)
        print("| %g | %.3f | %.3f |" % (m, ax, ay))


if __name__ == "__main__":
    main()

#!/usr/bin/env python3
"""Makes the bundled small-rig record data/rig4/rig4_measured.csv (issue 13's realistic example).

    python3 scripts/make_rig4_record.py [--build build] [--check-convergence]

The lab's nominal model is data/rig4/rig4.yaml (quasi_static cables, what the lab believes). The
"rig" is that case with three things the lab does not know, simulated by cdpm's *other* scheme at
high resolution (full cable dynamics, `du2012`, NODES nodes per cable, cvode_bdf at rtol 1e-9):

  - body damping of the plate's swing: 0.12 N s/m along the body's x and y axes (about 1 % of
    critical for the 0.60 and 0.64 Hz pendulum modes: a real rig's 0.4-1.5 %);
  - a homing offset of cable 3: its true free length is 1 mm longer than the encoder says
    (length_offset L3 = 0.001 m; on four taut cables an offset beyond ~2 mm leaves one slack);
  - the current proxy of motor 2 reads 0.55 A/N instead of the datasheet's 0.5 A/N
    (sensor_gain T2 = 0.55; its no-load offset, 0.12 A, is as the datasheet says).

The plate is pulled aside by hand (HOLD: 30 mm along x and -20 mm along y from the homing pose),
held, and let go at t = 0 with the winches holding: initial_state.pose, which cdpm projects onto
the rig's cables (the truth's own lengths), at rest. The lab measured the held pose as the mean of
1 s of motion capture (noise / 10) and writes it into rig4.yaml's initial_state.pose (this script
does that), with velocity zero.

Sensors (seeded Gaussian noise, like a motion-capture system and a current reading): position
0.1 mm, angles 0.5 mrad, each proxy 0.005 A (0.01 N of tension). 20 s at 100 Hz.

--check-convergence also runs the rig at 2 NODES - 1 nodes and at rtol 1e-10 and prints, per
channel, how far the record's truth is from the refined one in noise units (the generator's own
numerical error must be far below the noise: see data/rig4/README.md).

Writes data/rig4/rig4_measured.csv and data/rig4/rig4_truth.yaml (the rig's case, for reference:
never given to the diagnosis). Needs numpy and PyYAML (the `python3` with them, not matplotlib).
"""
import argparse
import os
import subprocess
import sys
import tempfile

import numpy as np
import yaml

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
NOMINAL = os.path.join(ROOT, "data", "rig4", "rig4.yaml")
OUT_CSV = os.path.join(ROOT, "data", "rig4", "rig4_measured.csv")
OUT_TRUTH = os.path.join(ROOT, "data", "rig4", "rig4_truth.yaml")

CHANNELS = ["x", "y", "z", "alpha", "beta", "gamma", "T1", "T2", "T3", "T4"]
NOISE = {"x": 1e-4, "y": 1e-4, "z": 1e-4, "alpha": 5e-4, "beta": 5e-4, "gamma": 5e-4,
         "T1": 5e-3, "T2": 5e-3, "T3": 5e-3, "T4": 5e-3}
SEED = 20261222
SCHEME = "du2012"
NODES = 21
HOLD = [0.03, -0.02, 0.0, 0.0, 0.0, 0.0]  # m, rad from the homing pose


def truth_case(nodes, rtol):
    with open(NOMINAL) as f:
        c = yaml.safe_load(f)
    c["name"] = "rig4: the rig itself (hidden effects; made by scripts/make_rig4_record.py)"
    c["discretization"] = {"nodes": nodes, "scheme": SCHEME}
    e = c.setdefault("effects", {})
    e["body_damping"] = {"translational": [0.12, 0.12, 0.0], "rotational": [0.0, 0.0, 0.0]}
    e["length_offset"] = {"L3": 0.001}
    e["sensor_gain"] = dict(e["sensor_gain"], T2=0.55)
    home = c["end_effector"]["pose"]
    c["initial_state"] = {"equilibrium": True, "pose": [h + d for h, d in zip(home, HOLD)],
                          "velocity": [0.0] * 6}
    c["simulation"] = dict(c["simulation"], integrator="cvode_bdf", rtol=rtol, atol=rtol * 1e-2)
    return c


def run(build, case, out_dir):
    path = os.path.join(out_dir, "case.yaml")
    with open(path, "w") as f:
        yaml.safe_dump(case, f, sort_keys=False)
    exe = os.path.join(build, "apps", "cdpm_dyn")
    r = subprocess.run([exe, path, "--out", os.path.join(out_dir, "run")], capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit(f"make_rig4_record: cdpm_dyn failed ({r.returncode}):\n{r.stdout}\n{r.stderr}")
    sys.stderr.write(r.stdout.splitlines()[-2] + "\n" if r.stdout else "")
    data = np.genfromtxt(os.path.join(out_dir, "run", "trajectory.csv"), delimiter=",", names=True)
    return data


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    ap.add_argument("--build", default=os.path.join(ROOT, "build"))
    ap.add_argument("--check-convergence", action="store_true")
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        os.makedirs(os.path.join(tmp, "a"))
        case = truth_case(NODES, 1e-9)
        truth = run(a.build, case, os.path.join(tmp, "a"))
        if a.check_convergence:
            for label, nodes, rtol in ((f"{2 * NODES - 1} nodes", 2 * NODES - 1, 1e-9), ("rtol 1e-10", NODES, 1e-10)):
                d = os.path.join(tmp, label.replace(" ", "_"))
                os.makedirs(d)
                fine = run(a.build, truth_case(nodes, rtol), d)
                diff = {ch: float(np.sqrt(np.mean((fine[ch] - truth[ch]) ** 2)) / NOISE[ch]) for ch in CHANNELS}
                worst = max(diff, key=diff.get)
                print(f"{NODES} nodes rtol 1e-9 vs {label}: RMS difference {diff[worst]:.3f} noise units at most "
                      f"({worst}); " + ", ".join(f"{k} {v:.3f}" for k, v in diff.items()))
    rng = np.random.default_rng(SEED)
    t = truth["t"]
    cols = [t] + [truth[ch] + NOISE[ch] * rng.standard_normal(t.size) for ch in CHANNELS]
    with open(OUT_CSV, "w") as f:
        f.write("t," + ",".join(CHANNELS) + "\n")
        for i in range(t.size):
            f.write(f"{cols[0][i]:.2f}," + ",".join(f"{c[i]:.7g}" for c in cols[1:]) + "\n")
    with open(OUT_TRUTH, "w") as f:
        f.write("# The rig of data/rig4/rig4_measured.csv: data/rig4/rig4.yaml with its hidden effects, as\n"
                "# scripts/make_rig4_record.py simulated it. For reference only: never the diagnosis's input.\n")
        yaml.safe_dump(case, f, sort_keys=False)
    # The lab's measured held pose: the truth's t = 0 pose (projected onto the rig's cables) as
    # the mean of 100 motion-capture samples.
    held = [float(truth[ch][0]) + NOISE[ch] / 10.0 * rng.standard_normal() for ch in CHANNELS[:6]]
    with open(NOMINAL) as f:
        lines = f.read().split("\n")
    k = next(i for i, l in enumerate(lines) if l.startswith("  pose: ") and "held" in l)
    lines[k] = "  pose: [" + ", ".join(f"{v:.5f}" for v in held) + "]  # m, rad: held there (mean of 1 s of mocap), let go at t = 0"
    with open(NOMINAL, "w") as f:
        f.write("\n".join(lines))
    print(f"wrote {OUT_CSV} ({t.size} samples), {OUT_TRUTH} and the held pose into {NOMINAL}")


if __name__ == "__main__":
    main()

#!/usr/bin/env python3
"""cdpm against MoorDyn at equal node counts (issue 6 target: within 10 % of the vibration
amplitude on FAST 50 m), from the runs cached by crossval.py (run it first).

    python3 scripts/moordyn/equal_nodes.py [--cases single,hoist,fast50m]

For each pair (cdpm run, MoorDyn run with the same number of segments) the largest and RMS
distance of the end-effector over time relative to the converged reference's vibration
amplitude, split into the driven part and the rest (FAST 50 m: the path ends at t = 10 s), the
largest rotation difference relative to the rotational amplitude, and the largest tension
difference relative to the reference's largest tension change; then every run against the
converged reference in the same windows. Writes data/reference/moordyn/equal_nodes.csv and
fast50m_reference.csv (the converged reference at the output rate: pose, vibration, tensions).
"""
import argparse
import os
import pickle
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import crossval as cv  # noqa: E402
import mdcommon as mc  # noqa: E402

# lu<n> and MoorDyn at n - 1 segments are the same discrete model (the attachment's half segment on
# the end-effector in both); they differ in the time integration only (adaptive ERK against RK4).
PAIRS = [("du21", "md20"), ("lu21", "md20"), ("du41", "md40"), ("lu41", "md40"), ("du81", "md80"),
         ("lu81", "md80"), ("du21", "lu21"), ("du81", "lu81"), ("du161", "lu161")]
TO_REF = ["du21", "lu21", "md20", "du41", "lu41", "md40", "du81", "lu81", "md80", "du161", "lu161"]
T_DRIVE_END = {"single": 5.22, "hoist": 48.5, "fast50m": 10.0}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cache", default=os.path.join(mc.REPO, "out", "moordyn"))
    ap.add_argument("--cases", default="single,hoist,fast50m")
    a = ap.parse_args()
    rows = []
    for key in a.cases.split(","):
        cache = os.path.join(a.cache, key)
        dof, n = (6, 6) if key == "fast50m" else (3, 1)

        def load(label):
            if label.startswith("md"):
                p = os.path.join(cache, "md_%s.pkl" % label)
                return pickle.load(open(p, "rb"))[1] if os.path.exists(p) else None
            p = os.path.join(cache, label, "result.pkl")
            if not os.path.exists(p):
                return None
            tr = pickle.load(open(p, "rb"))[1]
            return cv.as_run(tr, dof, n, False) if tr is not None else None
        ref, ref_tr, vib, vib_rot, _ = cv.build_reference(cache, dof, n, key)
        # the reference at the full output rate, for peer_bench.py (bench/run)
        cols = {"t": ref["t"]} if key == "fast50m" else None
        if cols is not None:
            for c in ["x", "y", "z", "alpha", "beta", "gamma"][:dof]:
                cols[c] = ref_tr[c]
            cols["vib_trans"] = ref_tr["vib_trans"]
            if dof == 6:
                cols["vib_rot"] = ref_tr["vib_rot"]
            for j in range(n):
                cols["T%d" % (j + 1)] = ref["T"][:, j]
            for j in range(n):
                cols["P%d" % (j + 1)] = ref["P"][:, j]
            mc.write_csv(os.path.join(cv.DATA, key + "_reference.csv"), list(cols), cols, fmt="%.12g")
        T_all = np.hstack([ref["T"], ref["P"]])
        dT_ref = float(np.max(np.abs(T_all - T_all[0])))
        print("\n### %s: vibration amplitude %.3g mm%s, tension change %.4g N\n" % (
            key, 1e3 * vib, (", %.3g mrad" % (1e3 * vib_rot)) if dof == 6 else "", dT_ref))
        print("| A | B | max dist | RMS dist | max dist, driven | max dist, after | max rot | max dT |")
        print("| --- | --- | --- | --- | --- | --- | --- | --- |")
        for A, B in PAIRS + [(l, "ref") for l in TO_REF]:
            ra = load(A)
            rb = ref if B == "ref" else load(B)
            if ra is None or rb is None:
                continue
            dp, dr, dT = cv.compare(ra, rb, dof)
            t = np.asarray(ref["t"][:len(dp)])
            drive = t <= T_DRIVE_END[key]
            r = dict(case=key, a=A, b=B, max_dist_rel=dp.max() / vib, rms_dist_rel=np.sqrt(np.mean(dp ** 2)) / vib,
                     max_dist_drive_rel=dp[drive].max() / vib,
                     max_dist_after_rel=dp[~drive].max() / vib if (~drive).any() else float("nan"),
                     max_rot_rel=dr.max() / vib_rot if dof == 6 else float("nan"), max_dT_rel=dT.max() / dT_ref,
                     max_dist_m=dp.max(), max_dT_N=dT.max())
            rows.append(r)
            print("| %s | %s | %.1f %% | %.1f %% | %.1f %% | %.1f %% | %s | %.1f %% (%.3g N) |" % (
                A, B, 100 * r["max_dist_rel"], 100 * r["rms_dist_rel"], 100 * r["max_dist_drive_rel"],
                100 * r["max_dist_after_rel"], "%.1f %%" % (100 * r["max_rot_rel"]) if dof == 6 else "-",
                100 * r["max_dT_rel"], r["max_dT_N"]))
    cols = ["case", "a", "b", "max_dist_rel", "rms_dist_rel", "max_dist_drive_rel", "max_dist_after_rel", "max_rot_rel",
            "max_dT_rel", "max_dist_m", "max_dT_N"]
    path = os.path.join(cv.DATA, "equal_nodes.csv")
    with open(path + ".tmp", "w") as f:
        f.write("# scripts/moordyn/equal_nodes.py: run a against run b (ref = crossval.py's converged reference); "
                "*_rel relative to the reference's vibration amplitude (dist), rotational amplitude (rot) or "
                "largest tension change (dT); driven / after: before / after the drive ends. Labels as in "
                "summary.csv (du = cdpm du2012, lu = cdpm lumped, md = MoorDyn RK4 CFL 0.15; the number: "
                "nodes, segments for MoorDyn)\n")
        f.write(",".join(cols) + "\n")
        for r in rows:
            f.write(",".join(r[c] if isinstance(r[c], str) else "%.6g" % r[c] for c in cols) + "\n")
    os.replace(path + ".tmp", path)


if __name__ == "__main__":
    main()

#!/usr/bin/env python3
"""cdpm vs MoorDyn on the same FAST 50 m line-motion run, at matched accuracy (issue 6, bench).

    python3 scripts/moordyn/peer_bench.py [--build build] [--json out.json]

Both codes run the committed case data/reference/moordyn/fast50m.yaml (lengths table
fast50m_lengths.csv, made by crossval.py); the error of a run is its largest distance from the
converged cdpm reference (the x, y, z columns of data/reference/moordyn/fast50m_reference.csv,
every 0.01 s) relative to the reference's vibration amplitude. Wall times: cdpm_dyn's
integration time (summary.json wall_seconds: no equilibrium solve, no static reference); MoorDyn:
the time spent inside moordyn.Step() (no initial-condition solve, no Python-side length updates).
Every run here is fresh (nothing cached). For each MoorDyn run, the fastest cdpm run that is at
least as accurate gives the speed ratio.
"""
import argparse
import json
import os
import sys
import tempfile

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import crossval as cv  # noqa: E402
import mdcommon as mc  # noqa: E402

# (label, scheme, nodes, rk4 step or None for the case's integrator: auto = adaptive ERK, rtol 1e-6).
# The rk4 steps are inside cdpm's stability bound (2.5 / omega_max: 3.43e-4 s at 21 nodes, 1.71e-4 s at 41, c5 being
# shortest at q2; cdpm_dyn refuses a larger one). cdpm_dyn writes every 20 steps; where that interval does not divide
# the reference's 0.01 s (h = 1/3000 s: every 1/150 s) the output is interpolated linearly to the reference's times,
# which costs < 0.2 % of the vibration amplitude.
CDPM_RUNS = [("cdpm du2012 21 nodes, ERK", "du2012", 21, None), ("cdpm lumped 21 nodes, ERK", "lumped", 21, None),
             ("cdpm du2012 41 nodes, ERK", "du2012", 41, None), ("cdpm lumped 41 nodes, ERK", "lumped", 41, None),
             ("cdpm du2012 21 nodes, rk4 h = 1/4000 s", "du2012", 21, 1.0 / 4000),
             ("cdpm lumped 21 nodes, rk4 h = 1/4000 s", "lumped", 21, 1.0 / 4000),
             ("cdpm du2012 21 nodes, rk4 h = 1/3000 s", "du2012", 21, 1.0 / 3000),
             ("cdpm lumped 21 nodes, rk4 h = 1/3000 s", "lumped", 21, 1.0 / 3000),
             ("cdpm lumped 41 nodes, rk4 h = 1/8000 s", "lumped", 41, 1.0 / 8000),
             ("cdpm lumped 41 nodes, rk4 h = 1/6000 s", "lumped", 41, 1.0 / 6000)]
# MoorDyn at CFL 0.15 (the setting of the cross-validation) and at 0.2, the largest at which it is
# right on FAST 50 m (robustness.csv: it stops with an error at 0.25-0.4).
MD_RUNS = [("MoorDyn 20 segments, RK4, CFL 0.15", 20, 0.15), ("MoorDyn 20 segments, RK4, CFL 0.2", 20, 0.2),
           ("MoorDyn 40 segments, RK4, CFL 0.15", 40, 0.15), ("MoorDyn 40 segments, RK4, CFL 0.2", 40, 0.2)]


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--build", default=os.path.join(mc.REPO, "build"))
    ap.add_argument("--json", default=None, help="also write the results here")
    a = ap.parse_args()
    case = os.path.join(cv.DATA, "fast50m.yaml")
    ref = mc.read_csv(os.path.join(cv.DATA, "fast50m_reference.csv"))
    t_ref = ref["t"]
    p_ref = np.column_stack([ref[c] for c in ("x", "y", "z")])
    vib = float(np.max(ref["vib_trans"]))
    lt = mc.read_csv(os.path.join(cv.DATA, "fast50m_lengths.csv"))
    L = np.column_stack([lt["L%d" % (j + 1)] for j in range(6)])
    c = mc.load_case(case)

    def error(t, p):
        q = np.column_stack([np.interp(t_ref, t, p[:, k]) for k in range(3)])
        return float(np.max(np.linalg.norm(q - p_ref, axis=1)) / vib)

    results = []
    out = tempfile.mkdtemp(prefix="cdpm_peer_")
    pose0 = None
    with open(case) as f:
        case_text = f.read()
    for label, scheme, nodes, h in CDPM_RUNS:
        args = ["--scheme", scheme, "--nodes", nodes]
        run_case = case
        if h:  # cdpm_dyn's rk4 step is output_dt / 20
            run_case = os.path.join(out, "rk4_%g.yaml" % h)
            with open(run_case, "w") as f:
                f.write(case_text.replace("output_dt: 0.01", "output_dt: %.17g" % (20 * h)).replace(
                    "lengths: fast50m_lengths.csv", "lengths: " + os.path.join(cv.DATA, "fast50m_lengths.csv")))
            args += ["--integrator", "rk4"]
        res, tr = mc.run_cdpm(a.build, run_case, os.path.join(out, "%s%d_%s" % (scheme, nodes, h)), *args)
        if pose0 is None:
            pose0 = mc.cdpm_pose(tr, 6)[0].tolist()
        results.append(dict(code="cdpm", run=label, wall=res["wall_seconds"],
                            error=error(tr["t"], mc.cdpm_pose(tr, 6)), steps=res["steps"], rhs=res["rhs_evals"]))
    sysd = dict(point_mass=False, mass=float(c["end_effector"]["mass"]),
                inertia=[float(v) for v in c["end_effector"]["inertia"]], EA=cv.FAST_EA, rho=cv.FAST_RHO,
                cables=[dict(anchor=[float(v) for v in k["anchor"]], attachment=[float(v) for v in k["attachment"]])
                        for k in c["cables"]], t=lt["t"], L=L, t_end=14.0)
    t_out = np.round(np.arange(0, 1401) * 0.01, 10)
    for label, nseg, cfl in MD_RUNS:
        kw = cv.moordyn_model(sysd, nseg, sysd["mass"], pose0)
        r = mc.run_moordyn(t_out=t_out, tscheme="RK4", cfl=cfl, **kw)
        if r["status"] != "ok":
            results.append(dict(code="MoorDyn", run=label, wall=float("nan"), error=float("nan"), status=r["status"]))
            continue
        results.append(dict(code="MoorDyn", run=label, wall=r["wall"], error=error(r["t"], r["pose"]),
                            dtM=r["dtM"]))
    for r in results:
        r["real_time_factor"] = 14.0 / r["wall"]
    matched = []
    for m in [r for r in results if r["code"] == "MoorDyn" and np.isfinite(r["error"])]:
        ok = [r for r in results if r["code"] == "cdpm" and r["error"] <= m["error"]]
        best = min(ok, key=lambda r: r["wall"]) if ok else None
        matched.append(dict(moordyn=m["run"], moordyn_wall=m["wall"], moordyn_error=m["error"],
                            cdpm=best["run"] if best else None, cdpm_wall=best["wall"] if best else None,
                            cdpm_error=best["error"] if best else None,
                            speedup=m["wall"] / best["wall"] if best else None))
    doc = dict(vibration_amplitude_m=vib, runs=results, matched=matched)
    if a.json:
        with open(a.json, "w") as f:
            json.dump(doc, f, indent=1)
    for r in results:
        print("%-40s wall %7.2f s  (%6.1fx real time)  error %6.2f %% of the vibration amplitude" % (
            r["run"], r["wall"], r["real_time_factor"], 100 * r["error"]))
    for m in matched:
        if m["cdpm"]:
            print("matched: %s (%.2f s, %.2f %%) vs %s (%.2f s, %.2f %%): cdpm %.2fx faster" % (
                m["moordyn"], m["moordyn_wall"], 100 * m["moordyn_error"], m["cdpm"], m["cdpm_wall"],
                100 * m["cdpm_error"], m["speedup"]))
        else:
            print("matched: %s (%.2f s, %.2f %%): no cdpm run as accurate" % (
                m["moordyn"], m["moordyn_wall"], 100 * m["moordyn_error"]))


if __name__ == "__main__":
    main()

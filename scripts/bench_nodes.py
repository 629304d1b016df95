#!/usr/bin/env python3
"""Cost at fixed accuracy from 11 to 161 nodes (issue 15): FAST 50 m line motion, 14 s.

    python3 scripts/bench_nodes.py [--build build] [--nodes 11,21,41,81,161]
                                   [--methods du2012:arkode_erk,lumped:rk4,lumped:arkode_erk] [--json out.json]

For each method (scheme:integrator) and node count: the reference is the same discretisation
integrated with ERK at rtol 1e-10, atol 1e-13 (--ref-rtol); the method's run is the cheapest that
is within --tol (3 %) of the vibration amplitude in every quantity: body position (largest
distance over the run, relative to the reference's largest distance from the static pose along
the path), orientation (largest rotation angle, relative to the reference's rotational vibration)
and tensions (largest difference of any anchor- or attachment-end tension, relative to the
reference's largest tension change from t = 0). Adaptive integrators try rtol 1e-3, 1e-4, ...
(--rtols) and keep the loosest that meets it; rk4 runs at the largest fixed step h = 1e-3 / k
that cdpm_dyn accepts (its stability bound) and is refined (k + 1, ...) until it meets it.
Cost = cdpm_dyn's cpu_seconds (CPU time of the integration: no equilibrium solve, no static
reference, no output). The table gives the cost per node and the growth exponent
log(cost_i / cost_{i-1}) / log(n_i / n_{i-1}) between successive rows (1 = linear in nodes, 2 = the
explicit schemes' square: the stable step shrinks with the segment length).

References are cached under out/bench_nodes/ (keyed on the cdpm_dyn binary and the arguments);
the timed runs are always fresh. Speed is measured, never asserted.
"""
import argparse
import json
import math
import os
import sys
import tempfile

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "scripts", "moordyn"))
import crossval as cv  # noqa: E402
import mdcommon as mc  # noqa: E402

CASE = os.path.join(ROOT, "data", "fast50m.yaml")
T_END = 14.0


def variant(work, output_dt=None, atol=None):
    with open(CASE) as f:
        text = f.read()
    if output_dt:
        text = text.replace("output_dt: 0.01", "output_dt: %.17g" % output_dt)
    if atol:
        text = text.replace("atol: 1.0e-9", "atol: %g" % atol)
    path = os.path.join(work, "fast50m_dt%s_atol%s.yaml" % (output_dt, atol))
    with open(path + ".tmp", "w") as f:
        f.write(text)
    mc.replace_if_changed(path + ".tmp", path)   # keeps the cache keys (modification times)
    return path


def quantities(tr):
    T, P = mc.cdpm_tensions(tr, 6)
    return dict(t=tr["t"], pose=mc.cdpm_pose(tr, 6), T=np.hstack([T, P]))


def error(run, ref, scale):
    """Largest differences at the times both outputs have (rk4 runs write every 20 steps)."""
    if abs(run["t"][-1] - ref["t"][-1]) > 1e-9:
        return float("inf"), {}
    _, i, j = np.intersect1d(np.round(run["t"] * 1e6), np.round(ref["t"] * 1e6), return_indices=True)
    dp = float(np.max(mc.position_diff(run["pose"][i], ref["pose"][j]))) / scale["pos"]
    dr = float(np.max(mc.rotation_diff(run["pose"][i], ref["pose"][j]))) / scale["rot"]
    dT = float(np.max(np.abs(run["T"][i] - ref["T"][j]))) / scale["T"]
    return max(dp, dr, dT), dict(pos=dp, rot=dr, T=dT)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--build", default=os.path.join(ROOT, "build"))
    ap.add_argument("--nodes", default="11,21,41,81,161")
    ap.add_argument("--methods", default="du2012:arkode_erk,lumped:rk4,lumped:arkode_erk",
                    help="scheme:integrator, comma-separated (e.g. add du2012:arkode_imex)")
    ap.add_argument("--tol", type=float, default=0.03, help="error bound, fraction of the vibration amplitude")
    ap.add_argument("--rtols", default="1e-3,1e-4,1e-5,1e-6,1e-7,1e-8")
    ap.add_argument("--ref-rtol", type=float, default=1e-10)
    ap.add_argument("--ref-atol", type=float, default=1e-13)
    ap.add_argument("--cache", default=os.path.join(ROOT, "out", "bench_nodes"))
    ap.add_argument("--json", default=None)
    a = ap.parse_args()
    nodes = [int(v) for v in a.nodes.split(",")]
    methods = [tuple(m.split(":")) for m in a.methods.split(",")]
    os.makedirs(a.cache, exist_ok=True)
    work = tempfile.mkdtemp(prefix="cdpm_nodes_")
    ref_case = variant(a.cache, atol=a.ref_atol)
    refs = {}

    def reference(scheme, n):
        if (scheme, n) not in refs:
            res, tr = cv.cached_cdpm(a.build, ref_case, os.path.join(a.cache, "ref_%s_%d_%g" % (scheme, n, a.ref_rtol)),
                                     ["--scheme", scheme, "--nodes", str(n), "--integrator", "arkode_erk", "--rtol",
                                      "%g" % a.ref_rtol])
            if tr is None:
                sys.exit("reference failed: %s" % res.get("stderr"))
            q = quantities(tr)
            scale = dict(pos=res["max_vibration_translation"], rot=res["max_vibration_rotation"],
                         T=float(np.max(np.abs(q["T"] - q["T"][0]))))
            refs[scheme, n] = (q, scale, res["cpu_seconds"])
            print("  reference %s %d nodes: %.1f s CPU" % (scheme, n, res["cpu_seconds"]), file=sys.stderr, flush=True)
        return refs[scheme, n]

    rows = []
    for scheme, integ in methods:
        for n in nodes:
            ref, scale, ref_cpu = reference(scheme, n)
            found = None
            tried = []
            if integ == "rk4":
                k = 1   # h = 1e-3 / k; cdpm_dyn's rk4 step is output_dt / 20
                while k < 400 and not found:
                    case = variant(work, output_dt=0.02 / k)
                    res, tr = mc.run_cdpm(a.build, case, os.path.join(work, "rk4_%s_%d_%d" % (scheme, n, k)), "--scheme",
                                          scheme, "--nodes", n, "--integrator", "rk4", check=False)
                    if tr is None:
                        if "stability limit" not in res.get("stderr", ""):
                            break
                        k += 1
                        continue
                    e, parts = error(quantities(tr), ref, scale)
                    tried.append((1e-3 / k, e))
                    if e <= a.tol:
                        found = dict(setting="h = %.3g s" % (1e-3 / k), res=res, e=e, parts=parts)
                    k += 1
            else:
                for rtol in [float(v) for v in a.rtols.split(",")]:
                    res, tr = mc.run_cdpm(a.build, CASE, os.path.join(work, "%s_%s_%d_%g" % (integ, scheme, n, rtol)),
                                          "--scheme", scheme, "--nodes", n, "--integrator", integ, "--rtol", rtol,
                                          check=False)
                    if tr is None:
                        tried.append((rtol, float("nan")))
                        continue
                    e, parts = error(quantities(tr), ref, scale)
                    tried.append((rtol, e))
                    if e <= a.tol:
                        found = dict(setting="rtol %g" % rtol, res=res, e=e, parts=parts)
                        break
            row = dict(scheme=scheme, integrator=integ, nodes=n, reference_cpu=ref_cpu, tried=tried,
                       vib_mm=1e3 * scale["pos"], vib_mrad=1e3 * scale["rot"], dT_N=scale["T"])
            if found:
                r = found["res"]
                row.update(setting=found["setting"], cpu=r["cpu_seconds"], steps=r["steps"], rhs=r["rhs_evals"],
                           error=found["e"], parts=found["parts"])
            rows.append(row)
            print("  %s %s %d: %s" % (scheme, integ, n, ("%s, %.3f s CPU, error %.2f %%" % (
                row["setting"], row["cpu"], 100 * row["error"])) if found else "not within %g %%: %s" % (
                100 * a.tol, tried)), file=sys.stderr, flush=True)
    for i, r in enumerate(rows):
        p = rows[i - 1] if i else None
        r["growth"] = (math.log(r["cpu"] / p["cpu"]) / math.log(r["nodes"] / p["nodes"])
                       if p and p["scheme"] == r["scheme"] and p["integrator"] == r["integrator"]
                       and r.get("cpu") and p.get("cpu") else None)
    if a.json:
        with open(a.json, "w") as f:
            json.dump(dict(tol=a.tol, ref_rtol=a.ref_rtol, rows=rows, cpu_model=mc.cpu_model()), f, indent=1)
    print("FAST 50 m line motion, 14 s; error <= %g %% of the vibration amplitude (pose and tensions) against the "
          "same discretisation with ERK at rtol %g, atol %g; CPU time of the integration.\n" % (
              100 * a.tol, a.ref_rtol, a.ref_atol))
    print("| scheme, integrator | nodes | setting | CPU [s] | real time | steps | error [% of vib.] | "
          "CPU per node [ms] | growth exponent |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for r in rows:
        if r.get("cpu"):
            print("| %s, %s | %d | %s | %.3f | %.1fx | %d | %.2f | %.2f | %s |" % (
                r["scheme"], r["integrator"], r["nodes"], r["setting"], r["cpu"], T_END / r["cpu"], r["steps"],
                100 * r["error"], 1e3 * r["cpu"] / r["nodes"], "%.2f" % r["growth"] if r["growth"] else ""))
        else:
            print("| %s, %s | %d | none within %g %% | | | | | | |" % (r["scheme"], r["integrator"], r["nodes"],
                                                                        100 * a.tol))


if __name__ == "__main__":
    main()

#!/usr/bin/env python3
"""What MoorDyn and cdpm do where MoorDyn is known to go wrong (issue 6, robustness).

    python3 scripts/moordyn/robustness.py [--build build]     # after crossval.py (its references)

For each system of crossval.py (single, hoist, fast50m):
  1. MoorDyn at its defaults (tScheme RK2, CFL 0.5, no dtM), and with RK4 at CFL 0.15 and 0.5
     (the CFL number of the first time step: MoorDyn fixes dtM at t = 0);
  2. cdpm_dyn at its defaults (auto = adaptive ERK, rtol 1e-6) and with fixed-step rk4 at the
     step MoorDyn used in each of those runs (same node count: 21 nodes = 20 segments);
  3. a sweep of cdpm's rk4 step on FAST 50 m across its stability limit, to see whether a fixed
     step ever returns a wrong answer without an error.
Each run is classified against the same discrete model integrated accurately (cdpm: the same
scheme and nodes with the adaptive ERK at rtol 1e-6; MoorDyn: 20 segments, RK4 at CFL 0.05):
'right' (within 10 % of the vibration amplitude of the converged reference, and the peak tension
within 10 %), 'WRONG' (finished without an error but outside that), or 'stopped' (an error; cdpm:
exit 1 with a message). The distance to the converged reference of crossval.py is listed too
(it includes the discretisation error of 20 segments, see crossval.py).
Writes data/reference/moordyn/robustness.csv and a markdown table on stdout.
"""
import argparse
import copy
import math
import os
import pickle
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import crossval as cv  # noqa: E402
import mdcommon as mc  # noqa: E402

TOL = 0.10   # 'right': within 10 % of the vibration amplitude / of the peak tension


def reference(cache, dof, n, key):
    ref, _, vib, _, _ = cv.build_reference(cache, dof, n, key)
    return ref, vib


def classify(run, own, ref, vib, dof):
    """own: the same discrete model integrated accurately; ref: the converged reference."""
    dp, _, _ = cv.compare(run, own, dof)
    dref, _, _ = cv.compare(run, ref, dof)
    peak = float(np.nanmax(np.hstack([run["T"], run["P"]])))
    peak_own = float(np.max(np.hstack([own["T"], own["P"]])))
    ok = np.all(np.isfinite(dp)) and dp.max() <= TOL * vib and abs(peak - peak_own) <= TOL * peak_own
    return dict(verdict="right" if ok else "WRONG", max_dist_rel=float(dp.max() / vib),
                ref_dist_rel=float(dref.max() / vib), peak_tension=peak, peak_ref=peak_own, message="")


def resample(run, t):
    return {k: (np.array([np.interp(t, run["t"], col) for col in v.T]).T if k != "t" else t) for k, v in run.items()}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--build", default=os.path.join(mc.REPO, "build"))
    ap.add_argument("--cache", default=os.path.join(mc.REPO, "out", "moordyn"))
    ap.add_argument("--cases", default="single,hoist,fast50m")
    a = ap.parse_args()
    rows = []
    for key in a.cases.split(","):
        cache = os.path.join(a.cache, key)
        sysd = {"single": cv.system_single, "hoist": cv.system_hoist}.get(key)
        sysd = sysd() if sysd else cv.system_fast50m(a.build, cache)
        dof = 3 if sysd["point_mass"] else 6
        ref, vib = reference(cache, dof, len(sysd["cables"]), key)
        case = cv.write_case(sysd, key)
        with open(os.path.join(cache, "lu21", "result.pkl"), "rb") as f:  # MoorDyn's discrete model
            pose0 = mc.cdpm_pose(pickle.load(f)[1], dof)[0].tolist()
        t_out = np.round(np.arange(0, int(round(sysd["t_end"] / sysd["output_dt"])) + 1) * sysd["output_dt"], 10)

        def add(code, setting, r, extra=""):
            r = dict(r, case=key, code=code, setting=setting)
            r["message"] = (r.get("message") or "") + extra
            rows.append(r)
            print("| %s | %s | %s | %s | %s | %s | %s |" % (
                key, code, setting, r["verdict"],
                "%.1f %%" % (100 * r["max_dist_rel"]) if "max_dist_rel" in r else "",
                "%.1f %%" % (100 * r["ref_dist_rel"]) if "ref_dist_rel" in r else "",
                ("peak %.4g N (accurate: %.4g N)" % (r["peak_tension"], r["peak_ref"]) if "peak_tension" in r else "")
                + (" " + r["message"] if r["message"] else "")), flush=True)

        if key == a.cases.split(",")[0]:
            print("| case | code | setting | verdict | max dist to the accurate run / vib | to the reference / vib | notes |")
            print("| --- | --- | --- | --- | --- | --- | --- |")
        n = len(sysd["cables"])
        own = {}
        for scheme, label in (("du2012", "du21"), ("lumped", "lu21")):
            res, tr = cv.cached_cdpm(a.build, case, os.path.join(cache, label), ["--scheme", scheme, "--nodes", "21"])
            own[scheme] = cv.as_run(tr, dof, n, False)
        add("cdpm", "defaults (auto = ERK, rtol 1e-6), du2012, 21 nodes", classify(own["du2012"], own["du2012"], ref, vib, dof))
        kw = cv.moordyn_model(sysd, 20, sysd["mass"], pose0)
        kw.update(t_out=t_out, tscheme="RK4", cfl=0.05 * float(np.min(sysd["L"] / sysd["L"][0])))
        own["moordyn"] = cv.cached_moordyn(cache, "md20_cfl05", sysd, **kw)

        done_rk4 = set()

        def cdpm_rk4(h, scheme, what):
            if (round(h, 12), scheme) in done_rk4:  # MoorDyn's defaults and RK4 CFL 0.5 share a step
                return
            done_rk4.add((round(h, 12), scheme))
            s2 = copy.deepcopy(sysd)
            s2["output_dt"] = 20.0 * h   # cdpm_dyn's rk4 step is output_dt / 20
            c2 = cv.write_case(s2, key, directory=os.path.join(cache, "cases"), file_name="%s_rk4_%.6g.yaml" % (key, h))
            res, tr = cv.cached_cdpm(a.build, c2, os.path.join(cache, "rk4_%s_%.6g" % (scheme, h)),
                                     ["--scheme", scheme, "--nodes", "21", "--integrator", "rk4"])
            if tr is None:
                cls = dict(verdict="stopped", message="cdpm_dyn exit %d: %s" % (
                    res["returncode"], res.get("stderr", "").replace("\n", " ")[:300]))
            else:
                cls = classify(resample(cv.as_run(tr, dof, n, False), own[scheme]["t"]), own[scheme], ref, vib, dof)
            add("cdpm", "rk4, h = %.3g s (%s), %s, 21 nodes" % (h, what, scheme), cls)

        md_settings = [("defaults (RK2, CFL 0.5)", dict(tscheme="RK2")),
                       ("RK4, CFL 0.5", dict(tscheme="RK4", cfl=0.5)),
                       ("RK4, CFL 0.15", dict(tscheme="RK4", cfl=0.15))]
        for label, opt in md_settings:
            kw = cv.moordyn_model(sysd, 20, sysd["mass"], pose0)
            kw.update(t_out=t_out, stop_on_nonfinite=True, **opt)
            tag = "rob_" + "".join(ch for ch in label.replace(" ", "_") if ch.isalnum() or ch == "_")
            r = cv.cached_moordyn(cache, tag, sysd, **kw)
            if r["status"] != "ok":
                Lf = mc.Hermite(sysd["t"], sysd["L"])(r["t_reached"])
                cls = dict(verdict="stopped", message="MoorDyn: %s at t = %.3f s (L = %s m)" % (
                    r["status"][:60], r["t_reached"], "/".join("%.1f" % v for v in Lf)))
            else:
                cls = classify(r, own["moordyn"], ref, vib, dof)
            add("MoorDyn", "%s [step %.3g s, CFL %.3g]" % (label, r.get("dt_internal", float("nan")),
                                                            r.get("cfl_internal", float("nan"))), cls)
            h = r.get("dt_internal")
            if h and h < 1.0:  # cdpm's fixed-step RK4 at MoorDyn's step, same system, 21 nodes
                for scheme in ("lumped", "du2012"):
                    cdpm_rk4(h, scheme, "MoorDyn's step")
        if key == "hoist":
            # MoorDyn fixes its step from the CFL number at t = 0, and the hoist's segments
            # shorten 12.5-fold: the step must be chosen for the shortest length (crossval's md20).
            k_short = float(np.min(sysd["L"] / sysd["L"][0]))
            kw = cv.moordyn_model(sysd, 20, sysd["mass"], pose0)
            kw.update(t_out=t_out, tscheme="RK4", cfl=0.15 * k_short)
            r = cv.cached_moordyn(cache, "md20", sysd, **kw)
            add("MoorDyn", "RK4, CFL 0.15 at the shortest length [step %.3g s]" % r["dt_internal"],
                classify(r, own["moordyn"], ref, vib, dof) if r["status"] == "ok" else dict(verdict="stopped",
                                                                                          message=r["status"]))
            for scheme in ("lumped", "du2012"):  # inside cdpm's rk4 bound at the shortest length
                cdpm_rk4(1.2e-4, scheme, "inside cdpm's bound")
        if key == "fast50m":
            # MoorDyn's RK4 across its stability limit (does it stop, or return a wrong answer?)
            for cfl in (0.2, 0.25, 0.3, 0.4):
                kw = cv.moordyn_model(sysd, 20, sysd["mass"], pose0)
                kw.update(t_out=t_out, tscheme="RK4", cfl=cfl, stop_on_nonfinite=True)
                r = cv.cached_moordyn(cache, "rob_RK4_CFL_%g" % cfl, sysd, **kw)
                if r["status"] != "ok":
                    cls = dict(verdict="stopped", message="MoorDyn: %s at t = %.3f s" % (r["status"][:60], r["t_reached"]))
                else:
                    cls = classify(r, own["moordyn"], ref, vib, dof)
                add("MoorDyn", "RK4, CFL %g [step %.3g s, CFL %.3g]" % (cfl, r.get("dt_internal", float("nan")),
                                                                      r.get("cfl_internal", float("nan"))), cls)
            # cdpm's rk4 across its stability limit, in units of MoorDyn's CFL number
            with open(os.path.join(cache, "md_rob_RK4_CFL_015.pkl"), "rb") as f:
                h15 = pickle.load(f)[1]["dt_internal"]
            for f_ in (1.2, 1.3, 1.4, 1.5, 1.6, 1.8, 2.0):
                cdpm_rk4(h15 * f_, "lumped", "= MoorDyn CFL %.3g" % (0.15 * f_))
    cols = ["case", "code", "setting", "verdict", "max_dist_rel", "ref_dist_rel", "peak_tension", "peak_ref", "message"]
    path = os.path.join(cv.DATA, "robustness.csv")
    if os.path.exists(path):  # keep the rows of the cases not rerun
        import csv
        with open(path) as f:
            done = set(a.cases.split(","))
            rows = [r for r in csv.DictReader(l for l in f if not l.startswith("#")) if r["case"] not in done] + rows
    with open(os.path.join(cv.DATA, "robustness.csv") + ".tmp", "w") as f:
        f.write("# scripts/moordyn/robustness.py: verdict against the same discrete model integrated accurately "
                "(right: within 10 % of the vibration amplitude and of the peak tension)\n")
        f.write(",".join(cols) + "\n")
        for r in rows:
            vals = []
            for c in cols:
                v = r.get(c, "")
                v = ("%.6g" % v) if isinstance(v, float) else str(v)
                vals.append('"%s"' % v.replace('"', "'") if ("," in v or '"' in v) else v)
            f.write(",".join(vals) + "\n")
    os.replace(os.path.join(cv.DATA, "robustness.csv") + ".tmp", os.path.join(cv.DATA, "robustness.csv"))


if __name__ == "__main__":
    main()

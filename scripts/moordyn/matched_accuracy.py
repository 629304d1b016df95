#!/usr/bin/env python3
"""cdpm vs MoorDyn at matched accuracy on a 20 s FAST 50 m record, q1 -> q3 with smooth ramps (issue 15).

    python3 scripts/moordyn/matched_accuracy.py [--build build] [--integrator arkode_erk] [--json out.json]
    python3 scripts/moordyn/matched_accuracy.py --reference     # (re)build the converged reference (slow)
    python3 scripts/moordyn/matched_accuracy.py --make-case     # (re)write the case and its lengths table

The record: the FAST 50 m body (data/fast50m.yaml: cables, anchors, attachments, EA, rho, mass,
inertia) held at q1 for 1 s, moved along the straight line q1 -> q3 of Du et al. Sec. 5.2 with a
smooth time law (the speed rises as (1 - cos) over 2 s, constant for 6 s, falls as (1 - cos) over
2 s: q3 reached at t = 11 s), then held at q3 to t = 20 s. The cable lengths are cdpm's
elastic-catenary inverse statics along that path (a pose_path with a waypoint every 0.05 s, knots
of the length schedule every 0.02 s), written as the table fast50m_q3_lengths.csv, so that both
codes are driven by the same L(t) (cdpm's C1 Hermite interpolant of the table; mdcommon.Hermite
for MoorDyn). Case: data/reference/moordyn/fast50m_q3.yaml.

Channels and noise (issue 12's realistic record): body position x, y, z (0.3 mm), Euler angles
alpha, beta, gamma (0.3 mrad), the six anchor-end tensions T1..T6 (3 N). The distance of a run
from the reference in noise units is, per channel, the RMS over the record (every 0.01 s) of the
difference divided by the channel's noise; the run's error E is the worst channel. (RMS, because
that is what a fit sees: a difference of E noise units RMS adds E^2 to chi^2 per sample.) The
largest differences (mm, mrad, N, and in noise units) are reported beside it.

Converged reference (--reference; committed as fast50m_q3_reference.csv): both codes refined,
cdpm lumped and du2012 at 41 / 81 nodes (--ref-nodes; ERK, rtol 1e-8, atol 1e-11), MoorDyn at 40 /
80 segments (RK4, CFL 0.1); the reference is cdpm lumped at 81 nodes, and the script prints how far
each fine run is from it and from MoorDyn's finest, in noise units (fast50m_q3_refinement.csv).
On this smooth record lumped 41 and 81 nodes are 0.04 noise units apart (RMS; 0.15 at most), so
161 nodes (7 min of CPU for lumped alone) add nothing at the noise level.

The sweep (default): cdpm (--integrator, --schemes, --nodes, rk4 at the largest fixed step below its
stability limit) and MoorDyn (segments 10 / 20 / 40, RK4 at CFL 0.2, the largest at which it is right on
FAST 50 m, and at a fixed 1e-4 s) against the committed reference: error and CPU time of the
integration (cdpm_dyn's cpu_seconds; MoorDyn: process time inside Step()). The matched-accuracy
ratio at a level E: MoorDyn's CPU time at error E (log-log interpolation along its cost/error
front) over the CPU time of the cheapest cdpm run with error <= E.
"""
import argparse
import json
import math
import os
import sys
import tempfile

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import crossval as cv  # noqa: E402
import mdcommon as mc  # noqa: E402

KEY = "fast50m_q3"
CASE = os.path.join(cv.DATA, KEY + ".yaml")
LENGTHS = os.path.join(cv.DATA, KEY + "_lengths.csv")
REFERENCE = os.path.join(cv.DATA, KEY + "_reference.csv")
REF_RUNS = os.path.join(cv.DATA, KEY + "_refinement.csv")
T_END = 20.0
Q1 = [1.00, 1.00, 15.00, 0.0816, -0.0813, 3.108]
Q3 = [2.50, 1.50, 16.2, 0.135, -0.263, 3.121]
T_HOLD, T_RAMP, T_CONST = 1.0, 2.0, 6.0
NOISE = {"pos": 0.3e-3, "rot": 0.3e-3, "T": 3.0}   # m, rad, N (issue 12)
CHANNELS = ["x", "y", "z", "alpha", "beta", "gamma"] + ["T%d" % (j + 1) for j in range(6)]
SIGMA = np.array([NOISE["pos"]] * 3 + [NOISE["rot"]] * 3 + [NOISE["T"]] * 6)
REF_RTOL, REF_ATOL = 1e-8, 1e-11


def path_s(t):
    """Normalised path coordinate 0..1: hold, (1 - cos) speed ramp, constant speed, ramp down, hold."""
    v = 1.0 / (T_CONST + T_RAMP)
    t1, t2, t3 = T_HOLD + T_RAMP, T_HOLD + T_RAMP + T_CONST, T_HOLD + 2 * T_RAMP + T_CONST
    if t <= T_HOLD:
        return 0.0
    if t <= t1:
        u = t - T_HOLD
        return v / 2 * (u - T_RAMP / math.pi * math.sin(math.pi * u / T_RAMP))
    if t <= t2:
        return v * T_RAMP / 2 + v * (t - t1)
    if t <= t3:
        u = t - t2
        return v * T_RAMP / 2 + v * T_CONST + v / 2 * (u + T_RAMP / math.pi * math.sin(math.pi * u / T_RAMP))
    return 1.0


def make_case(build):
    """Writes the lengths table (cdpm's catenary inverse statics along the smooth path) and the case."""
    with open(os.path.join(mc.REPO, "data", "fast50m.yaml")) as f:
        base = f.read()
    head, rest = base.split("drive:", 1)
    tail = rest[rest.index("initial_state:"):]
    wp = ["      - [%.10g, [%s]]" % (t, ", ".join("%.12g" % (a + path_s(t) * (b - a)) for a, b in zip(Q1, Q3)))
          for t in np.round(np.arange(0.0, T_END + 1e-9, 0.05), 10)]
    drive = "drive:\n  pose_path:\n    waypoints:\n" + "\n".join(wp) + "\n    statics: catenary\n\n"
    tail = tail.replace("t_end: 14.0                            # s, T = 14 s (Sec. 5.2)", "t_end: %g" % T_END)
    d = tempfile.mkdtemp(prefix="cdpm_q3_")
    pcase = os.path.join(d, "path.yaml")
    with open(pcase, "w") as f:
        f.write(head + drive + tail)
    res, tr = mc.run_cdpm(build, pcase, os.path.join(d, "out"), "--nodes", 11, "--t-end", T_END)
    idx = np.arange(0, len(tr["t"]), 2)   # every 0.02 s: the knots of the pose_path's length schedule
    L = np.column_stack([tr["L%d" % (j + 1)][idx] for j in range(6)])
    c = mc.load_case(os.path.join(mc.REPO, "data", "fast50m.yaml"))
    ee = c["end_effector"]
    sysd = dict(name="FAST 50 m, q1 -> q3 with smooth ramps, 20 s (scripts/moordyn/matched_accuracy.py)",
                point_mass=False, mass=float(ee["mass"]), inertia=[float(v) for v in ee["inertia"]],
                pose=[float(v) for v in ee["pose"]], EA=cv.FAST_EA, rho=cv.FAST_RHO,
                cables=[dict(name=k["name"], anchor=[float(v) for v in k["anchor"]],
                             attachment=[float(v) for v in k["attachment"]]) for k in c["cables"]],
                t=tr["t"][idx], L=L, t_end=T_END, output_dt=0.01)
    cv.write_case(sysd, KEY, generator="matched_accuracy.py --make-case")
    return sysd


def load_sysd():
    c = mc.load_case(CASE)
    lt = mc.read_csv(LENGTHS)
    ee = c["end_effector"]
    return dict(point_mass=False, mass=float(ee["mass"]), inertia=[float(v) for v in ee["inertia"]],
                pose=[float(v) for v in ee["pose"]], EA=cv.FAST_EA, rho=cv.FAST_RHO,
                cables=[dict(anchor=[float(v) for v in k["anchor"]], attachment=[float(v) for v in k["attachment"]])
                        for k in c["cables"]],
                t=lt["t"], L=np.column_stack([lt["L%d" % (j + 1)] for j in range(6)]), t_end=T_END)


T_OUT = np.round(np.arange(0, int(round(T_END / 0.01)) + 1) * 0.01, 10)


def channels_cdpm(tr):
    return dict(t=tr["t"], Y=np.column_stack([tr[c] for c in CHANNELS]))


def channels_md(r):
    return dict(t=r["t"], Y=np.column_stack([r["pose"], r["T"]]))


def distance(a, b):
    """Per-channel RMS and max |a - b| at the times both have (rk4 runs write every 20 steps)."""
    _, i, j = np.intersect1d(np.round(a["t"] * 1e6), np.round(b["t"] * 1e6), return_indices=True)
    A, B = a["Y"][i], b["Y"][j]
    D = A - B
    rms = np.sqrt(np.mean(D * D, axis=0))
    mx = np.max(np.abs(D), axis=0)
    rot = mc.rotation_diff(A[:, :6], B[:, :6])
    return dict(rms_nu=rms / SIGMA, max_nu=mx / SIGMA, E=float(np.max(rms / SIGMA)), E_max=float(np.max(mx / SIGMA)),
                worst=CHANNELS[int(np.argmax(rms / SIGMA))], pos_mm=1e3 * float(np.max(mc.position_diff(
                    A[:, :3], B[:, :3]))), rot_mrad=1e3 * float(np.max(rot)), T_N=float(np.max(mx[6:])),
                complete=abs(a["t"][-1] - T_END) < 1e-9 and abs(b["t"][-1] - T_END) < 1e-9)


def write_case_variant(out, *, output_dt=None, atol=None):
    with open(CASE) as f:
        text = f.read()
    text = text.replace("lengths: " + os.path.basename(LENGTHS), "lengths: " + LENGTHS)
    if output_dt:
        text = text.replace("output_dt: 0.01", "output_dt: %.17g" % output_dt)
    if atol:
        text = text.replace("atol: 1e-09", "atol: %g" % atol)
    os.makedirs(out, exist_ok=True)
    path = os.path.join(out, "case_dt%s_atol%s.yaml" % (output_dt, atol))
    with open(path + ".tmp", "w") as f:
        f.write(text)
    mc.replace_if_changed(path + ".tmp", path)   # keeps the cache keys (modification times)
    return path


def cdpm_run(build, work, scheme, nodes, integrator, rtol=None, atol=None, rk4_k=None, cache=False):
    """One cdpm_dyn run; rk4_k: rk4 with h = 1e-3 / k (cdpm_dyn's rk4 step is output_dt / 20; output
    every 0.02 / k s, compared at the times the reference has). Returns (summary, channels) or (summary, None)."""
    label = "%s_%d_%s_r%s_a%s_k%s" % (scheme, nodes, integrator, rtol, atol, rk4_k)
    out = os.path.join(work, label)
    case = write_case_variant(work, output_dt=0.02 / rk4_k if rk4_k else None, atol=atol)
    args = ["--scheme", scheme, "--nodes", str(nodes), "--integrator", integrator] + (
        ["--rtol", "%g" % rtol] if rtol else [])
    if cache:
        res, tr = cv.cached_cdpm(build, case, out, args)
    else:
        res, tr = mc.run_cdpm(build, case, out, *args, check=False)
    return res, (channels_cdpm(tr) if tr is not None else None)


def cdpm_rk4(build, work, scheme, nodes):
    """rk4 at the largest step h = 1e-3 / k that cdpm_dyn accepts (its stability bound)."""
    for k in range(1, 200):
        res, ch = cdpm_run(build, work, scheme, nodes, "rk4", rk4_k=k)
        if ch is not None:
            return res, ch, 1e-3 / k
        if "stability limit" not in res.get("stderr", ""):
            return res, None, None
    return res, None, None


def md_run(sysd, nseg, pose0, cache_dir=None, **opt):
    kw = cv.moordyn_model(sysd, nseg, sysd["mass"], pose0)
    kw.update(t_out=T_OUT, tscheme="RK4", **opt)
    if cache_dir:
        os.makedirs(cache_dir, exist_ok=True)
        r = cv.cached_moordyn(cache_dir, "q3_%d_%s" % (nseg, "_".join("%s%g" % kv for kv in sorted(opt.items()))),
                              sysd, **kw)
    else:
        r = mc.run_moordyn(**kw)
    return r


def read_reference():
    ref = mc.read_csv(REFERENCE)
    return dict(t=ref["t"], Y=np.column_stack([ref[c] for c in CHANNELS]))


def reference(a):
    """Refines both codes; writes the reference (cdpm lumped, finest) and the refinement table."""
    sysd = load_sysd()
    work = os.path.join(a.cache, "cdpm")
    runs = {}
    ref_nodes = [int(v) for v in a.ref_nodes.split(",")]
    for scheme in ("lumped", "du2012"):
        for n in ref_nodes:
            res, ch = cdpm_run(a.build, work, scheme, n, "arkode_erk", rtol=REF_RTOL, atol=REF_ATOL, cache=True)
            if ch is None:
                sys.exit("reference run failed: %s" % res.get("stderr"))
            runs["cdpm %s %d nodes, ERK rtol %g" % (scheme, n, REF_RTOL)] = (ch, res["cpu_seconds"])
            print("  %s %d: %.1f s CPU" % (scheme, n, res["cpu_seconds"]), flush=True)
    pose0 = list(runs["cdpm lumped 41 nodes, ERK rtol %g" % REF_RTOL][0]["Y"][0, :6])
    for nseg in [n - 1 for n in ref_nodes]:
        r = md_run(sysd, nseg, pose0, cache_dir=os.path.join(a.cache, "md"), cfl=0.1)
        if r["status"] != "ok":
            sys.exit("MoorDyn %d failed: %s" % (nseg, r["status"]))
        runs["MoorDyn %d segments, RK4 CFL 0.1 (%.3g s)" % (nseg, r["dt_internal"])] = (channels_md(r), r["cpu"])
        print("  MoorDyn %d: %.1f s CPU" % (nseg, r["cpu"]), flush=True)
    ref_label = "cdpm lumped %d nodes, ERK rtol %g" % (ref_nodes[-1], REF_RTOL)
    ref = runs[ref_label][0]
    mc.write_csv(REFERENCE, ["t"] + CHANNELS, np.column_stack([ref["t"], ref["Y"]]), fmt="%.12g", comments=[
        "Converged reference of the FAST 50 m q1 -> q3 record (%s): %s" % (os.path.basename(CASE), ref_label),
        "made by scripts/moordyn/matched_accuracy.py --reference; distances of the other fine runs from it in %s"
        % os.path.basename(REF_RUNS)])
    # du2012 converges at first order in the end tensions and the position (41 -> 81 nodes halves its
    # distance from lumped 81): its Richardson limit 2 x(81) - x(41) is the independent check.
    du = ["cdpm du2012 %d nodes, ERK rtol %g" % (n, REF_RTOL) for n in ref_nodes[-2:]]
    if len(ref_nodes) >= 2:
        lo, hi = runs[du[0]][0], runs[du[1]][0]
        runs["cdpm du2012 first-order Richardson 2 x (%d) - (%d)" % (ref_nodes[-1], ref_nodes[-2])] = (
            dict(t=hi["t"], Y=2 * hi["Y"] - lo["Y"]), None)
    # every fine run against the reference; MoorDyn against cdpm lumped at equal nodes (the same discrete
    # model: what is left is the two codes); du2012's own refinement step
    pairs = [(l, ref_label) for l in runs if l != ref_label]
    for n in ref_nodes:
        pairs += [(l, "cdpm lumped %d nodes, ERK rtol %g" % (n, REF_RTOL)) for l in runs
                  if l.startswith("MoorDyn %d " % (n - 1)) and n != ref_nodes[-1]]
    if len(ref_nodes) >= 2:
        pairs.append((du[1], du[0]))
    rows = []
    for la, lb in pairs:
        d = distance(runs[la][0], runs[lb][0])
        rows.append([la, lb, d["E"], d["worst"], d["E_max"], d["pos_mm"], d["rot_mrad"], d["T_N"]])
    with open(REF_RUNS + ".tmp", "w") as f:
        f.write("# Refinement of both codes on fast50m_q3.yaml: distance of each run from another (the reference: "
                "cdpm lumped %d nodes). E_rms_nu: worst channel RMS difference in noise units (0.3 mm 0.3 mrad 3 N); "
                "E_max_nu: worst channel largest difference in noise units\n" % ref_nodes[-1])
        f.write("run,against,E_rms_nu,worst_channel,E_max_nu,max_pos_mm,max_rot_mrad,max_T_N\n")
        for r in rows:
            f.write("%s,%s,%.4g,%s,%.4g,%.4g,%.4g,%.4g\n" % tuple(r))
    mc.replace_if_changed(REF_RUNS + ".tmp", REF_RUNS)
    print("\n| run | against | E (RMS, noise units) | worst channel | max (noise units) | max pos [mm] | "
          "max rot [mrad] | max T [N] |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    for r in rows:
        print("| %s | %s | %.3g | %s | %.3g | %.3g | %.3g | %.3g |" % tuple(r))


def front_time(runs, E):
    """CPU time at error E along the cost/error front of runs [(cpu, err)], log-log interpolated
    between the bracketing runs; None if no run reaches E. A run is on the front if it is at least
    2 % more accurate than every cheaper run (a smaller step at the same segments changes the
    error in the fourth digit, which must not count as a front point)."""
    pts = sorted((c, e) for c, e in runs if np.isfinite(e))
    front = []
    for c, e in pts:
        if not front or e < 0.98 * front[-1][1]:
            front.append((c, e))
    for i, (c, e) in enumerate(front):
        if e <= E:
            if i == 0 or e == E:
                return c
            c0, e0 = front[i - 1]
            w = math.log(E / e0) / math.log(e / e0)
            return math.exp(math.log(c0) + w * (math.log(c) - math.log(c0)))
    return None


def sweep(a):
    sysd = load_sysd()
    ref = read_reference()
    work = tempfile.mkdtemp(prefix="cdpm_matched_")
    results = []

    def add(code, run, cpu, ch, extra=None):
        d = distance(ch, ref) if ch is not None else None
        r = dict(code=code, run=run, cpu=cpu, error=d["E"] if d and d["complete"] else float("nan"))
        if d:
            r.update(worst=d["worst"], error_max=d["E_max"], pos_mm=d["pos_mm"], rot_mrad=d["rot_mrad"], T_N=d["T_N"])
        r.update(extra or {})
        results.append(r)
        print("  %-52s CPU %7.2f s  E %6.2f (%s)" % (run, cpu if cpu else float("nan"), r["error"], r.get("worst")),
              flush=True)

    for path in (a.add.split(",") if a.add else []):   # runs measured by earlier invocations (--json)
        with open(path) as f:
            results += json.load(f)["runs"]
    for integ in ([] if a.skip_cdpm else a.integrator.split(",")):
        for scheme in a.schemes.split(","):
            for n in [int(v) for v in a.nodes.split(",")]:
                if integ == "rk4":
                    res, ch, h = cdpm_rk4(a.build, work, scheme, n)
                    add("cdpm", "cdpm %s %d nodes, rk4 h = %.3g s" % (scheme, n, h or float("nan")),
                        res.get("cpu_seconds"), ch, dict(scheme=scheme, nodes=n, integrator=integ, h=h,
                                                         steps=res.get("steps")))
                    continue
                for rtol in [float(v) for v in a.rtols.split(",")]:
                    res, ch = cdpm_run(a.build, work, scheme, n, integ, rtol=rtol)
                    add("cdpm", "cdpm %s %d nodes, %s rtol %g" % (scheme, n, integ, rtol), res.get("cpu_seconds"),
                        ch, dict(scheme=scheme, nodes=n, integrator=integ, rtol=rtol, steps=res.get("steps")))
    pose0 = list(ref["Y"][0, :6])
    if not a.skip_moordyn:
        for nseg in [int(v) for v in a.segments.split(",")]:
            for opt, what in ((dict(cfl=0.2), "CFL 0.2"), (dict(dtM=1e-4), "dt 1e-4 s")):
                r = md_run(sysd, nseg, pose0, **opt)
                label = "MoorDyn %d segments, RK4 %s" % (nseg, what)
                if r["status"] != "ok":
                    add("MoorDyn", label + " (%s)" % r["status"], None, None)
                    continue
                add("MoorDyn", label + " (step %.3g s)" % r["dt_internal"], r["cpu"], channels_md(r),
                    dict(segments=nseg, dt=r["dt_internal"]))
    matched = []
    md = [(r["cpu"], r["error"]) for r in results if r["code"] == "MoorDyn" and r["cpu"]]
    for E in [float(v) for v in a.levels.split(",")]:
        ok = [r for r in results if r["code"] == "cdpm" and r["cpu"] and r["error"] <= E]
        best = min(ok, key=lambda r: r["cpu"]) if ok else None
        t_md = front_time(md, E)
        mdok = [r for r in results if r["code"] == "MoorDyn" and r["cpu"] and r["error"] <= E]
        md_best = min(mdok, key=lambda r: r["cpu"]) if mdok else None
        matched.append(dict(level=E, cdpm=best["run"] if best else None, cdpm_cpu=best["cpu"] if best else None,
                            cdpm_error=best["error"] if best else None, moordyn_cpu_at_E=t_md,
                            moordyn_best=md_best["run"] if md_best else None,
                            moordyn_best_cpu=md_best["cpu"] if md_best else None,
                            moordyn_best_error=md_best["error"] if md_best else None,
                            ratio=t_md / best["cpu"] if best and t_md else None,
                            ratio_measured=md_best["cpu"] / best["cpu"] if best and md_best else None))
    side = [r for r in results if r["run"].startswith("cdpm du2012 41 nodes, arkode_erk rtol 1e-06")] + [
        r for r in results if r["run"].startswith("MoorDyn 20 segments, RK4 dt 1e-4 s")]
    doc = dict(case=os.path.relpath(CASE, mc.REPO), noise=NOISE, runs=results, matched=matched,
               side_by_side=side, cpu_model=mc.cpu_model())
    if a.json:
        with open(a.json, "w") as f:
            json.dump(doc, f, indent=1)
    print("\n| run | CPU [s] | E (RMS, noise units) | worst channel | max (noise units) | max pos [mm] | "
          "max rot [mrad] | max T [N] |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    for r in results:
        print("| %s | %s | %.3g | %s | %.3g | %.3g | %.3g | %.3g |" % (
            r["run"], "%.2f" % r["cpu"] if r["cpu"] else "-", r["error"], r.get("worst", "-"), r.get("error_max", np.nan),
            r.get("pos_mm", np.nan), r.get("rot_mrad", np.nan), r.get("T_N", np.nan)))
    print()
    for m in matched:
        if m["ratio"]:
            print("E <= %g noise units: MoorDyn %.2f s (front; cheapest measured: %s, %.2f s at %.2f), cheapest cdpm: %s, %.2f s "
                  "at %.2f: ratio %.1fx (cheapest measured runs: %.1fx)" % (
                      m["level"], m["moordyn_cpu_at_E"], m["moordyn_best"], m["moordyn_best_cpu"] or np.nan,
                      m["moordyn_best_error"] or np.nan, m["cdpm"], m["cdpm_cpu"], m["cdpm_error"], m["ratio"],
                      m["ratio_measured"] or np.nan))
        else:
            print("E <= %g noise units: %s" % (m["level"], "no cdpm run" if not m["cdpm"] else "no MoorDyn run"))
    return doc


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--build", default=os.path.join(mc.REPO, "build"))
    ap.add_argument("--cache", default=os.path.join(mc.REPO, "out", "matched"), help="reference runs' cache")
    ap.add_argument("--make-case", action="store_true")
    ap.add_argument("--reference", action="store_true", help="refine both codes, write the reference (slow)")
    ap.add_argument("--ref-nodes", default="41,81", help="cdpm nodes (MoorDyn: segments + 1) of the refinement; "
                    "the reference is cdpm lumped at the last")
    ap.add_argument("--integrator", default="arkode_erk,rk4", help="cdpm integrators (comma-separated)")
    ap.add_argument("--schemes", default="du2012,lumped")
    ap.add_argument("--nodes", default="11,21,41")
    ap.add_argument("--rtols", default="1e-6", help="for the adaptive integrators")
    ap.add_argument("--segments", default="10,20,40")
    ap.add_argument("--levels", default="0.05,0.3,1", help="error levels E (noise units) for the ratio")
    ap.add_argument("--skip-moordyn", action="store_true")
    ap.add_argument("--skip-cdpm", action="store_true")
    ap.add_argument("--add", default=None, help="include the runs of earlier --json outputs (comma-separated)")
    ap.add_argument("--json", default=None)
    a = ap.parse_args()
    if a.make_case or not os.path.exists(CASE):
        make_case(a.build)
    if a.reference or not os.path.exists(REFERENCE):
        reference(a)
        return
    sweep(a)


if __name__ == "__main__":
    main()

#!/usr/bin/env python3
"""Cross-validation of cdpm_dyn against MoorDyn v2 (issue 6).

    pip install moordyn numpy pyyaml
    python3 scripts/moordyn/crossval.py [--build build] [--cases single,hoist,fast50m] [--quick]

Three systems, each built once as a cdpm case driven by a cable-length table
(data/reference/moordyn/<case>.yaml + <case>_lengths.csv) and once as a MoorDyn model of the same
system (mdcommon.md_input: in air, no seabed, no drag or added mass; same EA, rho, segments, body
mass and inertia, anchors and attachments) driven by the same table:
  single   one 30 m cable from a fixed anchor to a 20 kg point mass, paid out 2 m at 1 m/s
  hoist    a vertical hoist: 100 m to 8 m with a 100 kg weight at 2 m/s (2 s velocity ramps)
  fast50m  the FAST 50 m line motion (data/fast50m.yaml): its lengths L1..L6(t) as cdpm_dyn
           computes them (the knots of its pose_path schedule, every 0.02 s)
Every run is compared with a converged cdpm reference (see REF_ORDER, reference_desc) by
the largest and the RMS distance of the end-effector over time, relative to the reference's
vibration amplitude (max |p - p_static|), and by the largest tension difference relative to the
reference's largest tension change.

Outputs: data/reference/moordyn/<case>_compare.csv (reference pose, vibration and tensions, and
every run's distance to it, every 0.05 s), data/reference/moordyn/summary.csv (one row per run) and
a markdown table on stdout. Raw runs are cached under out/moordyn/ (delete it to rerun).
"""
import argparse
import json
import math
import os
import pickle
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import mdcommon as mc  # noqa: E402

DATA = os.path.join(mc.REPO, "data", "reference", "moordyn")
FAST_EA, FAST_RHO = 2.39e6, 0.14        # Du et al. Table 2 (data/fast50m.yaml)
G = 9.8
# The converged reference: cdpm's lumped scheme at 81 and 161 nodes, rtol 1e-8, extrapolated to
# infinitely many nodes (Richardson) with the order REF_ORDER[case], x_ref = x_161 + (x_161 - x_81)
# / (2^p - 1), or the 161-node run where the order is None. The lumped scheme carries the
# attachment's half segment on the end-effector as MoorDyn does (commit c94e669), and the orders
# are the observed ones (observed_orders, data/reference/moordyn/convergence.csv; 41 / 81 / 161 nodes):
#  - single, hoist: the position converges at order 2.00 -> (4 x_161 - x_81) / 3. The tensions
#    (of the first and last element, as MoorDyn's are computed in mdcommon) at order 1.00 (hoist,
#    damped single; 1.35 on the undamped single): an element's tension is the cable's at l / 2
#    from the end, O(l) off (rho g l / 2 of weight) -> 2 x_161 - x_81.
#  - fast50m: not cleanly second order: 2.0 up to t = 2 s, 1.9-2.0 up to 5 s, 1.5-1.7 over the
#    whole run (position 1.54, rotation 1.70, tensions 1.57; the velocity steps at t = 0 and 10 s
#    excite many modes whose phases drift apart; 21 / 41 / 81 nodes are not yet asymptotic, 0.1-0.5)
#    -> no extrapolation: the 161-node run, whose uncertainty is about its distance from the
#    81-node run (run lu81r against the reference in summary.csv: 6.0 % of the vibration amplitude).
REF_ORDER = {"single": {"pose": 2, "tension": 1}, "hoist": {"pose": 2, "tension": 1},
             "fast50m": {"pose": None, "tension": None}}


def reference_desc(key):
    def one(p):
        return {None: "161 nodes (not extrapolated)", 1: "2 x (161 nodes) - (81 nodes) (first order)",
                2: "(4 x (161 nodes) - (81 nodes)) / 3 (second order)"}[p]
    o = REF_ORDER[key]
    if o["pose"] is None and o["tension"] is None:
        return "REFERENCE: cdpm lumped, 161 nodes, rtol 1e-8 (not extrapolated: not cleanly second order)"
    return "REFERENCE: cdpm lumped, rtol 1e-8, Richardson: pose %s, tensions %s" % (one(o["pose"]), one(o["tension"]))


# ------------------------------------------------------------------ the systems
def smooth_ramp_lengths(L0, L1, v, t_hold0, t_ramp, t_hold1, dt=0.01):
    """Length table: hold L0, accelerate over t_ramp (velocity (1 - cos) ramp) to speed v, go at
    v, decelerate over t_ramp, hold L1. Returns t, L (column)."""
    sign = 1.0 if L1 > L0 else -1.0
    d_ramp = v * t_ramp / 2.0
    t_const = (abs(L1 - L0) - 2 * d_ramp) / v
    t1 = t_hold0 + t_ramp
    t2 = t1 + t_const
    t3 = t2 + t_ramp
    t_end = t3 + t_hold1
    t = np.round(np.arange(0.0, t_end + dt / 2, dt), 10)
    s = np.zeros_like(t)
    for k, tt in enumerate(t):
        if tt <= t_hold0:
            s[k] = 0.0
        elif tt <= t1:
            u = tt - t_hold0
            s[k] = v / 2 * (u - t_ramp / math.pi * math.sin(math.pi * u / t_ramp))
        elif tt <= t2:
            s[k] = d_ramp + v * (tt - t1)
        elif tt <= t3:
            u = tt - t2
            s[k] = d_ramp + v * t_const + v / 2 * (u + t_ramp / math.pi * math.sin(math.pi * u / t_ramp))
        else:
            s[k] = abs(L1 - L0)
    return t, (L0 + sign * s)[:, None], t_end


def hanging_guess(L, m):
    """Start guess below the anchor, stretched by the weight: exactly -L would give cdpm's
    equilibrium solver a vertical chain with a zero-tension last element (README: cdpm fails)."""
    return [0.0, 0.0, -L * (1.0 + (m + FAST_RHO * L / 2) * G / FAST_EA)]


def system_single():
    # A 20 ms velocity ramp: the 50 kg mass bounces on the cable's axial mode (6.2 Hz) with an
    # amplitude v / omega = 2.6 mm, under the static stretch of 6.4 mm (the cable stays taut).
    t, L, t_end = smooth_ramp_lengths(30.0, 30.5, 0.1, 0.2, 0.02, 2.0)
    return dict(
        name="single cable, 50 kg point mass, paid out 30 -> 30.5 m at 0.1 m/s",
        point_mass=True, mass=50.0, pose=hanging_guess(30.0, 50.0), EA=FAST_EA, rho=FAST_RHO,
        cables=[dict(name="c1", anchor=[0.0, 0.0, 0.0])], t=t, L=L, t_end=t_end, output_dt=0.01)


def system_hoist():
    # 2 s velocity ramps (1.6 m/s^2 at most): with 0.5 s ramps the weight bounces off the cable
    # (its vibration exceeds the static stretch) and the run is a slack-and-snap study instead.
    t, L, t_end = smooth_ramp_lengths(100.0, 8.0, 2.0, 0.5, 2.0, 2.0)
    return dict(
        name="vertical hoist, 100 kg, 100 -> 8 m at 2 m/s",
        point_mass=True, mass=100.0, pose=hanging_guess(100.0, 100.0), EA=FAST_EA, rho=FAST_RHO,
        cables=[dict(name="c1", anchor=[0.0, 0.0, 0.0])], t=t, L=L, t_end=t_end, output_dt=0.01)


def system_fast50m(build, cache):
    case = mc.load_case(os.path.join(mc.REPO, "data", "fast50m.yaml"))
    out = os.path.join(cache, "pose_path_du2012")
    res, tr = cached_cdpm(build, os.path.join(mc.REPO, "data", "fast50m.yaml"), out, [])
    # Every other output row is a knot of cdpm's pose_path schedule (every 0.02 s), so the table
    # below with the same Hermite interpolation is cdpm's L(t) exactly.
    idx = np.arange(0, len(tr["t"]), 2)
    L = np.column_stack([tr["L%d" % (j + 1)][idx] for j in range(6)])
    ee = case["end_effector"]
    return dict(
        name="FAST 50 m line motion q1 -> q2 (data/fast50m.yaml)",
        point_mass=False, mass=float(ee["mass"]), inertia=[float(v) for v in ee["inertia"]],
        pose=[float(v) for v in ee["pose"]], EA=FAST_EA, rho=FAST_RHO,
        cables=[dict(name=c["name"], anchor=[float(v) for v in c["anchor"]],
                     attachment=[float(v) for v in c["attachment"]]) for c in case["cables"]],
        t=tr["t"][idx], L=L, t_end=14.0, output_dt=0.01)


def write_case(sysd, key, nodes=21, directory=DATA, file_name=None, effects="{}", generator="crossval.py"):
    """The cdpm case of a system (lengths table next to it); returns the path."""
    n = len(sysd["cables"])
    lengths = os.path.join(DATA, key + "_lengths.csv")
    if directory == DATA:
        cols = ["t"] + ["L%d" % (j + 1) for j in range(n)]
        mc.write_csv(lengths, cols, np.column_stack([sysd["t"], sysd["L"]]), fmt="%.17g")
    rel = os.path.relpath(lengths, directory)
    ee = {"type": "point_mass" if sysd["point_mass"] else "rigid_body",
          "mass": sysd["mass"], "pose": sysd["pose"]}
    if not sysd["point_mass"]:
        ee["inertia"] = sysd["inertia"]
    # length: L(0) of the table, so that cdpm does not need inverse statics at the guess pose.
    cables = [dict(c, type="cable", length=float(sysd["L"][0, j])) for j, c in enumerate(sysd["cables"])]
    text = mc.case_yaml(
        name=sysd["name"], gravity=[0, 0, -G], end_effector=ee,
        cable_types={"cable": {"EA": sysd["EA"], "rho": sysd["rho"]}}, cables=cables, nodes=nodes,
        scheme="du2012", drive="  lengths: %s\n" % rel, effects=effects,
        simulation={"t_end": sysd["t_end"], "output_dt": sysd["output_dt"], "integrator": "auto",
                    "rtol": 1.0e-6, "atol": 1.0e-9})
    os.makedirs(directory, exist_ok=True)
    path = os.path.join(directory, file_name or key + ".yaml")
    with open(path + ".tmp", "w") as f:
        f.write("# Generated by scripts/moordyn/%s: the cdpm side of the MoorDyn cross-validation.\n" % generator)
        f.write(text)
    mc.replace_if_changed(path + ".tmp", path)
    return path


# ------------------------------------------------------------------ runs (cached)
def cached_cdpm(build, case, out, args):
    key = json.dumps([case, args, os.path.getmtime(case), os.path.getmtime(mc.cdpm_exe(build))])
    stamp = os.path.join(out, "cache_key.json")
    if os.path.exists(stamp) and open(stamp).read() == key:
        with open(os.path.join(out, "result.pkl"), "rb") as f:
            return pickle.load(f)
    os.makedirs(out, exist_ok=True)
    res, tr = mc.run_cdpm(build, case, out, *args, check=False)
    with open(os.path.join(out, "result.pkl"), "wb") as f:
        pickle.dump((res, tr), f)
    with open(stamp, "w") as f:
        f.write(key)
    return res, tr


EQ_FAILED = "static equilibrium of the discretised system failed"
GUESS_DZ = 1e-3   # m: the shifted start guess of the equilibrium solve (cached_cdpm_guess)


def cached_cdpm_guess(build, case, sysd, key, cache, out, args):
    """cached_cdpm, and where cdpm_dyn's static equilibrium at t = 0 fails from the case's pose
    guess (KINSol: 'The line search algorithm was unable to find an iterate sufficiently distinct
    from the current iterate'; with the lumped scheme on FAST 50 m at 61, 71, 81, 101 and 121 nodes
    from the case's guess, not at 21, 41, 91 or 161; at 81 nodes it succeeds from z - 20, - 10 and
    + 1 mm and fails from - 1 and + 10 mm), the same run from a start guess GUESS_DZ higher. The
    equilibrium it finds is the same (from z - 20, - 10 and + 1 mm: within 1e-11 m and 1e-11 rad).
    Since commit b453322 (the wrench balance accepted at its noise floor) cdpm_dyn no longer fails
    there (FAST 50 m, lumped, 81 and 161 nodes: tests/dynamics); this is kept for robustness only.
    Returns (status, trajectory, True if the shifted guess was used)."""
    flag = os.path.join(out, "guess_shifted.json")
    first = json.dumps([case, args, os.path.getmtime(case), os.path.getmtime(mc.cdpm_exe(build))])
    if not (os.path.exists(flag) and open(flag).read() == first):
        res, tr = cached_cdpm(build, case, out, args)
        if tr is not None or EQ_FAILED not in res.get("stderr", ""):
            return res, tr, False
    pose = list(sysd["pose"])
    pose[2] += GUESS_DZ
    c2 = write_case(dict(sysd, pose=pose), key, directory=os.path.join(cache, "cases"),
                    file_name="%s_guess_dz%g.yaml" % (key, GUESS_DZ))
    res, tr = cached_cdpm(build, c2, out, args)
    with open(flag, "w") as f:
        f.write(first)
    return res, tr, True


def cached_moordyn(cache, label, sysd, **kw):
    path = os.path.join(cache, "md_" + label + ".pkl")
    key = "v2" + repr(sorted((k, v) for k, v in kw.items() if k not in ("body", "point_mass", "schedule", "t_out"))) + repr(
        kw.get("body", kw.get("point_mass"))) + repr((sysd["t"].tolist(), sysd["L"].tolist(), len(kw["t_out"])))
    if os.path.exists(path):
        with open(path, "rb") as f:
            k, r = pickle.load(f)
        if k == key:
            return r
    r = mc.run_moordyn(**kw)
    with open(path, "wb") as f:
        pickle.dump((key, r), f)
    return r


def moordyn_model(sysd, nseg, mass, pose):
    n = len(sysd["cables"])
    cables = [dict(anchor=c["anchor"], attach=c.get("attachment"), L=sysd["L"][0, j])
              for j, c in enumerate(sysd["cables"])]
    kw = dict(cables=cables, EA=sysd["EA"], rho=sysd["rho"], nseg=nseg, g=G,
              schedule=mc.Hermite(sysd["t"], sysd["L"]), t_end=sysd["t_end"])
    if sysd["point_mass"]:
        kw["point_mass"] = dict(pos=pose[:3], mass=mass)
    else:
        kw["body"] = dict(pose=pose, mass=mass, inertia=sysd["inertia"])
    assert n == len(cables)
    return kw


# ------------------------------------------------------------------ comparison
def as_run(tr_or_md, dof, n, is_md):
    if is_md:
        return dict(t=tr_or_md["t"], pose=tr_or_md["pose"], T=tr_or_md["T"], P=tr_or_md["P"])
    T, P = mc.cdpm_tensions(tr_or_md, n)
    return dict(t=tr_or_md["t"], pose=mc.cdpm_pose(tr_or_md, dof), T=T, P=P)


def compare(run, ref, dof):
    K = min(len(run["t"]), len(ref["t"]))
    dp = mc.position_diff(run["pose"][:K], ref["pose"][:K])
    dr = mc.rotation_diff(run["pose"][:K], ref["pose"][:K]) if dof == 6 else np.zeros(K)
    dT = np.maximum(np.abs(run["T"][:K] - ref["T"][:K]).max(axis=1), np.abs(run["P"][:K] - ref["P"][:K]).max(axis=1))
    return dp, dr, dT


def extrapolate(hi, lo, order):
    """Richardson from runs at 2 h (lo) and h (hi) for an error O(h^order); order None: hi."""
    return hi if order is None else hi + (hi - lo) / (2.0 ** order - 1.0)


def observed_orders(cache, dof, n):
    """The observed order of convergence of the lumped scheme from the cached runs lu41r, lu81r and
    lu161 (all rtol 1e-8; 40, 80, 160 elements): p = log2(d(41, 81) / d(81, 161)), d the largest
    difference over the run of the position, rotation angle or tensions (both ends, all cables).
    Returns a list of dicts (quantity, d_41_81, d_81_161, order)."""
    def load(label):
        with open(os.path.join(cache, label, "result.pkl"), "rb") as f:
            return as_run(pickle.load(f)[1], dof, n, False)
    r41, r81, r161 = load("lu41r"), load("lu81r"), load("lu161")
    out = []
    d1, d2 = compare(r41, r81, dof), compare(r81, r161, dof)
    for k, q in enumerate(("position", "rotation", "tension")):
        if q == "rotation" and dof != 6:
            continue
        a_, b_ = float(d1[k].max()), float(d2[k].max())
        out.append(dict(quantity=q, d_41_81=a_, d_81_161=b_, order=math.log2(a_ / b_) if b_ > 0 else float("nan")))
    return out


def build_reference(cache, dof, n, key):
    """The extrapolated reference (REF_ORDER[key]) from the cached runs lu81r and lu161: (run dict,
    columns with pose and vibration, vibration amplitude (m), rotation amplitude (rad), where the
    static pose came from)."""
    order = REF_ORDER[key]

    def load(label):
        with open(os.path.join(cache, label, "result.pkl"), "rb") as f:
            return pickle.load(f)
    lo = as_run(load("lu81r")[1], dof, n, False)
    hi = as_run(load("lu161")[1], dof, n, False)
    ref = {k: extrapolate(hi[k], lo[k], order["pose" if k == "pose" else "tension"]) if k != "t" else hi[k]
           for k in hi}
    # The vibration is measured about the static pose along the path, extrapolated the same
    # way. cdpm_dyn's static reference fails on the vertical single cable at >= 81 nodes
    # (README: a cdpm bug), and with the lumped scheme on FAST 50 m at 81 and 161 nodes (54 and 121
    # of 1401 outputs); then the static pose comes from the finest run where it succeeded.
    static = {}
    for label in ("lu161", "lu81r", "lu41", "lu21"):
        if not os.path.exists(os.path.join(cache, label, "result.pkl")):
            continue
        r2, tr2 = load(label)
        if r2.get("static_reference_failures", 1) == 0:
            static[label] = mc.cdpm_static_pose(tr2, dof)
    if "lu161" in static and order["pose"] is None:
        ps, static_from = static["lu161"], "run lu161"
    elif "lu161" in static and "lu81r" in static:
        ps, static_from = extrapolate(static["lu161"], static["lu81r"], order["pose"]), "extrapolated like the reference"
    else:
        label = next(l for l in ("lu161", "lu81r", "lu41", "lu21") if l in static)
        ps, static_from = static[label], "run " + label
    ref_tr = {c: ref["pose"][:, k] for k, c in enumerate(["x", "y", "z", "alpha", "beta", "gamma"][:dof])}
    ref_tr["vib_trans"] = mc.position_diff(ref["pose"], ps)
    if dof == 6:
        ref_tr["vib_rot"] = mc.rotation_diff(ref["pose"], ps)
    vib = float(np.nanmax(ref_tr["vib_trans"]))
    vib_rot = float(np.nanmax(ref_tr["vib_rot"])) if dof == 6 else float("nan")
    return ref, ref_tr, vib, vib_rot, static_from


BA_SINGLE = 1200.0  # N s: Kelvin-Voigt cable damping for the damped single-cable comparison


def damped_single(a, sysd, cache, conv_rows):
    """The single cable with internal damping on purpose: cdpm's cable_damping (coefficient, N s)
    against MoorDyn's BA (N s), both Kelvin-Voigt, T = EA eps + c d(eps)/dt. The damping ratio of
    the 6.2 Hz bounce is about BA / (L 2 sqrt(k m)) = 1 %. One difference is known: MoorDyn's
    strain rate is (d lstr / dt) / l, without the rate of the unstretched length, so paying out
    at Ldot adds BA Ldot / L (4 N here) to its tension while the length changes."""
    key, dof, n = "single_damped", 3, 1
    eff = "{cable_damping: {coefficient: %r}}" % BA_SINGLE
    cdir = os.path.join(cache, "damped")
    case = write_case(sysd, "single", directory=os.path.join(cdir, "cases"), file_name="single_damped.yaml",
                      effects=eff)
    runs = {}

    def cdpm(label, desc, scheme, nodes, rtol=None):
        c = case
        args = ["--scheme", scheme, "--nodes", nodes] + (["--rtol", rtol] if rtol else [])
        res, tr = cached_cdpm(a.build, c, os.path.join(cdir, label), [str(x) for x in args])
        runs[label] = (desc, as_run(tr, dof, n, False) if tr is not None else None, res.get("wall_seconds"),
                       "ok" if tr is not None else res.get("message", "failed"))
        return tr
    cdpm("du21", "cdpm du2012, 21 nodes, cable_damping %g N s" % BA_SINGLE, "du2012", 21)
    tr_lu21 = cdpm("lu21", "cdpm lumped, 21 nodes, cable_damping %g N s" % BA_SINGLE, "lumped", 21)
    cdpm("lu41r", "cdpm lumped, 41 nodes, rtol 1e-8, damped", "lumped", 41, rtol=1e-8)
    cdpm("lu81r", "cdpm lumped, 81 nodes, rtol 1e-8, damped", "lumped", 81, rtol=1e-8)
    cdpm("lu161", "cdpm lumped, 161 nodes, rtol 1e-8, damped", "lumped", 161, rtol=1e-8)
    t_out = np.round(np.arange(0, int(round(sysd["t_end"] / sysd["output_dt"])) + 1) * sysd["output_dt"], 10)
    # MoorDyn's CFL number ignores the damping: at CFL 0.15 (and 20 or 80 segments) RK4 blows up
    # (the damping eigenvalues ~ 4 BA / (rho l^2) leave RK4's stability region); these CFL numbers
    # keep h 4 BA / (rho l^2) < 2.
    for label, nseg, cfl in (("md20_cfl015", 20, 0.15), ("md20", 20, 0.04), ("md80", 80, 0.01)):
        kw = moordyn_model(sysd, nseg, sysd["mass"], mc.cdpm_pose(tr_lu21, dof)[0].tolist())
        kw.update(t_out=t_out, tscheme="RK4", cfl=cfl, BA=BA_SINGLE)
        r = cached_moordyn(cdir, label, sysd, **kw)
        runs[label] = ("MoorDyn %d segments, RK4, CFL %g, BA %g N s" % (nseg, cfl, BA_SINGLE),
                       r if r["status"] == "ok" else None, r.get("wall"),
                       r["status"] if r["status"] == "ok" else "%s at t = %.3f s" % (r["status"], r["t_reached"]))
    undamped = None
    with open(os.path.join(cache, "lu161", "result.pkl"), "rb") as f:
        undamped = as_run(pickle.load(f)[1], dof, n, False)
    for o in observed_orders(cdir, dof, n):
        conv_rows.append(dict(case=key, ref_order=REF_ORDER["single"][
            "tension" if o["quantity"] == "tension" else "pose"], **o))
        print("  damped: %-8s |x41 - x81| = %.4g, |x81 - x161| = %.4g, order %.2f" % (
            o["quantity"], o["d_41_81"], o["d_81_161"], o["order"]))
    ref, _, vib, _, _ = build_reference(cdir, dof, n, "single")
    print("\n### single cable with cable damping %g N s (MoorDyn BA)\n" % BA_SINGLE)
    print("reference (Richardson, damped) vibration amplitude %.4g mm; the damping moves the undamped reference "
          "by up to %.4g mm\n" % (1e3 * vib, 1e3 * compare(ref, undamped, dof)[0].max()))
    print("| run | max dist [% of vib] | RMS dist [% of vib] | max dT [N] |")
    print("| --- | --- | --- | --- |")
    rows = []
    for label, (desc, run, wall, status) in runs.items():
        if run is None:
            print("| %s: %s | %s | | |" % (label, desc, status))
            continue
        dp, _, dT = compare(run, ref, dof)
        rows.append(dict(case=key, run=label, description=desc, status=status, wall_s=wall, vib_amplitude_m=vib,
                         max_dist_m=dp.max(), rms_dist_m=float(np.sqrt(np.mean(dp ** 2))), max_dT_N=dT.max(),
                         max_dist_rel=dp.max() / vib, rms_dist_rel=float(np.sqrt(np.mean(dp ** 2))) / vib))
        print("| %s: %s | %.2f | %.2f | %.2f |" % (label, desc, 100 * dp.max() / vib,
                                                  100 * np.sqrt(np.mean(dp ** 2)) / vib, dT.max()))
    return rows


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--build", default=os.path.join(mc.REPO, "build"))
    ap.add_argument("--cache", default=os.path.join(mc.REPO, "out", "moordyn"))
    ap.add_argument("--cases", default="single,hoist,fast50m")
    ap.add_argument("--quick", action="store_true", help="skip the 81/161-node runs (no reference)")
    a = ap.parse_args()
    os.makedirs(DATA, exist_ok=True)
    summary_rows, conv_rows = [], []
    for key in a.cases.split(","):
        cache = os.path.join(a.cache, key)
        os.makedirs(cache, exist_ok=True)
        sysd = {"single": system_single, "hoist": system_hoist}.get(key)
        sysd = sysd() if sysd else system_fast50m(a.build, cache)
        dof = 3 if sysd["point_mass"] else 6
        n = len(sysd["cables"])
        case = write_case(sysd, key)
        print("\n## %s (%s)\n" % (key, sysd["name"]), flush=True)

        runs = {}   # label -> (description, run dict, wall seconds, status)

        def cdpm(label, desc, scheme, nodes, rtol=None, integrator=None):
            c = case
            args = ["--scheme", scheme, "--nodes", nodes] + (["--rtol", rtol] if rtol else []) + (
                ["--integrator", integrator] if integrator else [])
            res, tr, shifted = cached_cdpm_guess(a.build, c, sysd, key, cache, os.path.join(cache, label),
                                                 [str(x) for x in args])
            if shifted:
                desc += " (equilibrium start guess z + %g mm: from the case's guess cdpm's solver fails)" % (
                    1e3 * GUESS_DZ)
            if tr is None:
                print("  %s: cdpm FAILED: %s" % (label, res.get("stderr", "")), flush=True)
                runs[label] = (desc, None, None, res.get("message", "failed"))
                return None
            runs[label] = (desc, as_run(tr, dof, n, False), res["wall_seconds"], "ok")
            return tr

        def moordyn(label, desc, nseg, mass, pose, **opt):
            kw = moordyn_model(sysd, nseg, mass, pose)
            kw.update(t_out=np.round(np.arange(0, int(round(sysd["t_end"] / sysd["output_dt"])) + 1)
                                     * sysd["output_dt"], 10), **opt)
            r = cached_moordyn(cache, label, sysd, **kw)
            runs[label] = (desc + " [step %.3g s, CFL %.3g]" % (r.get("dt_internal", float("nan")),
                                                                r.get("cfl_internal", float("nan"))),
                           r if r["status"] == "ok" else None, r.get("wall"), r["status"])
            if r["status"] != "ok":
                print("  %s: MoorDyn %s at t = %.3f s" % (label, r["status"], r["t_reached"]), flush=True)
            return r

        # cdpm at the shipped node count and finer, both schemes. The lumped scheme is MoorDyn's
        # discrete model (the attachment's half segment rides on the end-effector in both).
        cdpm("du21", "cdpm du2012, 21 nodes", "du2012", 21)
        tr_lu21 = cdpm("lu21", "cdpm lumped, 21 nodes", "lumped", 21)
        for nn in (41, 81):
            cdpm("lu%d" % nn, "cdpm lumped, %d nodes" % nn, "lumped", nn)
            cdpm("du%d" % nn, "cdpm du2012, %d nodes" % nn, "du2012", nn)
        if not a.quick:
            # The reference: cdpm's lumped scheme at 81 and 161 nodes (rtol 1e-8), extrapolated to
            # infinitely many nodes (REF_ORDER, reference_desc); lu41r gives the observed order
            # of convergence (observed_orders) that the extrapolation rests on.
            cdpm("lu41r", "cdpm lumped, 41 nodes, rtol 1e-8", "lumped", 41, rtol=1e-8)
            cdpm("lu81r", "cdpm lumped, 81 nodes, rtol 1e-8", "lumped", 81, rtol=1e-8)
            cdpm("lu161", "cdpm lumped, 161 nodes, rtol 1e-8", "lumped", 161, rtol=1e-8)
            cdpm("du161", "cdpm du2012, 161 nodes, rtol 1e-8", "du2012", 161, rtol=1e-8)

        # MoorDyn: its IC solver starts from the equilibrium of its own discrete model, which is
        # cdpm's lumped model at 21 nodes (run lu21).
        pose0 = mc.cdpm_pose(tr_lu21, dof)[0].tolist() if tr_lu21 is not None else sysd["pose"]
        # MoorDyn fixes its time step from the CFL number at t = 0; segments that shorten (the
        # hoist) raise the CFL number with them, so the step is chosen for the shortest length.
        k = float(np.min(sysd["L"] / sysd["L"][0]))
        cfl = lambda c: c * k  # noqa: E731
        at = "" if k > 0.99 else " (at the shortest length)"
        m_md = sysd["mass"]
        moordyn("md20", "MoorDyn 20 segments, RK4, CFL 0.15" + at, 20, m_md, pose0, tscheme="RK4", cfl=cfl(0.15))
        moordyn("md20_cfl05", "MoorDyn 20 segments, RK4, CFL 0.05" + at, 20, m_md, pose0, tscheme="RK4",
                cfl=cfl(0.05))
        for ns in (40, 80):
            moordyn("md%d" % ns, "MoorDyn %d segments, RK4, CFL 0.15%s" % (ns, at), ns, m_md, pose0, tscheme="RK4",
                    cfl=cfl(0.15))

        if not all(l in runs and runs[l][1] is not None for l in ("lu81r", "lu161")):
            print("  (no reference: --quick or a reference run failed)")
            continue
        if "lu41r" in runs and runs["lu41r"][1] is not None:
            print("observed order of the lumped scheme (41 / 81 / 161 nodes, rtol 1e-8; reference extrapolated "
                  "with order %s):" % REF_ORDER[key])
            for o in observed_orders(cache, dof, n):
                conv_rows.append(dict(case=key, ref_order=REF_ORDER[key][
                    "tension" if o["quantity"] == "tension" else "pose"], **o))
                print("  %-8s |x41 - x81| = %.4g, |x81 - x161| = %.4g, order %.2f" % (
                    o["quantity"], o["d_41_81"], o["d_81_161"], o["order"]))
        ref, ref_tr, vib, vib_rot, static_from = build_reference(cache, dof, n, key)
        runs = dict([("ref", (reference_desc(key), ref, None, "ok"))] + list(runs.items()))
        T_all = np.hstack([ref["T"], ref["P"]])
        dT_ref = float(np.max(np.abs(T_all - T_all[0])))
        print("reference: vibration amplitude %.4g mm%s (static pose: %s); largest tension change %.4g N\n" % (
            1e3 * vib, (", %.4g mrad" % (1e3 * vib_rot)) if dof == 6 else "", static_from, dT_ref))
        print("| run | max dist [% of vib] | RMS dist [% of vib] | max rot [% of vib] | max dT [% of tension change] | max dist [mm] | max dT [N] | wall [s] |")
        print("| --- | --- | --- | --- | --- | --- | --- | --- |")
        cmp_cols = {"t": ref["t"], "vib_trans": ref_tr["vib_trans"]}
        for c in ["x", "y", "z", "alpha", "beta", "gamma"][:dof]:
            cmp_cols[c] = ref_tr[c]
        for j in range(n):
            cmp_cols["T%d" % (j + 1)] = ref["T"][:, j]
        if dof == 6:
            cmp_cols["vib_rot"] = ref_tr["vib_rot"]
        for label, (desc, run, wall, status) in runs.items():
            row = dict(case=key, run=label, description=desc, status=status, wall_s=wall,
                       vib_amplitude_m=vib, vib_amplitude_rad=vib_rot, tension_change_N=dT_ref)
            if run is None:
                print("| %s: %s | %s | | | | | | |" % (label, desc, status))
                summary_rows.append(row)
                continue
            dp, dr, dT = compare(run, ref, dof)
            row.update(max_dist_m=dp.max(), rms_dist_m=float(np.sqrt(np.mean(dp ** 2))), max_rot_rad=dr.max(),
                       max_dT_N=dT.max(), max_dist_rel=dp.max() / vib, rms_dist_rel=float(np.sqrt(np.mean(dp ** 2))) / vib,
                       max_rot_rel=dr.max() / vib_rot if dof == 6 else float("nan"), max_dT_rel=dT.max() / dT_ref,
                       max_tension_N=float(np.max(np.hstack([run["T"], run["P"]]))))
            summary_rows.append(row)
            print("| %s: %s | %.2f | %.2f | %s | %.2f | %.4f | %.2f | %s |" % (
                label, desc, 100 * row["max_dist_rel"], 100 * row["rms_dist_rel"],
                "%.2f" % (100 * row["max_rot_rel"]) if dof == 6 else "-", 100 * row["max_dT_rel"],
                1e3 * row["max_dist_m"], row["max_dT_N"], "%.2f" % wall if wall is not None else ""), flush=True)
            if label not in ("ref",):
                full = np.full(len(ref["t"]), np.nan)
                full[:len(dp)] = dp
                cmp_cols["dist_" + label] = full
                if dof == 6:
                    full = np.full(len(ref["t"]), np.nan)
                    full[:len(dr)] = dr
                    cmp_cols["rot_" + label] = full
                full = np.full(len(ref["t"]), np.nan)
                full[:len(dT)] = dT
                cmp_cols["dT_" + label] = full
        if key == "single":
            summary_rows += damped_single(a, sysd, cache, conv_rows)
        step = max(1, int(round(0.05 / sysd["output_dt"])))
        cols = list(cmp_cols)
        table = np.column_stack([np.asarray(cmp_cols[c], float)[::step] for c in cols])
        mc.write_csv(os.path.join(DATA, key + "_compare.csv"), cols, table, fmt="%.6g", comments=[
            "cdpm vs MoorDyn cross-validation, case %s: %s" % (key, sysd["name"]),
            "made by scripts/moordyn/crossval.py; every 0.05 s. Reference (x.., T.., vib_*): " + runs["ref"][0],
            "dist_<run> = |p_run - p_ref| (m), rot_<run> = rotation angle between them (rad), "
            "dT_<run> = max over cables and both ends of |T_run - T_ref| (N); runs: " +
            "; ".join("%s = %s" % (l, d[0]) for l, d in runs.items() if l != "ref")])
    if summary_rows:
        cols = ["case", "run", "status", "max_dist_rel", "rms_dist_rel", "max_rot_rel", "max_dT_rel", "max_dist_m",
                "rms_dist_m", "max_rot_rad", "max_dT_N", "max_tension_N", "vib_amplitude_m", "vib_amplitude_rad",
                "tension_change_N", "wall_s", "description"]
        path = os.path.join(DATA, "summary.csv")
        old = []
        if os.path.exists(path):  # keep the rows of cases not rerun
            import csv
            with open(path) as f:
                old = [r for r in csv.DictReader(l for l in f if not l.startswith("#"))
                       if r["case"] not in {r2["case"] for r2 in summary_rows}]
        with open(path + ".tmp", "w") as f:
            f.write("# cdpm vs MoorDyn cross-validation (scripts/moordyn/crossval.py); *_rel: relative to the "
                    "reference's vibration amplitude (dist, rot) or largest tension change (dT); wall_s: integration "
                    "only (MoorDyn: its Step() loop incl. Python calls) on %s\n" % mc.cpu_model())
            f.write(",".join(cols) + "\n")
            for r in old + summary_rows:
                vals = []
                for c in cols:
                    v = r.get(c, "")
                    if isinstance(v, float):
                        v = "%.6g" % v
                    v = str(v if v is not None else "")
                    vals.append('"%s"' % v if "," in v else v)
                f.write(",".join(vals) + "\n")
        os.replace(path + ".tmp", path)
    if conv_rows:
        write_rows(os.path.join(DATA, "convergence.csv"), conv_rows,
                   ["case", "quantity", "d_41_81", "d_81_161", "order", "ref_order"],
                   "# scripts/moordyn/crossval.py: observed order of convergence of cdpm's lumped scheme, "
                   "order = log2(d_41_81 / d_81_161), d the largest difference over the run between the runs at "
                   "41, 81 and 161 nodes (rtol 1e-8) of the end-effector position (m), its rotation (rad) or the "
                   "tensions (N, all cables, both ends); ref_order: the order the reference is extrapolated with "
                   "(empty: not extrapolated, the 161-node run)\n")


def write_rows(path, rows, cols, header):
    """A CSV of dict rows; the rows of cases not in `rows` are kept from the existing file."""
    old = []
    if os.path.exists(path):
        import csv
        with open(path) as f:
            done = {r["case"] for r in rows}
            old = [r for r in csv.DictReader(l for l in f if not l.startswith("#")) if r["case"] not in done]
    with open(path + ".tmp", "w") as f:
        f.write(header)
        f.write(",".join(cols) + "\n")
        for r in old + rows:
            vals = []
            for c in cols:
                v = r.get(c, "")
                v = "%.6g" % v if isinstance(v, float) else str(v if v is not None else "")
                vals.append('"%s"' % v if "," in v else v)
            f.write(",".join(vals) + "\n")
    os.replace(path + ".tmp", path)


if __name__ == "__main__":
    main()

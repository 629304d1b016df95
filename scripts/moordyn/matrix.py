#!/usr/bin/env python3
"""The diagnosis test matrix of issue 12: records that cdpm did not make, each with a known hidden
effect (or none), diagnosed by cdpm_compare; writes the README table.

    pip install moordyn numpy pyyaml
    python3 scripts/moordyn/matrix.py --build build            # generate (cached) and diagnose
    python3 scripts/moordyn/matrix.py --build build --only ea_large,null_a

System: make_compare_data.py's single cable (EA 2.39e6 N, rho 0.14 kg/m, 30 -> 30.5 m at
0.1 m/s, 50 kg point mass, 7.22 s at 100 Hz), measured x, y, z, T1, P1 with the same noise
(0.5 mm, 20 N) and 1 % missing cells; the model compared is du2012 at 21 nodes (case.yaml).

Generators (independent of the model under test):
  moordyn   MoorDyn v2 (PyPI), 80 segments, RK4 at CFL 0.15: refinement to 160 segments moves
            the null record by REFINE_NOTE (written to refinement.json, in noise units)
  lumped    cdpm's other scheme, lumped masses at 81 nodes, rtol 1e-8 (for effects MoorDyn has
            no input for: a steady wind force on the mass, cable stored behind the anchor)
Effects made by the generator: mass, EA, length offset, internal damping (MoorDyn BA), wind and
extra length (lumped); sensor effects (bias, latency) are applied to the generator's output.
Outlier copies: one tension cell of a record raised by 100 sigma.

Writes data/reference/moordyn/matrix/: case.yaml, lengths.csv, <record>.csv, truth.json,
refinement.json, results.csv, table.md (the README table). Runs are cached in out/moordyn/matrix/.
"""
import argparse
import json
import os
import subprocess
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import crossval as cv  # noqa: E402
import mdcommon as mc  # noqa: E402

OUT = os.path.join(mc.REPO, "data", "reference", "moordyn", "matrix")
NODES = 21
MD_SEGMENTS = 80
SIGMA = {"x": 5.0e-4, "y": 5.0e-4, "z": 5.0e-4, "T1": 20.0, "P1": 20.0}
CHANNELS = ["x", "y", "z", "T1", "P1"]
MISSING = 0.01
FINE_DT = 5.0e-4    # s: generator output step for the latency records (then decimated)

# name: generator, what is hidden (generator parameters), the effects that must be named with
# their true value (effect, parameter, value), stepwise?, and for outlier copies the clean record.
RECORDS = [
    dict(name="null_a", gen="moordyn", hidden={}, expect=[]),
    dict(name="null_b", gen="moordyn", hidden={}, expect=[], seed=2),
    dict(name="null_lumped", gen="lumped", hidden={}, expect=[]),
    dict(name="mass_small", gen="moordyn", hidden={"mass": 1.01}, expect=[("mass", "", 0.01)]),
    dict(name="mass_large", gen="moordyn", hidden={"mass": 1.05}, expect=[("mass", "", 0.05)]),
    dict(name="ea_small", gen="moordyn", hidden={"EA": 0.97}, expect=[("EA", "", -0.03)]),
    dict(name="ea_large", gen="moordyn", hidden={"EA": 0.70}, expect=[("EA", "", -0.30)]),
    dict(name="offset_small", gen="moordyn", hidden={"offset": 3.0e-4}, expect=[("length_offset", "L1", 3.0e-4)]),
    dict(name="offset_large", gen="moordyn", hidden={"offset": 0.05}, expect=[("length_offset", "L1", 0.05)]),
    dict(name="damping_small", gen="moordyn", hidden={"BA": 50.0}, expect=[("cable_damping", "coefficient", 50.0)]),
    dict(name="damping_large", gen="moordyn", hidden={"BA": 500.0},
         expect=[("cable_damping", "coefficient", 500.0)]),
    dict(name="bias_T1", gen="moordyn", hidden={"bias_T1": 10.0}, expect=[("sensor_bias", "T1", 10.0)]),
    dict(name="latency", gen="moordyn", hidden={"latency": 0.005}, expect=[("sensor_latency", "seconds", 0.005)]),
    dict(name="wind_small", gen="lumped", hidden={"wind": 0.003},
         expect=[("external_wrench", "force_x", 0.003)]),
    dict(name="wind_large", gen="lumped", hidden={"wind": 40.0}, expect=[("external_wrench", "force_x", 40.0)]),
    dict(name="extra_small", gen="lumped", hidden={"extra": 0.5}, expect=[("extra_length", "length", 0.5)]),
    dict(name="extra_large", gen="lumped", hidden={"extra": 10.0}, expect=[("extra_length", "length", 10.0)]),
    dict(name="two", gen="moordyn", hidden={"mass": 1.01, "BA": 50.0}, stepwise=True,
         expect=[("mass", "", 0.01), ("cable_damping", "coefficient", 50.0)]),
    dict(name="three", gen="moordyn", hidden={"mass": 1.01, "BA": 50.0, "offset": 1.0e-3}, stepwise=True,
         expect=[("mass", "", 0.01), ("cable_damping", "coefficient", 50.0), ("length_offset", "L1", 1.0e-3)]),
    dict(name="three_lumped", gen="lumped", hidden={"wind": 0.01, "BA": 50.0, "offset": 1.0e-3}, stepwise=True,
         expect=[("external_wrench", "force_x", 0.01), ("cable_damping", "coefficient", 50.0),
                 ("length_offset", "L1", 1.0e-3)]),
    dict(name="null_a_outlier", of="null_a"),
    dict(name="mass_small_outlier", of="mass_small"),
    dict(name="damping_small_outlier", of="damping_small"),
]
# Effects whose signature is another's on this system (one cable, one axial mode): the verdict may
# name either; both fits are checked against the truth's equivalent.
EQUIVALENT = {
    "cable_damping": [("body_damping", "translational_z", lambda ba, L: ba / L),
                      ("body_damping", "translational", lambda ba, L: ba / L)],
    "extra_length": [("EA", "", lambda le, L: L / (L + le) - 1.0)],
}
OUTLIER_ROW, OUTLIER_COL, OUTLIER_SIGMAS = 300, "T1", 100.0


def write_case(sysd, path, *, scheme="du2012", nodes=NODES, effects="{}", rtol=1.0e-6, lengths="lengths.csv"):
    ee = {"type": "point_mass", "mass": sysd["mass"], "pose": sysd["pose"]}
    cables = [dict(c, type="cable", length=float(sysd["L"][0, j])) for j, c in enumerate(sysd["cables"])]
    text = mc.case_yaml(
        name=sysd["name"], gravity=[0, 0, -cv.G], end_effector=ee,
        cable_types={"cable": {"EA": sysd["EA"], "rho": sysd["rho"]}}, cables=cables, nodes=nodes,
        scheme=scheme, drive="  lengths: %s\n" % lengths, effects=effects,
        simulation={"t_end": round(sysd["t_end"], 9), "output_dt": sysd["output_dt"], "integrator": "auto",
                    "rtol": rtol, "atol": 1.0e-9})
    with open(path + ".tmp", "w") as f:
        f.write("# Generated by scripts/moordyn/matrix.py: the cdpm case the matrix records are compared with.\n")
        f.write(text)
    os.replace(path + ".tmp", path)


def noise_free(rec, sysd, t_out, cache, build):
    """The generator's noise-free channels on t_out, with the hidden effects."""
    h = rec["hidden"]
    fine = "latency" in h
    t_gen = np.arange(0.0, t_out[-1] + 0.5 * FINE_DT, FINE_DT) if fine else t_out
    if rec["gen"] == "moordyn":
        d = dict(sysd)
        off = h.get("offset", 0.0)
        d["L"] = sysd["L"] + off
        # MoorDyn's initial static solve starts from the nominal pose moved by the offset: from 5 cm
        # off it did not settle, and the mass started bouncing 4 cm (T1's noise estimate 77 N for 20).
        pose = list(sysd["pose"])
        pose[2] -= off
        kw = cv.moordyn_model(d, MD_SEGMENTS, sysd["mass"] * h.get("mass", 1.0), pose)
        kw.update(t_out=t_gen, tscheme="RK4", cfl=0.15, BA=h.get("BA", 0.0), EA=sysd["EA"] * h.get("EA", 1.0))
        # RK4 on the damping eigenvalue ~ -4 BA / (rho l^2) needs h |lambda| < 2.78: the CFL step
        # (8.5e-5 s) holds for BA = 50 N s (0.84), not for 500; then a step with h |lambda| = 2.
        if h.get("BA", 0.0) > 0.0:
            lam = 4.0 * h["BA"] / (sysd["rho"] * (float(sysd["L"].max()) / MD_SEGMENTS) ** 2)
            if 2.0 / lam < 8.0e-5:
                kw["dtM"] = 2.0 / lam
        label = "matrix_" + "_".join("%s%r" % (k, v) for k, v in sorted(h.items()) if k not in ("bias_T1", "latency"))
        label += "_fine" if fine else ""
        r = cv.cached_moordyn(cache, label, d, **kw)
        if r["status"] != "ok" or len(r["t"]) != len(t_gen):
            sys.exit("MoorDyn run %s: %s at t = %s" % (label, r["status"], r.get("t_reached")))
        ch = {"x": r["pose"][:, 0], "y": r["pose"][:, 1], "z": r["pose"][:, 2], "T1": r["T"][:, 0], "P1": r["P"][:, 0]}
    else:
        eff = []
        if "wind" in h:
            eff.append("external_wrench: {force: [%r, 0.0, 0.0]}" % h["wind"])
        if "extra" in h:
            eff.append("extra_length: {length: %r}" % h["extra"])
        if "BA" in h:
            eff.append("cable_damping: {coefficient: %r}" % h["BA"])
        if "offset" in h:
            eff.append("length_offset: {L1: %r}" % h["offset"])
        tag = "lumped_" + ("_".join("%s%r" % (k, v) for k, v in sorted(h.items())) or "null")
        os.makedirs(os.path.join(cache, "cases"), exist_ok=True)
        mc.write_csv(os.path.join(cache, "cases", "lengths.csv"), ["t", "L1"], np.column_stack([sysd["t"], sysd["L"]]),
                     fmt="%.17g")
        case = os.path.join(cache, "cases", tag + ".yaml")
        write_case(sysd, case, scheme="lumped", nodes=81, effects="{" + ", ".join(eff) + "}", rtol=1.0e-8)
        res, tr = cv.cached_cdpm(build, case, os.path.join(cache, tag), [])
        if tr is None:
            sys.exit("cdpm_dyn (generator) failed on %s: %s" % (case, res.get("stderr")))
        ch = {c: np.asarray(tr[c], float) for c in CHANNELS}
    if fine:
        k = int(round(h["latency"] / FINE_DT))
        step = int(round(sysd["output_dt"] / FINE_DT))
        for c in CHANNELS:
            v = ch[c]
            delayed = np.concatenate([np.full(k, v[0]), v[:len(v) - k]])
            ch[c] = delayed[::step][:len(t_out)]
    if "bias_T1" in h:
        ch["T1"] = ch["T1"] + h["bias_T1"]
    return ch


def write_record(path, t_out, ch, seed):
    rng = np.random.default_rng(seed)
    with open(path + ".tmp", "w") as f:
        f.write(",".join(["t"] + CHANNELS) + "\n")
        cols = {}
        for c in CHANNELS:
            v = ch[c] + rng.normal(0.0, SIGMA[c], len(t_out))
            v[rng.random(len(t_out)) < MISSING] = np.nan
            cols[c] = v
        for k in range(len(t_out)):
            f.write(",".join(["%.8g" % t_out[k]] + ["" if np.isnan(cols[c][k]) else "%.8g" % cols[c][k]
                                                      for c in CHANNELS]) + "\n")
    os.replace(path + ".tmp", path)


def corrupt(src, dst):
    """Copy of src with one cell raised by OUTLIER_SIGMAS sigma (a missing cell is not chosen)."""
    lines = open(src).read().splitlines()
    head = lines[0].split(",")
    j = head.index(OUTLIER_COL)
    row = OUTLIER_ROW
    while lines[row + 1].split(",")[j] == "":
        row += 1
    cells = lines[row + 1].split(",")
    cells[j] = "%.8g" % (float(cells[j]) + OUTLIER_SIGMAS * SIGMA[OUTLIER_COL])
    lines[row + 1] = ",".join(cells)
    with open(dst + ".tmp", "w") as f:
        f.write("\n".join(lines) + "\n")
    os.replace(dst + ".tmp", dst)
    return row


def diagnose(build, name, stepwise, cache):
    out = os.path.join(cache, "diag_" + name)
    cmd = [mc.cdpm_exe(build, "cdpm_compare"), os.path.join(OUT, "case.yaml"), "--measured",
           os.path.join(OUT, name + ".csv"), "--out", out]
    if stepwise:
        cmd.append("--stepwise")
    t0 = time.perf_counter()
    p = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if p.returncode != 0:
        return dict(status="exit %d: %s" % (p.returncode, p.stderr.strip().splitlines()[-1:]), wall=wall)
    with open(os.path.join(out, "report.json")) as f:
        rep = json.load(f)
    rep["wall"] = wall
    return rep


def fits_of(rep):
    """(effect, parameter) -> (value, stderr): the steps when stepwise, else the ranking's fits."""
    f = {}
    for r in rep.get("ranking", []):
        f.setdefault((r["effect"], r["parameter"]), (r["value"], r["stderr"]))
    for s in rep.get("steps", []) or []:
        f[(s["effect"], s["parameter"])] = (s["value"], s["stderr"])
        # stepwise: the rivals the data cannot tell from the step, at their joint refits
        for a in s.get("alternatives", []):
            f[(a["effect"], a["parameter"])] = (a["value"], a["stderr"])
    return f


def named(rep):
    """The effects the report names: the steps (stepwise), or the verdict and its alternatives."""
    if rep.get("steps") and len(rep["steps"]) > 1:
        return [e for s in rep["steps"] for e in [s["effect"]] + [a["effect"] for a in s.get("alternatives", [])]]
    v = rep.get("verdict", "none")
    if v == "ambiguous":
        return list(rep.get("alternatives", []))
    return [] if v in ("none", "") else [v]


def named_text(rep):
    """For the table: the steps, each with the rivals the data cannot tell from it, or the verdict."""
    if rep.get("steps") and len(rep["steps"]) > 1:
        out = []
        for st in rep["steps"]:
            alts = sorted({a["effect"] for a in st.get("alternatives", [])} - {st["effect"]})
            out.append(st["effect"] + (" (or %s)" % ", ".join(alts) if alts else ""))
        return " + ".join(out)
    return " + ".join(named(rep)) or "none"


def judge(rec, rep, L):
    """(right?, text per expected effect). Large effects within 10 %, small ones within
    max(10 %, 3 stderr); an effect counts as named when the verdict, one of the alternatives of an
    ambiguous verdict or a step names it or its equivalent (EQUIVALENT) with the equivalent value."""
    if "verdict" not in rep:
        return False, [rep.get("status", "failed")]
    names = named(rep)
    fits = fits_of(rep)
    if not rec["expect"]:
        return names == [], ["none" if not names else "named " + ", ".join(names)]
    ok_all, text = True, []
    for eff, par, val in rec["expect"]:
        options = [(eff, par, val)] + [(e, p, fn(val, L)) for e, p, fn in EQUIVALENT.get(eff, [])]
        hit = None
        for e, p, v in options:
            if e not in names:
                continue
            for (fe, fp), (fv, fs) in fits.items():
                if fe == e and (p == "" or fp == p):
                    tol = max(0.10 * abs(v), 3.0 * fs)
                    hit = (e, fp, fv, fs, v, abs(fv - v) <= tol)
                    break
            if hit:
                break
        if hit is None:
            ok_all = False
            text.append("%s not named" % eff)
        else:
            e, p, fv, fs, v, good = hit
            ok_all &= good
            text.append("%s%s %.4g +- %.2g (truth %.4g)%s" % (e, "." + p if p else "", fv, fs, v,
                                                              "" if good else " OUT"))
    return ok_all, text


def num(v):
    return "" if v is None else "%.3f" % v


def refinement(sysd, t_out, cache):
    """MoorDyn 80 vs 160 segments on the null record, in noise units per channel."""
    out = {}
    runs = {}
    for nseg in (MD_SEGMENTS, 2 * MD_SEGMENTS):
        kw = cv.moordyn_model(sysd, nseg, sysd["mass"], sysd["pose"])
        kw.update(t_out=t_out, tscheme="RK4", cfl=0.15, BA=0.0)
        r = cv.cached_moordyn(cache, "matrix_refine_%d" % nseg, sysd, **kw)
        runs[nseg] = {"x": r["pose"][:, 0], "y": r["pose"][:, 1], "z": r["pose"][:, 2], "T1": r["T"][:, 0],
                      "P1": r["P"][:, 0]}
    chi2 = 0.0
    for c in CHANNELS:
        d = (runs[2 * MD_SEGMENTS][c] - runs[MD_SEGMENTS][c]) / SIGMA[c]
        out[c] = dict(rms=float(np.sqrt(np.mean(d ** 2))), max=float(np.abs(d).max()))
        chi2 += float(np.sum(d ** 2))
    out["chi2_all_cells"] = chi2
    out["segments"] = [MD_SEGMENTS, 2 * MD_SEGMENTS]
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--build", default=os.path.join(mc.REPO, "build"))
    ap.add_argument("--cache", default=os.path.join(mc.REPO, "out", "moordyn", "matrix"))
    ap.add_argument("--only", default="", help="comma-separated record names (diagnose only these)")
    ap.add_argument("--generate-only", action="store_true")
    ap.add_argument("--no-generate", action="store_true",
                    help="diagnose the committed records as they are (no generator runs: a new build, same data)")
    ap.add_argument("--list", action="store_true", help="print the record names, one per line")
    ap.add_argument("--check", default="",
                    help="judge this committed record (and, for an outlier copy, its clean copy) with the build, "
                         "writing nothing but the cache; exit 1 when wrong (the ctest of label matrix)")
    a = ap.parse_args()
    if a.list:
        print("\n".join(r["name"] for r in RECORDS))
        return
    if a.check:
        os.makedirs(a.cache, exist_ok=True)
        sys.exit(check(a, float(cv.system_single()["L"][0, 0])))
    os.makedirs(OUT, exist_ok=True)
    os.makedirs(a.cache, exist_ok=True)
    sysd = cv.system_single()
    if a.no_generate:
        main_diagnose(a, float(sysd["L"][0, 0]))
        return
    mc.write_csv(os.path.join(OUT, "lengths.csv"), ["t", "L1"], np.column_stack([sysd["t"], sysd["L"]]), fmt="%.17g")
    write_case(sysd, os.path.join(OUT, "case.yaml"))
    # the nominal model's own run: its output times and start pose (the generators start there too)
    _, tr0 = cv.cached_cdpm(a.build, os.path.join(OUT, "case.yaml"), os.path.join(a.cache, "cdpm_case"), [])
    if tr0 is None:
        sys.exit("cdpm_dyn failed on the matrix case")
    t_out = np.asarray(tr0["t"], float)
    sysd["pose"] = [float(tr0["x"][0]), float(tr0["y"][0]), float(tr0["z"][0])]
    L = float(sysd["L"][0, 0])

    truth = {}
    for i, rec in enumerate(RECORDS):
        path = os.path.join(OUT, rec["name"] + ".csv")
        if "of" in rec:
            row = corrupt(os.path.join(OUT, rec["of"] + ".csv"), path)
            base = next(r for r in RECORDS if r["name"] == rec["of"])
            rec.update(gen=base["gen"], hidden=base["hidden"], expect=base["expect"],
                       stepwise=base.get("stepwise", False))
            truth[rec["name"]] = dict(of=rec["of"], corrupted=dict(row=row, column=OUTLIER_COL, sigmas=OUTLIER_SIGMAS))
            continue
        ch = noise_free(rec, sysd, t_out, a.cache, a.build)
        write_record(path, t_out, ch, 7000 + 10 * i + rec.get("seed", 0))
        truth[rec["name"]] = dict(generator=rec["gen"], hidden=rec["hidden"], expect=rec["expect"],
                                  stepwise=rec.get("stepwise", False))
    with open(os.path.join(OUT, "truth.json"), "w") as f:
        json.dump(truth, f, indent=1)
    ref = refinement(sysd, t_out, a.cache)
    with open(os.path.join(OUT, "refinement.json"), "w") as f:
        json.dump(ref, f, indent=1)
    print("MoorDyn %d -> %d segments (null): " % tuple(ref["segments"]) +
          ", ".join("%s rms %.3f max %.3f" % (c, ref[c]["rms"], ref[c]["max"]) for c in CHANNELS) +
          " noise units, chi2 %.2f" % ref["chi2_all_cells"], flush=True)
    if a.generate_only:
        return
    main_diagnose(a, L)


def check(a, L):
    """--check NAME: 0 when cdpm_compare (a.build) is right on the committed record, else 1."""
    rec = next((r for r in RECORDS if r["name"] == a.check), None)
    if rec is None:
        print("matrix: no record %r (see --list)" % a.check, file=sys.stderr)
        return 2
    clean = None
    if "of" in rec:
        base = next(r for r in RECORDS if r["name"] == rec["of"])
        rec = dict(rec, gen=base["gen"], hidden=base["hidden"], expect=base["expect"],
                   stepwise=base.get("stepwise", False))
        # its own directory: the clean record's check may run at the same time (ctest -j)
        clean = diagnose(a.build, base["name"], rec["stepwise"], os.path.join(a.cache, "clean_of_" + rec["name"]))
    rep = diagnose(a.build, rec["name"], rec.get("stepwise", False), a.cache)
    ok, text = judge(rec, rep, L)
    if clean is not None:
        same = "verdict" in clean and "verdict" in rep and \
            (clean["verdict"], named(clean)) == (rep["verdict"], named(rep))
        ok = ok and same
        text.append("verdict as the clean copy" if same else "verdict CHANGED from the clean copy")
    err = rep.get("baseline", {}).get("error")
    print("matrix: %s: %s: named %s; %s; error %s; %.1f s" % (
        rec["name"], "RIGHT" if ok else "WRONG", named_text(rep) if "verdict" in rep else rep.get("status"),
        "; ".join(text), "%.3f" % err if err is not None else "-", rep.get("wall", 0.0)))
    return 0 if ok else 1


def main_diagnose(a, L):
    """Diagnoses the records in OUT (all, or --only) and writes results.csv and table.md."""
    for rec in RECORDS:
        if "of" in rec:
            base = next(r for r in RECORDS if r["name"] == rec["of"])
            rec.update(gen=base["gen"], hidden=base["hidden"], expect=base["expect"],
                       stepwise=base.get("stepwise", False))
    only = set(filter(None, a.only.split(",")))
    rows = []
    results_path = os.path.join(OUT, "results.csv")
    previous = {}
    if os.path.exists(results_path) and only:
        import csv
        with open(results_path) as f:
            previous = {r["record"]: r for r in csv.DictReader(f)}
    verdicts = {}
    for rec in RECORDS:
        if only and rec["name"] not in only:
            if rec["name"] in previous:
                rows.append(previous[rec["name"]])
            continue
        print("matrix: %s (%s) ..." % (rec["name"], rec["gen"]), file=sys.stderr, flush=True)
        rep = diagnose(a.build, rec["name"], rec.get("stepwise", False), a.cache)
        ok, text = judge(rec, rep, L)
        names = named(rep) if "verdict" in rep else []
        verdicts[rec["name"]] = (rep.get("verdict"), names)
        if "of" in rec and rec["of"] in verdicts:
            same = verdicts[rec["of"]] == verdicts[rec["name"]]
            ok = ok and same
            text.append("verdict as the clean copy" if same else "verdict CHANGED from the clean copy")
        steps = rep.get("steps") or []
        rk = rep.get("ranking") or []
        err_after = (steps[-1]["error"] if steps else rk[0]["error_after"] if names and rk
                     else rep["baseline"]["error"] if "baseline" in rep else float("nan"))
        row = dict(record=rec["name"], generator=rec["gen"],
                   hidden="; ".join("%s %s" % (e + ("." + p if p else ""), v) for e, p, v in rec["expect"]) or "none",
                   verdict=rep.get("verdict", "failed"),
                   named=named_text(rep) if "verdict" in rep else "none", found="; ".join(text), right=int(ok),
                   error_before="%.3f" % rep["baseline"]["error"] if "baseline" in rep else "",
                   error_after="%.3f" % err_after if "baseline" in rep else "",
                   holdout_before=num(rep.get("holdout_error_before")),
                   holdout_after=num(rep.get("holdout_error_after")),
                   outliers=len(rep.get("outliers", [])), runs=rep.get("model_evaluations", 0),
                   seconds="%.1f" % rep["wall"])
        rows.append(row)
        print("matrix: %s: %s, %s, error %s -> %s, %s s" % (rec["name"], "RIGHT" if ok else "WRONG", row["found"],
                                                           row["error_before"], row["error_after"], row["seconds"]),
              file=sys.stderr, flush=True)
    cols = list(rows[0].keys())
    import csv
    with open(results_path + ".tmp", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=cols)
        w.writeheader()
        for r in rows:
            w.writerow(r)
    os.replace(results_path + ".tmp", results_path)
    right = sum(int(r["right"]) for r in rows)
    with open(os.path.join(OUT, "table.md"), "w") as f:
        f.write("| record | generator | hidden (truth) | verdict | found (value +- stderr) | error before -> after |"
                " held-out before -> after | outliers | runs | time (s) | right |\n")
        f.write("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n")
        for r in rows:
            f.write("| %s | %s | %s | %s | %s | %s -> %s | %s -> %s | %s | %s | %s | %s |\n" % (
                r["record"], r["generator"], r["hidden"], r["named"], r["found"], r["error_before"], r["error_after"],
                r["holdout_before"], r["holdout_after"], r["outliers"], r["runs"], r["seconds"],
                "yes" if int(r["right"]) else "**no**"))
        f.write("\n%d of %d right.\n" % (right, len(rows)))
    print("%d of %d right" % (right, len(rows)))


if __name__ == "__main__":
    main()

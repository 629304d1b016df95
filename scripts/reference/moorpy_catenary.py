#!/usr/bin/env python3
"""Reference values for the elastic catenary from MoorPy (independent of cdpm).

Writes data/reference/moorpy_catenary.csv, read by tests/cables/catenary_moorpy_test.cpp.

    pip install moorpy mpmath
    python3 scripts/reference/moorpy_catenary.py            # writes the CSV
    python3 scripts/reference/moorpy_catenary.py --out F    # elsewhere

MoorPy's catenary(XF, ZF, L, EA, W, CB, ...) (moorpy/Catenary.py, a port of FAST v7's
catenary routine by J. Jonkman) solves one line between end A (anchor, at the origin)
and end B (fairlead) at horizontal distance XF >= 0 and height ZF (up positive) above A.
It returns (fAH, fAV, fBH, fBV, info): the forces the line exerts on end A and on end B,
horizontal positive from A toward B, vertical positive up. So, for a freely hanging line,
fAH = H, fAV = V_A, fBH = -H, fBV = -V_B in the notation of cdpm::CableSolution.

Seabed: CB < 0 means "no seabed contact at A; the seabed lies -CB below A". We pass a
seabed 1e8 m below A (far below any cable here) so that MoorPy uses its freely suspended
profile (ProfileType 1); every other profile type (seabed contact, 'U' shapes, the slack
or vertical special cases 4/5/6 and the non-converged fall-backs -1/-2) is rejected.
ZF < 0 (B below A) is accepted by MoorPy when CB < 0: it swaps the ends internally and
maps the forces back. We do not swap ourselves, but every case is also solved with the
ends swapped (XF, -ZF) and must agree: H' = H, V_A' = -V_B, V_B' = -V_A.

MoorPy's Tol is an absolute tolerance (m) on the span residuals. We try Tol = 1e-12,
1e-11, 1e-10 (tightest first, MaxIter = 1000) and keep the first that MoorPy reports as
converged (info['catenary']['success'] and ProfileType 1). Then every kept MoorPy answer
is checked against a 40-digit mpmath solution of the same elastic catenary equations
(Irvine) and dropped if its relative error exceeds MAX_REL_ERR: double-precision MoorPy
loses digits for taut spans with large H/w (cancellation in asinh differences). The CSV
holds MoorPy's values, not mpmath's.

Deterministic: a fixed grid, no randomness. Only the timing line changes between runs.
"""

import argparse
import contextlib
import importlib.metadata
import io
import math
import os
import platform
import sys
import timeit
from pathlib import Path

import mpmath as mp
import numpy as np
from moorpy.Catenary import catenary

# MoorPy calls breakpoint() on some error paths; never stop in a debugger here.
sys.breakpointhook = lambda *args, **kwargs: None

REPO = Path(__file__).resolve().parents[2]
DEFAULT_OUT = REPO / "data" / "reference" / "moorpy_catenary.csv"

SEABED_DEPTH = 1.0e8          # m below A: CB = -SEABED_DEPTH (no contact)
TOLS = (1e-12, 1e-11, 1e-10)  # MoorPy Tol (m, absolute), tightest first
MAX_ITER = 1000
MAX_REL_ERR = 1e-8            # keep a MoorPy answer only if within this of the mpmath solution
MAX_WEIGHT_STRAIN = 0.1       # skip (EA, w) pairs with w L / EA above this (rubber bands)

# ---------------------------------------------------------------- the grid
SPANS = (0.5, 3.0, 20.0, 100.0, 300.0, 600.0)                 # X, m
SLOPES = (0.0, 0.02, -0.02, 0.6, -0.6, 3.0, -3.0, 20.0, -20.0)  # Z / X
MAX_RISE = 2000.0                                             # m, skip |Z| above this
# Unstretched length: taut, L = chord / (1 + strain); or hanging, L = factor * chord.
LENGTHS = (("taut", 1e-4), ("taut", 1e-3), ("taut", 1e-2),
           ("sag", 1.02), ("sag", 1.15), ("sag", 1.5))
EAS = (1e3, 1e5, 1e7, 3e8, 3e9)                               # N
WEIGHTS = (0.1, 1.0, 10.0, 100.0)                             # N/m
PAIRS = [(ea, w) for w in WEIGHTS for ea in EAS]              # 20 (EA, w) pairs


def grid():
    """Cases (X, Z, L, EA, w), deterministic. (EA, w) cycle through PAIRS with stride 7
    (coprime with 20), skipping pairs whose self-weight strain w L / EA is too large."""
    cases = []
    k = 0
    for X in SPANS:
        for s in SLOPES:
            Z = s * X
            if abs(Z) > MAX_RISE:
                continue
            chord = math.hypot(X, Z)
            for kind, p in LENGTHS:
                L = chord / (1.0 + p) if kind == "taut" else p * chord
                for j in range(len(PAIRS)):
                    EA, w = PAIRS[(7 * k + j) % len(PAIRS)]
                    if w * L / EA <= MAX_WEIGHT_STRAIN:
                        break
                cases.append((float(X), float(Z), float(L), float(EA), float(w)))
                k += 1
    return cases


# ---------------------------------------------------------------- MoorPy
def moorpy_call(X, Z, L, EA, w, tol, max_iter=MAX_ITER):
    """One catenary() call, MoorPy's console output swallowed. Returns the raw tuple or None."""
    with contextlib.redirect_stdout(io.StringIO()):
        try:
            return catenary(X, Z, L, EA, w, CB=-SEABED_DEPTH, Tol=tol, MaxIter=max_iter)
        except Exception:  # CatenaryError and numerical failures: not a reference value
            return None


def moorpy_solve(X, Z, L, EA, w):
    """(H, V_A, V_B, tol) from the tightest tolerance MoorPy converges at, or None."""
    for tol in TOLS:
        r = moorpy_call(X, Z, L, EA, w, tol)
        if r is None:
            continue
        fAH, fAV, fBH, fBV, info = r
        cat = info.get("catenary", {})
        if info.get("ProfileType") != 1 or not cat.get("success", False) or info.get("error"):
            continue
        if np.max(np.abs(cat["err"])) >= tol:
            continue
        if not all(math.isfinite(v) for v in (fAH, fAV, fBH, fBV)):
            continue
        return float(fAH), float(fAV), float(-fBV), tol, float(-fBH)
    return None


# ---------------------------------------------------------------- mpmath check
def mp_solve(X, Z, L, EA, w, H0, VA0):
    """Elastic catenary (Irvine), 40 digits: unknowns H, V_A; V_B = V_A + w L.
    X = H L / EA + (H / w) [asinh(V_B / H) - asinh(V_A / H)]
    Z = (V_B^2 - V_A^2) / (2 w EA) + (H / w) [sqrt(1 + (V_B / H)^2) - sqrt(1 + (V_A / H)^2)]"""
    mp.mp.dps = 40
    X, Z, L, EA, w = (mp.mpf(v) for v in (X, Z, L, EA, w))

    def f(H, VA):
        VB = VA + w * L
        fx = H * L / EA + H / w * (mp.asinh(VB / H) - mp.asinh(VA / H)) - X
        fz = (VB**2 - VA**2) / (2 * w * EA) + H / w * (mp.sqrt(1 + (VB / H)**2) - mp.sqrt(1 + (VA / H)**2)) - Z
        return [fx, fz]

    def J(H, VA):
        VB = VA + w * L
        sa, sb = mp.sqrt(1 + (VA / H)**2), mp.sqrt(1 + (VB / H)**2)
        dx_dH = L / EA + (mp.asinh(VB / H) - mp.asinh(VA / H)) / w - (VB / sb - VA / sa) / (w * H)
        dx_dV = (1 / sb - 1 / sa) / w
        dz_dH = (sb - sa) / w - ((VB / H)**2 / sb - (VA / H)**2 / sa) / w
        dz_dV = (VB - VA) / (w * EA) + (VB / sb - VA / sa) / (w * H)
        return [[dx_dH, dx_dV], [dz_dH, dz_dV]]

    H, VA = mp.mpf(H0), mp.mpf(VA0)
    for _ in range(200):  # plain Newton from MoorPy's answer, halving steps that leave H > 0
        fx, fz = f(H, VA)
        (a, b), (c, d) = J(H, VA)
        det = a * d - b * c
        dH, dV = -(d * fx - b * fz) / det, -(a * fz - c * fx) / det
        while H + dH <= 0:
            dH, dV = dH / 2, dV / 2
        H, VA = H + dH, VA + dV
        if abs(dH) + abs(dV) < mp.mpf(10)**-34 * (abs(H) + abs(VA)):
            break
    res = f(H, VA)
    scale = abs(X) + abs(Z)
    if max(abs(res[0]), abs(res[1])) > mp.mpf(10)**-30 * scale:
        raise RuntimeError("mpmath did not converge")
    return H, VA, VA + w * L


def rel_err(H, VA, VB, He, VAe, VBe):
    TA, TB = mp.sqrt(He**2 + VAe**2), mp.sqrt(He**2 + VBe**2)
    return float(max(abs(H - He) / min(TA, TB), abs(VA - VAe) / TA, abs(VB - VBe) / TB))


# ---------------------------------------------------------------- main
def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", type=Path, default=DEFAULT_OUT)
    args = ap.parse_args()

    cases = grid()
    rows, calls = [], []
    dropped = {"moorpy": 0, "accuracy": 0}
    tol_count = {t: 0 for t in TOLS}
    worst_err, worst_swap = 0.0, 0.0
    for X, Z, L, EA, w in cases:
        sol = moorpy_solve(X, Z, L, EA, w)
        if sol is None:
            dropped["moorpy"] += 1
            continue
        H, VA, VB, tol, HB = sol
        assert H > 0 and HB == H, (X, Z, L, EA, w, H, HB)
        He, VAe, VBe = mp_solve(X, Z, L, EA, w, H, VA)
        err = rel_err(H, VA, VB, He, VAe, VBe)
        if err > MAX_REL_ERR:
            dropped["accuracy"] += 1
            continue
        # ends swapped: A' = B, B' = A, horizontal axis reversed
        swap = moorpy_solve(X, -Z, L, EA, w)
        if swap is not None:
            Hs, VAs, VBs = swap[0], swap[1], swap[2]
            TA, TB = math.hypot(H, VA), math.hypot(H, VB)
            worst_swap = max(worst_swap, abs(Hs - H) / min(TA, TB), abs(VAs + VB) / TB,
                             abs(VBs + VA) / TA)
        worst_err = max(worst_err, err)
        tol_count[tol] += 1
        rows.append((X, Z, L, EA, w, H, VA, VB))
        calls.append((X, Z, L, EA, w, tol))

    # time per catenary() call over the kept grid: as recorded (tight Tol) and at MoorPy's
    # defaults (Tol = 1e-6, MaxIter = 100), best of 5 passes
    def run(tight):
        for X, Z, L, EA, w, tol in calls:
            if tight:
                catenary(X, Z, L, EA, w, CB=-SEABED_DEPTH, Tol=tol, MaxIter=MAX_ITER)
            else:
                catenary(X, Z, L, EA, w, CB=-SEABED_DEPTH)
    with contextlib.redirect_stdout(io.StringIO()):
        t_tight = min(timeit.repeat(lambda: run(True), number=1, repeat=5)) / len(calls)
        t_default = min(timeit.repeat(lambda: run(False), number=1, repeat=5)) / len(calls)

    def rng(i):
        vals = [r[i] for r in rows]
        return f"{min(vals):.6g} .. {max(vals):.6g}"
    chords = [math.hypot(r[0], r[1]) for r in rows]
    ratio = [r[2] / c for r, c in zip(rows, chords)]
    steep = [abs(r[1]) / r[0] for r in rows]
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            cpu = next(l.split(":", 1)[1].strip() for l in f if l.startswith("model name"))
    except (OSError, StopIteration):
        pass

    header = f"""\
MoorPy reference values for the elastic catenary, freely hanging (no seabed contact).
Made by: python3 scripts/reference/moorpy_catenary.py   (pip install moorpy mpmath)
moorpy {importlib.metadata.version('moorpy')} (moorpy.Catenary.catenary); numpy {np.__version__}; python {platform.python_version()}; mpmath {mp.__version__} (check only)
Call: fAH, fAV, fBH, fBV, info = catenary(XF=X, ZF=Z, L=L, EA=EA, W=w, CB=-{SEABED_DEPTH:g}, Tol=tol, MaxIter={MAX_ITER})
  CB < 0: no seabed contact, seabed -CB below end A. End A = anchor at the origin, end B at
  horizontal distance X >= 0 and height Z (up positive, may be < 0) above A. Tol (absolute, m,
  on the span residuals): tightest of {', '.join(f'{t:g}' for t in TOLS)} that converged; used {', '.join(f'{t:g}: {n}' for t, n in tol_count.items())} cases.
  Kept only ProfileType 1 (suspended, no seabed) with info['catenary']['success'].
Columns (SI units; forces in N):
  X   horizontal span A->B (m, > 0)      Z   vertical rise A->B (m, up positive)
  L   unstretched length (m)             EA  axial stiffness (N)      w  weight per unstretched length (N/m)
  H   horizontal tension (N, > 0) = fAH = -fBH
  V_A vertical tension component at A, pointing along the cable from A toward B, up positive = fAV
  V_B the same at B = -fBV;  V_B - V_A = w L
  Force of the cable on A: (H e_h + V_A up); on B: -(H e_h + V_B up); e_h = horizontal unit A->B.
Grid: X in {{{', '.join(f'{x:g}' for x in SPANS)}}} m; Z/X in {{{', '.join(f'{s:g}' for s in SLOPES)}}} (|Z| <= {MAX_RISE:g} m);
  L = chord/(1+e), e in {{1e-4, 1e-3, 1e-2}} (taut), or L = {{1.02, 1.15, 1.5}} chord (hanging);
  (EA, w) from EA {{{', '.join(f'{e:g}' for e in EAS)}}} N x w {{{', '.join(f'{x:g}' for x in WEIGHTS)}}} N/m cycled (stride 7), w L / EA <= {MAX_WEIGHT_STRAIN:g}.
  Note: MoorPy replaces |ZF| < Tol by ZF = Tol, so the Z = 0 rows are solved at Z = Tol (<= 1e-10 m).
Cases: {len(rows)} kept of {len(cases)}; dropped {dropped['moorpy']} (MoorPy did not converge / not ProfileType 1), {dropped['accuracy']} (MoorPy off the
  40-digit mpmath solution by more than {MAX_REL_ERR:g} relative to the end tension).
Ranges kept: X {rng(0)} m; Z {rng(1)} m; |Z|/X {min(steep):.3g} .. {max(steep):.3g}; L/chord {min(ratio):.6g} .. {max(ratio):.6g};
  EA {rng(3)} N; w {rng(4)} N/m; H {rng(5)} N; V_A {rng(6)} N; V_B {rng(7)} N.
Accuracy of the kept rows vs mpmath: max relative error {worst_err:.2e}; MoorPy with ends swapped (X, -Z) agrees to {worst_swap:.2e}.
MoorPy time per catenary() call on this machine ({cpu}, best of 5 passes over the {len(calls)} kept cases):
  {t_tight * 1e6:.1f} us at the recorded Tol/MaxIter; {t_default * 1e6:.1f} us at MoorPy's defaults (Tol=1e-6, MaxIter=100)."""

    args.out.parent.mkdir(parents=True, exist_ok=True)
    with open(args.out, "w") as f:
        for line in header.splitlines():
            f.write("# " + line + "\n")
        f.write("X,Z,L,EA,w,H,V_A,V_B\n")
        for r in rows:
            f.write(",".join(repr(float(v)) for v in r) + "\n")
    print(f"wrote {args.out}: {len(rows)} cases of {len(cases)} "
          f"(dropped {dropped}); max rel err vs mpmath {worst_err:.2e}; swap {worst_swap:.2e}; "
          f"{t_tight * 1e6:.1f} us/call (tight), {t_default * 1e6:.1f} us/call (default)")


if __name__ == "__main__":
    main()

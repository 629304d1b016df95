"""Shared pieces of the MoorDyn cross-validation: cdpm runs, MoorDyn models of the same systems,
the length drive both codes see, and the comparison measures.

Requires: pip install moordyn numpy pyyaml (MoorDyn v2 Python bindings, tested with 2.7.2).

Conventions (checked, see crossval.py):
 - MoorDyn's body angles r0, p0, y0 are the same X-Y-Z Euler angles as cdpm's alpha, beta, gamma:
   R = Rx(r) Ry(p) Rz(y) (a fixed body's attached points land at R d_B).
 - MoorDyn wants bodies below the water surface, so every MoorDyn model is the cdpm system moved
   down by ZSHIFT, in a "sea" of air (rho = 1.2 kg/m^3) 10 km deep (no seabed contact), with no
   drag or added mass (Cd = Ca = CdAx = CaAx = 0) and a line diameter of 1 mm, so the buoyancy is
   rho_air pi d^2 / 4 / rho = 7e-6 of the weight. Gravity is the case's (9.8 m/s^2).
 - Tensions: cdpm's T_j is the tension of the first element (anchor end), P_j of the last
   (attachment end). MoorDyn's ANCHTEN/FAIRTEN are the net force on the end node (they include
   the end node's half-segment weight), so the segment tensions are recomputed here from the node
   positions: T = EA (|r_1 - r_0| - l) / l (no damping in any compared case).
 - Lengths: MoorDyn's SetLineUnstretchedLength + SetLineUnstretchedLengthVel ramp the length
   linearly inside one coupling step (moordyn::Line::updateUnstretchedLength). We evaluate cdpm's
   own C1 cubic Hermite interpolant of the length table (LengthSchedule, same slopes) at every
   coupling step and pass the secant rate, so MoorDyn follows cdpm's L(t) to O(dt^2 L'').
"""
import csv
import json
import math
import os
import re
import subprocess
import sys
import tempfile
import time

import numpy as np

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
ZSHIFT = -200.0           # m, MoorDyn model = cdpm system moved down by this
DEPTH = 10000.0           # m, seabed far below everything
RHO_AIR = 1.2             # kg/m^3
LINE_DIAMETER = 1e-3      # m (buoyancy only; no drag, no added mass)


# ------------------------------------------------------------------ CSV
def read_csv(path):
    with open(path) as f:
        rows = [r for r in csv.reader(l for l in f if not l.startswith("#"))]
    head, data = rows[0], np.array([[float(v) for v in r] for r in rows[1:]])
    return {h: data[:, k] for k, h in enumerate(head)}


def write_csv(path, columns, table, comments=(), fmt="%.10g"):
    """columns: names; table: dict name -> array (or a 2-D array in column order)."""
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    if isinstance(table, dict):
        table = np.column_stack([np.asarray(table[c], dtype=float) for c in columns])
    tmp = path + ".tmp"
    with open(tmp, "w") as f:
        for c in comments:
            f.write("# " + c + "\n")
        f.write(",".join(columns) + "\n")
        for row in table:
            f.write(",".join(fmt % v for v in row) + "\n")
    replace_if_changed(tmp, path)


def replace_if_changed(tmp, path):
    """Renames tmp to path unless path already has the same content (then its modification time,
    which the run caches key on, is kept)."""
    if os.path.exists(path):
        with open(tmp, "rb") as a, open(path, "rb") as b:
            if a.read() == b.read():
                os.remove(tmp)
                return
    os.replace(tmp, path)


# ------------------------------------------------------------------ length schedule
class Hermite:
    """cdpm::LengthSchedule for a table: C1 cubic Hermite, slopes one-sided at the ends and
    weighted central differences inside; constant outside the table."""

    def __init__(self, t, L):
        self.t = np.asarray(t, float)
        self.L = np.asarray(L, float).reshape(len(self.t), -1)
        K = len(self.t)
        m = np.zeros_like(self.L)
        if K >= 2:
            m[0] = (self.L[1] - self.L[0]) / (self.t[1] - self.t[0])
            m[-1] = (self.L[-1] - self.L[-2]) / (self.t[-1] - self.t[-2])
            h0 = np.diff(self.t)[:-1, None]
            h1 = np.diff(self.t)[1:, None]
            d0 = (self.L[1:-1] - self.L[:-2]) / h0
            d1 = (self.L[2:] - self.L[1:-1]) / h1
            m[1:-1] = (h1 * d0 + h0 * d1) / (h0 + h1)
        self.m = m

    def __call__(self, t):
        t = float(t)
        if len(self.t) == 1 or t <= self.t[0]:
            return self.L[0].copy()
        if t >= self.t[-1]:
            return self.L[-1].copy()
        k = int(np.searchsorted(self.t, t, side="right")) - 1
        h = self.t[k + 1] - self.t[k]
        s = (t - self.t[k]) / h
        s2, s3 = s * s, s * s * s
        return ((2 * s3 - 3 * s2 + 1) * self.L[k] + (s3 - 2 * s2 + s) * h * self.m[k]
                + (-2 * s3 + 3 * s2) * self.L[k + 1] + (s3 - s2) * h * self.m[k + 1])


# ------------------------------------------------------------------ rotations
def rot_xyz(a, b, g):
    ca, sa, cb, sb, cg, sg = math.cos(a), math.sin(a), math.cos(b), math.sin(b), math.cos(g), math.sin(g)
    Rx = np.array([[1, 0, 0], [0, ca, -sa], [0, sa, ca]])
    Ry = np.array([[cb, 0, sb], [0, 1, 0], [-sb, 0, cb]])
    Rz = np.array([[cg, -sg, 0], [sg, cg, 0], [0, 0, 1]])
    return Rx @ Ry @ Rz


def euler_xyz(R):
    b = math.asin(max(-1.0, min(1.0, R[0, 2])))
    a = math.atan2(-R[1, 2], R[2, 2])
    g = math.atan2(-R[0, 1], R[0, 0])
    return np.array([a, b, g])


def rot_angle(R):
    return math.acos(max(-1.0, min(1.0, 0.5 * (np.trace(R) - 1.0))))


# ------------------------------------------------------------------ cdpm
def cdpm_exe(build, name="cdpm_dyn"):
    return os.path.join(build, "apps", name)


def run_cdpm(build, case, out, *args, check=True):
    """Runs cdpm_dyn; returns (status dict, trajectory dict or None, stderr)."""
    cmd = [cdpm_exe(build), case, "--out", out] + [str(a) for a in args]
    t0 = time.perf_counter()
    p = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    res = {"cmd": " ".join(cmd), "returncode": p.returncode, "stdout": p.stdout, "stderr": p.stderr.strip(),
           "process_wall": wall}
    if p.returncode == 0:
        with open(os.path.join(out, "summary.json")) as f:
            res.update(json.load(f))
        return res, read_csv(os.path.join(out, "trajectory.csv"))
    if check:
        sys.exit("cdpm_dyn failed (%d): %s\n%s" % (p.returncode, res["cmd"], p.stderr))
    failed = os.path.join(out, "failed.json")
    if os.path.exists(failed):
        with open(failed) as f:
            res.update(json.load(f))
    return res, None


def case_yaml(*, name, gravity, end_effector, cable_types, cables, nodes, scheme, drive, simulation,
              effects="{}", initial_state="  equilibrium: true\n"):
    """A cdpm case file as text (the keys of formats.md section 1)."""
    def vec(v):
        return "[" + ", ".join(repr(float(x)) for x in v) + "]"
    s = ["format: cdpm-case/1", "name: " + name, "source: cdpm scripts/moordyn (cross-validation against MoorDyn)",
         "gravity: " + vec(gravity), "", "end_effector:"]
    ee = end_effector
    s.append("  type: " + ee["type"])
    s.append("  mass: %r" % float(ee["mass"]))
    if ee["type"] == "rigid_body":
        s.append("  inertia: " + vec(ee["inertia"]))
    s.append("  pose: " + vec(ee["pose"]))
    s += ["", "cable_types:"]
    for k, v in cable_types.items():
        s += ["  %s:" % k, "    EA: %r" % float(v["EA"]), "    rho: %r" % float(v["rho"])]
    s += ["", "cables:"]
    for c in cables:
        s += ["  - name: " + c["name"], "    type: " + c["type"], "    anchor: " + vec(c["anchor"])]
        if "attachment" in c:
            s.append("    attachment: " + vec(c["attachment"]))
        if "length" in c:
            s.append("    length: %.17g" % c["length"])
    s += ["", "discretization:", "  nodes: %d" % nodes, "  scheme: " + scheme, "", "effects: " + effects, "",
          "drive:", drive.rstrip(), "", "initial_state:", initial_state.rstrip(), "", "simulation:"]
    for k, v in simulation.items():
        s.append("  %s: %s" % (k, v))
    return "\n".join(s) + "\n"


def load_case(path):
    import yaml
    with open(path) as f:
        return yaml.safe_load(f)


# ------------------------------------------------------------------ MoorDyn
def md_input(path, *, cables, EA, rho, nseg, body=None, point_mass=None, g=9.8, dtM=None, cfl=None,
             tscheme="RK4", threshIC=1e-6, TmaxIC=200.0, BA=0.0):
    """Writes a MoorDyn v2 input file.
    cables: list of dicts with anchor (world), attach (body frame if body, ignored for point mass), L.
    body: dict with pose (x y z a b g, world, rad), mass, inertia (3 diagonal values) -> Free body.
    point_mass: dict with pos, mass -> one Free point shared by all cables."""
    sh = np.array([0.0, 0.0, ZSHIFT])
    L = ["--------------------- MoorDyn Input File ------------------------------------",
         "cdpm cross-validation model (scripts/moordyn/mdcommon.py); the cdpm system moved by z %+g m" % ZSHIFT,
         "---------------------- LINE TYPES ----------------------------------------------------------",
         "TypeName   Diam    Mass/m     EA     BA/-zeta    EI      Cd     Ca     CdAx    CaAx",
         "(name)     (m)     (kg/m)     (N)    (N-s/-)     (N-m^2) (-)    (-)    (-)     (-)",
         "cable      %g  %r  %r  %r  0  0  0  0  0" % (LINE_DIAMETER, float(rho), float(EA), float(BA))]
    if body is not None:
        p = np.asarray(body["pose"], float)
        I = body["inertia"]
        L += ["---------------------- BODIES ---------------------------------------",
              "ID   Attachment  X0  Y0  Z0  r0  p0  y0  Mass  CG*  I*  Volume  CdA*  Ca*",
              "(#)  (word)      (m) (m) (m) (deg) (deg) (deg) (kg) (m) (kg-m^2) (m^3) (m^2) (-)",
              "1    Free  %.17g %.17g %.17g %.17g %.17g %.17g  %r  0  %r|%r|%r  0  0  0" % (
                  p[0], p[1], p[2] + ZSHIFT, math.degrees(p[3]), math.degrees(p[4]), math.degrees(p[5]),
                  float(body["mass"]), float(I[0]), float(I[1]), float(I[2]))]
    L += ["---------------------- POINTS ---------------------------------------",
          "ID   Attachment  X   Y   Z   Mass  Volume  CdA  Ca",
          "(#)  (word/ID)   (m) (m) (m) (kg)  (m^3)   (m^2) (-)"]
    n = len(cables)
    for j, c in enumerate(cables):
        a = np.asarray(c["anchor"], float) + sh
        L.append("%d  Fixed  %.17g %.17g %.17g  0 0 0 0" % (j + 1, a[0], a[1], a[2]))
    if body is not None:
        for j, c in enumerate(cables):
            d = np.asarray(c["attach"], float)
            L.append("%d  Body1  %.17g %.17g %.17g  0 0 0 0" % (n + j + 1, d[0], d[1], d[2]))
        ends = [n + j + 1 for j in range(n)]
    else:
        q = np.asarray(point_mass["pos"], float) + sh
        L.append("%d  Free  %.17g %.17g %.17g  %r 0 0 0" % (n + 1, q[0], q[1], q[2], float(point_mass["mass"])))
        ends = [n + 1] * n
    L += ["---------------------- LINES ----------------------------------------",
          "ID   LineType  AttachA  AttachB  UnstrLen  NumSegs  LineOutputs",
          "(#)  (name)    (ID)     (ID)     (m)       (-)      (-)"]
    for j, c in enumerate(cables):
        L.append("%d  cable  %d  %d  %.17g  %d  -" % (j + 1, j + 1, ends[j], float(c["L"]), nseg))
    L += ["---------------------- OPTIONS -----------------------------------------",
          "0        writeLog",
          "%s   tScheme" % tscheme,
          "%r      g" % float(g),
          "%r      rho" % RHO_AIR,
          "%r      WtrDpth" % DEPTH,
          "%r      threshIC" % threshIC,
          "%r      TmaxIC" % TmaxIC,
          "1        disableOutput",
          "1        disableOutTime"]
    if dtM is not None:
        L.append("%r  dtM" % float(dtM))
    if cfl is not None:
        L.append("%r  CFL" % float(cfl))
    L.append("--------------------- need this line ------------------")
    with open(path, "w") as f:
        f.write("\n".join(L) + "\n")


def _none_leak(fn, *args):
    """References to None that one call of fn(*args) drops (cmoordyn 2.7.2's line_set_ulen and
    line_set_ulenv return Py_None without Py_INCREF: after ~None's refcount calls CPython aborts
    with 'none_dealloc'). Measured, so that a fixed binding is not over-compensated."""
    before = sys.getrefcount(None)
    for _ in range(8):
        fn(*args)
    return max(0, round((before - sys.getrefcount(None)) / 8))


class _LineSetter:
    """Sets a line's unstretched length and its rate, compensating the binding's refcount bug."""

    def __init__(self, line):
        import ctypes
        import cmoordyn
        self.line, self.set_l, self.set_v = line, cmoordyn.line_set_ulen, cmoordyn.line_set_ulenv
        self.incref = ctypes.pythonapi.Py_IncRef
        self.incref.argtypes = [ctypes.py_object]
        L = cmoordyn.line_get_ulen(line)
        self.leak_l = _none_leak(self.set_l, line, L)
        self.leak_v = _none_leak(self.set_v, line, 0.0)
        for _ in range(8 * (self.leak_l + self.leak_v)):
            self.incref(None)

    def __call__(self, L, Ld):
        self.set_l(self.line, L)
        self.set_v(self.line, Ld)
        for _ in range(self.leak_l + self.leak_v):
            self.incref(None)


class _Capture:
    """Sends MoorDyn's console output (C-level stdout and stderr) to a file while active."""

    def __init__(self, path):
        self.path = path

    def __enter__(self):
        sys.stdout.flush()
        sys.stderr.flush()
        self.saved = (os.dup(1), os.dup(2))
        self.f = os.open(self.path, os.O_WRONLY | os.O_CREAT | os.O_APPEND, 0o644)
        os.dup2(self.f, 1)
        os.dup2(self.f, 2)
        return self

    def __exit__(self, *exc):
        sys.stdout.flush()
        sys.stderr.flush()
        os.dup2(self.saved[0], 1)
        os.dup2(self.saved[1], 2)
        for fd in self.saved + (self.f,):
            os.close(fd)


def run_moordyn(*, cables, EA, rho, nseg, schedule, t_end, t_out, body=None, point_mass=None, g=9.8,
                dtM=None, cfl=None, tscheme="RK4", dt_couple=2e-3, threshIC=1e-6, stop_on_nonfinite=True, BA=0.0):
    """Builds the MoorDyn model, initialises it (MoorDyn's own static solve) and drives the line
    lengths with `schedule` (callable t -> lengths). Samples at the times t_out (equally spaced
    from 0). Returns a dict: t, pose (K x 6 or K x 3, cdpm frame), T, P (segment tensions at
    the anchor/attachment ends), status ('ok', 'nan', 'error: ...'), t_reached, wall (s, the
    Step() loop only), cpu (s, process time of the same calls), dtM (MoorDyn's internal step), cfl."""
    import moordyn
    d = tempfile.mkdtemp(prefix="cdpm_md_")
    inp = os.path.join(d, "model.txt")
    md_input(inp, cables=cables, EA=EA, rho=rho, nseg=nseg, body=body, point_mass=point_mass, g=g, dtM=dtM, BA=BA,
             cfl=cfl, tscheme=tscheme, threshIC=threshIC)
    n = len(cables)
    res = {"status": "ok", "t_reached": 0.0, "log": os.path.join(d, "console.txt")}
    with _Capture(res["log"]):
        s = moordyn.Create(inp)
        import cmoordyn  # moordyn.GetDt/GetCFL drop the value (no return) in 2.7.2
        res["dtM"] = cmoordyn.get_dt(s)
        res["tscheme"] = cmoordyn.get_tscheme(s)
        lines = [moordyn.GetLine(s, j + 1) for j in range(n)]
        setters = [_LineSetter(l) for l in lines]
        L0 = schedule(0.0)
        for j in range(n):
            setters[j](float(L0[j]), 0.0)
        rc = moordyn.Init(s, [], [])
        if rc != 0:
            res["status"] = "error: Init returned %d" % rc
    if res["status"] != "ok":
        return res
    sh = np.array([0.0, 0.0, ZSHIFT])
    bod = moordyn.GetBody(s, 1) if body is not None else None
    pm = moordyn.GetPoint(s, n + 1) if body is None else None
    K = len(t_out)
    dof = 6 if body is not None else 3
    pose = np.full((K, dof), np.nan)
    T = np.full((K, n), np.nan)
    P = np.full((K, n), np.nan)
    nodes = [moordyn.GetLineN(l) for l in lines]

    def sample(k):
        if bod is not None:
            x, _ = moordyn.GetBodyState(bod)
            pose[k, :3] = np.array(x[:3]) - sh
            pose[k, 3:] = x[3:6]
        else:
            pose[k] = np.array(moordyn.GetPointPos(pm)) - sh
        for j, l in enumerate(lines):
            lj = moordyn.GetLineUnstretchedLength(l) / nodes[j]
            r0 = np.array(moordyn.GetLineNodePos(l, 0))
            r1 = np.array(moordyn.GetLineNodePos(l, 1))
            rn1 = np.array(moordyn.GetLineNodePos(l, nodes[j] - 1))
            rn = np.array(moordyn.GetLineNodePos(l, nodes[j]))
            T[k, j] = EA * (np.linalg.norm(r1 - r0) - lj) / lj
            P[k, j] = EA * (np.linalg.norm(rn - rn1) - lj) / lj
            if BA:  # MoorDyn's internal damping: + BA (d|r_1 - r_0|/dt) / l, the rate of the
                # stretched length only (moordyn::Line::getStateDeriv: Td = c A ldstr / l): unlike
                # cdpm's cable_damping it ignores the rate of the unstretched length.
                for a_, b_, ra, rb, col in ((0, 1, r0, r1, T), (nodes[j] - 1, nodes[j], rn1, rn, P)):
                    va = np.array(moordyn.GetLineNodeVel(l, a_))
                    vb = np.array(moordyn.GetLineNodeVel(l, b_))
                    u = (rb - ra) / np.linalg.norm(rb - ra)
                    col[k, j] += BA * u.dot(vb - va) / lj
            T[k, j], P[k, j] = max(0.0, T[k, j]), max(0.0, P[k, j])

    # MoorDyn splits a coupling step dtC into ceil(dtC / dtM) equal internal steps, so a coupling
    # step shorter than dtM would silently lower the CFL number. The coupling step is a whole
    # number of internal steps dt_eff = T / ceil(T / dtM) (T: output interval, dt_eff <= dtM),
    # as long as possible up to dt_couple (the lengths ramp linearly inside it).
    with open(res["log"]) as f:
        m = re.search(r"dtM = ([0-9.eE+-]+) s \(CFL = ([0-9.eE+-]+)\)", f.read())
    dtM0 = float(m.group(1)) if m else dt_couple
    T_out = float(t_out[1] - t_out[0])
    n_sub = max(1, int(math.ceil(T_out / dtM0 - 1e-9)))
    dt_eff = T_out / n_sub
    k = max(d for d in range(1, n_sub + 1) if n_sub % d == 0 and (d == 1 or d * dt_eff <= dt_couple * (1 + 1e-9)))
    dt_couple = k * dt_eff
    res["dt_internal"] = dt_eff
    res["dt_couple"] = dt_couple
    if m:
        res["cfl_internal"] = float(m.group(2)) * dt_eff / dtM0
    out_steps = np.rint(np.asarray(t_out) / dt_couple).astype(int)
    nsteps = int(round(t_end / dt_couple))
    k_out = 0
    if out_steps[0] == 0:
        sample(0)
        k_out = 1
    wall = cpu = 0.0
    Lk = np.asarray(L0, float)
    with _Capture(res["log"]):
        for i in range(nsteps):
            t = i * dt_couple
            L1 = schedule(t + dt_couple)
            for j in range(n):
                setters[j](float(Lk[j]), float((L1[j] - Lk[j]) / dt_couple))
            t0, c0 = time.perf_counter(), time.process_time()
            try:
                moordyn.Step(s, [], [], t, dt_couple)
            except Exception as e:  # MoorDyn raises on NaN (ERRCODE_NAN_ERROR) and other failures
                res["status"] = "error: %s" % e
                res["t_reached"] = t
                break
            wall += time.perf_counter() - t0
            cpu += time.process_time() - c0
            Lk = L1
            if k_out < K and i + 1 == out_steps[k_out]:
                try:
                    sample(k_out)
                except Exception as e:  # a blown-up state can also raise when it is read
                    res["status"] = "error: %s (reading the state)" % e
                    res["t_reached"] = t + dt_couple
                    break
                ok = np.all(np.isfinite(pose[k_out])) and np.all(np.isfinite(T[k_out]))
                if not ok and res["status"] == "ok":
                    res["status"] = "nan"
                    res["t_reached"] = t + dt_couple
                    if stop_on_nonfinite:
                        k_out += 1
                        break
                k_out += 1
        else:
            res["t_reached"] = t_end
        moordyn.Close(s)
    res.update(t=np.asarray(t_out[:k_out]), pose=pose[:k_out], T=T[:k_out], P=P[:k_out], wall=wall,
               cpu=cpu, model=inp)
    with open(res["log"]) as f:
        text = f.read()
    m = re.search(r"dtM = ([0-9.eE+-]+) s \(CFL = ([0-9.eE+-]+)\)", text)
    if m:  # MoorDyn's own numbers; it steps at dt_internal (<= dtM), CFL number cfl_internal
        res["dtM"], res["cfl"] = float(m.group(1)), float(m.group(2))
    m = re.findall(r"Remaining error after ([0-9.eE+-]+) s = ([0-9.eE+-]+) m/s2", text)
    if m:
        res["ic_time"], res["ic_residual"] = float(m[-1][0]), float(m[-1][1])
    errs = [l.strip() for l in text.splitlines() if l.startswith("ERR") or "NaN" in l]
    res["errors"] = errs[:3]
    return res


# ------------------------------------------------------------------ comparison
def position_diff(pa, pb):
    return np.linalg.norm(pa[:, :3] - pb[:, :3], axis=1)


def rotation_diff(pa, pb):
    return np.array([rot_angle(rot_xyz(*a[3:6]) @ rot_xyz(*b[3:6]).T) for a, b in zip(pa, pb)])


def cdpm_pose(tr, dof):
    cols = ["x", "y", "z", "alpha", "beta", "gamma"][:dof]
    return np.column_stack([tr[c] for c in cols])


def cdpm_static_pose(tr, dof):
    cols = ["x_static", "y_static", "z_static", "alpha_static", "beta_static", "gamma_static"][:dof]
    return np.column_stack([tr[c] for c in cols])


def cdpm_tensions(tr, n):
    return (np.column_stack([tr["T%d" % (j + 1)] for j in range(n)]),
            np.column_stack([tr["P%d" % (j + 1)] for j in range(n)]))


def cpu_model():
    try:
        with open("/proc/cpuinfo") as f:
            return next(l.split(":", 1)[1].strip() for l in f if l.startswith("model name"))
    except (OSError, StopIteration):
        return "unknown"

#include "cdpm/dynamics/simulation.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <limits>

#include "cdpm/core/error.hpp"

namespace cdpm {

SimulationSettings SimulationSettingsFromCase(const Case& c) {
  SimulationSettings s;
  if (c.simulation.listed) {
    s.t_end = c.simulation.t_end;
    s.output_dt = c.simulation.output_dt;
    s.integrator = c.simulation.integrator;
    s.rtol = c.simulation.rtol;
    s.atol = c.simulation.atol;
  }
  return s;
}

namespace {

// The integrator for "auto" (docs/models.md, Integrators; FAST 50 m, 14 s line motion, idle
// machine, CPU of the integration):
//  - arkode_imex when rtol >= kImexRtol and the explicit methods' stability step on the fastest
//    axial mode, 3.3 / omega_max, is below kImexErkStep: its steps are set by accuracy (at
//    rtol = atol = 1e-5: 1925 / 2184 / 3985 at 21 / 41 / 81 nodes; 0.4 % of the vibration
//    amplitude at 21 nodes), each costing about 9 ERK steps (0.32 ms against 35 us), while ERK's are set by
//    stability (50k / 102k / 204k): 0.61 s against 1.72 s at 21 nodes (stability step 0.48 ms), 1.79 s
//    against 6.0 s at 41;
//    and atol >= kImexAtol (m, m/s): at rtol 1e-5 and 21 nodes, atol 1e-6 gives 4256 steps and
//    0.96 s (0.02 % of the amplitude), atol 1e-9 10.6k steps and 3.2 s, slower than ERK;
//  - arkode_imex also whatever the tolerances when that stability step is below kImexStiffStep
//    and is set by what the IMEX split treats implicitly (the axial modes, the Kelvin-Voigt
//    cable_damping, pulley_friction's dashpot; not string_damping, which is explicit there): a
//    stiff dashpot. ERK then takes steps of a few microseconds (cable_damping 1.2e5 N s, the top
//    of cdpm_compare's range, on FAST 50 m at 21 nodes: ~6e-6 s, 40-75 s per 20 s run, most of
//    a diagnosis's time), IMEX steps set by accuracy (FAST 50 m, 11 nodes, 3e5 N s, 0.3 s at
//    rtol 1e-6, atol 1e-9: 289 IMEX steps against 33 678 ERK steps; dynamics_test.cpp);
//  - arkode_erk otherwise: below rtol 1e-5 the IMEX error test resolves the cables' transverse
//    modes (41 nodes, rtol 1e-6: 22.9k steps, twice ERK's time on a loaded machine), and at 11
//    nodes (0.96 ms) the two cost about the same.
constexpr double kImexRtol = 1e-5, kImexAtol = 1e-6, kImexErkStep = 7e-4,
                 kImexStiffStep = 2e-5;  // -, -, s, s

Eigen::VectorXd PoseRow(const Pose& p, int dof, const Eigen::VectorXd* previous) {
  Eigen::VectorXd row(dof);
  row.head<3>() = p.p_W;
  if (dof == 6) {
    Eigen::Vector3d e = EulerXYZFromRotation(p.R_WB);
    if (previous) {
      for (int k = 0; k < 3; ++k) {  // unwrap: continuous in time
        const double prev = (*previous)(3 + k);
        e(k) += 2.0 * M_PI * std::round((prev - e(k)) / (2.0 * M_PI));
      }
    }
    row.tail<3>() = e;
  }
  return row;
}

// Fixed-step RK4 has no error control: beyond its stability limit (|h lambda| <= 2.78 on the
// negative real axis, 2.83 on the imaginary one) the cable modes grow until the tension-only
// elements clip them, and a run can end without any error but with a wrong answer (issue 6:
// a 8.9 kN peak for 1.8 kN on FAST 50 m, 24 kN for 0.76 kN on a single cable). Such a step is
// refused up front. The fastest axial mode of a discretised cable is omega = 2 sqrt(EA / rho) / l
// (lumped masses rho l on springs EA / l; du2012's is lower), the fastest damping eigenvalue
// 4 c / (rho l^2), with l = L / (nodes - 1) at the shortest length the drive reaches. The
// limit keeps a margin: on FAST 50 m (lumped, 21 nodes) RK4 is stable at h omega = 2.60 and
// wrong at 2.79 (scripts/moordyn/robustness.py).
struct FastestMode {
  double omega = 0.0;  // 1/s
  double l = 0.0;      // m, the segment length it has
  int cable = 0;
  double explicit_rate = 0.0;  // 1/s, the largest of it that arkode_imex treats explicitly
};

// quasi_static has no cable modes, only the body's (2.5-8 Hz on FAST 50 m): CVODE's BDF with the
// finite-difference body Jacobian took the least CPU on the FAST 50 m 14 s line motion at the
// case's rtol 1e-6 (0.080 s, 7 287 RHS evaluations; arkode_erk 0.126 s, arkode_dirk 0.76 s,
// rk4 at output_dt / 20 0.36 s), each RHS evaluation being six catenary solves.
IntegratorKind AutoIntegrator(const SimulationSettings& s, Scheme scheme, const FastestMode& m) {
  if (scheme == Scheme::kQuasiStatic) return IntegratorKind::kCvodeBdf;
  const double erk_step = m.omega > 0.0 ? 3.3 / m.omega : std::numeric_limits<double>::infinity();
  if (s.rtol >= kImexRtol && s.atol >= kImexAtol && erk_step < kImexErkStep)
    return IntegratorKind::kArkodeImex;
  if (erk_step < kImexStiffStep && !(3.3 / m.explicit_rate < kImexStiffStep))
    return IntegratorKind::kArkodeImex;
  return IntegratorKind::kArkodeErk;
}

FastestMode FastestAxialMode(const Case& c, const CableSystem& sys, double t_end, double dt) {
  FastestMode m;
  for (double t = 0.0;; t = std::min(t + dt, t_end)) {
    const Eigen::VectorXd L = sys.schedule().At(t);
    for (int j = 0; j < c.num_cables(); ++j) {
      const CableType& ty = c.type_of(j);
      const double l = L(j) / (sys.nodes(j) - 1);
      const CableEffects e = ResolveCableEffects(c, j);
      const double damping = e.cable_damping.listed ? e.cable_damping.coefficient : 0.0;
      double lambda = std::max(2.0 * std::sqrt(ty.EA / ty.rho) / l, 4.0 * damping / (ty.rho * l * l));
      // The losses' own rates: pulley_friction's dashpot (its tanh's slope at rest) on node 1's
      // mass, string_damping's c / rho on every node.
      const PulleyFrictionEffect& f = e.pulley_friction;
      if (f.listed && f.velocity_scale > 0.0)
        lambda = std::max(lambda, (f.viscous + f.coulomb / f.velocity_scale) / (ty.rho * l));
      if (e.string_damping.listed) {
        lambda = std::max(lambda, e.string_damping.coefficient / ty.rho);
        m.explicit_rate = std::max(m.explicit_rate, e.string_damping.coefficient / ty.rho);
      }
      if (lambda > m.omega) m = {lambda, l, j, m.explicit_rate};
    }
    if (t >= t_end) break;
  }
  return m;
}

void CheckRk4Step(const Case& c, double h, const FastestMode& m) {
  constexpr double kLimit = 2.5;
  if (h * m.omega > kLimit) {
    throw Error(
        c.path, 0, "simulation.integrator",
        "an rk4 step of at most " + std::to_string(kLimit / m.omega) + " s (its stability limit: cable " +
            c.cables[m.cable].name + " has segments of " + std::to_string(m.l) + " m, fastest mode " +
            std::to_string(m.omega) + " 1/s; a larger fixed step gives a wrong answer)",
        "h = " + std::to_string(h) + " s (use a smaller rk4 step, fewer nodes or an adaptive integrator)");
  }
}

// Steps of Simulate.

IntegratorOptions MakeIntegratorOptions(const Case& c, const SimulationSettings& s,
                                        const FastestMode& fastest) {
  IntegratorOptions io;
  if (s.integrator == "auto") {
    io.kind = AutoIntegrator(s, s.model.scheme.value_or(c.discretization.scheme), fastest);
  } else {
    const auto k = IntegratorKindFromString(s.integrator);
    if (!k) {
      throw Error(c.path, 0, "simulation.integrator", "auto, " + IntegratorNames(), "'" + s.integrator + "'");
    }
    io.kind = *k;
  }
  io.max_order = s.max_order;
  io.rtol = s.rtol;
  io.atol = s.atol;
  if (io.kind == IntegratorKind::kRk4) io.max_step = s.rk4_step > 0.0 ? s.rk4_step : s.output_dt / 20.0;
  return io;
}

// Output times 0, dt, 2 dt, ..., t_end (t_end always included). The count is checked in
// double before anything is allocated: t_end / output_dt overflowed a long and left the list
// empty (output_dt 1e-300, t_end 1e300), or asked for billions of samples (output_dt 1e-9).
std::vector<double> OutputTimes(const Case& c, const SimulationSettings& s) {
  const double count = std::floor(s.t_end / s.output_dt + 1e-9) + 1.0;
  if (!(count <= static_cast<double>(kMaxOutputSamples))) {
    char found[160];
    std::snprintf(found, sizeof found, "t_end = %.6g s and output_dt = %.6g s, i.e. %.3g samples", s.t_end,
                  s.output_dt, count);
    throw Error(c.path, 0, "simulation.output_dt",
                "at most " + std::to_string(kMaxOutputSamples) +
                    " output samples (t_end / output_dt; a larger output_dt or a shorter t_end)",
                found);
  }
  const long K = static_cast<long>(count) - 1;
  std::vector<double> times;
  times.reserve(static_cast<size_t>(K) + 2);
  for (long k = 0; k <= K; ++k) times.push_back(std::min(static_cast<double>(k) * s.output_dt, s.t_end));
  if (times.back() < s.t_end - 1e-12) times.push_back(s.t_end);
  return times;
}

// The state at t = 0: the static equilibrium of the discretised system (from the case's pose,
// robustly started); then, with initial_state.pose (absolute), the nearest state consistent
// with the cables (CableSystem::ConsistentState: the pose and twist projected onto the taut
// cables' chord lengths, the nodes in static equilibrium with the body held there), into
// `projection`; with pose_offset (from that equilibrium) or velocity alone, that pose and twist
// as given with the nodes in static equilibrium for the pose.
// `y_static` is the equilibrium. Returns false with `why` when a solver fails: a solver
// failure, not bad input.
bool SolveInitialState(const Case& c, const CableSystem& sys, const SimulationSettings& s,
                       Eigen::VectorXd& y0, Eigen::VectorXd& y_static, std::string& why,
                       std::optional<ConsistentStateResult>& projection) {
  const int dof = c.dof();
  const Pose guess =
      dof == 6 ? Pose::FromVector(c.end_effector.pose) : Pose::FromPosition(c.end_effector.pose.head<3>());
  EquilibriumOptions eo = s.equilibrium;
  if (!eo.progress) eo.progress = s.status;
  const EquilibriumResult eq = sys.SolveEquilibrium(0.0, guess, eo);
  if (eq.status == EquilibriumStatus::kInadmissible) {
    throw Error(c.path, 0, "initial_state", "a static equilibrium at t = 0", eq.message);
  }
  if (!eq.ok()) {
    why = "the static equilibrium at t = 0 failed: " + eq.message;
    return false;
  }
  y0 = eq.y;
  y_static = eq.y;
  const InitialState& is = c.initial_state;
  if (!is.pose && is.pose_offset.squaredNorm() == 0.0 && is.velocity.squaredNorm() == 0.0) return true;
  Vector6d vel = is.velocity;
  if (dof == 3) vel.tail<3>().setZero();
  Pose target;
  if (is.pose) {
    target = dof == 6 ? Pose::FromVector(*is.pose) : Pose::FromPosition(is.pose->head<3>());
  } else {
    // The case gives the offset as [dx dy dz dalpha dbeta dgamma]: applied in Euler angles.
    const Vector6d q = sys.BodyPose(y0).ToVector();
    Vector6d off = is.pose_offset;
    if (dof == 3) off.tail<3>().setZero();
    target = dof == 6 ? Pose::FromVector(q + off) : Pose::FromPosition(q.head<3>() + off.head<3>());
  }
  // A measured pose is projected; an offset (Du et al.'s initial pose error: the cables
  // stretched on purpose) and a velocity alone are kept as given, the nodes on their static
  // shapes for that pose either way.
  const bool project = is.pose.has_value();
  ConsistentStateResult cs = sys.ConsistentState(0.0, eq.y, target, vel, eo, project);
  if (!cs.ok) {
    why = "the consistent initial state at t = 0 failed: " + cs.message;
    return false;
  }
  y0 = cs.y;
  if (s.status && project) {
    char buf[320];
    std::snprintf(buf, sizeof buf,
                  "initial state: moved onto the cables (%d taut cables held): %.3g m, %.3g rad; "
                  "velocity changed by %.3g m/s, angular velocity by %.3g rad/s",
                  cs.constraints, cs.translation, cs.rotation, cs.velocity_change,
                  cs.angular_velocity_change);
    s.status(buf);
  }
  cs.y.resize(0);  // the report only
  projection = std::move(cs);
  return true;
}

// Collects the output samples into the trajectory's tables (sized for every requested time up
// front; the rows past a failure are dropped by Finish).
class SampleRecorder {
 public:
  SampleRecorder(const Case& c, const CableSystem& sys, const SimulationSettings& s, size_t samples,
                 Trajectory& tr)
      : sys_(sys),
        s_(s),
        tr_(tr),
        ws_(sys.MakeWorkspace()),
        dof_(c.dof()),
        n_(c.num_cables()),
        TA_(n_),
        TB_(n_),
        L_(n_),
        Ld_(n_),
        Ldd_(n_) {
    const auto K = static_cast<Eigen::Index>(samples);
    tr.t.reserve(samples);
    tr.slack.reserve(samples);
    tr.pose.resize(K, dof_);
    tr.T_anchor.resize(K, n_);
    tr.T_attach.resize(K, n_);
    tr.lengths.resize(K, n_);
  }
  bool operator()(double t, const Eigen::VectorXd& y) {
    const auto k = static_cast<Eigen::Index>(tr_.t.size());
    tr_.t.push_back(t);
    prev_ = PoseRow(sys_.BodyPose(y), dof_, k > 0 ? &prev_ : nullptr);
    tr_.pose.row(k) = prev_.transpose();
    sys_.EndTensions(t, y, TA_, TB_, ws_);
    tr_.T_anchor.row(k) = TA_.transpose();
    tr_.T_attach.row(k) = TB_.transpose();
    sys_.schedule().Eval(t, L_, Ld_, Ldd_);
    tr_.lengths.row(k) = L_.transpose();
    tr_.slack.push_back(sys_.SlackElements(t, y, ws_));
    if (s_.profile_every > 0 && k % s_.profile_every == 0) {
      tr_.profile_t.push_back(t);
      std::vector<Eigen::Matrix3Xd> pr;
      for (int j = 0; j < n_; ++j) pr.push_back(sys_.NodePositions(j, y, ws_));
      tr_.profiles.push_back(std::move(pr));
    }
    if (s_.progress) s_.progress(t);
    return true;
  }
  void Finish() {
    const auto K = static_cast<Eigen::Index>(tr_.t.size());
    tr_.pose.conservativeResize(K, dof_);
    tr_.T_anchor.conservativeResize(K, n_);
    tr_.T_attach.conservativeResize(K, n_);
    tr_.lengths.conservativeResize(K, n_);
  }

 private:
  const CableSystem& sys_;
  const SimulationSettings& s_;
  Trajectory& tr_;
  CableSystem::Workspace ws_;
  int dof_, n_;
  Eigen::VectorXd TA_, TB_, L_, Ld_, Ldd_, prev_;
};

// The integration from y0 over the output times, recorded into tr.
void Integrate(const CableSystem& sys, const SimulationSettings& s, IntegratorOptions io,
               const Eigen::VectorXd& y0, const std::vector<double>& times, SampleRecorder& record,
               Trajectory& tr) {
  CableSystem::Workspace rhs_ws = sys.MakeWorkspace(), jac_ws = sys.MakeWorkspace();
  auto rhs = [&](double t, const Eigen::Ref<const Eigen::VectorXd>& y, Eigen::Ref<Eigen::VectorXd> yd) {
    return sys.EvalRhs(t, y, yd, rhs_ws);
  };
  // The IMEX split (CableSystem's RhsPart), each part with its own workspace: ARKStep
  // evaluates them in turn, and the failure message of either is kept.
  CableSystem::Workspace fe_ws = sys.MakeWorkspace(), fi_ws = sys.MakeWorkspace();
  if (io.kind == IntegratorKind::kArkodeImex) BindImexSplit(sys, io, fe_ws, fi_ws);
  const Eigen::SparseMatrix<double> pattern = sys.JacobianPattern();
  if (!s.fd_jacobian) {
    io.jacobian = [&sys, &jac_ws](double t, const Eigen::Ref<const Eigen::VectorXd>& y, double* values) {
      return sys.EvalJacobian(t, y, values, jac_ws);
    };
  }
  if (s.tune_integrator) s.tune_integrator(io);
  const auto t0 = std::chrono::steady_clock::now();
  const std::clock_t c0 = std::clock();
  tr.outcome = cdpm::Integrate(
      rhs, 0.0, y0, times, [&](double t, const Eigen::VectorXd& y) { return record(t, y); }, io, &pattern);
  tr.cpu_seconds = static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC;
  tr.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (!tr.outcome.ok()) {
    std::string why;
    for (const CableSystem::Workspace* w : {&rhs_ws, &fi_ws, &fe_ws, &jac_ws}) {
      if (why.empty()) why = w->failure();
    }
    if (!why.empty()) tr.outcome.message += "; the model said: " + why;
  }
}

// Static reference: the discretised system's equilibrium with the lengths at t, solved on a
// coarse grid (warm-started; at most kMaxReferenceSolves + 1 solves, the grid widened for
// long runs) and interpolated linearly; a constant schedule needs one solve. Each solve is
// bounded (EquilibriumOptions); a failed one is counted, not fatal.
void AddStaticReference(const Case& c, const CableSystem& sys, const SimulationSettings& s,
                        const Eigen::VectorXd& y_static0, Trajectory& tr) {
  const int dof = c.dof();
  const Eigen::Index Kr = static_cast<Eigen::Index>(tr.t.size());
  tr.static_pose.resize(Kr, dof);
  tr.vib_trans.resize(Kr);
  tr.vib_rot.resize(Kr);
  bool have_reference = false;
  if (s.static_reference && Kr > 0) {
    tr.static_reference_failures = 0;
    const double t_last = tr.t.back();
    const bool constant = sys.schedule().t_first() == sys.schedule().t_last() && c.drive.sine.empty();
    std::vector<double> ts;
    std::vector<Pose> ps;
    Eigen::VectorXd near = y_static0, prev_ys;
    bool have_prev = false;
    const double dt = constant ? t_last + 1.0 : std::max(s.static_reference_dt, t_last / kMaxReferenceSolves);
    const long solves = constant ? 1 : static_cast<long>(std::ceil(t_last / dt)) + 1;
    // Each solve gets a tenth of the t = 0 budget (a converging one needs ~200 cable solves on
    // FAST 50 m), and the reference is abandoned after kMaxReferenceFailures failed solves: a
    // path where the solver fails costs seconds, not hours (issue 11: a 20 s FAST 50 m run was
    // seen inside this loop after 10 minutes; uncapped, one failing solve could take its outer
    // Newton's 100 iterations, each with 200-iteration cold restarts of every cable).
    EquilibriumOptions eo = s.equilibrium;
    eo.max_cable_solves = std::max(1L, eo.max_cable_solves / 10);
    eo.progress = nullptr;
    auto last_note = std::chrono::steady_clock::now();
    for (long k = 0;; ++k) {
      const double tt = std::min(static_cast<double>(k) * dt, t_last);
      const EquilibriumResult eq = sys.Equilibrate(tt, near, eo);
      if (eq.ok()) {
        // Warm start of the next solve: linear extrapolation from the last two (the static
        // pose moves smoothly with the lengths; the quaternion is renormalised by BodyPose).
        near = have_prev ? Eigen::VectorXd(2.0 * eq.y - prev_ys) : eq.y;
        prev_ys = eq.y;
        have_prev = true;
        ts.push_back(tt);
        ps.push_back(sys.BodyPose(eq.y));
      } else {
        // Not fatal: the dynamic result stands; the reference is interpolated over the gap.
        // The next solve starts from the last good one, not from the failed iterate.
        ++tr.static_reference_failures;
        tr.static_reference_message = "at t = " + std::to_string(tt) + " s: " + eq.message;
        if (have_prev) near = prev_ys;
        if (tr.static_reference_failures >= kMaxReferenceFailures) {
          tr.static_reference_message += " (the static reference was abandoned after " +
                                         std::to_string(kMaxReferenceFailures) + " failed solves)";
          break;
        }
      }
      if (s.status && std::chrono::steady_clock::now() - last_note > std::chrono::seconds(2)) {
        last_note = std::chrono::steady_clock::now();
        s.status("static reference: t = " + std::to_string(tt) + " s, solve " + std::to_string(k + 1) +
                 " of " + std::to_string(solves) + ", " + std::to_string(tr.static_reference_failures) +
                 " failed");
      }
      if (tt >= t_last) break;
    }
    have_reference = !ps.empty();
    size_t seg = 0;
    Eigen::VectorXd prev;
    for (Eigen::Index k = 0; k < Kr && have_reference; ++k) {
      const double t = tr.t[k];
      Pose p = ps.back();
      if (ps.size() > 1) {
        while (seg + 2 < ts.size() && t > ts[seg + 1]) ++seg;
        const double a = std::clamp((t - ts[seg]) / (ts[seg + 1] - ts[seg]), 0.0, 1.0);
        p.p_W = (1 - a) * ps[seg].p_W + a * ps[seg + 1].p_W;
        p.R_WB = ExpSO3(a * LogSO3(ps[seg + 1].R_WB * ps[seg].R_WB.transpose())) * ps[seg].R_WB;
      }
      const Eigen::VectorXd row = PoseRow(p, dof, k ? &prev : nullptr);
      prev = row;
      tr.static_pose.row(k) = row.transpose();
      const Pose actual = dof == 6 ? Pose::FromVector(tr.pose.row(k).transpose())
                                   : Pose::FromPosition(tr.pose.row(k).transpose());
      tr.vib_trans(k) = (actual.p_W - p.p_W).norm();
      tr.vib_rot(k) = dof == 6 ? LogSO3(actual.R_WB * p.R_WB.transpose()).norm() : 0.0;
    }
  }
  if (!have_reference) {
    tr.static_pose.setConstant(NAN);
    tr.vib_trans.setConstant(NAN);
    tr.vib_rot.setConstant(NAN);
  }
}

}  // namespace

void BindImexSplit(const CableSystem& sys, IntegratorOptions& io, CableSystem::Workspace& fe_ws,
                   CableSystem::Workspace& fi_ws) {
  io.explicit_part = [&sys, &fe_ws](double t, const Eigen::Ref<const Eigen::VectorXd>& y,
                                    Eigen::Ref<Eigen::VectorXd> yd) {
    return sys.EvalRhsPart(t, y, yd, RhsPart::kExplicit, fe_ws);
  };
  io.implicit_part = [&sys, &fi_ws](double t, const Eigen::Ref<const Eigen::VectorXd>& y,
                                    Eigen::Ref<Eigen::VectorXd> yd) {
    return sys.EvalRhsPart(t, y, yd, RhsPart::kImplicit, fi_ws);
  };
}

Trajectory Simulate(const Case& c, const SimulationSettings& s) {
  if (!(s.t_end > 0.0))
    throw Error(c.path, 0, "simulation.t_end", "a positive end time (s)", std::to_string(s.t_end));
  if (!(s.output_dt > 0.0))
    throw Error(c.path, 0, "simulation.output_dt", "a positive output step (s)", std::to_string(s.output_dt));
  if (s.integrator != "auto" && !IntegratorKindFromString(s.integrator)) {
    throw Error(c.path, 0, "simulation.integrator", "auto, " + IntegratorNames(), "'" + s.integrator + "'");
  }
  const std::vector<double> times = OutputTimes(c, s);

  const Eigen::VectorXd L0 = InitialLengths(c, CableModel::kCatenary);
  const CableSystem sys(c, MakeLengthSchedule(c, L0, kPathSampling, s.t_end), s.model);
  // quasi_static has no cable nodes, hence none of the axial modes (omega 0: no rk4 limit).
  const FastestMode fastest =
      sys.scheme() == Scheme::kQuasiStatic ? FastestMode{} : FastestAxialMode(c, sys, s.t_end, s.output_dt);
  const IntegratorOptions io = MakeIntegratorOptions(c, s, fastest);
  if (io.kind == IntegratorKind::kRk4) CheckRk4Step(c, io.max_step, fastest);

  Trajectory tr;
  tr.integrator = ToString(io.kind);
  tr.nodes = sys.nodes(0);
  Eigen::VectorXd y0, y_static0;
  std::string why;
  if (!SolveInitialState(c, sys, s, y0, y_static0, why, tr.initial_projection)) {
    // A solver failure, not bad input: reported like a failed integration at t = 0.
    tr.outcome.reason = IntegrationReason::kInitialStateFailure;
    tr.outcome.t_reached = 0.0;
    tr.outcome.message = why;
    SampleRecorder(c, sys, s, 0, tr).Finish();
    AddStaticReference(c, sys, s, y0, tr);
    return tr;
  }
  SampleRecorder record(c, sys, s, times.size(), tr);
  Integrate(sys, s, io, y0, times, record, tr);
  record.Finish();
  AddStaticReference(c, sys, s, y_static0, tr);
  return tr;
}

std::vector<std::string> TrajectoryColumns(const Case& c) {
  std::vector<std::string> cols = {"t", "x", "y", "z"};
  const bool rigid = c.dof() == 6;
  if (rigid) cols.insert(cols.end(), {"alpha", "beta", "gamma"});
  for (int j = 1; j <= c.num_cables(); ++j) cols.push_back("T" + std::to_string(j));
  for (int j = 1; j <= c.num_cables(); ++j) cols.push_back("P" + std::to_string(j));
  for (const char* k : {"x", "y", "z", "alpha", "beta", "gamma"}) {
    if (!rigid && (k[0] == 'a' || k[0] == 'b' || k[0] == 'g')) continue;
    cols.push_back(std::string(k) + "_static");
  }
  cols.push_back("vib_trans");
  if (rigid) cols.push_back("vib_rot");
  for (int j = 1; j <= c.num_cables(); ++j) cols.push_back("L" + std::to_string(j));
  cols.push_back("slack_elements");
  return cols;
}

Eigen::MatrixXd TrajectoryTable(const Case& c, const Trajectory& tr) {
  const int dof = c.dof(), n = c.num_cables();
  const Eigen::Index K = static_cast<Eigen::Index>(tr.t.size());
  const Eigen::Index ncol = 1 + dof + 2 * n + dof + (dof == 6 ? 2 : 1) + n + 1;
  Eigen::MatrixXd M(K, ncol);
  for (Eigen::Index k = 0; k < K; ++k) {
    Eigen::Index col = 0;
    M(k, col++) = tr.t[k];
    for (int d = 0; d < dof; ++d) M(k, col++) = tr.pose(k, d);
    for (int j = 0; j < n; ++j) M(k, col++) = tr.T_anchor(k, j);
    for (int j = 0; j < n; ++j) M(k, col++) = tr.T_attach(k, j);
    for (int d = 0; d < dof; ++d) M(k, col++) = tr.static_pose(k, d);
    M(k, col++) = tr.vib_trans(k);
    if (dof == 6) M(k, col++) = tr.vib_rot(k);
    for (int j = 0; j < n; ++j) M(k, col++) = tr.lengths(k, j);
    M(k, col++) = tr.slack[k];
  }
  return M;
}

}  // namespace cdpm

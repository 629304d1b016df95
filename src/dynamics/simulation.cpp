#include "cdpm/dynamics/simulation.hpp"

#include <algorithm>
#include <chrono>
#include <ctime>
#include <cmath>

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

// The integrator for "auto": ERK, the fastest with error control on both seed cases (timings:
// docs/benchmarks.md, "Code history"). The undamped axial cable modes are excited above the
// tolerance, so the implicit methods must resolve them as well and take no longer steps than
// ERK's stability limit; see docs/models.md (Integrators) and docs/benchmarks.md (Dynamics).
IntegratorKind AutoIntegrator() { return IntegratorKind::kArkodeErk; }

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
void CheckRk4Step(const Case& c, const CableSystem& sys, double h, double t_end, double dt) {
  constexpr double kLimit = 2.5;
  double worst = 0.0, worst_l = 0.0;
  int worst_j = 0;
  for (double t = 0.0;; t = std::min(t + dt, t_end)) {
    const Eigen::VectorXd L = sys.schedule().At(t);
    for (int j = 0; j < c.num_cables(); ++j) {
      const CableType& ty = c.type_of(j);
      const double l = L(j) / (sys.nodes(j) - 1);
      const CableEffects e = ResolveCableEffects(c, j);
      const double damping = e.cable_damping.listed ? e.cable_damping.coefficient : 0.0;
      const double lambda = std::max(2.0 * std::sqrt(ty.EA / ty.rho) / l, 4.0 * damping / (ty.rho * l * l));
      if (lambda > worst) {
        worst = lambda;
        worst_l = l;
        worst_j = j;
      }
    }
    if (t >= t_end) break;
  }
  if (h * worst > kLimit) {
    throw Error(c.path, 0, "simulation.integrator",
                "an rk4 step of at most " + std::to_string(kLimit / worst) + " s (its stability limit: cable " +
                    c.cables[worst_j].name + " has segments of " + std::to_string(worst_l) +
                    " m, fastest mode " + std::to_string(worst) + " 1/s; a larger fixed step gives a wrong answer)",
                "h = " + std::to_string(h) + " s (use a smaller rk4 step, fewer nodes or an adaptive integrator)");
  }
}

}  // namespace

Trajectory Simulate(const Case& c, const SimulationSettings& s) {
  if (!(s.t_end > 0.0)) throw Error(c.path, 0, "simulation.t_end", "a positive end time (s)", std::to_string(s.t_end));
  if (!(s.output_dt > 0.0)) throw Error(c.path, 0, "simulation.output_dt", "a positive output step (s)", std::to_string(s.output_dt));
  IntegratorOptions io;
  if (s.integrator == "auto") {
    io.kind = AutoIntegrator();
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

  const Eigen::VectorXd L0 = InitialLengths(c, CableModel::kCatenary);
  CableSystem sys(c, MakeLengthSchedule(c, L0), s.model);
  if (io.kind == IntegratorKind::kRk4) CheckRk4Step(c, sys, io.max_step, s.t_end, s.output_dt);
  const int dof = c.dof(), n = c.num_cables();
  const Pose guess = dof == 6 ? Pose::FromVector(c.end_effector.pose) : Pose::FromPosition(c.end_effector.pose.head<3>());
  bool ok = false;
  std::string msg;
  Eigen::VectorXd y0 = sys.SolveEquilibrium(0.0, guess, &ok, &msg);
  if (!ok) throw Error(c.path, 0, "initial_state", "a static equilibrium at t = 0", msg, ErrorCategory::kSolverFailure);
  const Eigen::VectorXd y_static0 = y0;
  if (c.initial_state.pose_offset.squaredNorm() > 0.0 || c.initial_state.velocity.squaredNorm() > 0.0) {
    Vector6d off = c.initial_state.pose_offset, vel = c.initial_state.velocity;
    if (dof == 3) {
      off.tail<3>().setZero();
      vel.tail<3>().setZero();
    }
    // The case gives the offset as [dx dy dz dalpha dbeta dgamma]: apply it in Euler angles.
    const Vector6d q = sys.BodyPose(y0).ToVector();
    Vector6d twist_off = Vector6d::Zero();
    twist_off.head<3>() = off.head<3>();
    if (dof == 6) {
      const Eigen::Matrix3d R0 = RotationFromEulerXYZ(q.tail<3>());
      const Eigen::Matrix3d R1 = RotationFromEulerXYZ(q.tail<3>() + off.tail<3>());
      twist_off.tail<3>() = LogSO3(R1 * R0.transpose());
    }
    sys.ApplyInitialOffset(y0, twist_off, vel);
  }

  std::vector<double> times;
  const long K = static_cast<long>(std::floor(s.t_end / s.output_dt + 1e-9));
  for (long k = 0; k <= K; ++k) times.push_back(std::min(static_cast<double>(k) * s.output_dt, s.t_end));
  if (times.back() < s.t_end - 1e-12) times.push_back(s.t_end);

  Trajectory tr;
  tr.integrator = ToString(io.kind);
  tr.nodes = sys.nodes(0);
  std::vector<Eigen::VectorXd> rows;
  Eigen::VectorXd TA(n), TB(n);
  std::vector<Eigen::VectorXd> ta, tb, lens;
  long sample = 0;
  auto out = [&](double t, const Eigen::VectorXd& y) -> bool {
    tr.t.push_back(t);
    rows.push_back(PoseRow(sys.BodyPose(y), dof, rows.empty() ? nullptr : &rows.back()));
    sys.EndTensions(t, y, TA, TB);
    ta.push_back(TA);
    tb.push_back(TB);
    lens.push_back(sys.schedule().At(t));
    tr.slack.push_back(sys.SlackElements(t, y));
    if (s.profile_every > 0 && sample % s.profile_every == 0) {
      tr.profile_t.push_back(t);
      std::vector<Eigen::Matrix3Xd> pr;
      for (int j = 0; j < n; ++j) pr.push_back(sys.NodePositions(j, y));
      tr.profiles.push_back(std::move(pr));
    }
    ++sample;
    if (s.progress) s.progress(t);
    return true;
  };
  auto rhs = [&](double t, const Eigen::Ref<const Eigen::VectorXd>& y, Eigen::Ref<Eigen::VectorXd> yd) {
    return sys.EvalRhs(t, y, yd);
  };
  const Eigen::SparseMatrix<double> pattern = sys.JacobianPattern();
  if (!s.fd_jacobian) {
    io.jacobian = [&sys](double t, const Eigen::Ref<const Eigen::VectorXd>& y, double* values) {
      return sys.EvalJacobian(t, y, values);
    };
  }
  if (s.tune_integrator) s.tune_integrator(io);
  const auto t0 = std::chrono::steady_clock::now();
  const std::clock_t c0 = std::clock();
  tr.outcome = Integrate(rhs, 0.0, y0, times, out, io, &pattern);
  tr.cpu_seconds = static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC;
  tr.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (!tr.outcome.ok() && !sys.last_failure().empty()) tr.outcome.message += "; the model said: " + sys.last_failure();

  const Eigen::Index Kr = static_cast<Eigen::Index>(tr.t.size());
  tr.pose.resize(Kr, dof);
  tr.T_anchor.resize(Kr, n);
  tr.T_attach.resize(Kr, n);
  tr.lengths.resize(Kr, n);
  for (Eigen::Index k = 0; k < Kr; ++k) {
    tr.pose.row(k) = rows[k].transpose();
    tr.T_anchor.row(k) = ta[k].transpose();
    tr.T_attach.row(k) = tb[k].transpose();
    tr.lengths.row(k) = lens[k].transpose();
  }

  // Static reference: the discretised system's equilibrium with the lengths at t, solved on a
  // coarse grid (warm-started) and interpolated linearly; a constant schedule needs one solve.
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
    const double dt = constant ? t_last + 1.0 : s.static_reference_dt;
    for (double t = 0.0;; t += dt) {
      const double tt = std::min(t, t_last);
      bool sok = false;
      const Eigen::VectorXd ys = sys.Equilibrate(tt, near, &sok, &msg);
      if (sok) {
        // Warm start of the next solve: linear extrapolation from the last two (the static
        // pose moves smoothly with the lengths; the quaternion is renormalised by BodyPose).
        near = have_prev ? Eigen::VectorXd(2.0 * ys - prev_ys) : ys;
        prev_ys = ys;
        have_prev = true;
        ts.push_back(tt);
        ps.push_back(sys.BodyPose(ys));
      } else {
        // Not fatal: the dynamic result stands; the reference is interpolated over the gap.
        ++tr.static_reference_failures;
        tr.static_reference_message = "at t = " + std::to_string(tt) + " s: " + msg;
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
      const Pose actual = dof == 6 ? Pose::FromVector(tr.pose.row(k).transpose()) : Pose::FromPosition(tr.pose.row(k).transpose());
      tr.vib_trans(k) = (actual.p_W - p.p_W).norm();
      tr.vib_rot(k) = dof == 6 ? LogSO3(actual.R_WB * p.R_WB.transpose()).norm() : 0.0;
    }
  }
  if (!have_reference) {
    tr.static_pose.setConstant(NAN);
    tr.vib_trans.setConstant(NAN);
    tr.vib_rot.setConstant(NAN);
  }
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

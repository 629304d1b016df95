// The quasi-static cable level (discretization.scheme quasi_static): the body integrated on
// elastic catenaries solved at every evaluation, no cable states. See cable_system.hpp for the
// model and what it leaves out. Every function here is reached from CableSystem's public
// methods by one early branch, so the node schemes' code stays as it is.
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include <Eigen/LU>

#include "../cables/cable_internal.hpp"
#include "cdpm/cables/cable_span.hpp"
#include "cdpm/cables/drag.hpp"
#include "cdpm/cables/strain_limit.hpp"
#include "cdpm/core/finite.hpp"
#include "cdpm/dynamics/cable_system.hpp"

namespace cdpm {
namespace {

// A body state of the quasi-static layout: [p, v] (+ [q, omega_B]) at rest.
Eigen::VectorXd RestState(int size, bool rigid, const Pose& pose) {
  Eigen::VectorXd y = Eigen::VectorXd::Zero(size);
  y.head<3>() = pose.p_W;
  if (rigid) {
    const Eigen::Quaterniond q(pose.R_WB);
    y(6) = q.w();
    y(7) = q.x();
    y(8) = q.y();
    y(9) = q.z();
  }
  return y;
}

}  // namespace

bool CableSystem::QuasiStaticCables(const Pose& pose, const Vector6d& twist, Eigen::Vector3d& F,
                                    Eigen::Vector3d& M, Workspace& ws) const {
  const double gn = g_.norm();
  const Eigen::Vector3d up = gn > 0.0 ? Eigen::Vector3d(-g_ / gn) : Eigen::Vector3d::UnitZ();
  for (int j = 0; j < num_cables(); ++j) {
    const CableData& d = cables_[j];
    const std::string& name = case_.cables[j].name;
    const Eigen::Vector3d arm = pose.R_WB * d.attach_B;
    CableSpan& sp = ws.qs_span_[j];
    sp.p_B = pose.p_W + arm;
    sp.p_A = d.anchor;
    double L = ws.L_(j);
    if (d.pulley && L > 0.0) {
      // The exit point toward the attachment (the chord's direction stands for the catenary's
      // tangent at the wheel) and the free length changed by the wrap.
      const PulleyGeometry::Exit ex = d.pulley->ExitToward(sp.p_B);
      if (!ex.outside) {
        ws.failure_ = "cable " + name + ": the attachment is inside its pulley wheel";
        return false;
      }
      sp.p_A = ex.T;
      L += d.pulley->FreeLengthChange(ex);
    }
    if (!(L > 0.0)) {
      ws.failure_ = "cable " + name + " length " + std::to_string(L) + " m is not positive";
      return false;
    }
    sp.L = L;
    sp.EA = d.EA;
    sp.w = d.rho * gn;
    sp.up = up;
    sp.extra_length = d.extra;
    CableSolution& sol = ws.qs_sol_[j];
    sol = SolveCatenary(sp, ws.qs_guess_[j]);
    if (sol.status != CableStatus::kOk && sol.status != CableStatus::kSlack) {
      ws.failure_ =
          "cable " + name + ": the quasi-static catenary failed (" + ToString(sol.status) +
          ") for a free length of " + std::to_string(L) + " m over a chord of " +
          std::to_string((sp.p_B - sp.p_A).norm()) + " m" +
          (sol.status == CableStatus::kOutOfRange ? " (a slack vertical span has no catenary)" : "");
      return false;
    }
    if (sol.status == CableStatus::kOk && sol.H > 0.0) ws.qs_guess_[j] = CatenaryGuess{sol.H, sol.V_A, true};
    Eigen::Vector3d f = sol.f_B;
    double Td = 0.0;
    if (d.c > 0.0 && sol.status == CableStatus::kOk && sol.tension_B > 0.0) {
      // Kelvin-Voigt on the chord's strain rate (v_A = 0: the exit point's motion is left out).
      const Eigen::Vector3d u = (sp.p_B - sp.p_A) / sol.chord;
      const Eigen::Vector3d vB = twist.head<3>() + twist.tail<3>().cross(arm);
      Td = std::max(d.c * (u.dot(vB) - ws.Ld_(j)) / L, -std::min(sol.tension_A, sol.tension_B));
      f -= Td * u;
    }
    ws.qs_TA_(j) = sol.tension_A + Td;
    ws.qs_TB_(j) = sol.tension_B + Td;
    if (!f.allFinite()) {
      ws.failure_ = "cable " + name + ": non-finite quasi-static end force";
      return false;
    }
    const double eps = std::max(ws.qs_TA_(j), ws.qs_TB_(j)) / d.EA;
    if (StrainExceeds(eps, case_.type_of(j))) {
      ws.failure_ = "cable " + name + " reached a strain of " + std::to_string(eps) + " (limit " +
                    std::to_string(StrainLimit(case_.type_of(j))) + "): the cable has failed";
      return false;
    }
    ws.m_end_(j) = end_mass_ ? d.rho * L / 3.0 : 0.0;  // inertia only: the weight is in f
    F += f;
    M += arm.cross(f);
  }
  return true;
}

bool CableSystem::QuasiStaticSolveAt(double t, const Eigen::Ref<const Eigen::VectorXd>& y,
                                     Workspace& ws) const {
  if (ws.qs_valid_ && t == ws.qs_t_ && y == ws.qs_yc_) return true;
  ws.failure_.clear();
  schedule_.Eval(t, ws.L_, ws.Ld_, ws.Ldd_);
  Eigen::Vector3d F = Eigen::Vector3d::Zero(), M = Eigen::Vector3d::Zero();
  ws.qs_valid_ = AllFinite(y) && QuasiStaticCables(BodyPose(y), BodyTwist(y), F, M, ws);
  ws.qs_t_ = t;
  ws.qs_yc_ = y;
  return ws.qs_valid_;
}

bool CableSystem::QuasiStaticRhs(double t, const Eigen::Ref<const Eigen::VectorXd>& y,
                                 Eigen::Ref<Eigen::VectorXd> ydot, Workspace& ws) const {
  ws.qs_valid_ = false;  // qs_sol_ is this evaluation's
  ws.qs_t_ = t;          // (NodePositions takes the lengths at the last time seen)
  schedule_.Eval(t, ws.L_, ws.Ld_, ws.Ldd_);
  const Pose pose = BodyPose(y);
  const Vector6d twist = BodyTwist(y);
  Eigen::Vector3d F = Eigen::Vector3d::Zero(), M = Eigen::Vector3d::Zero();
  AddBodyLoad(pose, 1.0, F, M);
  if (air_density_ > 0.0) F += BodyDrag(air_density_, body_cda_, wind_ - twist.head<3>());
  if (body_damping_) AddBodyDamping(pose, twist, F, M);
  if (!QuasiStaticCables(pose, twist, F, M, ws)) return false;
  ydot.head<3>() = twist.head<3>();
  const Eigen::Vector3d w = rigid_ ? Eigen::Vector3d(y.segment<3>(10)) : Eigen::Vector3d::Zero();
  ws.body_ =
      SolveBody(pose, w, F, rigid_ ? Eigen::Vector3d(pose.R_WB.transpose() * M) : Eigen::Vector3d::Zero(),
                ws.m_end_, false);
  ydot.segment<3>(3) = ws.body_.acc.head<3>();
  if (rigid_) {
    const Eigen::Quaterniond q(y(6), y(7), y(8), y(9));
    const Eigen::Quaterniond qd = q * Eigen::Quaterniond(0.0, w.x(), w.y(), w.z());
    const double drift = q.squaredNorm() - 1.0;  // the gentle pull back to |q| = 1 of EvalRhsImpl
    ydot(6) = 0.5 * qd.w() - drift * q.w();
    ydot(7) = 0.5 * qd.x() - drift * q.x();
    ydot(8) = 0.5 * qd.y() - drift * q.y();
    ydot(9) = 0.5 * qd.z() - drift * q.z();
    ydot.segment<3>(10) = ws.body_.acc.tail<3>();
  }
  if (!AllFinite(ydot)) {
    ws.failure_ = "non-finite body acceleration";
    return false;
  }
  return true;
}

bool CableSystem::QuasiStaticJacobian(double t, const Eigen::Ref<const Eigen::VectorXd>& y, double* values,
                                      Workspace& ws) const {
  // Forward differences, one column at a time (the body block is dense; size() <= 13
  // evaluations), written in the compressed order of JacobianPattern().
  auto f0 = ws.qs_f0_.head(size_);
  auto f1 = ws.qs_f1_.head(size_);
  if (!EvalRhs(t, y, f0, ws)) return false;
  ws.qs_y_ = y;
  const int* outer = jac_pattern_.outerIndexPtr();
  const int* inner = jac_pattern_.innerIndexPtr();
  const double sqrt_eps = std::sqrt(std::numeric_limits<double>::epsilon());
  for (int c = 0; c < size_; ++c) {
    const double yc = y(c) + sqrt_eps * std::max(std::abs(y(c)), 1.0);
    const double h = yc - y(c);
    ws.qs_y_(c) = yc;
    const bool ok = EvalRhs(t, ws.qs_y_, f1, ws);
    ws.qs_y_(c) = y(c);
    if (!ok) return false;
    for (int p = outer[c]; p < outer[c + 1]; ++p) values[p] = (f1(inner[p]) - f0(inner[p])) / h;
  }
  return true;
}

void CableSystem::QuasiStaticEndTensions(double t, const Eigen::Ref<const Eigen::VectorXd>& y,
                                         Eigen::Ref<Eigen::VectorXd> T_anchor,
                                         Eigen::Ref<Eigen::VectorXd> T_attach, int* slack,
                                         Workspace& ws) const {
  if (!QuasiStaticSolveAt(t, y, ws)) {  // a state the integrator never accepts
    T_anchor.setConstant(std::numeric_limits<double>::quiet_NaN());
    T_attach.setConstant(std::numeric_limits<double>::quiet_NaN());
    if (slack) ++*slack;  // the failed cable
    return;
  }
  for (int j = 0; j < num_cables(); ++j) {
    T_anchor(j) = ws.qs_TA_(j);
    T_attach(j) = ws.qs_TB_(j);
    if (slack && (ws.qs_sol_[j].status == CableStatus::kSlack || !(ws.qs_TB_(j) > 0.0))) ++*slack;
  }
}

Eigen::Matrix3Xd CableSystem::QuasiStaticNodes(int j, const Eigen::Ref<const Eigen::VectorXd>& y,
                                               Workspace& ws) const {
  const int n = cables_[j].n + 1;
  // The lengths of the workspace's last evaluation (NodePositions takes no time).
  if (!QuasiStaticSolveAt(ws.qs_t_, y, ws)) {  // the chord, for a plot
    const Pose pose = BodyPose(y);
    const Eigen::Vector3d B = pose.p_W + pose.R_WB * cables_[j].attach_B, A = cables_[j].anchor;
    Eigen::Matrix3Xd P(3, n);
    for (int i = 0; i < n; ++i) P.col(i) = A + (B - A) * (static_cast<double>(i) / (n - 1));
    return P;
  }
  return SampleCableShape(CableModel::kCatenary, ws.qs_span_[j], ws.qs_sol_[j], n);
}

double CableSystem::QuasiStaticEnergy(double t, const Eigen::Ref<const Eigen::VectorXd>& y,
                                      Workspace& ws) const {
  const Pose pose = BodyPose(y);
  const Vector6d twist = BodyTwist(y);
  double E = BodyEnergy(y);
  if (!QuasiStaticSolveAt(t, y, ws)) return std::numeric_limits<double>::quiet_NaN();
  for (int j = 0; j < num_cables(); ++j) {
    const CableSolution& sol = ws.qs_sol_[j];
    const CableSpan& sp = ws.qs_span_[j];
    const Eigen::Vector3d vB = twist.head<3>() + twist.tail<3>().cross(pose.R_WB * cables_[j].attach_B);
    E += 0.5 * ws.m_end_(j) * vB.squaredNorm();    // the lumped cable inertia
    if (sol.status != CableStatus::kOk) continue;  // slack straight cable: no energy
    const double Lf = sol.L_free, H = sol.H, VA = sol.V_A, VB = sol.V_B, EA = sp.EA, w = sp.w;
    // Elastic: int_0^Lf T^2 / (2 EA) ds with T^2 = H^2 + (V_A + w s)^2; the series compliance
    // behind the anchor at T_A (extra_length) as a spring of that unstretched length.
    E += Lf * (H * H + (VA * VA + VA * VB + VB * VB) / 3.0) / (2.0 * EA);
    E += sp.extra_length * sol.tension_A * sol.tension_A / (2.0 * EA);
    if (w > 0.0) {  // weight: w int_0^Lf (r(s) . up) ds, Simpson's rule on 64 intervals
      const int K = 64;
      const double sgn = sol.Z >= 0.0 ? 1.0 : -1.0;
      auto z = [&](double s) {
        if (H > 0.0) return internal::CatenaryPointAt(H, VA, w, EA, s).z;
        return sgn * s + s * (2.0 * VA + w * s) / (2.0 * EA);  // vertical span (SolveVertical)
      };
      double acc = 0.0;
      for (int k = 0; k <= K; ++k) {
        const double wk = (k == 0 || k == K) ? 1.0 : (k % 2 ? 4.0 : 2.0);
        acc += wk * z(Lf * k / K);
      }
      E += w * (Lf * sp.p_A.dot(sp.up) + acc * Lf / (3.0 * K));
    }
  }
  return E;
}

EquilibriumResult CableSystem::QuasiStaticEquilibrium(double t, const Pose& guess,
                                                      const EquilibriumOptions& opt) const {
  EquilibriumResult res;
  res.wrench_residual = std::numeric_limits<double>::quiet_NaN();
  res.y = RestState(size_, rigid_, guess);
  Workspace ws = MakeWorkspace();
  schedule_.Eval(t, ws.L_, ws.Ld_, ws.Ldd_);
  for (int j = 0; j < num_cables(); ++j) {
    if (!(ws.L_(j) > 0.0)) {
      res.status = EquilibriumStatus::kInadmissible;
      res.message = "cable " + case_.cables[j].name + " length " + std::to_string(ws.L_(j)) +
                    " m at t = " + std::to_string(t) + " s is not positive";
      return res;
    }
  }
  ws.Ld_.setZero();  // at rest
  const int dof = rigid_ ? 6 : 3;
  // Residual: the wrench on the body at rest, force over the load scale, moment over the load
  // scale times the body's size.
  const double fscale = std::max({mass_ * g_.norm(), f_ext_.norm(), 1e-9});
  double ell = 1.0;
  for (const CableData& d : cables_) ell = std::max(ell, d.attach_B.norm());
  long evaluations = 0;
  auto wrench = [&](const Pose& p, Eigen::VectorXd& W) {
    Eigen::Vector3d F = Eigen::Vector3d::Zero(), M = Eigen::Vector3d::Zero();
    AddBodyLoad(p, 1.0, F, M);
    if (air_density_ > 0.0) F += BodyDrag(air_density_, body_cda_, wind_);
    ++evaluations;
    if (!QuasiStaticCables(p, Vector6d::Zero(), F, M, ws)) return false;
    W.head<3>() = F / fscale;
    if (rigid_) W.tail<3>() = M / (fscale * ell);
    return true;
  };
  auto moved = [&](const Pose& p, const Eigen::VectorXd& dx) {
    Vector6d d = Vector6d::Zero();
    d.head(dof) = dx;
    return p.Perturbed(d);
  };
  constexpr double kTol = 1e-12, kStallTol = 1e-8;
  auto newton = [&](Pose pose, long& iterations) {
    Eigen::VectorXd W(dof), Wk(dof), dx(dof);
    Eigen::MatrixXd J(dof, dof);
    if (!wrench(pose, W)) return std::make_pair(pose, std::numeric_limits<double>::quiet_NaN());
    double r = W.norm();
    for (long it = 0; it < opt.max_outer_iterations && r > kTol; ++it, ++iterations) {
      for (int k = 0; k < dof; ++k) {
        Eigen::VectorXd e = Eigen::VectorXd::Zero(dof);
        e(k) = 1e-7;
        if (!wrench(moved(pose, e), Wk))
          return std::make_pair(pose, std::numeric_limits<double>::quiet_NaN());
        J.col(k) = (Wk - W) / 1e-7;
      }
      dx = J.partialPivLu().solve(-W);
      const double len = dx.head<3>().norm(), ang = rigid_ ? dx.tail<3>().norm() : 0.0;
      dx *= std::min({1.0, len > 1.0 ? 1.0 / len : 1.0, ang > 0.5 ? 0.5 / ang : 1.0});
      bool stepped = false;
      for (double a = 1.0; a > 1e-6 && !stepped; a *= 0.5) {
        const Pose trial = moved(pose, a * dx);
        if (wrench(trial, Wk) && Wk.norm() < (1.0 - 1e-4 * a) * r) {
          pose = trial;
          W = Wk;
          r = Wk.norm();
          stepped = true;
        }
      }
      if (!stepped) break;  // at rounding level (or stuck: judged below)
    }
    return std::make_pair(pose, r);
  };
  long iterations = 0;
  auto [pose, r] = newton(guess, iterations);
  if (!(r <= kStallTol)) {
    // From the straight-cable equilibrium near the guess (robust for slack starts).
    const std::string first = ws.failure_;
    ws.failure_.clear();
    const Pose straight = StraightCablePose(t, guess, ws);
    ws.Ld_.setZero();  // StraightCablePose evaluated the schedule: at rest again
    ws.qs_guess_.assign(ws.qs_guess_.size(), CatenaryGuess{});
    auto [pose2, r2] = newton(straight, iterations);
    if (r2 <= kStallTol || (!std::isfinite(r) && std::isfinite(r2))) {
      pose = pose2;
      r = r2;
    }
    if (!(r <= kStallTol) && ws.failure_.empty()) ws.failure_ = first;
  }
  res.stats.outer_iterations = iterations;
  res.stats.cable_solves = evaluations * num_cables();
  res.y = RestState(size_, rigid_, pose);
  res.wrench_residual = r;
  if (r <= kStallTol) {
    res.status = EquilibriumStatus::kOk;
    return res;
  }
  if (std::isfinite(r)) {
    res.status = EquilibriumStatus::kNoConvergence;
    res.message = "the quasi-static wrench balance did not converge (residual " + std::to_string(r) +
                  " of the load after " + std::to_string(iterations) + " Newton iterations)";
  } else {
    res.status = EquilibriumStatus::kCableFailure;
    res.message = "quasi-static equilibrium: " + ws.failure_;
  }
  return res;
}

}  // namespace cdpm

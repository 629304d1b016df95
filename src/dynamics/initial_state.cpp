// The t = 0 state from a measured (or offset) pose and twist: projected onto the states the
// cables allow (CableSystem::ConsistentState, docs/models.md "Initial state").
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include <Eigen/QR>
#include <Eigen/SVD>

#include "cdpm/dynamics/cable_system.hpp"

namespace cdpm {

double CableSystem::ChordLength(int j, const Pose& pose) const {
  const CableData& d = cables_[j];
  const Eigen::Vector3d B = pose.p_W + pose.R_WB * d.attach_B;
  if (!d.pulley) return (B - d.anchor).norm();
  // The tangent from the exit point plus the wrapped arc: the cable consumed from the entry
  // point, which a held winch keeps (to the cable's stretch).
  const PulleyGeometry::Exit ex = d.pulley->ExitToward(B);
  return (B - ex.T).norm() - d.pulley->FreeLengthChange(ex);
}

ConsistentStateResult CableSystem::ConsistentState(double t, const Eigen::VectorXd& y_static,
                                                   const Pose& given, const Vector6d& twist_given,
                                                   const EquilibriumOptions& opt, bool project) const {
  ConsistentStateResult r;
  const int n = num_cables(), dof = rigid_ ? 6 : 3;
  Workspace ws = MakeWorkspace();
  const Pose eq = BodyPose(y_static);

  // The constraints: every cable taut at the equilibrium keeps its chord length there. Taut: the
  // attachment tension above twice the cable's own weight (a slack, hanging cable carries about
  // its weight) and above 1e-3 of the body's.
  Eigen::VectorXd TA(n), TB(n);
  EndTensions(t, y_static, TA, TB, ws);
  schedule_.Eval(t, ws.L_, ws.Ld_, ws.Ldd_);
  const double g = g_.norm();
  std::vector<int> taut;
  std::vector<double> chord0;
  for (int j = 0; j < n; ++j) {
    const double own = 2.0 * cables_[j].rho * ws.L_(j) * g;
    if (TB(j) > std::max(own, 1e-3 * mass_ * g)) {
      taut.push_back(j);
      chord0.push_back(ChordLength(j, eq));
    }
  }
  const int m = project ? static_cast<int>(taut.size()) : 0;  // not projecting: no constraints
  r.constraints = m;

  // The metric: |dp|^2 + L_w^2 |dtheta|^2, L_w the rms attachment radius (at least 1 cm).
  double lw2 = 0.0;
  for (const CableData& d : cables_) lw2 += d.attach_B.squaredNorm();
  const double Lw = rigid_ ? std::max(std::sqrt(lw2 / std::max(n, 1)), 0.01) : 1.0;
  r.length_scale = rigid_ ? Lw : 0.0;
  Eigen::VectorXd w = Eigen::VectorXd::Ones(dof), winv = Eigen::VectorXd::Ones(dof);
  if (rigid_) {
    w.tail<3>().setConstant(Lw);
    winv.tail<3>().setConstant(1.0 / Lw);
  }
  auto moved = [&](const Pose& p, const Eigen::VectorXd& dx) {
    Pose q = p;
    q.p_W += dx.head<3>();
    if (rigid_) q.R_WB = ExpSO3(dx.tail<3>()) * p.R_WB;
    return q;
  };
  auto residual = [&](const Pose& p, Eigen::VectorXd& c) {
    for (int k = 0; k < m; ++k) c(k) = ChordLength(taut[k], p) - chord0[k];
  };
  // d chord / d [dp; dtheta] by central differences (1e-7 m, rad): smooth, and with a pulley the
  // tangent point's motion is in it.
  Eigen::MatrixXd J(m, dof);
  Eigen::VectorXd cp(m), cm(m), c(m);
  auto jacobian = [&](const Pose& p) {
    constexpr double h = 1e-7;
    for (int k = 0; k < dof; ++k) {
      Eigen::VectorXd dx = Eigen::VectorXd::Zero(dof);
      dx(k) = h;
      residual(moved(p, dx), cp);
      residual(moved(p, -dx), cm);
      J.col(k) = (cp - cm) / (2.0 * h);
    }
  };
  auto error = [&](const Pose& p) {
    Eigen::VectorXd e(dof);
    e.head<3>() = p.p_W - given.p_W;
    if (rigid_) e.tail<3>() = LogSO3(p.R_WB * given.R_WB.transpose());
    return e;
  };

  // (a) Gauss-Newton on min |W e|^2 subject to the linearised constraints c + J dx = 0: in
  // z = W dx, z = -W e + B^+ (-c + B W e), B = J W^-1 (minimum-norm least squares: more
  // constraints than dof, or dependent ones, are met in the least-squares sense).
  Pose p = given;
  if (m > 0) {
    for (int it = 0; it < 50; ++it) {
      residual(p, c);
      jacobian(p);
      const Eigen::MatrixXd B = J * winv.asDiagonal();
      const Eigen::VectorXd We = w.cwiseProduct(error(p));
      const Eigen::CompleteOrthogonalDecomposition<Eigen::MatrixXd> cod(B);
      const Eigen::VectorXd z = -We + cod.solve(Eigen::VectorXd(-c + B * We));
      Eigen::VectorXd dx = winv.cwiseProduct(z);
      // At most 5 cm and 0.1 rad per step: the chords are nonlinear far away.
      const double len = dx.head<3>().norm(), ang = rigid_ ? dx.tail<3>().norm() : 0.0;
      dx *= std::min({1.0, len > 0.05 ? 0.05 / len : 1.0, ang > 0.1 ? 0.1 / ang : 1.0});
      p = moved(p, dx);
      if (z.norm() < 1e-13 * std::max(1.0, p.p_W.norm())) break;
    }
    residual(p, c);
  }

  r.constraint_residual = m > 0 ? c.cwiseAbs().maxCoeff() : 0.0;

  // (c) The body at a pose, the nodes in static equilibrium with it (no axial ringing in the
  // cables), zero velocities.
  const int b = body_offset_;
  auto state_at = [&](const Pose& q, Eigen::VectorXd& yq) -> bool {
    // The body at q, the equilibrium's nodes spread along its move (the start of their solve).
    yq = y_static;
    Vector6d move;
    move << q.p_W - eq.p_W, rigid_ ? LogSO3(q.R_WB * eq.R_WB.transpose()) : Eigen::Vector3d::Zero();
    ApplyInitialOffset(yq, move, Vector6d::Zero());
    if (quasi_static_) return true;
    EquilibriumStats stats;
    const EquilibriumResult nodes = EquilibrateScaled(t, yq, opt, 1.0, stats, true);
    if (!nodes.ok()) {
      r.message = nodes.message;
      return false;
    }
    yq = nodes.y;
    return true;
  };
  // (d) The stretch the swing needs: held chords keep the equilibrium's tensions, but a body
  // released off its equilibrium accelerates along the swing only if the cables' tensions
  // are the quasi-static ones there, i.e. if no taut chord accelerates: J M^-1 F = 0 (the
  // chord-rate Jacobian times the body's acceleration at rest, from the right-hand side). The
  // pose is moved along the stretching directions (the row space of B, ~0.1 mm) to meet it by
  // Newton; else the stiff axial modes of body and cables start with the tension's first-order
  // change and ring (2 % of the static tension for 3 mm on the small rig of the tests).
  Eigen::VectorXd y;
  if (!state_at(p, y)) return r;
  if (m > 0) {
    jacobian(p);
    const Eigen::MatrixXd B = J * winv.asDiagonal();
    const Eigen::JacobiSVD<Eigen::MatrixXd> svd(B, Eigen::ComputeFullV);
    const Eigen::VectorXd sv = svd.singularValues();
    int rank = 0;
    for (Eigen::Index k = 0; k < sv.size(); ++k) rank += sv(k) > 1e-6 * sv(0);
    const Eigen::MatrixXd V = svd.matrixV().leftCols(rank);
    Eigen::VectorXd ydot(size_);
    auto chord_accel = [&](const Eigen::VectorXd& nu_s, Eigen::VectorXd& out, Eigen::VectorXd& yq) -> bool {
      const Pose q = moved(p, winv.cwiseProduct(V * nu_s));
      if (!state_at(q, yq) || !EvalRhs(t, yq, ydot, ws)) return false;
      Eigen::VectorXd acc(dof);
      acc.head<3>() = ydot.segment<3>(b + 3);
      if (rigid_) acc.tail<3>() = q.R_WB * ydot.segment<3>(b + 10);
      out = V.transpose() * w.cwiseProduct(acc);  // J acc = U S V^T W acc: its independent part
      return out.allFinite();
    };
    Eigen::VectorXd nu_s = Eigen::VectorXd::Zero(rank), g0(rank), g1(rank), y1;
    Eigen::MatrixXd G(rank, rank);
    bool good = chord_accel(nu_s, g0, y);
    const double acc_tol = 1e-9 * std::max(g, 1.0);
    for (int it = 0; good && it < 20 && g0.cwiseAbs().maxCoeff() > acc_tol; ++it) {
      constexpr double h = 1e-7;  // m (weighted)
      for (int k = 0; k < rank && good; ++k) {
        Eigen::VectorXd e = nu_s;
        e(k) += h;
        good = chord_accel(e, g1, y1);
        G.col(k) = (g1 - g0) / h;
      }
      if (!good) break;
      Eigen::VectorXd step = G.fullPivLu().solve(g0);
      const double len = step.norm();
      if (len > 0.002) step *= 0.002 / len;  // at most 2 mm per step: a stretch is ~0.1 mm
      nu_s -= step;
      good = chord_accel(nu_s, g0, y);
    }
    if (!good) {
      if (r.message.empty()) r.message = "the quasi-static stretch of the swing: " + ws.failure();
      return r;
    }
    p = moved(p, winv.cwiseProduct(V * nu_s));
  }

  // (b) The twist: z = W nu minus its part in the row space of B (least squares, same metric).
  Vector6d nu = twist_given;
  if (!rigid_) nu.tail<3>().setZero();
  if (m > 0) {
    jacobian(p);
    const Eigen::MatrixXd B = J * winv.asDiagonal();
    Eigen::VectorXd z = w.cwiseProduct(nu.head(dof));
    const Eigen::CompleteOrthogonalDecomposition<Eigen::MatrixXd> cod(B);
    z -= cod.solve(Eigen::VectorXd(B * z));
    nu.head(dof) = winv.cwiseProduct(z);
  }

  r.pose = p;
  r.twist = nu;
  r.translation = (p.p_W - given.p_W).norm();
  r.rotation = rigid_ ? LogSO3(p.R_WB * given.R_WB.transpose()).norm() : 0.0;
  r.velocity_change = (nu.head<3>() - twist_given.head<3>()).norm();
  r.angular_velocity_change = rigid_ ? (nu.tail<3>() - twist_given.tail<3>()).norm() : 0.0;

  ApplyInitialOffset(y, Vector6d::Zero(), nu);
  r.y = y;
  r.ok = true;
  return r;
}

}  // namespace cdpm

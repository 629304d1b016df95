// Static equilibrium of the discretised cable-plus-body system: the initial state of a
// dynamic run (initial_state.equilibrium) and the static reference pose along a path.
#include <cmath>
#include <cstdio>

#include "../statics/kinsol_solver.hpp"
#include "cdpm/cables/cable_span.hpp"
#include "cdpm/dynamics/cable_system.hpp"
#include "cdpm/statics/static_model.hpp"

namespace cdpm {

Eigen::VectorXd CableSystem::Equilibrate(double t, Eigen::VectorXd y, bool* ok, std::string* message) const {
  *ok = false;
  // A tiny compressive stiffness (1e-6 EA) keeps the Newton matrices regular when an element
  // of a start guess is slack; at an equilibrium with every element in tension it has no
  // effect on the answer.
  struct Regularise {
    double& c;
    explicit Regularise(double& r) : c(r) { c = 1e-6; }
    ~Regularise() { c = 0.0; }
  } regularise(compression_);
  schedule_.Eval(t, L_, Ld_, Ldd_);
  const Eigen::VectorXd L = L_;
  const double g = std::max(g_.norm(), 1e-12);
  const int nb = rigid_ ? 6 : 3, b = body_offset_;
  const Pose guess = BodyPose(y);
  Eigen::VectorXd ydot(size_);
  std::vector<std::unique_ptr<internal::KinsolSolver>> inner;
  for (const CableData& d : cables_) inner.push_back(std::make_unique<internal::KinsolSolver>(3 * (d.n - 1), 8));
  std::string failure;
  const StaticSettings sag_settings = StaticSettingsFromCase(case_, CableModel::kCatenary);

  // Cable j's nodes in equilibrium with its ends fixed (velocities zero): banded system.
  // First from this call's last solution for the cable, moved with its attachment (the outer
  // Newton's iterates and difference quotients are close to each other: one or two inner
  // iterations); else, or if that fails, from the elastic catenary through the current ends
  // (always close to the discrete equilibrium and never slack; a warm start from other lengths
  // can be, with a zero Jacobian); last, from the nodes of the given state.
  std::vector<Eigen::VectorXd> last_x(cables_.size());
  std::vector<Eigen::Vector3d> last_end(cables_.size());
  auto solve_cable = [&](int j, const Pose& pose) -> bool {
    const CableData& d = cables_[j];
    const int m = 3 * (d.n - 1);
    const Eigen::Vector3d end = pose.p_W + pose.R_WB * d.attach_B;
    auto residual = [&](const Eigen::VectorXd& xi, Eigen::VectorXd& f) -> bool {
      for (int i = 1; i < d.n; ++i) {
        y.segment<3>(d.offset + 6 * (i - 1)) = xi.segment<3>(3 * (i - 1));
        y.segment<3>(d.offset + 6 * (i - 1) + 3).setZero();
      }
      FillNodes(j, y, pose, Vector6d::Zero());
      Eigen::Vector3d fb;
      CableRhs(j, L(j), 0.0, 0.0, ydot, fb, nullptr, nullptr, nullptr);
      // Scaled to a strain-like number (node force over EA): the noise floor is then ~eps.
      const double scale = d.rho * (L(j) / d.n) / d.EA;
      for (int i = 1; i < d.n; ++i) f.segment<3>(3 * (i - 1)) = ydot.segment<3>(d.offset + 6 * (i - 1) + 3) * scale;
      return f.allFinite();
    };
    Eigen::VectorXd f(m);
    // A warm start must converge outright: accepting it at the looser 1e-12 (a line-search stall
    // at the noise floor) would give the outer Newton inner solutions of mixed accuracy, whose
    // noise its difference quotients cannot converge through.
    auto attempt = [&](Eigen::VectorXd x, bool warm) -> bool {
      const internal::KinsolOutcome out = inner[j]->Solve(x, residual, {}, 1e-14, 1e-16, warm ? 10 : 200);
      if (warm && !out.converged) return false;
      const bool have = residual(x, f);
      if (!have || !(out.converged || f.cwiseAbs().maxCoeff() < 1e-12)) {
        failure = "cable " + case_.cables[j].name + " nodes: " + out.message;
        return false;
      }
      last_x[j] = x;
      last_end[j] = end;
      return true;
    };
    if (last_x[j].size() == m) {
      Eigen::VectorXd x = last_x[j];
      const Eigen::Vector3d shift = end - last_end[j];
      for (int i = 1; i < d.n; ++i) x.segment<3>(3 * (i - 1)) += (static_cast<double>(i) / d.n) * shift;
      if (attempt(x, true)) return true;
    }
    Eigen::VectorXd x(m);
    const CableSpan sp = MakeSpan(case_, sag_settings, pose, j, L(j));
    const CableSolution sol = SolveCatenary(sp);
    if (sol.status == CableStatus::kOk) {
      const Eigen::Matrix3Xd pts = SampleCableShape(CableModel::kCatenary, sp, sol, d.n + 1);
      for (int i = 1; i < d.n; ++i) x.segment<3>(3 * (i - 1)) = pts.col(i);
    } else {
      for (int i = 1; i < d.n; ++i) x.segment<3>(3 * (i - 1)) = y.segment<3>(d.offset + 6 * (i - 1));
    }
    return attempt(x, false);
  };
  auto pose_of = [&](const Eigen::VectorXd& x) {
    Pose p = guess;
    p.p_W = guess.p_W + x.head<3>();
    if (rigid_) p.R_WB = ExpSO3(x.tail<3>()) * guess.R_WB;
    return p;
  };
  auto set_pose = [&](const Pose& p) {
    y.segment<3>(b) = p.p_W;
    y.segment<3>(b + 3).setZero();
    if (rigid_) {
      const Eigen::Quaterniond q(p.R_WB);
      y(b + 6) = q.w();
      y(b + 7) = q.x();
      y(b + 8) = q.y();
      y(b + 9) = q.z();
      y.segment<3>(b + 10).setZero();
    }
  };
  // Outer: the body's wrench balance with every cable in its own equilibrium.
  auto wrench = [&](const Eigen::VectorXd& x, Eigen::VectorXd& f) -> bool {
    const Pose p = pose_of(x);
    set_pose(p);
    Eigen::Vector3d F = mass_ * g_ + f_ext_, M = m_ext_;
    if (air_density_ > 0.0) F += 0.5 * air_density_ * body_cda_.cwiseProduct(wind_.cwiseAbs().cwiseProduct(wind_));  // at rest in the wind
    for (int j = 0; j < num_cables(); ++j) {
      if (!solve_cable(j, p)) return false;
      FillNodes(j, y, p, Vector6d::Zero());
      Eigen::Vector3d fb;
      CableRhs(j, L(j), 0.0, 0.0, ydot, fb, nullptr, nullptr, nullptr);
      F += fb;
      M += (p.R_WB * cables_[j].attach_B).cross(fb);
    }
    const double scale = mass_ * g;
    f.head<3>() = F / scale;
    if (rigid_) f.tail<3>() = M / scale;
    return f.allFinite();
  };
  internal::KinsolSolver outer(nb);
  Eigen::VectorXd x = Eigen::VectorXd::Zero(nb);
  // The inner solves leave each node's force at ~1e-14 EA, and the end forces sum those along
  // the chain: the wrench balance has a noise floor of ~1e-12 of the weight (a light cable
  // under a light body, the aero_drag test) to 1e-10 (FAST 50 m with 81 nodes), where KINSOL's
  // Newton grinds without converging. It stops at 1e-10 and accepts 1e-8: a pose error of
  // ~1e-10 m on a FAST-like rig (1e-5 N against ~1e5 N/m).
  const internal::KinsolOutcome out = outer.Solve(x, wrench, {}, 1e-10, 1e-14, 100);
  Eigen::VectorXd f(nb);
  const bool have = wrench(x, f);
  constexpr double kWrenchTol = 1e-8;
  if (!have || !(out.converged || f.cwiseAbs().maxCoeff() < kWrenchTol)) {
    if (message) {
      *message = "static equilibrium of the discretised system failed: " + (failure.empty() ? out.message : failure);
      if (have) {
        char buf[96];
        std::snprintf(buf, sizeof buf, " (wrench residual %.3g of the weight, tolerance %.3g)", f.cwiseAbs().maxCoeff(),
                      kWrenchTol);
        *message += buf;
      }
    }
    return y;
  }
  *ok = true;
  return y;
}

Eigen::VectorXd CableSystem::SolveEquilibrium(double t, const Pose& guess, bool* ok, std::string* message) const {
  schedule_.Eval(t, L_, Ld_, Ldd_);
  Eigen::VectorXd y = Eigen::VectorXd::Zero(size_);
  const int b = body_offset_;
  y.segment<3>(b) = guess.p_W;
  if (rigid_) {
    const Eigen::Quaterniond q(guess.R_WB);
    y(b + 6) = q.w();
    y(b + 7) = q.x();
    y(b + 8) = q.y();
    y(b + 9) = q.z();
  }
  // Start the nodes on the elastic catenaries (full weight) between anchor and attachment.
  StaticSettings s = StaticSettingsFromCase(case_, CableModel::kCatenary);
  for (int j = 0; j < num_cables(); ++j) {
    const CableData& d = cables_[j];
    const CableSpan sp = MakeSpan(case_, s, guess, j, L_(j));
    const CableSolution sol = SolveCatenary(sp);
    const Eigen::Matrix3Xd pts = SampleCableShape(sol.ok() ? CableModel::kCatenary : CableModel::kStraight, sp, sol, d.n + 1);
    for (int i = 1; i < d.n; ++i) y.segment<3>(d.offset + 6 * (i - 1)) = pts.col(i);
  }
  return Equilibrate(t, y, ok, message);
}

Pose CableSystem::StaticPose(double t, const Eigen::VectorXd& near, bool* ok) const {
  std::string msg;
  const Eigen::VectorXd y = Equilibrate(t, near, ok, &msg);
  return BodyPose(y);
}

}  // namespace cdpm

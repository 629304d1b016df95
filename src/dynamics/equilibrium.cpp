// Static equilibrium of the discretised cable-plus-body system: the initial state of a
// dynamic run (initial_state.equilibrium) and the static reference pose along a path.
//
// Nested solves, every one bounded: per cable a banded Newton solve (KINSOL with a band
// matrix: O(nodes) storage and work, never an n x n matrix) for its nodes with the ends
// fixed, and outside it the body's wrench balance (a 3 or 6 unknown Newton solve). The start of
// SolveEquilibrium is robust: the body pose of straight elastic cables found by minimising their
// potential energy (global for a point mass: the energy is convex), then, if the discretised
// solve fails from there and from the case's pose, continuation in the weight.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>

#include <Eigen/Cholesky>

#include "../statics/kinsol_solver.hpp"
#include "cdpm/cables/cable_span.hpp"
#include "cdpm/dynamics/cable_system.hpp"
#include "cdpm/statics/static_model.hpp"

namespace cdpm {

const char* ToString(EquilibriumStatus s) {
  switch (s) {
    case EquilibriumStatus::kOk:
      return "ok";
    case EquilibriumStatus::kNoConvergence:
      return "no_convergence";
    case EquilibriumStatus::kCableFailure:
      return "cable_failure";
    case EquilibriumStatus::kBudgetExceeded:
      return "budget_exceeded";
    case EquilibriumStatus::kInadmissible:
      return "inadmissible";
  }
  return "?";
}

namespace {

// Thrown from inside a residual when the cable-solve budget is spent; KinsolSolver carries it
// across the C callbacks and rethrows it after KINSol returns.
struct BudgetSpent {};

// The wrench balance is accepted at this residual (of the weight) when KINSOL stalls above its
// target (see the noise floor below).
constexpr double kWrenchTol = 1e-8;

std::string Sci(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3g", v);
  return buf;
}

}  // namespace

EquilibriumResult CableSystem::Equilibrate(double t, const Eigen::VectorXd& y,
                                           const EquilibriumOptions& opt) const {
  if (quasi_static_) return QuasiStaticEquilibrium(t, BodyPose(y), opt);
  EquilibriumStats stats;
  EquilibriumResult r = EquilibrateScaled(t, y, opt, 1.0, stats);
  r.stats = stats;
  return r;
}

EquilibriumResult CableSystem::EquilibrateScaled(double t, const Eigen::VectorXd& y_start,
                                                 const EquilibriumOptions& opt, double weight,
                                                 EquilibriumStats& stats, bool body_fixed) const {
  EquilibriumResult res;
  res.y = y_start;
  res.wrench_residual = std::numeric_limits<double>::quiet_NaN();
  Eigen::VectorXd& y = res.y;
  Workspace ws = MakeWorkspace();
  schedule_.Eval(t, ws.L_, ws.Ld_, ws.Ldd_);
  const Eigen::VectorXd L = ws.L_;
  for (int j = 0; j < num_cables(); ++j) {
    if (!(L(j) > 0.0)) {
      res.status = EquilibriumStatus::kInadmissible;
      res.message = "cable " + case_.cables[j].name + " length " + std::to_string(L(j)) +
                    " m at t = " + std::to_string(t) + " s is not positive";
      return res;
    }
  }
  const StaticTerms terms{opt.compression, weight};
  const double g = std::max(weight * g_.norm(), 1e-12);
  const int nb = rigid_ ? 6 : 3, b = body_offset_;
  const Pose guess = BodyPose(y);
  Eigen::VectorXd ydot(size_);
  // Per cable a band solver: the node forces reach two nodes (du2012's Eq. 16 stencils) or one
  // (lumped) to each side, i.e. 8 or 5 coordinates.
  const int bandwidth = scheme_ == Scheme::kLumped ? 5 : 8;
  std::vector<std::unique_ptr<internal::KinsolSolver>> inner;
  for (const CableData& d : cables_) {
    inner.push_back(std::make_unique<internal::KinsolSolver>(3 * (d.n - 1), bandwidth));
    stats.matrix_entries = std::max(stats.matrix_entries, inner.back()->matrix_entries());
  }
  std::string failure;
  const StaticSettings sag_settings = StaticSettingsFromCase(case_, CableModel::kCatenary);

  // Rounding: node coordinates are absolute (|r| up to R, the rig's size), the strains are
  // differences over a segment l = L / n, so each element's tension carries an error of
  // ~eps R / l EA, and the last one (the force on the body) the random walk of those along the
  // chain, ~sqrt(n) times it. The tolerances scale with these floors (fixed ones of 1e-14 and
  // 1e-10 are out of reach at thousands of nodes, where KINSOL then ground on to its limits).
  // FAST 50 m at 81 nodes: a wrench floor of ~4e-10 of the weight; the data/compare rig at 3000
  // nodes: ~2e-9.
  const double eps = std::numeric_limits<double>::epsilon();
  double noise = 0.0;  // of the wrench balance, relative to the weight
  std::vector<double> inner_tol(cables_.size());
  for (std::size_t j = 0; j < cables_.size(); ++j) {
    const CableData& d = cables_[j];
    const double R =
        std::max({d.anchor.norm(), guess.p_W.norm() + d.attach_B.norm(), L(static_cast<Eigen::Index>(j))});
    const double strain_floor = eps * R * d.n / L(static_cast<Eigen::Index>(j));
    inner_tol[j] = std::max(1e-14, 4.0 * strain_floor);  // node force / EA
    noise = std::max(noise,
                     std::sqrt(static_cast<double>(d.n)) * strain_floor * d.EA / std::max(mass_ * g, 1e-300));
  }
  const double outer_tol = std::max(1e-10, 3.0 * noise), accept_tol = std::max(kWrenchTol, 30.0 * noise);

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
    const double scale = d.rho * (L(j) / d.n) / d.EA;
    auto residual = [&](const Eigen::VectorXd& xi, Eigen::VectorXd& f) -> bool {
      for (int i = 1; i < d.n; ++i) {
        y.segment<3>(d.offset + 6 * (i - 1)) = xi.segment<3>(3 * (i - 1));
        y.segment<3>(d.offset + 6 * (i - 1) + 3).setZero();
      }
      FillNodes(j, y, pose, Vector6d::Zero(), ws);
      Eigen::Vector3d fb;
      CableRhs(j, L(j), 0.0, 0.0, ydot, fb, nullptr, nullptr, nullptr, false, terms, RhsPart::kFull, ws);
      // Scaled to a strain-like number (node force over EA): the noise floor is then ~eps R / l.
      for (int i = 1; i < d.n; ++i)
        f.segment<3>(3 * (i - 1)) = ydot.segment<3>(d.offset + 6 * (i - 1) + 3) * scale;
      return f.allFinite();
    };
    Eigen::VectorXd f(m);
    const double tol = inner_tol[j];
    // A warm start must converge outright: accepting it at the looser floor (a line-search stall
    // at the noise floor) would give the outer Newton inner solutions of mixed accuracy, whose
    // noise its difference quotients cannot converge through.
    auto attempt = [&](Eigen::VectorXd x, bool warm) -> bool {
      if (++stats.cable_solves > opt.max_cable_solves) throw BudgetSpent{};
      const long iters = warm ? std::min(10L, opt.max_inner_iterations) : opt.max_inner_iterations;
      // Step tolerance 4 eps (relative): a Newton step below it cannot change the nodes.
      const internal::KinsolOutcome out = inner[j]->Solve(x, residual, {}, tol, 4.0 * eps, iters);
      stats.inner_iterations += out.iterations;
      if (warm && !out.converged) return false;
      const bool have = residual(x, f);
      if (!have || !(out.converged || f.cwiseAbs().maxCoeff() < 100.0 * tol)) {
        failure = "cable " + case_.cables[j].name + " nodes: " + out.message +
                  (have ? " (node force residual " + Sci(f.cwiseAbs().maxCoeff()) + " of EA, tolerance " +
                              Sci(100.0 * tol) + ")"
                        : "");
        return false;
      }
      last_x[j] = x;
      last_end[j] = end;
      return true;
    };
    if (body_fixed && last_x[j].size() != m) {
      // The nodes of the given state first (ConsistentState spreads the equilibrium's along the
      // body's move: closer than a catenary that ignores a pulley's wrap).
      Eigen::VectorXd x0(m);
      for (int i = 1; i < d.n; ++i) x0.segment<3>(3 * (i - 1)) = y_start.segment<3>(d.offset + 6 * (i - 1));
      if (attempt(x0, false)) return true;
    }
    if (last_x[j].size() == m) {
      Eigen::VectorXd x = last_x[j];
      const Eigen::Vector3d shift = end - last_end[j];
      for (int i = 1; i < d.n; ++i) x.segment<3>(3 * (i - 1)) += (static_cast<double>(i) / d.n) * shift;
      if (attempt(x, true)) return true;
    }
    Eigen::VectorXd x(m);
    CableSpan sp = MakeSpan(case_, sag_settings, pose, j, L(j));
    sp.w *= weight;
    const CableSolution sol = SolveCatenary(sp);
    if (sol.status == CableStatus::kOk) {
      const Eigen::Matrix3Xd pts = SampleCableShape(CableModel::kCatenary, sp, sol, d.n + 1);
      for (int i = 1; i < d.n; ++i) x.segment<3>(3 * (i - 1)) = pts.col(i);
    } else {
      for (int i = 1; i < d.n; ++i) x.segment<3>(3 * (i - 1)) = y_start.segment<3>(d.offset + 6 * (i - 1));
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
  auto last_note = std::chrono::steady_clock::now();
  auto wrench = [&](const Eigen::VectorXd& x, Eigen::VectorXd& f) -> bool {
    const Pose p = pose_of(x);
    set_pose(p);
    Eigen::Vector3d F = Eigen::Vector3d::Zero(), M = Eigen::Vector3d::Zero();
    AddBodyLoad(p, weight, F, M);
    if (air_density_ > 0.0)
      F += 0.5 * air_density_ *
           body_cda_.cwiseProduct(wind_.cwiseAbs().cwiseProduct(wind_));  // at rest in the wind
    for (int j = 0; j < num_cables(); ++j) {
      if (!solve_cable(j, p)) return false;
      FillNodes(j, y, p, Vector6d::Zero(), ws);
      Eigen::Vector3d fb;
      CableRhs(j, L(j), 0.0, 0.0, ydot, fb, nullptr, nullptr, nullptr, false, terms, RhsPart::kFull, ws);
      F += fb;
      M += (p.R_WB * cables_[j].attach_B).cross(fb);
    }
    const double scale = mass_ * g;
    f.head<3>() = F / scale;
    if (rigid_) f.tail<3>() = M / scale;
    if (opt.progress && std::chrono::steady_clock::now() - last_note > std::chrono::seconds(2)) {
      last_note = std::chrono::steady_clock::now();  // long work (thousands of nodes): say so
      opt.progress("static equilibrium: " + std::to_string(stats.cable_solves) +
                   " cable node solves, wrench residual " + Sci(f.cwiseAbs().maxCoeff()) + " of the weight");
    }
    return f.allFinite();
  };
  Eigen::VectorXd x = Eigen::VectorXd::Zero(nb);
  if (body_fixed) {
    // The nodes only (ConsistentState): every cable solved once with the body at y_start's pose;
    // the wrench left on the body is reported, not balanced.
    Eigen::VectorXd f0(nb);
    bool have0 = false;
    try {
      have0 = wrench(x, f0);
    } catch (const BudgetSpent&) {
      res.status = EquilibriumStatus::kBudgetExceeded;
      res.message =
          "cable node statics: gave up after " + std::to_string(opt.max_cable_solves) + " cable node solves";
      return res;
    }
    if (!have0) {
      res.status = EquilibriumStatus::kCableFailure;
      res.message =
          "cable node statics with the body held: " + (failure.empty() ? "non-finite forces" : failure);
      return res;
    }
    res.wrench_residual = f0.cwiseAbs().maxCoeff();
    res.status = EquilibriumStatus::kOk;
    return res;
  }
  internal::KinsolSolver outer(nb);
  // The wrench balance has the noise floor above (~1e-12 of the weight for a light cable under
  // a light body, the aero_drag test, to 1e-9 at thousands of nodes), where KINSOL's Newton
  // grinds without converging. It stops at max(1e-10, 3 x the floor) and accepts max(1e-8,
  // 30 x the floor): a pose error of ~1e-10 m on a FAST-like rig (1e-5 N against ~1e5 N/m).
  Eigen::VectorXd f(nb);
  bool have = false;
  internal::KinsolOutcome out;
  try {
    out = outer.Solve(x, wrench, {}, outer_tol, 1e-12, opt.max_outer_iterations);  // steps in m, rad
    stats.outer_iterations += out.iterations;
    have = wrench(x, f);
  } catch (const BudgetSpent&) {
    res.status = EquilibriumStatus::kBudgetExceeded;
    res.message = "static equilibrium of the discretised system: gave up after " +
                  std::to_string(opt.max_cable_solves) + " cable node solves (" +
                  std::to_string(stats.inner_iterations) + " Newton iterations)" +
                  (failure.empty() ? std::string() : "; last cable failure: " + failure);
    return res;
  }
  if (have) res.wrench_residual = f.cwiseAbs().maxCoeff();
  if (!have || !(out.converged || f.cwiseAbs().maxCoeff() < accept_tol)) {
    res.status = failure.empty() ? EquilibriumStatus::kNoConvergence : EquilibriumStatus::kCableFailure;
    res.message =
        "static equilibrium of the discretised system failed: " + (failure.empty() ? out.message : failure);
    if (have) {
      res.message += " (wrench residual " + Sci(res.wrench_residual) + " of the weight, tolerance " +
                     Sci(accept_tol) + ")";
    }
    return res;
  }
  res.status = EquilibriumStatus::kOk;
  return res;
}

Eigen::VectorXd CableSystem::StartState(double t, const Pose& pose, Workspace& ws) const {
  schedule_.Eval(t, ws.L_, ws.Ld_, ws.Ldd_);
  Eigen::VectorXd y = Eigen::VectorXd::Zero(size_);
  const int b = body_offset_;
  y.segment<3>(b) = pose.p_W;
  if (rigid_) {
    const Eigen::Quaterniond q(pose.R_WB);
    y(b + 6) = q.w();
    y(b + 7) = q.x();
    y(b + 8) = q.y();
    y(b + 9) = q.z();
  }
  // The nodes on the elastic catenaries (full weight) between anchor and attachment.
  StaticSettings s = StaticSettingsFromCase(case_, CableModel::kCatenary);
  for (int j = 0; j < num_cables(); ++j) {
    const CableData& d = cables_[j];
    const CableSpan sp = MakeSpan(case_, s, pose, j, ws.L_(j));
    const CableSolution sol = SolveCatenary(sp);
    const Eigen::Matrix3Xd pts =
        SampleCableShape(sol.ok() ? CableModel::kCatenary : CableModel::kStraight, sp, sol, d.n + 1);
    for (int i = 1; i < d.n; ++i) y.segment<3>(d.offset + 6 * (i - 1)) = pts.col(i);
  }
  return y;
}

Pose CableSystem::StraightCablePose(double t, const Pose& guess, Workspace& ws) const {
  // Minimum of the potential energy of the body on straight, massless, tension-only elastic
  // cables, each carrying half its weight at the attachment (and the body's drag at rest in the wind):
  //   V = sum EA s_j^2 / (2 L_j) - F . (p - p0) - M . theta,  s_j = max(0, |b_j - a_j| - L_j),
  // F, M the constant loads (weights, external wrench). For a point mass V is convex (a squared
  // hinge of a convex function), so the damped Newton below finds its minimum from any start:
  // slack cables let the body fall until they are taut. For a rigid body it is a local minimum
  // near the guess. Levenberg-Marquardt steps, the Hessian by differences of the gradient.
  schedule_.Eval(t, ws.L_, ws.Ld_, ws.Ldd_);
  const int dof = rigid_ ? 6 : 3;
  Eigen::Vector3d F_load = f_ext_ + mass_ * g_;
  for (int j = 0; j < num_cables(); ++j) F_load += 0.5 * cables_[j].rho * ws.L_(j) * g_;
  if (air_density_ > 0.0)
    F_load += 0.5 * air_density_ * body_cda_.cwiseProduct(wind_.cwiseAbs().cwiseProduct(wind_));
  const double scale = std::max(F_load.norm(), 1e-300);
  struct State {
    Pose pose;
    Eigen::Vector3d theta = Eigen::Vector3d::Zero();  // rotation from the guess (the moment's potential)
  };
  // Energy and gradient (minus the total wrench: world force, moment about the body origin).
  auto eval = [&](const State& st, Eigen::VectorXd* grad) {
    const Pose& p = st.pose;
    double V = -F_load.dot(p.p_W - guess.p_W) - m_ext_.dot(st.theta);
    Eigen::Vector3d F = F_load, M = m_ext_;
    if (com_offset_) {  // the weight at the centre of mass: potential -m g . R c, moment (R c) x m g
      const Eigen::Vector3d W = mass_ * g_, arm = p.R_WB * com_B_;
      V -= W.dot(arm - guess.R_WB * com_B_);
      M += arm.cross(W);
    }
    for (int j = 0; j < num_cables(); ++j) {
      const CableData& d = cables_[j];
      const double Lj = ws.L_(j);
      const Eigen::Vector3d arm = p.R_WB * d.attach_B, c = p.p_W + arm - d.anchor;
      const double len = c.norm(), s = len - Lj;
      if (s > 0.0) {
        const double k = d.EA / Lj;
        V += 0.5 * k * s * s;
        const Eigen::Vector3d f = -k * s * c / len;  // on the body
        F += f;
        M += arm.cross(f);
      }
    }
    if (grad) {
      grad->head<3>() = -F;
      if (rigid_) grad->tail<3>() = -M;
    }
    return V;
  };
  auto moved = [&](const State& st, const Eigen::VectorXd& dx) {
    State r = st;
    r.pose.p_W += dx.head<3>();
    if (rigid_) {
      r.pose.R_WB = ExpSO3(dx.tail<3>()) * st.pose.R_WB;
      r.theta += dx.tail<3>();
    }
    return r;
  };
  State st{guess};
  double V = eval(st, nullptr), mu = 0.0;
  Eigen::VectorXd G(dof), Gp(dof);
  Eigen::MatrixXd H(dof, dof);
  for (int it = 0; it < 200; ++it) {
    eval(st, &G);
    if (G.cwiseAbs().maxCoeff() < 1e-12 * scale) break;
    for (int k = 0; k < dof; ++k) {
      Eigen::VectorXd dx = Eigen::VectorXd::Zero(dof);
      dx(k) = 1e-7;
      eval(moved(st, dx), &Gp);
      H.col(k) = (Gp - G) / 1e-7;
    }
    H = (0.5 * (H + H.transpose())).eval();
    const double kmax = std::max(H.diagonal().cwiseAbs().maxCoeff(), scale);
    if (mu == 0.0) mu = 1e-6 * kmax;
    bool stepped = false;
    for (int tries = 0; tries < 60 && !stepped; ++tries) {
      Eigen::MatrixXd A = H;
      A.diagonal().array() += mu;
      Eigen::VectorXd dx = A.ldlt().solve(-G);
      // At most 1 m and 0.5 rad per step: the energy is quadratic only where the cables are taut.
      const double len = dx.head<3>().norm(), ang = rigid_ ? dx.tail<3>().norm() : 0.0;
      dx *= std::min({1.0, len > 1.0 ? 1.0 / len : 1.0, ang > 0.5 ? 0.5 / ang : 1.0});
      const State q = moved(st, dx);
      const double Vq = eval(q, nullptr);
      if (std::isfinite(Vq) && Vq < V) {
        st = q;
        V = Vq;
        mu = std::max(mu / 3.0, 1e-12 * kmax);
        stepped = true;
      } else {
        mu *= 4.0;
      }
    }
    if (!stepped) break;  // at the minimum to rounding
  }
  return st.pose;
}

EquilibriumResult CableSystem::SolveEquilibrium(double t, const Pose& guess,
                                                const EquilibriumOptions& opt) const {
  if (quasi_static_) return QuasiStaticEquilibrium(t, guess, opt);
  Workspace ws = MakeWorkspace();
  EquilibriumStats stats;
  auto finish = [&](EquilibriumResult r) {
    r.stats = stats;
    return r;
  };
  // 1. From the straight-cable equilibrium near the guess, the nodes on their catenaries.
  const Pose straight = StraightCablePose(t, guess, ws);
  EquilibriumResult r = EquilibrateScaled(t, StartState(t, straight, ws), opt, 1.0, stats);
  if (r.ok() || r.status == EquilibriumStatus::kInadmissible ||
      r.status == EquilibriumStatus::kBudgetExceeded) {
    return finish(r);
  }
  const std::string first = r.message;
  // 2. From the case's pose itself (the straight-cable pose can be far from a sagging one).
  const bool moved = (straight.p_W - guess.p_W).norm() > 0.0 || (straight.R_WB - guess.R_WB).norm() > 0.0;
  if (moved) {
    if (opt.progress) opt.progress("static equilibrium: retrying from the case's pose (" + first + ")");
    r = EquilibrateScaled(t, StartState(t, guess, ws), opt, 1.0, stats);
    if (r.ok() || r.status == EquilibriumStatus::kBudgetExceeded) return finish(r);
  }
  // 3. Continuation in the weight: from nearly weightless (straight, nearly taut cables) to the
  // full weight in geometric steps, each from the last solution.
  const int K = std::max(1, opt.continuation_steps);
  Eigen::VectorXd y = StartState(t, straight, ws);
  for (int k = 0; k <= K; ++k) {
    const double w = std::pow(opt.continuation_start, 1.0 - static_cast<double>(k) / K);
    if (opt.progress) {
      opt.progress("static equilibrium: weight continuation step " + std::to_string(k + 1) + " of " +
                   std::to_string(K + 1) + " (weight x " + Sci(w) + ")");
    }
    ++stats.continuation_steps;
    r = EquilibrateScaled(t, y, opt, w, stats);
    if (!r.ok()) {
      r.message = "the weight continuation failed at weight x " + Sci(w) + ": " + r.message +
                  "; the direct solve failed with: " + first;
      return finish(r);
    }
    y = r.y;
  }
  return finish(r);
}

}  // namespace cdpm

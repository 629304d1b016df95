#include "cdpm/statics/inverse_statics.hpp"

#include <cmath>
#include <cstdio>

#include <Eigen/QR>

#include "cdpm/cables/strain_limit.hpp"
#include "cdpm/statics/stiffness.hpp"
#include "kinsol_solver.hpp"

namespace cdpm {

const char* ToString(StaticsStatus s) {
  switch (s) {
    case StaticsStatus::kOk:
      return "ok";
    case StaticsStatus::kInfeasible:
      return "infeasible";
    case StaticsStatus::kNoConvergence:
      return "no convergence";
    case StaticsStatus::kCableFailure:
      return "cable model failure";
    case StaticsStatus::kOverStrained:
      return "over strained";
  }
  return "?";
}

namespace {

std::string CableList(const Case& c, const std::vector<int>& idx) {
  std::string s;
  for (size_t k = 0; k < idx.size(); ++k) {
    s += (k ? ", " : "") + std::to_string(idx[k] + 1) + " (" + c.cables[idx[k]].name + ")";
  }
  return s;
}

// Straight elastic length for attachment tension tau: L_free = c EA / (EA + tau), minus the
// extra-length feed l tau / EA (the commanded length is what the winch sets).
std::string Sci(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3g", v);
  return buf;
}

// The strain criterion (cables/strain_limit.hpp) on the solved cables: the largest tension of a
// cable is at one of its ends.
std::vector<int> OverStrained(const Case& c, const std::vector<CableSolution>& cables, std::string& detail) {
  std::vector<int> over;
  for (int j = 0; j < c.num_cables(); ++j) {
    const CableType& t = c.type_of(j);
    const double eps = StrainAt(std::max(cables[j].tension_A, cables[j].tension_B), t.EA);
    if (!StrainExceeds(eps, t)) continue;
    over.push_back(j);
    detail += (detail.empty() ? "" : ", ") + std::string("cable ") + c.cables[j].name + " strain " +
              Sci(eps) + " > limit " + Sci(StrainLimit(t)) +
              (t.breaking_load ? " (breaking_load / EA)" : " (default elastic limit, no breaking_load)");
  }
  return over;
}

// Whether every number a caller prints is finite (an overflow must not pass as an answer).
bool FiniteResult(const StaticsResult& r) {
  if (!r.lengths.allFinite()) return false;
  for (const CableSolution& cs : r.cables) {
    if (!std::isfinite(cs.chord) || !std::isfinite(cs.sag) || !std::isfinite(cs.tension_A) ||
        !std::isfinite(cs.tension_B) || !cs.f_B.allFinite() || !cs.K_B.allFinite()) {
      return false;
    }
  }
  return true;
}

// The common end of both models: non-finite numbers are a solver failure, over-strained
// cables make the pose infeasible.
void Conclude(const Case& c, StaticsResult& res) {
  if (!FiniteResult(res)) {
    res.status = StaticsStatus::kNoConvergence;
    res.message =
        "inverse statics gave a non-finite length, tension or stiffness (overflow: EA or the load "
        "beyond what double precision represents)";
    return;
  }
  std::string detail;
  const std::vector<int> over = OverStrained(c, res.cables, detail);
  res.over_strained = over;
  if (!over.empty()) {
    res.status = StaticsStatus::kOverStrained;
    res.message = "cable(s) " + CableList(c, over) + " over-strained: " + detail;
    return;
  }
  res.status = StaticsStatus::kOk;
}

}  // namespace

StaticsResult SolveInverseStatics(const Case& c, const StaticSettings& s, const Pose& pose,
                                  const InverseStaticsOptions& opt) {
  StaticsResult res;
  res.pose = pose;
  const int n = c.num_cables(), dof = c.dof();
  const Vector6d load = LoadWrench(c, s, pose);
  const Eigen::VectorXd F = -load.head(dof);

  // 1. Straight cables: the tension distribution decides feasibility and starts the rest.
  const Eigen::MatrixXd A = StructureMatrix(c, pose);
  const TensionDistribution td = DistributeTensions(A, F, opt.method, opt.t_min, opt.t_max);
  res.tensions_straight = td.tensions;
  if (!td.feasible) {
    res.status = StaticsStatus::kInfeasible;
    res.slack = td.violating;
    res.message = td.violating.empty()
                      ? td.message
                      : "no equilibrium with every cable in tension: cable(s) " + CableList(c, td.violating) +
                            " would need tension <= " + std::to_string(opt.t_min) + " N (straight-cable " +
                            ToString(opt.method) + " distribution)";
    return res;
  }
  res.lengths.resize(n);
  for (int j = 0; j < n; ++j) {
    const CableSpan sp = MakeSpan(c, s, pose, j, 1.0);
    const double chord = (sp.p_B - sp.p_A).norm();
    const double tau = td.tensions(j);
    double L = StraightLengthAtTension(chord, tau, sp.EA, sp.extra_length);
    if (s.cable_model != CableModel::kStraight && sp.w > 0.0) {
      // Small-sag arc excess of a parabola, w^2 X^2 c / (24 tau^2): a close first guess.
      const double X = (sp.p_B - sp.p_A - (sp.p_B - sp.p_A).dot(sp.up) * sp.up).norm();
      L += sp.w * sp.w * X * X * chord / (24.0 * tau * tau);
    }
    res.lengths(j) = L;
  }
  if (s.cable_model == CableModel::kStraight) {
    // The cables from their tensions, not from the lengths just computed: T = EA (c - L) / L
    // would lose every digit of T once T / EA nears the rounding level (EA 1e17 N for 30 N:
    // tensions off by 20 %; from 1e18 N all zero).
    res.cables.resize(n);
    for (int j = 0; j < n; ++j) {
      res.cables[j] = SolveStraightAtTension(MakeSpan(c, s, pose, j, res.lengths(j)), td.tensions(j));
      if (!res.cables[j].ok()) {
        res.status = StaticsStatus::kCableFailure;
        res.message = "cable " + c.cables[j].name + ": straight cable at tension " + Sci(td.tensions(j)) +
                      " N: " + ToString(res.cables[j].status);
        return res;
      }
    }
    Conclude(c, res);
    return res;
  }
  CableWrench cw = CalcCableWrench(c, s, pose, res.lengths);

  // 2. Sagging cables: solve for the lengths (KINSOL).
  const double scale = std::max(load.head(dof).norm(), 1e-300);
  std::vector<CatenaryGuess> guesses(n);
  auto remember = [&](const CableWrench& w) {
    for (int j = 0; j < n; ++j) guesses[j] = {w.cables[j].H, w.cables[j].V_A, w.cables[j].H > 0.0};
  };
  remember(cw);
  // Unknowns: the lengths L and, for redundant cables, multipliers lambda (dof) with
  // tau = A_B(L)^T lambda, which says the attachment tensions are the least 2-norm solution
  // for their own directions A_B (Yao Eq. 14, self-consistent with the sag). Square system
  // of n + dof (or n) equations with an exact Jacobian.
  const bool redundant = n > dof;
  const int m = redundant ? n + dof : n;
  auto direction_terms = [&](const CableWrench& w, int j, Eigen::VectorXd& a, Eigen::VectorXd& da) {
    const CableSolution& cs = w.cables[j];
    const double tau = std::max(cs.tension_B, 1e-300);
    const Eigen::Vector3d fhat = cs.f_B / tau;
    const Eigen::Vector3d dfhat = (cs.df_B_dL - fhat * fhat.dot(cs.df_B_dL)) / tau;
    const Eigen::Vector3d r = AttachmentWorld(c, pose, j) - pose.p_W;
    a.head<3>() = fhat;
    da.head<3>() = dfhat;
    if (dof == 6) {
      a.tail<3>() = r.cross(fhat);
      da.tail<3>() = r.cross(dfhat);
    }
  };
  // Fewer cables than degrees of freedom (a planar rig modelled in 3-D): the wrench balance is
  // solved in the span of the cables' directions (A^T W = 0, n equations) and checked in full
  // afterwards.
  const bool under = n < dof;
  const int nw = under ? n : dof;
  const Eigen::MatrixXd Pj = under ? Eigen::MatrixXd(A.transpose()) : Eigen::MatrixXd::Identity(dof, dof);
  CableWrench last = cw;
  auto residual = [&](const Eigen::VectorXd& x, Eigen::VectorXd& f) -> bool {
    const Eigen::VectorXd L = x.head(n);
    if ((L.array() <= 0.0).any()) return false;
    CableWrench w = CalcCableWrench(c, s, pose, L, &guesses);
    if (!w.ok) return false;
    f.head(nw) = Pj * ((w.wrench.head(dof) + load.head(dof)) / scale);
    if (redundant) {
      Eigen::VectorXd a(dof), da(dof);
      for (int j = 0; j < n; ++j) {
        direction_terms(w, j, a, da);
        f(dof + j) = (w.cables[j].tension_B - a.dot(x.tail(dof))) / scale;
      }
    }
    remember(w);
    last = std::move(w);
    return true;
  };
  auto jacobian = [&](const Eigen::VectorXd& x, Eigen::MatrixXd& J) -> bool {
    CableWrench w = CalcCableWrench(c, s, pose, x.head(n), &guesses);
    if (!w.ok) return false;
    J.setZero();
    Eigen::VectorXd a(dof), da(dof), dW(dof);
    for (int j = 0; j < n; ++j) {
      const CableSolution& cs = w.cables[j];
      const Eigen::Vector3d& d = cs.df_B_dL;
      const Eigen::Vector3d r = AttachmentWorld(c, pose, j) - pose.p_W;
      dW.head<3>() = d / scale;
      if (dof == 6) dW.tail<3>() = r.cross(d) / scale;
      J.col(j).head(nw) = Pj * dW;
      if (redundant) {
        direction_terms(w, j, a, da);
        const double dtau = cs.f_B.dot(d) / std::max(cs.tension_B, 1e-300);
        J(dof + j, j) = (dtau - da.dot(x.tail(dof))) / scale;
        J.block(dof + j, n, 1, dof) = -a.transpose() / scale;
      }
    }
    return true;
  };

  internal::KinsolSolver solver(m);
  Eigen::VectorXd x(m);
  x.head(n) = res.lengths;
  if (redundant) x.tail(dof) = (A * A.transpose()).ldlt().solve(A * td.tensions);
  const internal::KinsolOutcome out = solver.Solve(x, residual, jacobian, 1e-11, 1e-14, 200);
  res.iterations = out.iterations;
  Eigen::VectorXd f(m);
  const bool have = residual(x, f);
  const double fmax = have ? f.cwiseAbs().maxCoeff() : INFINITY;
  if (!have || !(out.converged || fmax <= 1e-8)) {
    res.status = have ? StaticsStatus::kNoConvergence : StaticsStatus::kCableFailure;
    res.message = "inverse statics with " + std::string(ToString(s.cable_model)) +
                  " cables did not converge (" + out.message + ", scaled residual " + Sci(fmax) +
                  "): no equilibrium with sagging cables near the straight-cable solution";
    // The unknowns are the lengths: a nearly taut, very stiff cable changes its force by
    // |dF/dL| ulp(L) between neighbouring doubles, which may exceed the tolerance. Say so.
    double worst = 0.0;
    int worst_j = -1;
    for (int j = 0; j < n && have; ++j) {
      const double ulp = std::nextafter(x(j), INFINITY) - x(j);
      const double step = last.cables[j].df_B_dL.norm() * ulp / scale;
      if (step > worst) {
        worst = step;
        worst_j = j;
      }
    }
    if (worst > 1e-9) {
      res.message += "; cable " + c.cables[worst_j].name +
                     " is too stiff for its sag to be solved through its "
                     "length (one rounding step of the length changes the force by " +
                     Sci(worst) + " of the load): use straight cables";
    }
    return res;
  }
  const Eigen::VectorXd L = x.head(n);
  if (under) {
    const double wmax = ((last.wrench.head(dof) + load.head(dof)) / scale).cwiseAbs().maxCoeff();
    if (!(wmax <= 1e-8)) {
      res.status = StaticsStatus::kInfeasible;
      res.message = std::to_string(n) + " cables cannot balance the load in " + std::to_string(dof) +
                    " directions at this pose (scaled residual " + Sci(wmax) + ")";
      return res;
    }
  }
  res.lengths = L;
  res.cables = last.cables;
  for (int j = 0; j < n; ++j) {
    if (!(res.cables[j].tension_B > opt.t_min) || !(res.cables[j].tension_A > opt.t_min))
      res.slack.push_back(j);
  }
  if (!res.slack.empty()) {
    res.status = StaticsStatus::kInfeasible;
    res.message = "cable(s) " + CableList(c, res.slack) + " below the minimum tension";
    return res;
  }
  Conclude(c, res);
  return res;
}

StaticsResult SolveForwardStatics(const Case& c, const StaticSettings& s, const Eigen::VectorXd& lengths,
                                  const Pose& guess) {
  StaticsResult res;
  const int n = c.num_cables(), dof = c.dof();
  // The weight's moment about the origin turns with the body (end_effector.com): the load is
  // evaluated at every iterate, its scale at the guess.
  const double scale = std::max(LoadWrench(c, s, guess).head(dof).norm(), 1e-300);
  std::vector<CatenaryGuess> guesses(n);
  auto pose_of = [&](const Eigen::VectorXd& x) {
    Pose p = guess;
    p.p_W = guess.p_W + x.head<3>();
    if (dof == 6) p.R_WB = ExpSO3(x.tail<3>()) * guess.R_WB;
    return p;
  };
  CableWrench last;
  auto eval = [&](const Eigen::VectorXd& x, CableWrench& w) {
    w = CalcCableWrench(c, s, pose_of(x), lengths, &guesses);
    if (!w.ok) return false;
    for (int j = 0; j < n; ++j) guesses[j] = {w.cables[j].H, w.cables[j].V_A, w.cables[j].H > 0.0};
    return true;
  };
  auto residual = [&](const Eigen::VectorXd& x, Eigen::VectorXd& f) -> bool {
    CableWrench w;
    if (!eval(x, w)) return false;
    f = (w.wrench.head(dof) + LoadWrench(c, s, pose_of(x)).head(dof)) / scale;
    last = std::move(w);
    return true;
  };
  auto jacobian = [&](const Eigen::VectorXd& x, Eigen::MatrixXd& J) -> bool {
    CableWrench w;
    if (!eval(x, w)) return false;
    const Stiffness K = CalcStiffness(c, pose_of(x), w.cables, StiffnessTerms{true, 1.0});
    J = -K.K / scale;
    if (dof == 6) J.rightCols<3>() = J.rightCols<3>() * LeftJacobianSO3(x.tail<3>());
    return true;
  };
  internal::KinsolSolver solver(dof);
  Eigen::VectorXd x = Eigen::VectorXd::Zero(dof);
  const internal::KinsolOutcome out = solver.Solve(x, residual, jacobian, 1e-12, 1e-15, 200);
  res.iterations = out.iterations;
  Eigen::VectorXd f(dof);
  const bool have = residual(x, f);
  const double fmax = have ? f.cwiseAbs().maxCoeff() : INFINITY;
  res.pose = pose_of(x);
  res.lengths = lengths;
  if (!have || !(out.converged || fmax <= 1e-8)) {
    res.status = have ? StaticsStatus::kNoConvergence : StaticsStatus::kCableFailure;
    res.message = "forward statics did not converge (" + out.message + ", scaled residual " + Sci(fmax) + ")";
    return res;
  }
  res.cables = last.cables;
  for (int j = 0; j < n; ++j) {
    if (res.cables[j].status == CableStatus::kSlack) res.slack.push_back(j);
  }
  res.status = StaticsStatus::kOk;
  if (!res.slack.empty()) res.message = "equilibrium found with slack cable(s) " + CableList(c, res.slack);
  return res;
}

}  // namespace cdpm

#include "cdpm/workspace/catenary_statics.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Cholesky>
#include <Eigen/LU>

#include "cdpm/core/error.hpp"
#include "small_linear.hpp"

namespace cdpm {

namespace {

constexpr int kMaxIterations = 40;
// Scaled residual below which the last Newton step is taken without re-solving the cables.
constexpr double kLinearFinish = 1e-6;

// Fixed-size working types for N cables (Eigen::Dynamic: up to kMaxWorkspaceCables) and D dof.
template <int N, int D>
struct Types {
  static constexpr int NMax = N == Eigen::Dynamic ? kMaxWorkspaceCables : N;
  static constexpr int M = N == Eigen::Dynamic ? Eigen::Dynamic : (N > D ? N + D : N);
  static constexpr int MMax = N == Eigen::Dynamic ? kMaxWorkspaceCables + D : M;
  using Vec = Eigen::Matrix<double, M, 1, 0, MMax, 1>;
  using Mat = Eigen::Matrix<double, M, M, 0, MMax, MMax>;
  using MatA = Eigen::Matrix<double, D, N, 0, D, NMax>;
  using VecN = Eigen::Matrix<double, N, 1, 0, NMax, 1>;
  using VecD = Eigen::Matrix<double, D, 1>;
  using MatD = Eigen::Matrix<double, D, D>;
};

}  // namespace

CatenaryInverseStatics::CatenaryInverseStatics(const Case& c, const StaticSettings& s) {
  n_ = c.num_cables();
  dof_ = c.dof();
  if (n_ > kMaxWorkspaceCables) {
    throw Error(c.path, 0, "cables", "at most " + std::to_string(kMaxWorkspaceCables) + " cables for the workspace tools",
                std::to_string(n_));
  }
  CDPM_DEMAND(s.cable_model != CableModel::kStraight, "CatenaryInverseStatics needs a sagging cable model");
  model_ = s.cable_model;
  point_mass_ = c.end_effector.type == EndEffectorType::kPointMass;
  const Pose origin;
  for (int j = 0; j < n_; ++j) {
    const CableSpan sp = MakeSpan(c, s, origin, j, 1.0);
    anchor_W_[j] = sp.p_A;
    attachment_B_[j] = point_mass_ ? Eigen::Vector3d::Zero() : c.cables[j].attachment_B;
    EA_[j] = sp.EA;
    w_[j] = sp.w;
    extra_[j] = sp.extra_length;
    up_ = sp.up;
  }
  load_ = LoadWrench(c, s);
}

void CatenaryInverseStatics::Solve(const Pose& pose, CatenaryStaticsResult& out) const {
  if (dof_ == 3) {
    n_ == 4 ? SolveFixed<4, 3>(pose, out) : SolveFixed<Eigen::Dynamic, 3>(pose, out);
  } else {
    n_ == 6 ? SolveFixed<6, 6>(pose, out) : SolveFixed<Eigen::Dynamic, 6>(pose, out);
  }
}

template <int N, int D>
void CatenaryInverseStatics::SolveFixed(const Pose& pose, CatenaryStaticsResult& out) const {
  using Ty = Types<N, D>;
  using Vec = typename Ty::Vec;
  using Mat = typename Ty::Mat;
  using MatA = typename Ty::MatA;
  using MatD = typename Ty::MatD;
  using VecD = typename Ty::VecD;
  using VecN = typename Ty::VecN;
  const int n = n_;
  // Fixed sizes know at compile time whether there are multipliers (no dead code to compile).
  constexpr bool kMaybeRedundant = N == Eigen::Dynamic || N > D;
  const bool redundant = kMaybeRedundant && n > D;
  const int m = redundant ? n + D : n;
  out.iterations = 0;
  out.residual = std::numeric_limits<double>::infinity();
  out.lengths.resize(n);

  // Geometry and the straight start (half of each cable's weight at its attachment).
  std::array<Eigen::Vector3d, kMaxWorkspaceCables> B, r;
  MatA A(D, n);
  VecD F = -load_.template head<D>();
  for (int j = 0; j < n; ++j) {
    r[j] = point_mass_ ? Eigen::Vector3d::Zero() : Eigen::Vector3d(pose.R_WB * attachment_B_[j]);
    B[j] = pose.p_W + r[j];
    const Eigen::Vector3d v = anchor_W_[j] - B[j];
    const double c = v.norm();
    const Eigen::Vector3d u = v / c;
    A.col(j).template head<3>() = u;
    if constexpr (D == 6) A.col(j).template tail<3>() = r[j].cross(u);
    const Eigen::Vector3d half_weight = 0.5 * w_[j] * c * up_;
    F.template head<3>() += half_weight;
    if constexpr (D == 6) F.template tail<3>() += r[j].cross(half_weight);
  }
  VecN tau = VecN::Zero(n);
  VecD lambda = VecD::Zero();
  std::array<CatenaryGuess, kMaxWorkspaceCables> guess{};
  if (n >= D) {
    if (!internal::SolveNormal<D>(A * A.transpose(), F, lambda)) {
      out.status = StaticsStatus::kInfeasible;  // the cables cannot balance the load here
      return;
    }
    tau = A.transpose() * lambda;
  } else {
    out.status = StaticsStatus::kInfeasible;
    return;
  }
  if (!((A * tau - F).norm() <= 1e-9 * std::max(F.norm(), 1.0)) || !tau.allFinite()) {
    out.status = StaticsStatus::kInfeasible;  // the cables cannot balance the load here
    out.start_tension_ratio = 0.0;
    return;
  }
  const double tmax = tau.maxCoeff(), tmin = tau.minCoeff();
  out.start_tension_ratio = tmax > 0.0 ? tmin / tmax : -1.0;
  if (!(tmax > 0.0) || tmin < -0.01 * tmax) {
    out.status = StaticsStatus::kInfeasible;
    return;
  }
  const double t_floor = 0.01 * tmax;
  tau = tau.cwiseMax(t_floor);
  // Refine the start with the end forces of shallow sagging cables, f_B = t u - (w c / 2) up
  // (chord tension t less half the weight): the least-norm distribution for these forces' own
  // directions, iterated on t (the directions change little with t). This removes most of
  // the difference between the chord and the sagging directions (a few percent of the
  // tensions on the FAST prototype), so the catenary Newton starts within ~1e-4 of the load.
  VecN t_step = VecN::Zero(n);
  double t_step_prev = 0.0;
  for (int pass = 0; pass < 10; ++pass) {
    MatA AB(D, n);
    for (int j = 0; j < n; ++j) {
      const Eigen::Vector3d u = A.col(j).template head<3>();
      const Eigen::Vector3d fB = tau(j) * u - 0.5 * w_[j] * (anchor_W_[j] - B[j]).norm() * up_;
      const Eigen::Vector3d fhat = fB.normalized();
      AB.col(j).template head<3>() = fhat;
      if constexpr (D == 6) AB.col(j).template tail<3>() = r[j].cross(fhat);
    }
    VecD mu;
    if (!internal::SolveNormal<D>(AB * AB.transpose(), VecD(-load_.template head<D>()), mu)) break;
    const VecN TB = AB.transpose() * mu;
    bool positive = true;  // a loop: GCC 12 warns about TB.minCoeff() on the dynamic size
    for (int j = 0; j < n; ++j) positive = positive && TB(j) > 0.0;
    if (!positive) break;
    double change = 0.0;
    for (int j = 0; j < n; ++j) {
      const double h = 0.5 * w_[j] * (anchor_W_[j] - B[j]).norm(), uz = A.col(j).template head<3>().dot(up_);
      const double t = h * uz + std::sqrt(std::max(0.0, TB(j) * TB(j) - h * h * (1.0 - uz * uz)));
      t_step(j) = t - tau(j);
      change = std::max(change, std::abs(t_step(j)) / t);
      tau(j) = t;
    }
    if (change <= 1e-6) break;
    // The iteration converges linearly (factor ~0.3-0.45 on the FAST prototype): extrapolate
    // by the ratio of successive steps (Aitken), which leaves ~3 passes instead of ~10.
    const double dnorm = t_step.norm();
    if (pass > 0 && dnorm < 0.9 * t_step_prev) {
      const double rho = dnorm / t_step_prev;
      tau += (rho / (1.0 - rho)) * t_step;
    }
    t_step_prev = dnorm;
  }
  for (int j = 0; j < n; ++j) {
    const double t = tau(j);
    const Eigen::Vector3d d = B[j] - anchor_W_[j];
    const double c = d.norm();
    const double Z = d.dot(up_);
    const double X = std::sqrt(std::max(0.0, c * c - Z * Z));
    // The arc (chord plus the small-sag excess of a parabola) unstretched by the tension,
    // less the extra-length feed.
    const double arc = c + w_[j] * w_[j] * X * X * c / (24.0 * t * t);
    const double L = StraightLengthAtTension(arc, t, EA_[j], extra_[j]);  // no overflow for any EA
    out.lengths(j) = L;
    // Catenary warm start: the chord tension t, less half the weight at each end.
    guess[j] = {t * X / c, t * Z / c - 0.5 * w_[j] * L, X > 0.0};
  }
  std::array<CableSolution, kMaxWorkspaceCables>& sol = out.cables;
  const double scale = std::max(load_.template head<D>().norm(), 1e-300);
  Vec x(m), f(m), x_trial(m), f_trial(m);
  x.head(n) = out.lengths;
  double ws = 1.0;  // fraction of the cables' weight (below 1 only in the continuation)

  // Residual at x with the cables solved into `cs`; false when a cable model fails.
  auto evaluate = [&](const Vec& xv, std::array<CableSolution, kMaxWorkspaceCables>& cs, Vec& fv) {
    VecD W = load_.template head<D>();
    for (int j = 0; j < n; ++j) {
      if (!(xv(j) > 0.0)) return false;
      CableSpan sp;
      sp.p_A = anchor_W_[j];
      sp.p_B = B[j];
      sp.L = xv(j);
      sp.EA = EA_[j];
      sp.w = ws * w_[j];
      sp.up = up_;
      sp.extra_length = extra_[j];
      cs[j] = SolveCable(model_, sp, guess[j]);
      if (cs[j].status != CableStatus::kOk) return false;
      W.template head<3>() += cs[j].f_B;
      if constexpr (D == 6) W.template tail<3>() += r[j].cross(cs[j].f_B);
    }
    fv.head(D) = W / scale;
    if constexpr (kMaybeRedundant) if (redundant) {
      for (int j = 0; j < n; ++j) {
        const double T = cs[j].tension_B;
        const Eigen::Vector3d fhat = cs[j].f_B / T;
        double a_lambda = fhat.dot(xv.template segment<3>(n));
        if constexpr (D == 6) a_lambda += r[j].cross(fhat).dot(xv.template segment<3>(n + 3));
        fv(D + j) = (T - a_lambda) / scale;
      }
    }
    return true;
  };
  // Warm starts for the cables at lengths L + dL from the solutions `cs` at L.
  auto predict = [&](const std::array<CableSolution, kMaxWorkspaceCables>& cs, const VecN& dL) {
    for (int j = 0; j < n; ++j) {
      const double dH = -cs[j].df_B_dL.dot(cs[j].e_h) * dL(j);
      const double dVB = -cs[j].df_B_dL.dot(up_) * dL(j);
      double H = cs[j].H + dH;
      if (!(H > 0.0)) H = 0.5 * cs[j].H;
      guess[j] = {H, cs[j].V_A + dVB - ws * w_[j] * dL(j), cs[j].H > 0.0};
    }
  };

  Mat J(m, m);
  std::array<CableSolution, kMaxWorkspaceCables>* cur = &sol;    // solutions at x
  std::array<CableSolution, kMaxWorkspaceCables>* trial = &out.work;
  int it = 0;
  double fmax = 0.0, fnorm = 0.0;
  // Solves the cables at the lengths x.head(n) into *cur and, with multipliers, fits them.
  auto start_at = [&]() {
    if constexpr (kMaybeRedundant) if (redundant) x.tail(D).setZero();
    if (!evaluate(x, *cur, f)) return false;
    if constexpr (kMaybeRedundant) if (redundant) {
    // Multipliers that fit the closure tau_j = a_j . lambda best for the start's own sagging
    // directions a_j (least squares), so the first Newton step only corrects the lengths' error.
    MatA AB(D, n);
    VecN T(n);
    for (int j = 0; j < n; ++j) {
      T(j) = (*cur)[j].tension_B;
      const Eigen::Vector3d fhat = (*cur)[j].f_B / T(j);
      AB.col(j).template head<3>() = fhat;
      if constexpr (D == 6) AB.col(j).template tail<3>() = r[j].cross(fhat);
    }
    VecD mu;
    if (internal::SolveNormal<D>(AB * AB.transpose(), VecD(AB * T), mu)) x.tail(D) = mu;
    for (int j = 0; j < n; ++j) f(D + j) = (T(j) - AB.col(j).dot(x.tail(D))) / scale;
  }
    return true;
  };
  // Newton from x (cables solved into *cur, residual f); true when converged.
  auto newton = [&]() {
  fmax = f.cwiseAbs().maxCoeff();
  fnorm = f.norm();
  bool converged = fmax <= 1e-12;
  for (int local = 0; local < kMaxIterations && !converged; ++local, ++it) {
    // The Jacobian [[G, 0], [Delta, -A_B^T]]: G (D x n) the wrench columns dW/dL_j, Delta
    // diagonal (dtau_j/dL_j - da_j/dL_j . lambda), A_B the unit wrenches a_j, all / scale.
    // With multipliers the step comes from the D x D Schur complement
    // S = sum_j g_j a_j^T / delta_j; without them it is the square solve G dL = -f.
    std::array<VecD, Ty::NMax> g, a;
    std::array<double, Ty::NMax> delta{};
    for (int j = 0; j < n; ++j) {
      const CableSolution& cs = (*cur)[j];
      const Eigen::Vector3d& d = cs.df_B_dL;
      g[j].template head<3>() = d / scale;
      if constexpr (D == 6) g[j].template tail<3>() = r[j].cross(d) / scale;
      if constexpr (kMaybeRedundant) if (redundant) {
        const double T = cs.tension_B;
        const Eigen::Vector3d fhat = cs.f_B / T;
        const Eigen::Vector3d dfhat = (d - fhat * fhat.dot(d)) / T;
        double da_lambda = dfhat.dot(x.template segment<3>(n));
        if constexpr (D == 6) da_lambda += r[j].cross(dfhat).dot(x.template segment<3>(n + 3));
        delta[j] = (fhat.dot(d) - da_lambda) / scale;
        a[j].template head<3>() = fhat / scale;
        if constexpr (D == 6) a[j].template tail<3>() = r[j].cross(fhat) / scale;
      }
    }
    Vec dx = Vec::Zero(m);
    bool schur = false;
    if constexpr (kMaybeRedundant) if (redundant) {
      double dmax = 0.0;
      for (int j = 0; j < n; ++j) dmax = std::max(dmax, std::abs(delta[j]));
      bool regular = dmax > 0.0;
      for (int j = 0; j < n; ++j) regular = regular && std::abs(delta[j]) > 1e-12 * dmax;
      if (regular) {
        MatD S = MatD::Zero();
        VecD rhs = -f.template head<D>();
        for (int j = 0; j < n; ++j) {
          S += g[j] * a[j].transpose() / delta[j];
          rhs += g[j] * (f(D + j) / delta[j]);
        }
        const VecD dlambda = Eigen::PartialPivLU<MatD>(S).solve(rhs);
        dx.tail(D) = dlambda;
        for (int j = 0; j < n; ++j) dx(j) = (a[j].dot(dlambda) - f(D + j)) / delta[j];
        schur = true;
      }
    }
    if (!schur) {
      J.setZero();
      for (int j = 0; j < n; ++j) {
        J.col(j).template head<D>() = g[j];
        if constexpr (kMaybeRedundant) if (redundant) {
          J(D + j, j) = delta[j];
          J.block(D + j, n, 1, D) = -a[j].transpose();
        }
      }
      dx = -Eigen::PartialPivLU<Mat>(J).solve(f);
    }
    if (!dx.allFinite()) break;
    if (fmax <= kLinearFinish) {
      // Quadratic convergence: from a residual this small the full Newton step leaves an
      // error of order fmax^2 (~1e-12 of the load), so the step is taken without solving
      // the cables again and their end forces are moved by their exact dF/dL.
      x += dx;
      for (int j = 0; j < n; ++j) {
        CableSolution& cs = (*cur)[j];
        const double dL = dx(j);
        const double dH = -cs.df_B_dL.dot(cs.e_h) * dL, dVB = -cs.df_B_dL.dot(up_) * dL;
        const double TB = cs.tension_B;
        cs.f_B += cs.df_B_dL * dL;
        cs.tension_B = cs.f_B.norm();
        cs.tension_A += cs.tension_B - TB;  // d(T_A - T_B)/dL is of order w: negligible here
        cs.H += dH;
        cs.V_B += dVB;
        cs.V_A += dVB - ws * w_[j] * dL;
        cs.L_free += dL;
      }
      converged = true;
      ++it;
      break;
    }
    double alpha = 1.0;
    bool accepted = false;
    for (int bt = 0; bt < 12; ++bt, alpha *= 0.5) {
      x_trial = x + alpha * dx;
      predict(*cur, VecN(alpha * dx.head(n)));
      if (evaluate(x_trial, *trial, f_trial) && f_trial.norm() <= (1.0 - 1e-4 * alpha) * fnorm) {
        accepted = true;
        break;
      }
    }
    if (!accepted) {
      // No decrease: at the rounding floor if already tiny, otherwise a failure.
      converged = fmax <= 1e-9;
      break;
    }
    double step = 0.0;  // a loop: GCC 12 misreads dx.head(n).cwiseAbs().maxCoeff() as out of bounds
    for (int j = 0; j < n; ++j) step = std::max(step, std::abs(alpha * dx(j)));
    x = x_trial;
    f = f_trial;
    std::swap(cur, trial);
    fmax = f.cwiseAbs().maxCoeff();
    fnorm = f.norm();
    converged = fmax <= 1e-12 || (step <= 1e-14 * x.head(n).cwiseAbs().maxCoeff() && fmax <= 1e-9);
  }
  return converged;
  };

  if (!start_at()) {
    out.status = StaticsStatus::kCableFailure;
    return;
  }
  bool converged = newton();
  if (!converged) {
    // Continuation in the cables' weight from straight cables (w = 0, where the start is exact
    // up to the elastic stretch): each step starts from the last converged lengths, halving
    // the step on failure. A fold on this path (the step shrinking below 1/256) means there is
    // no sag-consistent least-norm distribution connected to the straight one: near slack, a
    // sagging cable flattens, the least-norm distribution gives it less tension, it sags more.
    Vec x_done(m);
    ws = 0.0;
    for (int j = 0; j < n; ++j) {
      x(j) = StraightLengthAtTension((anchor_W_[j] - B[j]).norm(), tau(j), EA_[j], extra_[j]);
    }
    guess.fill(CatenaryGuess{});
    converged = start_at() && newton();
    double done = 0.0, step = 0.25;
    x_done = x;
    while (converged && done < 1.0) {
      const double next = std::min(1.0, done + step);
      ws = next;
      for (int j = 0; j < n; ++j) guess[j] = {(*cur)[j].H, (*cur)[j].V_A - 0.5 * (next - done) * w_[j] * x(j), true};
      if (start_at() && newton()) {
        done = next;
        x_done = x;
        step = std::min(0.5, 1.5 * step);
      } else {
        step *= 0.5;
        if (step < 1.0 / 256.0) {
          converged = false;
          break;
        }
        ws = done;
        x = x_done;
        guess.fill(CatenaryGuess{});
        if (!start_at()) {
          converged = false;
          break;
        }
      }
    }
    ws = 1.0;
    if (!converged) {
      out.status = StaticsStatus::kInfeasible;
      out.iterations = it;
      out.residual = fmax;
      out.lengths = x.head(n);
      return;
    }
  }
  if (cur != &sol) std::copy_n(cur->begin(), n, sol.begin());
  out.iterations = it;
  out.residual = fmax;
  out.lengths = x.head(n);
  out.status = StaticsStatus::kOk;
}

}  // namespace cdpm

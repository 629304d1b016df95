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
    throw Error(c.path, 0, "cables",
                "at most " + std::to_string(kMaxWorkspaceCables) + " cables for the workspace tools",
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
  // Without the weight's moment, which LoadAt adds for the pose's orientation.
  load_ = LoadWrench(c, s, origin);
  load_.tail<3>() -= WeightMoment(c, origin.R_WB);
  if (!point_mass_) {
    com_B_ = c.end_effector.com_B;
    weight_W_ = c.end_effector.mass * c.gravity;
  }
}

void CatenaryInverseStatics::Solve(const Pose& pose, CatenaryStaticsResult& out) const {
  if (dof_ == 3) {
    n_ == 4 ? SolveFixed<4, 3>(pose, out) : SolveFixed<Eigen::Dynamic, 3>(pose, out);
  } else {
    n_ == 6 ? SolveFixed<6, 6>(pose, out) : SolveFixed<Eigen::Dynamic, 6>(pose, out);
  }
}

// One solve at one pose, in named steps: the straight start (StraightStart, RefineStart,
// InitialLengths), Newton on the catenaries (Newton: Step, LinearFinish, LineSearch) and, when
// Newton fails, the continuation in the cables' weight (Continuation). Every member is
// fixed-size storage (no heap); the object lives on the caller's stack for one pose.
template <int N, int D>
class CatenaryInverseStatics::Solver {
  using Ty = Types<N, D>;
  using Vec = typename Ty::Vec;
  using Mat = typename Ty::Mat;
  using MatA = typename Ty::MatA;
  using MatD = typename Ty::MatD;
  using VecD = typename Ty::VecD;
  using VecN = typename Ty::VecN;
  using Solutions = std::array<CableSolution, kMaxWorkspaceCables>;
  // Fixed sizes know at compile time whether there are multipliers (no dead code to compile).
  static constexpr bool kMaybeRedundant = N == Eigen::Dynamic || N > D;

 public:
  Solver(const CatenaryInverseStatics& p, const Pose& pose, CatenaryStaticsResult& out)
      : p_(p),
        out_(out),
        n_(p.n_),
        redundant_(kMaybeRedundant && p.n_ > D),
        m_(redundant_ ? n_ + D : n_),
        load_(p.LoadAt(pose)),
        A_(D, n_),
        F_(-load_.template head<D>()),
        tau_(VecN::Zero(n_)),
        x_(m_),
        f_(m_),
        x_trial_(m_),
        f_trial_(m_),
        J_(m_, m_),
        cur_(&out.cables),
        trial_(&out.work),
        scale_(std::max(load_.template head<D>().norm(), 1e-300)) {
    out_.iterations = 0;
    out_.residual = std::numeric_limits<double>::infinity();
    out_.lengths.resize(n_);
    for (int j = 0; j < n_; ++j) {
      r_[j] = p_.point_mass_ ? Eigen::Vector3d::Zero() : Eigen::Vector3d(pose.R_WB * p_.attachment_B_[j]);
      B_[j] = pose.p_W + r_[j];
    }
  }

  void Run() {
    if (!StraightStart()) {
      out_.status = StaticsStatus::kInfeasible;  // the cables cannot balance the load here
      return;
    }
    RefineStart();
    InitialLengths();
    x_.head(n_) = out_.lengths;
    if (!StartAt()) {
      out_.status = StaticsStatus::kCableFailure;
      return;
    }
    if (!Newton() && !Continuation()) {
      Finish(StaticsStatus::kInfeasible);
      return;
    }
    if (cur_ != &out_.cables) std::copy_n(cur_->begin(), n_, out_.cables.begin());
    Finish(StaticsStatus::kOk);
  }

 private:
  void Finish(StaticsStatus status) {
    out_.iterations = it_;
    out_.residual = fmax_;
    out_.lengths = x_.head(n_);
    out_.status = status;
  }

  // The straight-cable least-norm distribution for the load plus half of each cable's weight
  // at its attachment; false when it cannot balance the load or needs a slack cable.
  bool StraightStart() {
    for (int j = 0; j < n_; ++j) {
      const Eigen::Vector3d v = p_.anchor_W_[j] - B_[j];
      const double c = v.norm();
      const Eigen::Vector3d u = v / c;
      A_.col(j).template head<3>() = u;
      if constexpr (D == 6) A_.col(j).template tail<3>() = r_[j].cross(u);
      const Eigen::Vector3d half_weight = 0.5 * p_.w_[j] * c * p_.up_;
      F_.template head<3>() += half_weight;
      if constexpr (D == 6) F_.template tail<3>() += r_[j].cross(half_weight);
    }
    if (n_ < D) return false;
    VecD lambda = VecD::Zero();
    if (!internal::SolveNormal<D>(A_ * A_.transpose(), F_, lambda)) return false;
    tau_ = A_.transpose() * lambda;
    if (!((A_ * tau_ - F_).norm() <= 1e-9 * std::max(F_.norm(), 1.0)) || !tau_.allFinite()) {
      out_.start_tension_ratio = 0.0;
      return false;
    }
    const double tmax = tau_.maxCoeff(), tmin = tau_.minCoeff();
    out_.start_tension_ratio = tmax > 0.0 ? tmin / tmax : -1.0;
    if (!(tmax > 0.0) || tmin < -0.01 * tmax) return false;
    tau_ = tau_.cwiseMax(0.01 * tmax);
    return true;
  }

  // Refines the start with the end forces of shallow sagging cables, f_B = t u - (w c / 2) up
  // (chord tension t less half the weight): the least-norm distribution for these forces' own
  // directions, iterated on t (the directions change little with t). This removes most of
  // the difference between the chord and the sagging directions (a few percent of the
  // tensions on the FAST prototype), so the catenary Newton starts within ~1e-4 of the load.
  void RefineStart() {
    VecN t_step = VecN::Zero(n_);
    double t_step_prev = 0.0;
    for (int pass = 0; pass < 10; ++pass) {
      MatA AB(D, n_);
      for (int j = 0; j < n_; ++j) {
        const Eigen::Vector3d u = A_.col(j).template head<3>();
        const Eigen::Vector3d fB = tau_(j) * u - 0.5 * p_.w_[j] * (p_.anchor_W_[j] - B_[j]).norm() * p_.up_;
        const Eigen::Vector3d fhat = fB.normalized();
        AB.col(j).template head<3>() = fhat;
        if constexpr (D == 6) AB.col(j).template tail<3>() = r_[j].cross(fhat);
      }
      VecD mu;
      if (!internal::SolveNormal<D>(AB * AB.transpose(), VecD(-load_.template head<D>()), mu)) break;
      const VecN TB = AB.transpose() * mu;
      bool positive = true;  // a loop: GCC 12 warns about TB.minCoeff() on the dynamic size
      for (int j = 0; j < n_; ++j) positive = positive && TB(j) > 0.0;
      if (!positive) break;
      double change = 0.0;
      for (int j = 0; j < n_; ++j) {
        const double h = 0.5 * p_.w_[j] * (p_.anchor_W_[j] - B_[j]).norm();
        const double uz = A_.col(j).template head<3>().dot(p_.up_);
        const double t = h * uz + std::sqrt(std::max(0.0, TB(j) * TB(j) - h * h * (1.0 - uz * uz)));
        t_step(j) = t - tau_(j);
        change = std::max(change, std::abs(t_step(j)) / t);
        tau_(j) = t;
      }
      if (change <= 1e-6) break;
      // The iteration converges linearly (factor ~0.3-0.45 on the FAST prototype): extrapolate
      // by the ratio of successive steps (Aitken), which leaves ~3 passes instead of ~10.
      const double dnorm = t_step.norm();
      if (pass > 0 && dnorm < 0.9 * t_step_prev) {
        const double rho = dnorm / t_step_prev;
        tau_ += (rho / (1.0 - rho)) * t_step;
      }
      t_step_prev = dnorm;
    }
  }

  // The start's lengths and the catenaries' warm starts from the chord tensions tau.
  void InitialLengths() {
    for (int j = 0; j < n_; ++j) {
      const double t = tau_(j);
      const Eigen::Vector3d d = B_[j] - p_.anchor_W_[j];
      const double c = d.norm();
      const double Z = d.dot(p_.up_);
      const double X = std::sqrt(std::max(0.0, c * c - Z * Z));
      // The arc (chord plus the small-sag excess of a parabola) unstretched by the tension,
      // less the extra-length feed.
      const double arc = c + p_.w_[j] * p_.w_[j] * X * X * c / (24.0 * t * t);
      const double L = StraightLengthAtTension(arc, t, p_.EA_[j], p_.extra_[j]);  // no overflow for any EA
      out_.lengths(j) = L;
      // Catenary warm start: the chord tension t, less half the weight at each end.
      guess_[j] = {t * X / c, t * Z / c - 0.5 * p_.w_[j] * L, X > 0.0};
    }
  }

  // Residual at xv with the cables solved into `cs`; false when a cable model fails.
  bool Evaluate(const Vec& xv, Solutions& cs, Vec& fv) {
    VecD W = load_.template head<D>();
    for (int j = 0; j < n_; ++j) {
      if (!(xv(j) > 0.0)) return false;
      CableSpan sp;
      sp.p_A = p_.anchor_W_[j];
      sp.p_B = B_[j];
      sp.L = xv(j);
      sp.EA = p_.EA_[j];
      sp.w = ws_ * p_.w_[j];
      sp.up = p_.up_;
      sp.extra_length = p_.extra_[j];
      cs[j] = SolveCable(p_.model_, sp, guess_[j]);
      if (cs[j].status != CableStatus::kOk) return false;
      W.template head<3>() += cs[j].f_B;
      if constexpr (D == 6) W.template tail<3>() += r_[j].cross(cs[j].f_B);
    }
    fv.head(D) = W / scale_;
    if constexpr (kMaybeRedundant) {
      if (redundant_) {
        for (int j = 0; j < n_; ++j) {
          const double T = cs[j].tension_B;
          const Eigen::Vector3d fhat = cs[j].f_B / T;
          double a_lambda = fhat.dot(xv.template segment<3>(n_));
          if constexpr (D == 6) a_lambda += r_[j].cross(fhat).dot(xv.template segment<3>(n_ + 3));
          fv(D + j) = (T - a_lambda) / scale_;
        }
      }
    }
    return true;
  }

  // Warm starts for the cables at lengths L + dL from the solutions `cs` at L.
  void Predict(const Solutions& cs, const VecN& dL) {
    for (int j = 0; j < n_; ++j) {
      const double dH = -cs[j].df_B_dL.dot(cs[j].e_h) * dL(j);
      const double dVB = -cs[j].df_B_dL.dot(p_.up_) * dL(j);
      double H = cs[j].H + dH;
      if (!(H > 0.0)) H = 0.5 * cs[j].H;
      guess_[j] = {H, cs[j].V_A + dVB - ws_ * p_.w_[j] * dL(j), cs[j].H > 0.0};
    }
  }

  // The unit wrench a_j of cable j's end force at the attachment (its own sagging direction).
  VecD UnitWrench(int j) const {
    const CableSolution& cs = (*cur_)[j];
    const Eigen::Vector3d fhat = cs.f_B / cs.tension_B;
    VecD a;
    a.template head<3>() = fhat;
    if constexpr (D == 6) a.template tail<3>() = r_[j].cross(fhat);
    return a;
  }

  // Solves the cables at the lengths x.head(n) into *cur and, with multipliers, fits them.
  bool StartAt() {
    if constexpr (kMaybeRedundant) {
      if (redundant_) x_.tail(D).setZero();
    }
    if (!Evaluate(x_, *cur_, f_)) return false;
    if constexpr (kMaybeRedundant) {
      if (redundant_) {
        // Multipliers that fit the closure tau_j = a_j . lambda best for the start's own
        // sagging directions a_j (least squares), so the first Newton step only corrects the
        // lengths' error.
        // Accumulated in the loops (no per-cable vectors: GCC 12 misreads those as partly
        // uninitialised in this function, -Wmaybe-uninitialized).
        MatD ABAB = MatD::Zero();
        VecD ABT = VecD::Zero();
        for (int j = 0; j < n_; ++j) {
          const VecD a = UnitWrench(j);
          ABAB += a * a.transpose();
          ABT += a * (*cur_)[j].tension_B;
        }
        VecD mu;
        if (internal::SolveNormal<D>(ABAB, ABT, mu)) x_.tail(D) = mu;
        for (int j = 0; j < n_; ++j) {
          f_(D + j) = ((*cur_)[j].tension_B - UnitWrench(j).dot(x_.tail(D))) / scale_;
        }
      }
    }
    return true;
  }

  // The Newton step dx at x: the Jacobian [[G, 0], [Delta, -A_B^T]]: G (D x n) the wrench
  // columns dW/dL_j, Delta diagonal (dtau_j/dL_j - da_j/dL_j . lambda), A_B the unit wrenches
  // a_j, all / scale. With multipliers the step comes from the D x D Schur complement
  // S = sum_j g_j a_j^T / delta_j; without them it is the square solve G dL = -f.
  Vec Step() {
    std::array<VecD, Ty::NMax> g, a;
    std::array<double, Ty::NMax> delta{};
    for (int j = 0; j < n_; ++j) {
      const CableSolution& cs = (*cur_)[j];
      const Eigen::Vector3d& d = cs.df_B_dL;
      g[j].template head<3>() = d / scale_;
      if constexpr (D == 6) g[j].template tail<3>() = r_[j].cross(d) / scale_;
      if constexpr (kMaybeRedundant) {
        if (redundant_) {
          const double T = cs.tension_B;
          const Eigen::Vector3d fhat = cs.f_B / T;
          const Eigen::Vector3d dfhat = (d - fhat * fhat.dot(d)) / T;
          double da_lambda = dfhat.dot(x_.template segment<3>(n_));
          if constexpr (D == 6) da_lambda += r_[j].cross(dfhat).dot(x_.template segment<3>(n_ + 3));
          delta[j] = (fhat.dot(d) - da_lambda) / scale_;
          a[j].template head<3>() = fhat / scale_;
          if constexpr (D == 6) a[j].template tail<3>() = r_[j].cross(fhat) / scale_;
        }
      }
    }
    Vec dx = Vec::Zero(m_);
    if constexpr (kMaybeRedundant) {
      if (redundant_) {
        double dmax = 0.0;
        for (int j = 0; j < n_; ++j) dmax = std::max(dmax, std::abs(delta[j]));
        bool regular = dmax > 0.0;
        for (int j = 0; j < n_; ++j) regular = regular && std::abs(delta[j]) > 1e-12 * dmax;
        if (regular) {
          MatD S = MatD::Zero();
          VecD rhs = -f_.template head<D>();
          for (int j = 0; j < n_; ++j) {
            S += g[j] * a[j].transpose() / delta[j];
            rhs += g[j] * (f_(D + j) / delta[j]);
          }
          const VecD dlambda = Eigen::PartialPivLU<MatD>(S).solve(rhs);
          dx.tail(D) = dlambda;
          for (int j = 0; j < n_; ++j) dx(j) = (a[j].dot(dlambda) - f_(D + j)) / delta[j];
          return dx;
        }
      }
    }
    J_.setZero();
    for (int j = 0; j < n_; ++j) {
      J_.col(j).template head<D>() = g[j];
      if constexpr (kMaybeRedundant) {
        if (redundant_) {
          J_(D + j, j) = delta[j];
          J_.block(D + j, n_, 1, D) = -a[j].transpose();
        }
      }
    }
    dx = -Eigen::PartialPivLU<Mat>(J_).solve(f_);
    return dx;
  }

  // Quadratic convergence: from a residual this small the full Newton step leaves an error of
  // order fmax^2 (~1e-12 of the load), so the step is taken without solving the cables again
  // and their end forces are moved by their exact dF/dL.
  void LinearFinish(const Vec& dx) {
    x_ += dx;
    for (int j = 0; j < n_; ++j) {
      CableSolution& cs = (*cur_)[j];
      const double dL = dx(j);
      const double dH = -cs.df_B_dL.dot(cs.e_h) * dL, dVB = -cs.df_B_dL.dot(p_.up_) * dL;
      const double TB = cs.tension_B;
      cs.f_B += cs.df_B_dL * dL;
      cs.tension_B = cs.f_B.norm();
      cs.tension_A += cs.tension_B - TB;  // d(T_A - T_B)/dL is of order w: negligible here
      cs.H += dH;
      cs.V_B += dVB;
      cs.V_A += dVB - ws_ * p_.w_[j] * dL;
      cs.L_free += dL;
    }
  }

  // Backtracking along dx until the residual norm decreases; the trial becomes the iterate.
  // Returns the accepted fraction of the step, 0 when none decreased it.
  double LineSearch(const Vec& dx) {
    double alpha = 1.0;
    for (int bt = 0; bt < 12; ++bt, alpha *= 0.5) {
      x_trial_ = x_ + alpha * dx;
      Predict(*cur_, VecN(alpha * dx.head(n_)));
      if (Evaluate(x_trial_, *trial_, f_trial_) && f_trial_.norm() <= (1.0 - 1e-4 * alpha) * fnorm_) {
        x_ = x_trial_;
        f_ = f_trial_;
        std::swap(cur_, trial_);
        return alpha;
      }
    }
    return 0.0;
  }

  // Newton from x (cables solved into *cur, residual f); true when converged.
  bool Newton() {
    fmax_ = f_.cwiseAbs().maxCoeff();
    fnorm_ = f_.norm();
    bool converged = fmax_ <= 1e-12;
    for (int local = 0; local < kMaxIterations && !converged; ++local, ++it_) {
      const Vec dx = Step();
      if (!dx.allFinite()) break;
      if (fmax_ <= kLinearFinish) {
        LinearFinish(dx);
        ++it_;
        return true;
      }
      const double alpha = LineSearch(dx);
      if (alpha == 0.0) return fmax_ <= 1e-9;  // no decrease: at the rounding floor if already tiny
      double step = 0.0;  // a loop: GCC 12 misreads dx.head(n).cwiseAbs().maxCoeff() as out of bounds
      for (int j = 0; j < n_; ++j) step = std::max(step, std::abs(alpha * dx(j)));
      fmax_ = f_.cwiseAbs().maxCoeff();
      fnorm_ = f_.norm();
      converged = fmax_ <= 1e-12 || (step <= 1e-14 * x_.head(n_).cwiseAbs().maxCoeff() && fmax_ <= 1e-9);
    }
    return converged;
  }

  // Continuation in the cables' weight from straight cables (w = 0, where the start is exact up
  // to the elastic stretch): each step starts from the last converged lengths, halving the step
  // on failure. A fold on this path (the step shrinking below 1/256) means there is no
  // sag-consistent least-norm distribution connected to the straight one: near slack, a sagging
  // cable flattens, the least-norm distribution gives it less tension, it sags more.
  bool Continuation() {
    Vec x_done(m_);
    ws_ = 0.0;
    for (int j = 0; j < n_; ++j) {
      x_(j) = StraightLengthAtTension((p_.anchor_W_[j] - B_[j]).norm(), tau_(j), p_.EA_[j], p_.extra_[j]);
    }
    guess_.fill(CatenaryGuess{});
    bool converged = StartAt() && Newton();
    double done = 0.0, step = 0.25;
    x_done = x_;
    while (converged && done < 1.0) {
      const double next = std::min(1.0, done + step);
      ws_ = next;
      for (int j = 0; j < n_; ++j) {
        guess_[j] = {(*cur_)[j].H, (*cur_)[j].V_A - 0.5 * (next - done) * p_.w_[j] * x_(j), true};
      }
      if (StartAt() && Newton()) {
        done = next;
        x_done = x_;
        step = std::min(0.5, 1.5 * step);
        continue;
      }
      step *= 0.5;
      if (step < 1.0 / 256.0) {
        converged = false;
        break;
      }
      ws_ = done;
      x_ = x_done;
      guess_.fill(CatenaryGuess{});
      if (!StartAt()) {
        converged = false;
        break;
      }
    }
    ws_ = 1.0;
    return converged;
  }

  const CatenaryInverseStatics& p_;
  CatenaryStaticsResult& out_;
  const int n_;
  const bool redundant_;
  const int m_;
  std::array<Eigen::Vector3d, kMaxWorkspaceCables> B_, r_;  // attachments (world), their lever arms
  const Vector6d load_;                                     // the load at this pose (LoadAt)
  MatA A_;                                                  // unit chord wrenches
  VecD F_;                                                  // the straight start's load
  VecN tau_;                                                // chord tensions of the start
  std::array<CatenaryGuess, kMaxWorkspaceCables> guess_{};
  Vec x_, f_, x_trial_, f_trial_;
  Mat J_;
  Solutions* cur_;    // solutions at x
  Solutions* trial_;  // the line search's
  const double scale_;
  double ws_ = 1.0;  // fraction of the cables' weight (below 1 only in the continuation)
  int it_ = 0;
  double fmax_ = 0.0, fnorm_ = 0.0;
};

template <int N, int D>
void CatenaryInverseStatics::SolveFixed(const Pose& pose, CatenaryStaticsResult& out) const {
  Solver<N, D>(*this, pose, out).Run();
}

}  // namespace cdpm

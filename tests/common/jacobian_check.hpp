#pragma once
// One Jacobian check for every derivative test (as Ceres' gradient_checker.h, manif's tester):
// central differences with a step scaled per component, the worst entry reported with its row,
// column, both values and its relative error. Test-only; not part of the library.
//
//   const auto r = cdpm::testing::CheckJacobian(f, x, J_analytic, {.tolerance = 1e-6});
//   INFO(r);          // the worst entry, and both matrices when the check fails
//   CHECK(r.ok);
//
// f maps an Eigen::VectorXd (n) to an Eigen::VectorXd (m); J is m x n.
#include <algorithm>
#include <cmath>
#include <limits>
#include <ostream>

#include <Eigen/Core>

namespace cdpm::testing {

struct JacobianCheckOptions {
  /// Largest admissible relative error of an entry.
  double tolerance = 1e-6;
  /// Step of component k: relative_step * max(|x_k|, typical_size) (central differences: the
  /// truncation error ~ h^2, the rounding error ~ eps / h, balanced near h ~ 1e-5 relative).
  double relative_step = 1e-6;
  double typical_size = 1.0;
  /// Entries are compared relative to max(|numeric|, floor_fraction * the largest |numeric| of
  /// their row): entries far below their row's largest are checked in absolute terms (each row
  /// is one output, in its own unit).
  double floor_fraction = 1e-3;
};

struct JacobianCheckResult {
  bool ok = false;
  double worst_error = 0.0;         ///< largest relative error over the entries
  Eigen::Index row = -1, col = -1;  ///< where it is
  double analytic = 0.0, numeric = 0.0;
  Eigen::MatrixXd J_analytic, J_numeric;
};

inline std::ostream& operator<<(std::ostream& os, const JacobianCheckResult& r) {
  os << "Jacobian check " << (r.ok ? "passed" : "FAILED") << ": worst entry (" << r.row << ", " << r.col
     << ") analytic " << r.analytic << " numeric " << r.numeric << ", relative error " << r.worst_error;
  if (!r.ok) os << "\nanalytic\n" << r.J_analytic << "\nnumeric\n" << r.J_numeric;
  return os;
}

/// Central-difference Jacobian of f at x, step per component as in `opt`.
template <class F>
Eigen::MatrixXd NumericJacobian(F&& f, const Eigen::VectorXd& x, const JacobianCheckOptions& opt = {}) {
  const Eigen::VectorXd f0 = f(x);
  Eigen::MatrixXd J(f0.size(), x.size());
  for (Eigen::Index k = 0; k < x.size(); ++k) {
    const double h = opt.relative_step * std::max(std::abs(x(k)), opt.typical_size);
    Eigen::VectorXd xp = x, xm = x;
    xp(k) += h;
    xm(k) -= h;
    J.col(k) = (f(xp) - f(xm)) / (xp(k) - xm(k));  // the step as represented
  }
  return J;
}

/// Compares J with the central differences of f at x. An entry passes when
/// |analytic - numeric| <= tolerance * max(|numeric|, floor) + rounding, where rounding =
/// 16 eps max(|f_i(x + h)|, |f_i(x - h)|) / (2 h) is what the difference quotient of output i
/// cannot resolve (outputs far larger than their derivative times the step); the reported error
/// is the excess over that rounding, relative to the entry's scale.
template <class F>
JacobianCheckResult CheckJacobian(F&& f, const Eigen::VectorXd& x, const Eigen::MatrixXd& J,
                                  const JacobianCheckOptions& opt = {}) {
  JacobianCheckResult r;
  r.J_analytic = J;
  const Eigen::VectorXd f0 = f(x);
  r.J_numeric.resize(f0.size(), x.size());
  Eigen::MatrixXd rounding(f0.size(), x.size());
  for (Eigen::Index k = 0; k < x.size(); ++k) {
    const double h = opt.relative_step * std::max(std::abs(x(k)), opt.typical_size);
    Eigen::VectorXd xp = x, xm = x;
    xp(k) += h;
    xm(k) -= h;
    const Eigen::VectorXd fp = f(xp), fm = f(xm);
    const double step = xp(k) - xm(k);  // the step as represented
    r.J_numeric.col(k) = (fp - fm) / step;
    rounding.col(k) =
        16.0 * std::numeric_limits<double>::epsilon() * fp.cwiseAbs().cwiseMax(fm.cwiseAbs()) / step;
  }
  if (r.J_numeric.rows() != J.rows() || r.J_numeric.cols() != J.cols() || !J.allFinite() ||
      !r.J_numeric.allFinite()) {
    r.worst_error = INFINITY;
    return r;
  }
  for (Eigen::Index i = 0; i < J.rows(); ++i) {
    const double floor = opt.floor_fraction * r.J_numeric.row(i).cwiseAbs().maxCoeff();
    for (Eigen::Index j = 0; j < J.cols(); ++j) {
      const double a = J(i, j), n = r.J_numeric(i, j);
      const double scale = std::max(std::abs(n), floor);
      const double excess = std::max(0.0, std::abs(a - n) - rounding(i, j));
      const double e = scale > 0.0 ? excess / scale : excess;
      if (e > r.worst_error || r.row < 0) {
        r.worst_error = e;
        r.row = i;
        r.col = j;
        r.analytic = a;
        r.numeric = n;
      }
    }
  }
  r.ok = r.worst_error <= opt.tolerance;
  return r;
}

}  // namespace cdpm::testing

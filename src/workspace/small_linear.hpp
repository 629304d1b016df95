#pragma once
// Small dense solves of the workspace kernels (not public API).
#include <algorithm>
#include <cmath>

#include <Eigen/Cholesky>
#include <Eigen/Core>

namespace cdpm::internal {

// Solution of the symmetric positive definite D x D system M y = b: Cramer's rule for D = 3
// (the point mass, on every pose: a few times faster than a factorisation), LDLT otherwise.
// Returns false when M is singular to working precision.
// Inverse of a regular 3 x 3 matrix by its adjugate; false when singular to working precision.
inline bool Inverse3(const Eigen::Matrix3d& M, Eigen::Matrix3d& inv) {
  const double c00 = M(1, 1) * M(2, 2) - M(1, 2) * M(2, 1);
  const double c01 = M(1, 2) * M(2, 0) - M(1, 0) * M(2, 2);
  const double c02 = M(1, 0) * M(2, 1) - M(1, 1) * M(2, 0);
  const double det = M(0, 0) * c00 + M(0, 1) * c01 + M(0, 2) * c02;
  const double m = M.cwiseAbs().maxCoeff();
  if (!(std::abs(det) > 1e-14 * m * m * m)) return false;
  const double s = 1.0 / det;
  inv << c00 * s, (M(0, 2) * M(2, 1) - M(0, 1) * M(2, 2)) * s,
      (M(0, 1) * M(1, 2) - M(0, 2) * M(1, 1)) * s,                                                        //
      c01 * s, (M(0, 0) * M(2, 2) - M(0, 2) * M(2, 0)) * s, (M(0, 2) * M(1, 0) - M(0, 0) * M(1, 2)) * s,  //
      c02 * s, (M(0, 1) * M(2, 0) - M(0, 0) * M(2, 1)) * s, (M(0, 0) * M(1, 1) - M(0, 1) * M(1, 0)) * s;
  return inv.allFinite();
}

template <int D>
bool SolveNormal(const Eigen::Matrix<double, D, D>& M, const Eigen::Matrix<double, D, 1>& b,
                 Eigen::Matrix<double, D, 1>& y) {
  if constexpr (D == 3) {
    Eigen::Matrix3d inv;
    if (!Inverse3(M, inv)) return false;
    y = inv * b;
  } else {
    const Eigen::LDLT<Eigen::Matrix<double, D, D>> ldlt(M);
    if (ldlt.info() != Eigen::Success) return false;
    y = ldlt.solve(b);
  }
  return y.allFinite();
}

// Smallest eigenvalue of a symmetric 3 x 3 matrix: Newton's method on the characteristic
// polynomial p(x) = det(A - x I) from a lower bound. Left of the smallest root p is
// positive, decreasing and convex (p'' > 0 below the mean eigenvalue), so the iterates rise
// monotonically to it, quadratically near it; p is evaluated from its coefficients, which
// costs ~1e-16 of the largest eigenvalue. No transcendental functions (the hot path of the
// straight-cable sweeps).
inline double SmallestEigenvalueSym3(const Eigen::Matrix3d& A) {
  const double a = A(0, 0), b = A(1, 1), c = A(2, 2), d = A(0, 1), e = A(1, 2), f = A(0, 2);
  const double c2 = a + b + c;
  const double c1 = a * b + b * c + a * c - d * d - e * e - f * f;
  const double c0 = a * (b * c - e * e) - d * (d * c - e * f) + f * (d * e - b * f);
  // Start: for a positive definite A (all coefficients positive: the real roots are then all
  // positive) c0 / c1 = l1 / (1 + l1 / l2 + l1 / l3) <= l1, usually close to it; otherwise
  // Gershgorin's bound.
  double x = (c0 > 0.0 && c1 > 0.0 && c2 > 0.0)
                 ? c0 / c1
                 : std::min({a - std::abs(d) - std::abs(f), b - std::abs(d) - std::abs(e),
                             c - std::abs(e) - std::abs(f)});
  const double scale = std::abs(a) + std::abs(b) + std::abs(c) + std::abs(d) + std::abs(e) + std::abs(f);
  for (int it = 0; it < 100; ++it) {
    const double p = ((-x + c2) * x - c1) * x + c0;  // det(A - x I)
    const double dp = (-3.0 * x + 2.0 * c2) * x - c1;
    if (!(dp < 0.0) || !(p > 0.0)) break;  // at the root to rounding
    // Newton's step: Halley's takes fewer iterations but its longer dependent chain makes it
    // slower (measured: docs/benchmarks.md, "Code history").
    const double step = -p / dp;
    x += step;
    if (step <= 1e-15 * scale) break;
  }
  return x;
}

}  // namespace cdpm::internal

#include "cdpm/statics/tension_distribution.hpp"

#include <cmath>

#include <Eigen/QR>

namespace cdpm {

const char* ToString(DistributionMethod m) {
  switch (m) {
    case DistributionMethod::kAuto:
      return "auto";
    case DistributionMethod::kLeastNorm:
      return "least_norm";
    case DistributionMethod::kBounded:
      return "bounded";
  }
  return "?";
}

namespace {

void Verdict(const Eigen::MatrixXd& A, const Eigen::VectorXd& F, double t_min, double t_max,
             TensionDistribution& out) {
  out.residual = (A * out.tensions - F).norm() / std::max(F.norm(), 1.0);
  out.violating.clear();
  for (int j = 0; j < out.tensions.size(); ++j) {
    if (!(out.tensions(j) > t_min) || out.tensions(j) > t_max) out.violating.push_back(j);
  }
  const bool balanced = out.residual <= 1e-9;
  out.feasible = balanced && out.violating.empty();
  if (!balanced) {
    out.message = "the cables cannot balance the wrench (residual " + std::to_string(out.residual) + ")";
  } else if (!out.violating.empty()) {
    out.message = "tension out of bounds in cable(s)";
    for (int j : out.violating) out.message += " " + std::to_string(j + 1);
  }
}

}  // namespace

TensionDistribution DistributeTensions(const Eigen::MatrixXd& A, const Eigen::VectorXd& F,
                                       DistributionMethod method, double t_min, double t_max) {
  TensionDistribution out;
  const Eigen::Index n = A.cols();
  if (method != DistributionMethod::kBounded) {
    // Least 2-norm solution (for a square, regular A it is the determined solution).
    out.tensions = A.completeOrthogonalDecomposition().solve(F);
    Verdict(A, F, t_min, t_max, out);
    return out;
  }
  // Improved closed-form method (Pott 2009): start from the mid tension, correct by the
  // least-norm solution; clamp the worst violator at its bound and repeat with the others.
  const double t_mid = std::isfinite(t_max) ? 0.5 * (t_min + t_max) : t_min + 1.0;
  std::vector<bool> fixed(n, false);
  out.tensions = Eigen::VectorXd::Constant(n, t_mid);
  for (Eigen::Index round = 0; round <= n; ++round) {
    std::vector<Eigen::Index> free_idx;
    Eigen::VectorXd F_free = F;
    for (Eigen::Index j = 0; j < n; ++j) {
      if (fixed[j])
        F_free -= A.col(j) * out.tensions(j);
      else
        free_idx.push_back(j);
    }
    if (free_idx.empty()) break;
    Eigen::MatrixXd Af(A.rows(), static_cast<Eigen::Index>(free_idx.size()));
    for (size_t k = 0; k < free_idx.size(); ++k) Af.col(static_cast<Eigen::Index>(k)) = A.col(free_idx[k]);
    const Eigen::VectorXd mid = Eigen::VectorXd::Constant(Af.cols(), t_mid);
    const Eigen::VectorXd tf = mid + Af.completeOrthogonalDecomposition().solve(F_free - Af * mid);
    Eigen::Index worst = -1;
    double worst_violation = 0.0;
    for (size_t k = 0; k < free_idx.size(); ++k) {
      const double t = tf(static_cast<Eigen::Index>(k));
      out.tensions(free_idx[k]) = t;
      const double v = std::max(t_min - t, t - t_max);
      if (v > worst_violation) {
        worst_violation = v;
        worst = static_cast<Eigen::Index>(k);
      }
    }
    if (worst < 0) break;
    const Eigen::Index j = free_idx[worst];
    out.tensions(j) = std::clamp(out.tensions(j), t_min, t_max);
    fixed[j] = true;
  }
  Verdict(A, F, t_min - 1e-12 * std::max(1.0, std::abs(t_min)), t_max, out);
  return out;
}

}  // namespace cdpm

#pragma once
/// @file
/// Tension distribution: cable tensions tau >= 0 with A tau = F, where the columns of the
/// structure matrix A (dof x n) are the unit wrenches of the cables (Yao Eq. 12, Du Eqs. 26-27).

#include <limits>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace cdpm {

enum class DistributionMethod {
  kAuto,       ///< determined solve when n == rank, else least 2-norm
  kLeastNorm,  ///< tau = A^+ F, the least 2-norm solution (Yao Eq. 14)
  kBounded,    ///< closest to the mid tension within [t_min, t_max] (improved closed-form method)
};
const char* ToString(DistributionMethod m);

struct TensionDistribution {
  bool feasible = false;       ///< A tau = F holds and every tension is within the bounds
  Eigen::VectorXd tensions;    ///< N, one per cable
  std::vector<int> violating;  ///< cables (0-based) at or below t_min, or above t_max
  double residual = 0.0;       ///< |A tau - F| / max(|F|, 1)
  std::string message;         ///< why infeasible, or empty
};

/// @param A  dof x n structure matrix.   @param F  required wrench (dof).
/// @param t_min, t_max  tension bounds (N); kAuto and kLeastNorm only check them.
TensionDistribution DistributeTensions(const Eigen::MatrixXd& A, const Eigen::VectorXd& F,
                                       DistributionMethod method, double t_min = 0.0,
                                       double t_max = std::numeric_limits<double>::infinity());

}  // namespace cdpm

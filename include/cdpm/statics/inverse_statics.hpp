#pragma once
/// @file
/// Inverse statics (pose -> commanded unstretched lengths and cable end forces) and forward
/// statics (lengths -> equilibrium pose), with the static model of static_model.hpp.

#include <string>
#include <vector>

#include <Eigen/Core>

#include "cdpm/cables/cable_span.hpp"
#include "cdpm/geometry/pose.hpp"
#include "cdpm/model/case.hpp"
#include "cdpm/statics/static_model.hpp"
#include "cdpm/statics/tension_distribution.hpp"

namespace cdpm {

enum class StaticsStatus {
  kOk,
  kInfeasible,     ///< no equilibrium with every cable in tension (see `slack`)
  kNoConvergence,  ///< the nonlinear solver failed (see `message`)
  kCableFailure,   ///< a cable model could not be solved at some iterate
  kOverStrained,   ///< a cable's strain exceeds its limit (cables/strain_limit.hpp): no solution
};
const char* ToString(StaticsStatus s);

struct InverseStaticsOptions {
  DistributionMethod method = DistributionMethod::kAuto;
  double t_min = 0.0;  ///< N, every tension must exceed it
  double t_max = std::numeric_limits<double>::infinity();
};

struct StaticsResult {
  StaticsStatus status = StaticsStatus::kNoConvergence;
  std::string message;
  Pose pose;                          ///< the pose (given, or found by forward statics)
  Eigen::VectorXd lengths;            ///< m, commanded unstretched free lengths
  std::vector<CableSolution> cables;  ///< each cable at the solution
  Eigen::VectorXd tensions_straight;  ///< N, tension distribution of the straight model
  std::vector<int> slack;             ///< 0-based cables that are slack or below t_min
  std::vector<int> over_strained;     ///< 0-based cables beyond their StrainLimit (kOverStrained)
  long iterations = 0;
  bool ok() const { return status == StaticsStatus::kOk; }
};

/// Pose -> lengths. Straight cables: the tension distribution of the structure matrix, then
/// L = chord / (1 + tau / EA) (minus the extra-length feed). Sagging cables: Newton (KINSOL)
/// on the lengths so that the cable end forces balance the load; with redundant cables the
/// attachment tensions are the least 2-norm solution for their own directions (Yao Eq. 14 made
/// self-consistent with the sag). Infeasible poses are a result: status kInfeasible, `slack`;
/// a cable strained beyond StrainLimit is kOverStrained; a non-finite length, tension or
/// cable stiffness (overflow) is kNoConvergence, never kOk.
StaticsResult SolveInverseStatics(const Case& c, const StaticSettings& s, const Pose& pose,
                                  const InverseStaticsOptions& opt = {});

/// Lengths -> equilibrium pose from a first guess (KINSOL, analytic stiffness Jacobian; the
/// orientation is iterated as a rotation vector about the guess, so no Euler singularity).
StaticsResult SolveForwardStatics(const Case& c, const StaticSettings& s, const Eigen::VectorXd& lengths,
                                  const Pose& guess);

}  // namespace cdpm

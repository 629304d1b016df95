#pragma once
/// @file
/// Inverse statics with elastic catenaries for the workspace sweeps: the same equations and
/// the same solution as cdpm::SolveInverseStatics (cdpm/statics/inverse_statics.hpp) for a
/// catenary (or any sagging) static model, but allocation-free and without KINSOL, for up to
/// kMaxWorkspaceCables cables. The unknowns are the commanded lengths L and, with redundant
/// cables (n > dof), multipliers lambda with tau = A_B^T lambda: the attachment tensions are
/// the least 2-norm distribution for their own sagging directions A_B (Yao Eq. 14 made
/// self-consistent with the sag). Newton's method with the exact Jacobian (the cables' dF/dL),
/// a backtracking line search, and every cable solved by cdpm::SolveCatenary warm-started from
/// the previous Newton iterate, moved by its own length sensitivity.
///
/// The start is the straight-cable least-norm distribution for the load plus half of each
/// cable's weight at its attachment (the end force of a shallow catenary is the chord tension
/// less half its weight), with L from the straight elastic length and the small-sag arc excess.

#include <array>

#include <Eigen/Core>

#include "cdpm/cables/cable_span.hpp"
#include "cdpm/geometry/pose.hpp"
#include "cdpm/model/case.hpp"
#include "cdpm/statics/inverse_statics.hpp"
#include "cdpm/statics/static_model.hpp"

namespace cdpm {

/// Largest number of cables cdpm_workspace evaluates (fixed-size working storage).
inline constexpr int kMaxWorkspaceCables = 12;

/// Vector of per-cable values in fixed storage.
using CableVector = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxWorkspaceCables, 1>;

struct CatenaryStaticsResult {
  /// kOk; kInfeasible (the straight-cable start already needs a tension <= 0, or Newton
  /// failed next to such a pose: no sag-consistent least-norm distribution); kNoConvergence;
  /// kCableFailure (a cable model failed at the start).
  StaticsStatus status = StaticsStatus::kNoConvergence;
  int iterations = 0;                ///< Newton iterations
  double residual = 0.0;             ///< max |scaled residual| at the end
  double start_tension_ratio = 0.0;  ///< min/max tension of the straight start (<= 0: slack)
  CableVector lengths;               ///< m, commanded unstretched free lengths
  std::array<CableSolution, kMaxWorkspaceCables> cables;  ///< first n used
  /// Working storage of Solve (the line search's trial solutions): a result reused from pose
  /// to pose keeps Solve from initialising it again.
  std::array<CableSolution, kMaxWorkspaceCables> work;
};

class CatenaryInverseStatics {
 public:
  /// @param s  the static model (cable_model must not be kStraight); its weight factors,
  ///   extra lengths and external wrench are used.
  /// @throws cdpm::Error for more than kMaxWorkspaceCables cables.
  CatenaryInverseStatics(const Case& c, const StaticSettings& s);

  /// Solves at `pose` into `out` (no heap allocation; reuse `out` across poses to save
  /// initialising its storage). Thread-safe (const).
  void Solve(const Pose& pose, CatenaryStaticsResult& out) const;

  int num_cables() const { return n_; }
  int dof() const { return dof_; }

 private:
  template <int N, int D>
  void SolveFixed(const Pose& pose, CatenaryStaticsResult& out) const;  // N cables, D dof
  template <int N, int D>
  class Solver;  // one solve in named steps (catenary_statics.cpp)
  // The load at a pose: the weight's moment about the origin turns with the body (end_effector.com).
  Vector6d LoadAt(const Pose& pose) const {
    Vector6d w = load_;
    w.tail<3>() += (pose.R_WB * com_B_).cross(weight_W_);
    return w;
  }

  int n_ = 0, dof_ = 3;
  CableModel model_ = CableModel::kCatenary;
  std::array<Eigen::Vector3d, kMaxWorkspaceCables> anchor_W_{}, attachment_B_{};
  std::array<double, kMaxWorkspaceCables> EA_{}, w_{}, extra_{};
  Eigen::Vector3d up_ = Eigen::Vector3d::UnitZ();
  Vector6d load_ = Vector6d::Zero();  // without the weight's moment (LoadAt adds it)
  Eigen::Vector3d com_B_ = Eigen::Vector3d::Zero(), weight_W_ = Eigen::Vector3d::Zero();  // m, N
  bool point_mass_ = true;
};

}  // namespace cdpm

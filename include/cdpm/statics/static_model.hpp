#pragma once
/// @file
/// The static model a case asks for, and the cable forces on the end-effector at a pose.
/// The case's `effects` choose it (formats.md section 2): `cable_sag.weight_factor` (0 =
/// straight elastic cables, 1 = elastic catenaries with the full weight, continuous in
/// between), `geometric_stiffness.factor`, `extra_length.length` and `external_wrench`; an
/// app's `--cable-model` overrides the cable part.

#include <optional>
#include <vector>

#include <Eigen/Core>

#include "cdpm/cables/cable_span.hpp"
#include "cdpm/geometry/pose.hpp"
#include "cdpm/model/case.hpp"

namespace cdpm {

struct StaticSettings {
  CableModel cable_model = CableModel::kStraight;
  std::vector<double> weight_factor;  ///< per cable, fraction of rho |g| carried (0..1)
  std::vector<double> extra_length;   ///< per cable, m (extra_length effect)
  double geometric_factor = 0.0;      ///< fraction of the geometric stiffness included
  Eigen::Vector3d external_force = Eigen::Vector3d::Zero();   ///< N, world, at the body-frame origin
  Eigen::Vector3d external_torque = Eigen::Vector3d::Zero();  ///< N m, world
};

/// Settings from the case's effects; `cable_model` overrides the cable part (straight:
/// weight factor 0; parabolic/catenary: the case's factor if it lists cable_sag, else 1).
StaticSettings StaticSettingsFromCase(const Case& c, std::optional<CableModel> cable_model = std::nullopt);

/// The span of cable j at a pose for a given commanded unstretched length.
CableSpan MakeSpan(const Case& c, const StaticSettings& s, const Pose& pose, int j, double L);

/// World position of cable j's attachment at a pose (the position itself for a point mass).
Eigen::Vector3d AttachmentWorld(const Case& c, const Pose& pose, int j);

/// Gravity plus the external wrench on the end-effector at a pose, [force; moment about the
/// body-frame origin], world axes (first dof() entries used). The weight m g acts at the centre
/// of mass (end_effector.com), so its moment is (R com_B) x m g; the external wrench acts at the
/// origin.
Vector6d LoadWrench(const Case& c, const StaticSettings& s, const Pose& pose);

/// The weight's moment about the body-frame origin at orientation R: (R com_B) x m g (zero for
/// a point mass or com_B = 0).
Eigen::Vector3d WeightMoment(const Case& c, const Eigen::Matrix3d& R_WB);

/// Structure matrix of straight cables at a pose (dof x n): column j = [u_j; r_j x u_j],
/// u_j the unit vector from the attachment toward the anchor, r_j = R d_j (Yao Eq. 12).
Eigen::MatrixXd StructureMatrix(const Case& c, const Pose& pose);

/// The cables at a pose with given lengths: solutions and the total cable wrench on the body.
struct CableWrench {
  std::vector<CableSolution> cables;
  Vector6d wrench = Vector6d::Zero();  ///< [force; moment about the body-frame origin], world
  bool ok = true;                      ///< every cable solve succeeded
  int failed_cable = -1;               ///< first cable whose solve failed
};
CableWrench CalcCableWrench(const Case& c, const StaticSettings& s, const Pose& pose,
                            const Eigen::VectorXd& lengths,
                            const std::vector<CatenaryGuess>* guesses = nullptr);

}  // namespace cdpm

#pragma once
/// @file
/// Poses of the end-effector: position of the body frame's origin (the tracked frame; the
/// centroid unless end_effector.com moves the centre of mass) and orientation.
/// Orientation is stored as a rotation matrix (no gimbal lock); X-Y-Z Euler angles
/// (alpha, beta, gamma) are used only at input and output, with
/// T = Rx(alpha) Ry(beta) Rz(gamma) as in Du et al. Eq. 30.

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace cdpm {

using Vector6d = Eigen::Matrix<double, 6, 1>;
using Matrix6d = Eigen::Matrix<double, 6, 6>;

/// Skew-symmetric matrix [v x], so that Skew(a) * b = a.cross(b).
inline Eigen::Matrix3d Skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0.0, -v.z(), v.y(), v.z(), 0.0, -v.x(), -v.y(), v.x(), 0.0;
  return m;
}

/// Rotation matrix of X-Y-Z Euler angles (rad): Rx(alpha) Ry(beta) Rz(gamma) (Du Eq. 30).
Eigen::Matrix3d RotationFromEulerXYZ(const Eigen::Vector3d& alpha_beta_gamma);

/// X-Y-Z Euler angles of a rotation matrix, alpha, gamma in (-pi, pi], beta in [-pi/2, pi/2].
/// At beta = +-pi/2 (gimbal lock) gamma is set to zero and alpha carries the rotation.
Eigen::Vector3d EulerXYZFromRotation(const Eigen::Matrix3d& R);

/// Rotation matrix of a rotation vector (axis * angle, rad), the exponential map.
Eigen::Matrix3d ExpSO3(const Eigen::Vector3d& theta);

/// Rotation vector of a rotation matrix, the logarithm map (angle in [0, pi]).
Eigen::Vector3d LogSO3(const Eigen::Matrix3d& R);

/// Left Jacobian of SO(3): Exp(theta + d) ~= Exp(J_l(theta) d) Exp(theta) for small d.
Eigen::Matrix3d LeftJacobianSO3(const Eigen::Vector3d& theta);

/// Pose of the end-effector's body frame: origin position p_W (m) and rotation R_WB.
struct Pose {
  Eigen::Vector3d p_W = Eigen::Vector3d::Zero();
  Eigen::Matrix3d R_WB = Eigen::Matrix3d::Identity();

  /// From [x, y, z, alpha, beta, gamma] (m, rad, X-Y-Z Euler angles).
  static Pose FromVector(const Vector6d& q);
  /// From a position only (point-mass end-effector).
  static Pose FromPosition(const Eigen::Vector3d& p) { return Pose{p, Eigen::Matrix3d::Identity()}; }
  /// [x, y, z, alpha, beta, gamma].
  Vector6d ToVector() const;

  /// World position of a body-frame point: p_W + R_WB d_B (Du Eq. 29).
  Eigen::Vector3d Transform(const Eigen::Vector3d& d_B) const { return p_W + R_WB * d_B; }

  /// The pose moved by a world-frame twist increment [dp; dtheta]: p + dp, Exp(dtheta) R.
  Pose Perturbed(const Vector6d& delta_W) const;
};

}  // namespace cdpm

#pragma once
/// @file
/// Quadratic aerodynamic drag of the aero_drag effect (formats.md section 2): on cable elements
/// the normal-flow drag of a cylinder, on the end-effector a per-axis drag area. With the
/// derivatives the implicit integrators' Jacobian uses (checked against finite differences in
/// tests/cables/drag_test.cpp).

#include <Eigen/Core>

namespace cdpm {

/// N/m: drag per unit length of a cylinder of diameter d (m), drag coefficient cd, in air of
/// density rho_air (kg/m^3) flowing at u (m/s, relative to the cable) normal to its unit axis t:
/// f = 1/2 rho_air cd d |u_n| u_n with u_n = (I - t t^T) u.
inline Eigen::Vector3d NormalDrag(double rho_air, double cd, double d, const Eigen::Vector3d& u,
                                  const Eigen::Vector3d& t) {
  const Eigen::Vector3d un = u - u.dot(t) * t;
  return 0.5 * rho_air * cd * d * un.norm() * un;
}

/// d f / d u of NormalDrag (N s/m^2), 3 x 3: k (|u_n| I + u_n u_n^T / |u_n|)(I - t t^T),
/// k = 1/2 rho_air cd d; zero at u_n = 0. A node's velocity v enters as u = wind - v (-this).
inline Eigen::Matrix3d NormalDragJacobianFlow(double rho_air, double cd, double d, const Eigen::Vector3d& u,
                                              const Eigen::Vector3d& t) {
  const Eigen::Matrix3d P = Eigen::Matrix3d::Identity() - t * t.transpose();
  const Eigen::Vector3d un = P * u;
  const double unn = un.norm();
  if (!(unn > 0.0)) return Eigen::Matrix3d::Zero();
  const double k = 0.5 * rho_air * cd * d;
  return k * (unn * Eigen::Matrix3d::Identity() + un * un.transpose() / unn) * P;
}

/// d f / d t of NormalDrag (N/m per unit of t), 3 x 3, t varied as a free vector (the caller
/// chains it with the derivative of its unit tangent): d u_n / d t = -(t . u) I - t u^T.
inline Eigen::Matrix3d NormalDragJacobianAxis(double rho_air, double cd, double d, const Eigen::Vector3d& u,
                                              const Eigen::Vector3d& t) {
  const Eigen::Vector3d un = u - u.dot(t) * t;
  const double unn = un.norm();
  if (!(unn > 0.0)) return Eigen::Matrix3d::Zero();
  const double k = 0.5 * rho_air * cd * d;
  const Eigen::Matrix3d dun_dt = -u.dot(t) * Eigen::Matrix3d::Identity() - t * u.transpose();
  return k * (unn * Eigen::Matrix3d::Identity() + un * un.transpose() / unn) * dun_dt;
}

/// N: drag on the end-effector, per world axis: F = 1/2 rho_air CdA (.) |u| (.) u, u the wind
/// relative to the body (m/s), CdA the drag areas (m^2) along x, y, z.
inline Eigen::Vector3d BodyDrag(double rho_air, const Eigen::Vector3d& cda, const Eigen::Vector3d& u) {
  return 0.5 * rho_air * cda.cwiseProduct(u.cwiseAbs().cwiseProduct(u));
}

/// d F / d u of BodyDrag (N s/m), diagonal: rho_air CdA (.) |u|.
inline Eigen::Matrix3d BodyDragJacobianFlow(double rho_air, const Eigen::Vector3d& cda,
                                            const Eigen::Vector3d& u) {
  return (rho_air * cda.cwiseProduct(u.cwiseAbs())).asDiagonal();
}

}  // namespace cdpm

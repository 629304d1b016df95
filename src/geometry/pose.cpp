#include "cdpm/geometry/pose.hpp"

#include <algorithm>
#include <cmath>

namespace cdpm {

Eigen::Matrix3d RotationFromEulerXYZ(const Eigen::Vector3d& abg) {
  return (Eigen::AngleAxisd(abg.x(), Eigen::Vector3d::UnitX()) *
          Eigen::AngleAxisd(abg.y(), Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(abg.z(), Eigen::Vector3d::UnitZ()))
      .toRotationMatrix();
}

Eigen::Vector3d EulerXYZFromRotation(const Eigen::Matrix3d& R) {
  // R = Rx(a) Ry(b) Rz(c): R(0,2) = sin b, R(1,2) = -sin a cos b, R(2,2) = cos a cos b,
  // R(0,0) = cos b cos c, R(0,1) = -cos b sin c.
  const double sb = std::clamp(R(0, 2), -1.0, 1.0);
  const double cb = std::hypot(R(0, 0), R(0, 1));
  double a, b, c;
  b = std::atan2(sb, cb);
  if (cb > 1e-12) {
    a = std::atan2(-R(1, 2), R(2, 2));
    c = std::atan2(-R(0, 1), R(0, 0));
  } else {
    // Gimbal lock: only a +- c is defined; put it all in alpha.
    c = 0.0;
    a = std::atan2(R(2, 1), R(1, 1));
  }
  return {a, b, c};
}

Eigen::Matrix3d ExpSO3(const Eigen::Vector3d& theta) {
  const double angle = theta.norm();
  if (angle < 1e-300) return Eigen::Matrix3d::Identity() + Skew(theta);
  return Eigen::AngleAxisd(angle, theta / angle).toRotationMatrix();
}

Eigen::Vector3d LogSO3(const Eigen::Matrix3d& R) {
  const Eigen::AngleAxisd aa(R);
  return aa.angle() * aa.axis();
}

Eigen::Matrix3d LeftJacobianSO3(const Eigen::Vector3d& theta) {
  const double t = theta.norm();
  const Eigen::Matrix3d K = Skew(theta);
  double a, b;  // J = I + a K + b K^2
  if (t < 1e-4) {
    const double t2 = t * t;
    a = 0.5 - t2 / 24.0;
    b = 1.0 / 6.0 - t2 / 120.0;
  } else {
    a = (1.0 - std::cos(t)) / (t * t);
    b = (t - std::sin(t)) / (t * t * t);
  }
  return Eigen::Matrix3d::Identity() + a * K + b * K * K;
}

Pose Pose::FromVector(const Vector6d& q) { return Pose{q.head<3>(), RotationFromEulerXYZ(q.tail<3>())}; }

Vector6d Pose::ToVector() const {
  Vector6d q;
  q << p_W, EulerXYZFromRotation(R_WB);
  return q;
}

Pose Pose::Perturbed(const Vector6d& delta_W) const {
  return Pose{p_W + delta_W.head<3>(), ExpSO3(delta_W.tail<3>()) * R_WB};
}

}  // namespace cdpm

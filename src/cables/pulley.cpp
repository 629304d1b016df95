#include "cdpm/cables/pulley.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/Geometry>

namespace cdpm {
namespace {

// Unit vector of the part of v normal to the unit vector a; any normal if v is along a.
Eigen::Vector3d NormalPart(const Eigen::Vector3d& v, const Eigen::Vector3d& a) {
  Eigen::Vector3d n = v - v.dot(a) * a;
  if (n.norm() < 1e-12 * std::max(1.0, v.norm())) n = a.unitOrthogonal();
  return n.normalized();
}

}  // namespace

PulleyGeometry::PulleyGeometry(double radius, const Eigen::Vector3d& anchor, const Eigen::Vector3d& e_ref,
                               const Eigen::Vector3d& inflow, bool swivel)
    : r_(radius), swivel_(swivel), a_(inflow.normalized()) {
  const Eigen::Vector3d e = e_ref.normalized();
  // In the wheel's plane: n points from the entry side across the wheel towards the span; the
  // centre lies on the concave side of the cable at the exit, normal to e (towards -a).
  n_ref_ = NormalPart(e, a_);
  const Eigen::Vector3d m = NormalPart(-a_, e);
  C_ref_ = anchor + r_ * m;
  A_ = C_ref_ - r_ * n_ref_;
  wrap_ref_ = 0.0;
  wrap_ref_ = ExitToward(anchor + 10.0 * std::max(r_, 1.0) * e).wrap;
}

PulleyGeometry::Exit PulleyGeometry::ExitToward(const Eigen::Vector3d& B) const {
  Exit out;
  // The wheel's plane: centre C, in-plane axes n (across the wheel) and a (inflow).
  Eigen::Vector3d n = n_ref_, C = C_ref_;
  if (swivel_) {
    n = NormalPart(B - A_, a_);
    C = A_ + r_ * n;
  }
  const Eigen::Vector3d D = B - C;
  const double dx = D.dot(n), dy = D.dot(a_);
  // Points on the wheel: P(beta) = C + r (-cos beta n + sin beta a), beta = 0 at the entry,
  // travel direction (sin beta, cos beta). The span B - P(beta) is along the tangent: in the
  // frame (u, t) = ((-cos, sin), (sin, cos)) D = r u + s t, s = sqrt(d^2 - r^2).
  const double d2 = dx * dx + dy * dy;
  out.outside = d2 > r_ * r_;
  const double s = std::sqrt(std::max(d2 - r_ * r_, 0.0));
  double beta = M_PI - std::atan2(s, r_) - std::atan2(dy, dx);
  beta = std::fmod(beta, 2.0 * M_PI);
  if (beta < 0.0) beta += 2.0 * M_PI;
  out.wrap = beta;
  out.T = C + r_ * (-std::cos(beta) * n + std::sin(beta) * a_);
  return out;
}

}  // namespace cdpm

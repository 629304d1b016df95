// Poses and rotations (geometry/pose.hpp): the derivatives that the statics' stiffness and
// forward statics build on, against central differences.
#include <cmath>
#include <vector>

#include <catch2/catch.hpp>

#include "cdpm/geometry/pose.hpp"
#include "common/jacobian_check.hpp"

using namespace cdpm;
using cdpm::testing::CheckJacobian;

namespace {

const std::vector<Eigen::Vector3d> kRotations = {
    Eigen::Vector3d(0.3, -0.2, 0.5),     // moderate
    Eigen::Vector3d(1e-9, -2e-9, 3e-9),  // near the identity (series branch)
    Eigen::Vector3d(2.0, 1.5, -1.0),     // 2.7 rad, near pi
};

}  // namespace

TEST_CASE("geometry: a body point moves with the twist as [I, -[R d x]]", "[geometry]") {
  const Pose pose = Pose::FromVector((Vector6d() << 1.0, 1.0, 15.0, 0.0816, -0.0813, 3.108).finished());
  const Eigen::Vector3d d_B(-0.007, -0.206, 0.406);
  auto point = [&](const Eigen::VectorXd& twist) {
    return Eigen::VectorXd(pose.Perturbed(twist).Transform(d_B));
  };
  Eigen::MatrixXd J(3, 6);
  J << Eigen::Matrix3d::Identity(), -Skew(pose.R_WB * d_B);
  const auto r = CheckJacobian(point, Eigen::VectorXd::Zero(6), J, {.tolerance = 1e-7});
  INFO(r);
  CHECK(r.ok);
}

TEST_CASE("geometry: Exp(theta) x moves as -[Exp(theta) x x] J_l(theta)", "[geometry]") {
  const Eigen::Vector3d x(0.4, -1.1, 2.0);
  for (const Eigen::Vector3d& theta : kRotations) {
    INFO("theta " << theta.transpose());
    auto rotate = [&](const Eigen::VectorXd& th) { return Eigen::VectorXd(ExpSO3(th) * x); };
    const Eigen::Matrix3d J = -Skew(ExpSO3(theta) * x) * LeftJacobianSO3(theta);
    const auto r = CheckJacobian(rotate, theta, J, {.tolerance = 1e-7});
    INFO(r);
    CHECK(r.ok);
  }
}

TEST_CASE("geometry: the left Jacobian is d Log(Exp(theta + d) Exp(theta)^T) / d d", "[geometry]") {
  for (const Eigen::Vector3d& theta : kRotations) {
    INFO("theta " << theta.transpose());
    const Eigen::Matrix3d R0t = ExpSO3(theta).transpose();
    auto increment = [&](const Eigen::VectorXd& th) { return Eigen::VectorXd(LogSO3(ExpSO3(th) * R0t)); };
    const auto r = CheckJacobian(increment, theta, LeftJacobianSO3(theta), {.tolerance = 1e-7});
    INFO(r);
    CHECK(r.ok);
  }
  // Exp and Log are inverse, and the Euler angles round-trip (Du Eq. 30).
  for (const Eigen::Vector3d& theta : kRotations) CHECK((LogSO3(ExpSO3(theta)) - theta).norm() < 1e-12);
  const Eigen::Vector3d abg(0.0816, -0.0813, 3.108);
  CHECK((EulerXYZFromRotation(RotationFromEulerXYZ(abg)) - abg).norm() < 1e-12);
}

// Aerodynamic drag of the aero_drag effect (cables/drag.hpp): closed forms, and the derivatives
// the dynamics' Jacobian uses against central differences.
#include <cmath>

#include <catch2/catch.hpp>

#include <Eigen/Geometry>

#include "cdpm/cables/drag.hpp"
#include "common/jacobian_check.hpp"

using cdpm::testing::CheckJacobian;

namespace {
constexpr double kRho = 1.2, kCd = 1.2, kD = 0.006;  // air, a 6 mm cable
}

TEST_CASE("cable drag: only the flow normal to the cable, 1/2 rho cd d |u_n| u_n", "[cables]") {
  const Eigen::Vector3d t = Eigen::Vector3d(1.0, 2.0, -0.5).normalized();
  const Eigen::Vector3d n = t.unitOrthogonal();
  const double k = 0.5 * kRho * kCd * kD;
  CHECK((cdpm::NormalDrag(kRho, kCd, kD, 7.0 * n, t) - k * 49.0 * n).norm() < 1e-15);
  CHECK(cdpm::NormalDrag(kRho, kCd, kD, 7.0 * t, t).norm() < 1e-15);
  CHECK((cdpm::NormalDrag(kRho, kCd, kD, 3.0 * n + 5.0 * t, t) - k * 9.0 * n).norm() < 1e-15);
  CHECK(cdpm::NormalDragJacobianFlow(kRho, kCd, kD, 2.0 * t, t).isZero());  // no normal flow
}

TEST_CASE("cable drag: derivatives with respect to the flow (node velocity) and the axis", "[cables]") {
  const Eigen::Vector3d t = Eigen::Vector3d(0.3, -0.2, 0.93).normalized();
  for (const Eigen::Vector3d& u : {Eigen::Vector3d(4.0, 1.0, -2.0), Eigen::Vector3d(-0.01, 0.02, 0.005),
                                   Eigen::Vector3d(30.0, -25.0, 3.0)}) {
    INFO("u = " << u.transpose());
    auto of_u = [&](const Eigen::VectorXd& x) {
      return Eigen::VectorXd(cdpm::NormalDrag(kRho, kCd, kD, x, t));
    };
    const auto flow =
        CheckJacobian(of_u, u, cdpm::NormalDragJacobianFlow(kRho, kCd, kD, u, t), {.tolerance = 1e-7});
    INFO(flow);
    CHECK(flow.ok);
    // A node's velocity enters as u = wind - v: d f / d v = -d f / d u.
    const Eigen::Vector3d wind(5.0, 0.0, 0.0);
    auto of_v = [&](const Eigen::VectorXd& v) {
      return Eigen::VectorXd(cdpm::NormalDrag(kRho, kCd, kD, wind - Eigen::Vector3d(v), t));
    };
    const Eigen::Vector3d v = wind - u;
    const auto vel =
        CheckJacobian(of_v, v, -cdpm::NormalDragJacobianFlow(kRho, kCd, kD, u, t), {.tolerance = 1e-7});
    INFO(vel);
    CHECK(vel.ok);
    auto of_t = [&](const Eigen::VectorXd& x) {
      return Eigen::VectorXd(cdpm::NormalDrag(kRho, kCd, kD, u, x));
    };
    const auto axis =
        CheckJacobian(of_t, t, cdpm::NormalDragJacobianAxis(kRho, kCd, kD, u, t), {.tolerance = 1e-7});
    INFO(axis);
    CHECK(axis.ok);
  }
}

TEST_CASE("body drag: per-axis 1/2 rho CdA |u| u and its derivative", "[cables]") {
  const Eigen::Vector3d cda(0.5, 0.8, 1.1);
  const Eigen::Vector3d u(3.0, -2.0, 0.7);
  const Eigen::Vector3d F = cdpm::BodyDrag(kRho, cda, u);
  CHECK(F.x() == Approx(0.5 * kRho * 0.5 * 9.0));
  CHECK(F.y() == Approx(-0.5 * kRho * 0.8 * 4.0));
  auto of_u = [&](const Eigen::VectorXd& x) { return Eigen::VectorXd(cdpm::BodyDrag(kRho, cda, x)); };
  const auto r = CheckJacobian(of_u, u, cdpm::BodyDragJacobianFlow(kRho, cda, u), {.tolerance = 1e-7});
  INFO(r);
  CHECK(r.ok);
}

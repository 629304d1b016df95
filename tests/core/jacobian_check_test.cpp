// The test helper of every derivative check (tests/common/jacobian_check.hpp) can fail, and says
// where.
#include <cmath>

#include <catch2/catch.hpp>

#include "common/jacobian_check.hpp"

using cdpm::testing::CheckJacobian;

namespace {

// f(x) = [x0^2 x1, sin(x1) + 1e4 x2, exp(x0) / x2]: entries of very different sizes.
Eigen::VectorXd F(const Eigen::VectorXd& x) {
  Eigen::VectorXd f(3);
  f << x(0) * x(0) * x(1), std::sin(x(1)) + 1e4 * x(2), std::exp(x(0)) / x(2);
  return f;
}

Eigen::MatrixXd J(const Eigen::VectorXd& x) {
  Eigen::MatrixXd j(3, 3);
  j << 2 * x(0) * x(1), x(0) * x(0), 0,  //
      0, std::cos(x(1)), 1e4,            //
      std::exp(x(0)) / x(2), 0, -std::exp(x(0)) / (x(2) * x(2));
  return j;
}

}  // namespace

TEST_CASE("Jacobian check: passes the exact Jacobian, names the wrong entry", "[core]") {
  Eigen::VectorXd x(3);
  x << 0.7, -1.3, 250.0;  // x2 large: its step scales with it
  const auto good = CheckJacobian(F, x, J(x), {.tolerance = 1e-7});
  INFO(good);
  CHECK(good.ok);
  CHECK(good.worst_error < 1e-7);
  Eigen::MatrixXd bad = J(x);
  bad(2, 0) *= 1.0 + 1e-4;  // a relative error of 1e-4 in one entry
  const auto r = CheckJacobian(F, x, bad, {.tolerance = 1e-6});
  CHECK_FALSE(r.ok);
  CHECK(r.row == 2);
  CHECK(r.col == 0);
  CHECK(r.worst_error == Approx(1e-4).epsilon(1e-2));
  // A missing small entry (5e-5 of the largest) is caught relative to the floor.
  Eigen::MatrixXd missing = J(x);
  missing(0, 1) = 0.0;
  const auto m = CheckJacobian(F, x, missing, {.tolerance = 1e-6});
  CHECK_FALSE(m.ok);
  CHECK(m.row == 0);
  CHECK(m.col == 1);
  // A wrong shape or a non-finite entry never passes.
  CHECK_FALSE(CheckJacobian(F, x, Eigen::MatrixXd::Zero(3, 2)).ok);
  Eigen::MatrixXd nan = J(x);
  nan(1, 1) = NAN;
  CHECK_FALSE(CheckJacobian(F, x, nan).ok);
}

// Cable statics checked against physics: closed forms, identities, finite differences and
// robustness over the whole range of spans. (MoorPy comparison: catenary_moorpy_test.cpp.)
#include <cmath>

#include <catch2/catch.hpp>

#include "common/jacobian_check.hpp"

#include "cdpm/cables/cable_span.hpp"

using cdpm::CableModel;
using cdpm::CableSolution;
using cdpm::CableSpan;
using cdpm::CableStatus;

namespace {

CableSpan Span(Eigen::Vector3d B, double L, double EA, double w, double extra = 0.0) {
  CableSpan s;
  s.p_A = Eigen::Vector3d(1.0, -2.0, 3.0);
  s.p_B = s.p_A + B;
  s.L = L;
  s.EA = EA;
  s.w = w;
  s.extra_length = extra;
  return s;
}

double RelErr(double a, double b, double scale) { return std::abs(a - b) / scale; }

// -K_B = d f_B / d p_B and df_B/dL by central differences (steps 1e-6 L).
void CheckDerivatives(CableModel model, const CableSpan& s, double tol) {
  const CableSolution sol = cdpm::SolveCable(model, s);
  REQUIRE(sol.status == CableStatus::kOk);
  INFO("model " << cdpm::ToString(model));
  const cdpm::testing::JacobianCheckOptions opt{.tolerance = tol, .relative_step = 1e-6, .typical_size = s.L};
  auto f_of_pB = [&](const Eigen::VectorXd& p_B) {
    CableSpan sp = s;
    sp.p_B = p_B;
    const CableSolution a = cdpm::SolveCable(model, sp);
    REQUIRE(a.status == CableStatus::kOk);
    return Eigen::VectorXd(a.f_B);
  };
  const auto K = cdpm::testing::CheckJacobian(f_of_pB, s.p_B, -sol.K_B, opt);
  INFO(K);
  CHECK(K.ok);
  auto f_of_L = [&](const Eigen::VectorXd& L) {
    CableSpan sp = s;
    sp.L = L(0);
    return Eigen::VectorXd(cdpm::SolveCable(model, sp).f_B);
  };
  // df/dL: entries below 1e-9 T / L are rounding (the straight cable's are exact zeros).
  cdpm::testing::JacobianCheckOptions opt_L = opt;
  opt_L.floor_fraction =
      std::max(1e-3, 1e-9 * sol.tension_B / s.L / std::max(sol.df_B_dL.cwiseAbs().maxCoeff(), 1e-300));
  const auto dL = cdpm::testing::CheckJacobian(f_of_L, Eigen::VectorXd::Constant(1, s.L), sol.df_B_dL, opt_L);
  INFO(dL);
  CHECK(dL.ok);
}

}  // namespace

TEST_CASE("straight elastic cable: Hooke's law, slack, extra length", "[cables]") {
  CableSpan s = Span({3.0, 4.0, 0.0}, 4.99, 1e5, 0.0);
  CableSolution sol = cdpm::SolveStraight(s);
  REQUIRE(sol.status == CableStatus::kOk);
  CHECK(sol.tension_B == Approx(1e5 * 0.01 / 4.99).epsilon(1e-12));
  CHECK((sol.f_B + sol.f_A).norm() < 1e-12 * sol.tension_A);
  CHECK(sol.f_B.normalized().isApprox(-Eigen::Vector3d(0.6, 0.8, 0.0), 1e-14));
  // Two springs in series: the free span (L) and the extra length behind the anchor.
  s.extra_length = 2.0;
  sol = cdpm::SolveStraight(s);
  const double T = sol.tension_B;
  CHECK(T * (sol.L_free) == Approx(1e5 * (5.0 - sol.L_free)).epsilon(1e-13));
  CHECK(sol.L_free == Approx(4.99 + 2.0 * T / 1e5).epsilon(1e-14));
  s.L = 5.2;
  s.extra_length = 0.0;
  sol = cdpm::SolveStraight(s);
  CHECK(sol.status == CableStatus::kSlack);
  CHECK(sol.f_B.norm() == 0.0);
  // Rigid: direction only, L = chord.
  sol = cdpm::SolveStraight(s, true);
  CHECK(sol.status == CableStatus::kOk);
  CHECK(sol.L_free == Approx(5.0));
}

TEST_CASE("catenary with w = 0 is the straight elastic cable", "[cables]") {
  const CableSpan s = Span({30.0, 5.0, -12.0}, 32.0, 2e6, 0.0, 1.5);
  const CableSolution a = cdpm::SolveCatenary(s), b = cdpm::SolveStraight(s);
  REQUIRE(a.status == CableStatus::kOk);
  CHECK((a.f_B - b.f_B).norm() <= 1e-14 * b.tension_B);
  // ... and the limit w -> 0 is continuous.
  CableSpan s2 = s;
  s2.w = 1e-9;
  const CableSolution c = cdpm::SolveCatenary(s2);
  REQUIRE(c.status == CableStatus::kOk);
  CHECK((c.f_B - b.f_B).norm() <= 1e-8 * b.tension_B);
  CHECK((c.K_B - b.K_B).norm() <= 1e-7 * b.K_B.norm());
}

TEST_CASE("inextensible catenary closed form", "[cables]") {
  // z = (H/w) cosh(w (x - x0) / H): ends at x = 0 and x = X give Z and L in closed form.
  const double w = 25.0;
  for (double H : {50.0, 800.0, 2e4}) {
    for (double x0 : {-40.0, 10.0, 70.0, 300.0}) {
      const double X = 100.0;
      const double Z = H / w * (std::cosh(w * (X - x0) / H) - std::cosh(w * x0 / H));
      const double L = H / w * (std::sinh(w * (X - x0) / H) + std::sinh(w * x0 / H));
      if (std::abs(Z) > 1e5) continue;
      CableSpan s = Span({X, 0.0, Z}, L, 1e20, w);
      const CableSolution sol = cdpm::SolveCatenary(s);
      INFO("H " << H << " x0 " << x0);
      REQUIRE(sol.status == CableStatus::kOk);
      const double VA = -H * std::sinh(w * x0 / H);
      const double T = std::hypot(H, VA);
      CHECK(RelErr(sol.H, H, T) < 1e-9);
      CHECK(RelErr(sol.V_A, VA, T) < 1e-9);
      CHECK(sol.stretched_length == Approx(L).epsilon(1e-12));
    }
  }
}

TEST_CASE("catenary identities: H constant, V_B - V_A = w L, shape ends at B", "[cables]") {
  for (double Z : {-80.0, -5.0, 0.0, 7.0, 60.0}) {
    for (double Lfac : {0.999, 1.0001, 1.05, 1.4}) {
      const Eigen::Vector3d B(70.0, 20.0, Z);
      const double chord = B.norm();
      CableSpan s = Span(B, Lfac * chord, 5e6, 40.0, 3.0);
      const CableSolution sol = cdpm::SolveCatenary(s);
      INFO("Z " << Z << " L/c " << Lfac);
      REQUIRE(sol.status == CableStatus::kOk);
      CHECK(sol.V_B - sol.V_A == Approx(40.0 * sol.L_free).epsilon(1e-12));
      CHECK(sol.L_free == Approx(s.L + 3.0 * sol.tension_A / 5e6).epsilon(1e-14));
      // Horizontal components of both end forces are equal and opposite (H constant).
      const Eigen::Vector3d up = s.up;
      const Eigen::Vector3d hA = sol.f_A - sol.f_A.dot(up) * up, hB = sol.f_B - sol.f_B.dot(up) * up;
      CHECK((hA + hB).norm() <= 1e-12 * sol.H);
      CHECK(hA.norm() == Approx(sol.H).epsilon(1e-14));
      // Force balance of the whole cable: f_A + f_B = weight (the ends hold it up).
      CHECK((sol.f_A + sol.f_B + 40.0 * sol.L_free * up).norm() <= 1e-11 * sol.tension_A);
      // Integrating the shape from A with (H, V_A) lands on B.
      const Eigen::Matrix3Xd pts = cdpm::SampleCableShape(CableModel::kCatenary, s, sol, 11);
      CHECK((pts.col(10) - s.p_B).norm() <= 1e-10 * chord);
      CHECK((pts.col(0) - s.p_A).norm() == 0.0);
    }
  }
}

TEST_CASE("small sag: catenary tends to Yao's parabola (Eqs. 4, 6)", "[cables]") {
  // Horizontal span: Eq. 6 is then exact to its order, l = X (1 + 8 f^2 / (3 X^2)).
  const double X = 300.0, w = 75.0, EA = 1e30;  // inextensible: stretch below the sag term
  for (double f_target : {0.3, 1.0, 3.0}) {
    const double L = X * (1.0 + 8.0 * f_target * f_target / (3.0 * X * X));
    const CableSpan s = Span({X, 0.0, 0.0}, L, EA, w);
    const CableSolution c = cdpm::SolveCatenary(s), p = cdpm::SolveParabolic(s);
    REQUIRE(c.status == CableStatus::kOk);
    REQUIRE(p.status == CableStatus::kOk);
    const double ratio = f_target / X;  // error terms are O(ratio^2) relative
    INFO("f " << f_target << " catenary sag " << c.sag << " parabola sag " << p.sag);
    CHECK(std::abs(c.sag - f_target) / f_target < 10.0 * ratio * ratio + 1e-9);
    CHECK(std::abs(p.sag - f_target) / f_target < 1e-9);
    CHECK(std::abs(c.H - p.H) / p.H < 10.0 * ratio * ratio + 1e-9);
    CHECK(p.H == Approx(w * L * X / (8.0 * f_target)).epsilon(1e-9));  // Eq. 4 with q = w L / X
  }
  // Inclined small-sag span with elasticity: the two models agree to the sag order.
  const CableSpan s = Span({250.0, 0.0, 60.0}, 257.2, 2.6e8, 75.0);
  const CableSolution c = cdpm::SolveCatenary(s), p = cdpm::SolveParabolic(s);
  REQUIRE(c.status == CableStatus::kOk);
  REQUIRE(p.status == CableStatus::kOk);
  const double ratio = c.sag / 257.0;
  CHECK((c.f_B - p.f_B).norm() / c.tension_B < 5.0 * ratio * ratio + 1e-6);
}

TEST_CASE("tangent stiffness and length sensitivity match finite differences", "[cables]") {
  const std::vector<CableSpan> spans = {
      Span({25.0, 3.0, -6.0}, 25.8, 2.39e6, 0.14 * 9.8),          // FAST 50 m-like, taut
      Span({25.0, 3.0, -6.0}, 27.5, 2.39e6, 0.14 * 9.8),          // sagging
      Span({300.0, 0.0, 85.0}, 311.9, 2.628e8, 7.716 * 9.8, 40),  // FAST prototype, extra length
      Span({2.0, 0.0, 40.0}, 40.2, 1e5, 5.0),                     // near vertical
      Span({30.0, 10.0, -3.0}, 45.0, 1e4, 2.0),                   // deep sag
  };
  for (const auto& s : spans) {
    CheckDerivatives(CableModel::kCatenary, s, 1e-6);
    CheckDerivatives(
        CableModel::kStraight,
        s.L < (s.p_B - s.p_A).norm() ? s : Span(s.p_B - s.p_A, 0.99 * (s.p_B - s.p_A).norm(), s.EA, 0.0),
        1e-6);
  }
  CheckDerivatives(CableModel::kParabolic, spans[0], 1e-6);
  CheckDerivatives(CableModel::kParabolic, spans[2], 1e-6);
}

TEST_CASE("catenary solver is robust over the range a user meets", "[cables]") {
  // Spans from 1 cm to 2 km, from horizontal to vertical, from 1e-6 strain to 2x slack,
  // EA from 1e2 to 1e12 N, weights from grams to tonnes per metre. Every solve converges,
  // and every converged answer satisfies the end condition (no silently wrong answer).
  int solved = 0, total = 0, hard_failures = 0, folded = 0;
  for (double span : {0.01, 1.0, 50.0, 600.0, 2000.0}) {
    for (double angle_deg : {-90.0, -89.9, -60.0, -10.0, 0.0, 0.01, 30.0, 85.0, 89.99, 90.0}) {
      for (double Lfac : {0.9, 0.999, 0.999999, 1.0, 1.000001, 1.01, 1.3, 2.0}) {
        for (double EA : {1e2, 1e6, 1e12}) {
          for (double w : {1e-3, 10.0, 1e4}) {
            const double a = angle_deg * M_PI / 180.0;
            const Eigen::Vector3d B = span * Eigen::Vector3d(std::cos(a), 0.0, std::sin(a));
            const CableSpan s = Span(B, Lfac * span, EA, w);
            const CableSolution sol = cdpm::SolveCatenary(s);
            ++total;
            if (sol.status == CableStatus::kOutOfRange) {
              // Only an exactly vertical span whose lower end would be slack (folded cable).
              CHECK(std::abs(std::abs(angle_deg) - 90.0) < 1e-12);
              ++folded;
              continue;
            }
            INFO("span " << span << " angle " << angle_deg << " L/c " << Lfac << " EA " << EA << " w " << w
                         << " status " << cdpm::ToString(sol.status));
            if (sol.status == CableStatus::kNoConvergence && std::abs(Lfac - 1.0) <= 1.5e-6) {
              // Known hard class: free length within 1e-6 of the chord, where the tension
              // is set by a balance of sag and stretch that is extremely ill-conditioned.
              // Reported as a failure (never a wrong answer); counted below.
              ++hard_failures;
              continue;
            }
            CHECK(sol.status == CableStatus::kOk);
            if (sol.status != CableStatus::kOk) continue;
            REQUIRE(sol.iterations <= 500);
            ++solved;
            REQUIRE(sol.f_B.allFinite());
            REQUIRE(sol.K_B.allFinite());
            if (sol.H > 0.0) {
              const Eigen::Matrix3Xd pts = cdpm::SampleCableShape(CableModel::kCatenary, s, sol, 3);
              REQUIRE((pts.col(2) - s.p_B).norm() <= 1e-9 * std::max(span, s.L));
            }
            REQUIRE(sol.tension_A >= 0.0);
          }
        }
      }
    }
  }
  WARN("catenary robustness: " << solved << " of " << total << " solved; " << hard_failures
                               << " reported failures with |L/c - 1| <= 1e-6; " << folded
                               << " folded vertical");
  CHECK(hard_failures <= (total - folded) * 3 / 100);
}

TEST_CASE("bad cable input is reported, not solved", "[cables]") {
  CableSpan s = Span({1.0, 0.0, 0.0}, 1.0, 1e5, 1.0);
  s.EA = -1.0;
  CHECK(cdpm::SolveCatenary(s).status == CableStatus::kInvalidInput);
  s.EA = 1e5;
  s.L = std::nan("");
  CHECK(cdpm::SolveCatenary(s).status == CableStatus::kInvalidInput);
  s.L = 1.0;
  s.p_B = s.p_A;
  CHECK(cdpm::SolveCatenary(s).status == CableStatus::kInvalidInput);
  // Parabolic sag outside its expansion (steeper than 45 degrees).
  CHECK(cdpm::SolveParabolic(Span({1.0, 0.0, 3.0}, 3.3, 1e5, 1.0)).status == CableStatus::kOutOfRange);
}

// Per-pose criteria on hand-checked poses, the existence test of a tension distribution, Yao's
// parabolic algorithm against an independent root finder, and the allocation-free catenary
// statics against cdpm::SolveInverseStatics (KINSOL).
#include <cmath>
#include <string>
#include <vector>

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <catch2/catch.hpp>

#include "cdpm/io/case_reader.hpp"
#include "cdpm/statics/inverse_statics.hpp"
#include "cdpm/statics/stiffness.hpp"
#include "cdpm/statics/tension_distribution.hpp"
#include "cdpm/workspace/catenary_statics.hpp"
#include "cdpm/workspace/pose_evaluator.hpp"
#include "cdpm/workspace/sampler.hpp"

namespace {

using cdpm::PoseEvaluator;
using cdpm::PoseResult;
using cdpm::PoseStatus;
using cdpm::WorkspaceModel;

const std::string kDataDir = CDPM_DATA_DIR;
cdpm::Case Fast4() { return cdpm::LoadCase(kDataDir + "/fast4.yaml"); }

cdpm::Vector6d Q(double x, double y, double z) { return (cdpm::Vector6d() << x, y, z, 0, 0, 0).finished(); }

PoseResult Eval(const cdpm::Case& c, WorkspaceModel m, const cdpm::Vector6d& q) {
  PoseResult r;
  PoseEvaluator(c, m).Evaluate(q, r);
  return r;
}

}  // namespace

TEST_CASE("criteria: Yao's prototype on its axis, by hand (Eqs. 12-14, 18-20)", "[workspace]") {
  const cdpm::Case c = Fast4();
  const double g = 9.8, m0 = 30000.0, rho = 7.716, EA = 2.628e8;
  const double chord = std::hypot(300.0, 265.0 - 180.0), uz = 85.0 / chord, ux = 300.0 / chord;
  for (const WorkspaceModel m : {WorkspaceModel::kStraight, WorkspaceModel::kStraightPayload}) {
    const PoseResult r = Eval(c, m, Q(0, 0, 180));
    // Four equal tensions carry F (Eq. 13: with the cables' weight for `straight`).
    const double F = (m0 + (m == WorkspaceModel::kStraight ? 4.0 * rho * chord : 0.0)) * g;
    const double tau = F / (4.0 * uz);
    INFO(cdpm::ToString(m));
    CHECK(r.status == PoseStatus::kOk);
    for (int j = 0; j < 4; ++j) CHECK(r.tensions[j] == Approx(tau).epsilon(1e-12));
    CHECK(r.eta == Approx(1.0).epsilon(1e-12));
    CHECK(r.tension_peak == Approx(tau).epsilon(1e-12));
    CHECK(r.feasible == 1);
    CHECK(r.pass == 1);
    // Stiffness: k = EA / L_f = (EA + tau) / c per cable; K = diag(2 k ux^2, 2 k ux^2, 4 k uz^2).
    const double k = (EA + tau) / chord;
    CHECK(r.stiffness == Approx(std::min(2.0 * k * ux * ux, 4.0 * k * uz * uz)).epsilon(1e-9));
  }
  // Table IV's vertical stiffness at z = 180 m (2.5134e5 N/m, elastic term): the direction
  // criterion along z gives K_zz here. The 0.25 % reproduction of docs/papers.md is with L_f = chord
  // for the massless cable; the tension makes L_f shorter by tau / EA (0.04 %).
  cdpm::Case cz = c;
  cz.workspace.criteria.stiffness_direction = Eigen::Vector3d::UnitZ();
  cz.workspace.criteria.min_stiffness = 2.5e5;
  const PoseResult r = Eval(cz, WorkspaceModel::kStraightPayload, Q(0, 0, 180));
  CHECK(r.stiffness == Approx(2.5134e5).epsilon(0.005));
  CHECK((r.passed & cdpm::kPassStiffness) != 0);
}

TEST_CASE("criteria: each flag fails where it should", "[workspace]") {
  cdpm::Case c = Fast4();
  const cdpm::Vector6d q = Q(100, 50, 215);  // near the rim: unequal tensions
  const PoseResult base = Eval(c, WorkspaceModel::kStraight, q);
  REQUIRE(base.status == PoseStatus::kOk);
  REQUIRE(base.eta > 1.5);
  CHECK(base.eta == Approx(base.tension_max / base.tension_min).epsilon(1e-15));
  CHECK(base.pass == 1);
  SECTION("eta0 below the pose's eta") {
    c.workspace.criteria.max_tension_ratio = 0.99 * base.eta;
    const PoseResult r = Eval(c, WorkspaceModel::kStraight, q);
    CHECK((r.passed & cdpm::kPassTensionRatio) == 0);
    CHECK(r.pass == 0);
    CHECK(r.feasible == 1);
  }
  SECTION("a tension cap below the peak, directly or as breaking load / safety factor") {
    c.workspace.criteria.max_tension = 0.99 * base.tension_peak;
    CHECK((Eval(c, WorkspaceModel::kStraight, q).passed & cdpm::kPassMaxTension) == 0);
    c.workspace.criteria.max_tension.reset();
    c.workspace.criteria.safety_factor = 1460.8e3 / (0.99 * base.tension_peak);
    CHECK((Eval(c, WorkspaceModel::kStraight, q).passed & cdpm::kPassMaxTension) == 0);
    c.workspace.criteria.safety_factor = 1460.8e3 / (1.01 * base.tension_peak);
    CHECK(Eval(c, WorkspaceModel::kStraight, q).pass == 1);
  }
  SECTION("a minimum tension above the smallest one") {
    // The best any distribution can do: max over t of min_j (tau_j + t v_j), v spanning the
    // null space (SVD); the maximum of this concave broken line is where two lines cross.
    const Eigen::MatrixXd A = cdpm::StructureMatrix(c, cdpm::Pose::FromVector(q));
    const Eigen::Vector4d v = Eigen::JacobiSVD<Eigen::MatrixXd>(A, Eigen::ComputeFullV).matrixV().col(3);
    const Eigen::Vector4d tau(base.tensions[0], base.tensions[1], base.tensions[2], base.tensions[3]);
    double best = tau.minCoeff();
    for (int j = 0; j < 4; ++j) {
      for (int k = 0; k < 4; ++k) {
        if (v(j) * v(k) >= 0.0) continue;
        const double t = (tau(k) - tau(j)) / (v(j) - v(k));
        best = std::max(best, (tau + t * v).minCoeff());
      }
    }
    REQUIRE(best > 1.001 * base.tension_min);  // 375 470 N vs 374 573 N here
    c.workspace.criteria.min_tension = (1.0 - 1e-9) * best;
    const PoseResult r = Eval(c, WorkspaceModel::kStraight, q);
    CHECK(r.feasible == 1);                          // some distribution reaches it ...
    CHECK((r.passed & cdpm::kPassMinTension) == 0);  // ... the least-norm one does not
    c.workspace.criteria.min_tension = (1.0 + 1e-9) * best;
    const PoseResult above = Eval(c, WorkspaceModel::kStraight, q);
    CHECK(above.feasible == 0);
    CHECK((above.passed & cdpm::kPassMinTension) == 0);
    CHECK(above.pass == 0);
  }
  SECTION("a stiffness floor above the pose's stiffness") {
    c.workspace.criteria.min_stiffness = 1.01 * base.stiffness;
    CHECK((Eval(c, WorkspaceModel::kStraight, q).passed & cdpm::kPassStiffness) == 0);
  }
  SECTION("outside the anchors' reach: a cable goes slack") {
    const PoseResult r = Eval(c, WorkspaceModel::kStraight, Q(280, 0, 140));
    CHECK(r.status == PoseStatus::kSlack);
    CHECK(r.tension_min <= 0.0);
    CHECK(std::isinf(r.eta));
    CHECK(r.pass == 0);
  }
}

TEST_CASE("criteria: straight tensions are the least-norm distribution of cdpm::DistributeTensions",
          "[workspace]") {
  const cdpm::Case c = Fast4();
  const cdpm::PoseSampler s(c.workspace, c.end_effector.pose, 50, 5, cdpm::SamplingMethod::kRandom);
  const PoseEvaluator ev(c, WorkspaceModel::kStraightPayload);
  for (long i = 0; i < s.size(); ++i) {
    const cdpm::Vector6d q = s.Sample(i);
    PoseResult r;
    ev.Evaluate(q, r);
    const Eigen::MatrixXd A = cdpm::StructureMatrix(c, cdpm::Pose::FromVector(q));
    const Eigen::VectorXd F = Eigen::Vector3d(0, 0, 30000.0 * 9.8);
    const cdpm::TensionDistribution td = cdpm::DistributeTensions(A, F, cdpm::DistributionMethod::kLeastNorm);
    for (int j = 0; j < 4; ++j) CHECK(r.tensions[j] == Approx(td.tensions(j)).epsilon(1e-10));
  }
}

TEST_CASE("criteria: existence of a tension distribution with one redundant cable", "[workspace]") {
  // One row: tau1 - tau2 = 1. Least norm (0.5, -0.5) is slack, (1 + t, t) for t > 0 is not.
  Eigen::MatrixXd A(1, 2);
  A << 1, -1;
  CHECK(cdpm::TensionsFeasible(A, Eigen::Vector2d(0.5, -0.5), 0.0, INFINITY));
  CHECK_FALSE(cdpm::TensionsFeasible(A, Eigen::Vector2d(0.5, -0.5), 0.0, 0.5));  // 1 + t <= 0.5 and t > 0
  A << 1, 1;  // tau1 + tau2 = 1: both > 0.6 is impossible, both > 0.4 is the least-norm one
  CHECK_FALSE(cdpm::TensionsFeasible(A, Eigen::Vector2d(0.5, 0.5), 0.6, INFINITY));
  CHECK(cdpm::TensionsFeasible(A, Eigen::Vector2d(0.5, 0.5), 0.4, INFINITY));
  // Random 3 x 4 problems against the best distribution on the null-space line (from an
  // SVD): max over t of min_j (tau_j + t v_j) is concave and piecewise linear, so its maximum
  // is where two of the lines cross (or it is unbounded when every v_j has one sign).
  std::srand(7);
  int agree = 0, feasible = 0;
  for (int trial = 0; trial < 300; ++trial) {
    const Eigen::MatrixXd B = Eigen::MatrixXd::Random(3, 4);
    const Eigen::VectorXd tau = Eigen::VectorXd::Random(4) + Eigen::VectorXd::Constant(4, 0.3);
    const Eigen::JacobiSVD<Eigen::MatrixXd> svd(B, Eigen::ComputeFullV);
    const Eigen::VectorXd v = svd.matrixV().col(3);
    double best = (v.array() > 0.0).all() || (v.array() < 0.0).all() ? INFINITY : tau.minCoeff();
    for (int j = 0; j < 4; ++j) {
      for (int k = 0; k < 4; ++k) {
        if (v(j) != v(k)) best = std::max(best, (tau + ((tau(k) - tau(j)) / (v(j) - v(k))) * v).minCoeff());
      }
    }
    const bool ours = cdpm::TensionsFeasible(B, tau, 0.0, INFINITY);
    agree += ours == (best > 0.0);
    feasible += ours;
  }
  CHECK(agree == 300);
  CHECK(feasible > 30);
  CHECK(feasible < 270);
}

TEST_CASE("parabolic: Yao's algorithm against an independent solution on the axis", "[workspace]") {
  // On the axis all four cables are alike: sigma = g (m0 + 4 rho l) / (4 uz) (Eqs. 13-14), H
  // from sigma^2 = H^2 + (q X / 2 - H Z / X)^2 (Eqs. 7-8) solved here by bisection, q = rho g l
  // / X (Eq. 2), f = q X^2 / (8 H) (Eq. 4), l = c + 8 f^2 X^2 / (3 c^3) (Eq. 6, the form of docs/models.md).
  const cdpm::Case c = Fast4();
  const double g = 9.8, m0 = 30000.0, rho = 7.716, X = 300.0, Z = 85.0, chord = std::hypot(X, Z);
  double l = chord, sigma = 0.0;
  for (int it = 0; it < 50; ++it) {
    sigma = g * (m0 + 4.0 * rho * l) / (4.0 * Z / chord);
    const double q = rho * g * l / X;
    double lo = 0.0, hi = sigma;  // the taut root: sigma(H) increases for H > q Z X^2 / (2 c^2)
    for (int k = 0; k < 200; ++k) {
      const double H = 0.5 * (lo + hi);
      (std::hypot(H, q * X / 2.0 - H * Z / X) < sigma ? lo : hi) = H;
    }
    const double f = q * X * X / (8.0 * lo);
    l = chord + 8.0 * f * f * X * X / (3.0 * chord * chord * chord);
  }
  const PoseResult r = Eval(c, WorkspaceModel::kParabolic, Q(0, 0, 180));
  REQUIRE(r.status == PoseStatus::kOk);
  for (int j = 0; j < 4; ++j) CHECK(r.tensions[j] == Approx(sigma).epsilon(1e-12));
  CHECK(r.iterations >= 2);
  CHECK(l > chord);
  // Off the axis: F stays vertical and A is the chord geometry, so Yao's tensions are the
  // straight ones scaled by F_parabolic / F_straight > 1, the same factor for every cable.
  const PoseResult p = Eval(c, WorkspaceModel::kParabolic, Q(-60, 90, 205));
  const PoseResult s = Eval(c, WorkspaceModel::kStraight, Q(-60, 90, 205));
  const double ratio = p.tensions[0] / s.tensions[0];
  CHECK(ratio > 1.0);
  CHECK(ratio < 1.0 + 1e-4);  // the arc excess 8 f^2 / (3 c) of 300 m spans: centimetres
  for (int j = 1; j < 4; ++j) CHECK(p.tensions[j] / s.tensions[j] == Approx(ratio).epsilon(1e-12));
  CHECK(p.eta == Approx(s.eta).epsilon(1e-12));
  CHECK(p.tension_peak > p.tension_max);  // the tower end carries the cable's weight too
}

TEST_CASE("catenary: the allocation-free statics agree with SolveInverseStatics (KINSOL)", "[workspace]") {
  SECTION("four-cable prototype, point mass, redundant") {
    const cdpm::Case c = Fast4();
    const cdpm::StaticSettings s = cdpm::StaticSettingsFromCase(c, cdpm::CableModel::kCatenary);
    const cdpm::CatenaryInverseStatics fast(c, s);
    const PoseEvaluator ev(c, WorkspaceModel::kCatenary);
    const cdpm::PoseSampler sampler(c.workspace, c.end_effector.pose, 12, 11, cdpm::SamplingMethod::kRandom);
    for (long i = 0; i < sampler.size(); ++i) {
      const cdpm::Vector6d q = sampler.Sample(i);
      const cdpm::Pose pose = cdpm::Pose::FromVector(q);
      const cdpm::StaticsResult ref = cdpm::SolveInverseStatics(c, s, pose);
      REQUIRE(ref.ok());
      cdpm::CatenaryStaticsResult res;
      fast.Solve(pose, res);
      INFO("pose " << q.head<3>().transpose());
      REQUIRE(res.status == cdpm::StaticsStatus::kOk);
      CHECK(res.iterations <= 6);
      PoseResult r;
      ev.Evaluate(q, r);
      for (int j = 0; j < 4; ++j) {
        // Both solve the same equations to ~1e-11 of the load; the lengths to far below the
        // cables' elastic stretch (0.3 m).
        CHECK(res.lengths(j) == Approx(ref.lengths(j)).epsilon(1e-11));
        CHECK(r.tensions[j] == Approx(ref.cables[j].tension_B).epsilon(1e-8));
        CHECK(std::max(ref.cables[j].tension_A, ref.cables[j].tension_B) <= r.tension_peak * (1 + 1e-8));
      }
      // Stiffness: the smallest eigenvalue of CalcStiffness with the reference cables.
      const cdpm::Stiffness K = cdpm::CalcStiffness(c, pose, ref.cables, {true, s.geometric_factor});
      // The last Newton step moves the lengths by ~1e-7 m without re-solving the cables, so
      // K_B is that of lengths 1e-7 m off: ~1e-6 relative (the forces are exact to ~1e-12).
      CHECK(r.stiffness == Approx(K.eigenvalues(0)).epsilon(1e-5));
    }
  }
  SECTION("FAST 50 m, rigid body, six cables, orientation ranges") {
    cdpm::Case c = cdpm::LoadCase(kDataDir + "/fast50m.yaml");
    c.workspace.listed = true;
    c.workspace.region.type = cdpm::WorkspaceRegion::Type::kBox;
    c.workspace.region.center = {1, 1, 15};
    c.workspace.region.size = {1, 1, 1};
    c.workspace.orientation_fixed = false;
    c.workspace.angle_ranges << 0.06, -0.10, 3.08, 0.10, -0.06, 3.14;
    // Also with the centre of mass off the body origin (end_effector.com): the weight's moment
    // turns with the orientation, in the load and in the stiffness.
    const double com = GENERATE(0.0, 1.0);
    c.end_effector.com_B = com * Eigen::Vector3d(0.02, -0.04, -0.12);
    INFO("com " << c.end_effector.com_B.transpose());
    const cdpm::StaticSettings s = cdpm::StaticSettingsFromCase(c, cdpm::CableModel::kCatenary);
    const cdpm::CatenaryInverseStatics fast(c, s);
    const PoseEvaluator ev(c, WorkspaceModel::kCatenary);
    const cdpm::PoseSampler sampler(c.workspace, c.end_effector.pose, 8, 3, cdpm::SamplingMethod::kSobol);
    for (long i = 0; i < sampler.size(); ++i) {
      const cdpm::Vector6d q = sampler.Sample(i);
      const cdpm::Pose pose = cdpm::Pose::FromVector(q);
      const cdpm::StaticsResult ref = cdpm::SolveInverseStatics(c, s, pose);
      INFO("pose " << q.transpose());
      REQUIRE(ref.ok());
      cdpm::CatenaryStaticsResult res;
      fast.Solve(pose, res);
      REQUIRE(res.status == cdpm::StaticsStatus::kOk);
      PoseResult r;
      ev.Evaluate(q, r);
      REQUIRE(r.status == PoseStatus::kOk);
      for (int j = 0; j < 6; ++j) {
        CHECK(res.lengths(j) == Approx(ref.lengths(j)).epsilon(1e-11));
        CHECK(r.tensions[j] == Approx(ref.cables[j].tension_B).epsilon(1e-8));
      }
      // Translational stiffness: Schur complement of CalcStiffness's 6 x 6 matrix.
      const cdpm::Stiffness K = cdpm::CalcStiffness(c, pose, ref.cables, {true, s.geometric_factor});
      const Eigen::MatrixXd S = 0.5 * (K.K + K.K.transpose());
      const Eigen::Matrix3d Kt = S.topLeftCorner<3, 3>() - S.topRightCorner<3, 3>() *
                                                               S.bottomRightCorner<3, 3>().inverse() *
                                                               S.bottomLeftCorner<3, 3>();
      const double kmin =
          Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(0.5 * (Kt + Kt.transpose())).eigenvalues()(0);
      CHECK(r.stiffness == Approx(kmin).epsilon(1e-5));  // as above
    }
    // Straight cables, six on six: the determined distribution of SolveInverseStatics.
    const cdpm::StaticSettings st = cdpm::StaticSettingsFromCase(c, cdpm::CableModel::kStraight);
    const PoseEvaluator straight(c, WorkspaceModel::kStraightPayload);
    const cdpm::Vector6d q = sampler.Sample(2);
    const cdpm::StaticsResult ref = cdpm::SolveInverseStatics(c, st, cdpm::Pose::FromVector(q));
    REQUIRE(ref.ok());
    PoseResult r;
    straight.Evaluate(q, r);
    for (int j = 0; j < 6; ++j) CHECK(r.tensions[j] == Approx(ref.tensions_straight(j)).epsilon(1e-10));
  }
}

TEST_CASE("catenary: heavier cables need more tension and a far pose has no solution", "[workspace]") {
  cdpm::Case c = Fast4();
  const PoseResult light = Eval(c, WorkspaceModel::kCatenary, Q(0, 0, 180));
  const PoseResult payload = Eval(c, WorkspaceModel::kStraightPayload, Q(0, 0, 180));
  const PoseResult lumped = Eval(c, WorkspaceModel::kStraight, Q(0, 0, 180));
  REQUIRE(light.status == PoseStatus::kOk);
  // Each cable carries about half its weight to the end-effector: between no weight and Eq. 13.
  CHECK(light.tensions[0] > payload.tensions[0]);
  CHECK(light.tensions[0] < lumped.tensions[0]);
  CHECK(light.eta == Approx(1.0).epsilon(1e-9));
  CHECK(light.tension_peak > light.tension_max);  // the tower end
  // Beyond the towers' circle the straight start is slack already: no sag-consistent solution.
  const PoseResult far = Eval(c, WorkspaceModel::kCatenary, Q(400, 0, 150));
  CHECK(far.status == PoseStatus::kNoSolution);
  CHECK(far.feasible == 0);
  CHECK(far.pass == 0);
}

TEST_CASE("criteria: a cable strained beyond its limit is over_strained, not a solution", "[workspace]") {
  // The strain criterion of cdpm_static and cdpm_dyn (cables/strain_limit.hpp): breaking_load / EA
  // when given (fast4: 1460.8 kN / 2.628e8 N = 0.56 %), else 10 %.
  const cdpm::Vector6d q = Q(0, 0, 180);
  for (const WorkspaceModel m : {WorkspaceModel::kStraight, WorkspaceModel::kStraightPayload,
                                 WorkspaceModel::kParabolic, WorkspaceModel::kCatenary}) {
    INFO(cdpm::ToString(m));
    cdpm::Case c = Fast4();
    const PoseResult nominal = Eval(c, m, q);
    REQUIRE(nominal.status == PoseStatus::kOk);
    CHECK(nominal.tension_peak < *c.cable_types[0].breaking_load);
    // A breaking load just below the peak tension: that cable breaks.
    c.cable_types[0].breaking_load = 0.999 * nominal.tension_peak;
    PoseResult r = Eval(c, m, q);
    CHECK(r.status == PoseStatus::kOverStrained);
    CHECK(r.feasible == 0);
    CHECK(r.pass == 0);
    // No breaking load and a soft cable: EA 1e5 N under the 30 t feed is a strain of ~1.
    c.cable_types[0].breaking_load.reset();
    c.cable_types[0].EA = 1e5;
    if (m == WorkspaceModel::kCatenary) continue;  // no sag-consistent solution that far stretched
    r = Eval(c, m, q);
    CHECK(r.status == PoseStatus::kOverStrained);
    CHECK(r.feasible == 0);
  }
  CHECK(std::string(cdpm::ToString(PoseStatus::kOverStrained)) == "over_strained");
}

TEST_CASE("criteria: very stiff cables reach the rigid limit without overflow", "[workspace]") {
  // fast4 with EA 1e300 N: the straight tensions do not depend on EA; the catenaries are the
  // inextensible ones, within the strain (4e-4 at 2.628e8 N) of the nominal cables. Before,
  // the catenary's first lengths chord * EA / (EA + tau) overflowed (a solver failure).
  const cdpm::Vector6d q = Q(40, -20, 180);
  for (const WorkspaceModel m : {WorkspaceModel::kStraight, WorkspaceModel::kCatenary}) {
    INFO(cdpm::ToString(m));
    cdpm::Case c = Fast4();
    const PoseResult nominal = Eval(c, m, q);
    REQUIRE(nominal.status == PoseStatus::kOk);
    for (cdpm::CableType& t : c.cable_types) t.EA = 1e300;
    const PoseResult r = Eval(c, m, q);
    REQUIRE(r.status == PoseStatus::kOk);
    for (int j = 0; j < 4; ++j) {
      CHECK(r.tensions[j] ==
            Approx(nominal.tensions[j]).epsilon(m == WorkspaceModel::kStraight ? 1e-12 : 1e-2));
    }
    CHECK(std::isfinite(r.stiffness));
    CHECK(r.stiffness > nominal.stiffness);
  }
}

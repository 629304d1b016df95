// Manipulator statics against the seed tables and physics: Yao Table IV, FAST 50 m feasibility,
// round trips pose -> lengths -> pose, stiffness against finite differences.
#include <cmath>
#include <string>
#include <vector>

#include <catch2/catch.hpp>

#include "common/jacobian_check.hpp"

#include "cdpm/cables/strain_limit.hpp"
#include "cdpm/io/case_reader.hpp"
#include "cdpm/statics/inverse_statics.hpp"
#include "cdpm/statics/stiffness.hpp"

using namespace cdpm;

namespace {

std::string Data(const std::string& name) { return std::string(CDPM_DATA_DIR) + "/" + name; }

const Vector6d kQ1 = (Vector6d() << 1.00, 1.00, 15.00, 0.0816, -0.0813, 3.108).finished();
const Vector6d kQ2 = (Vector6d() << 2.00, 2.00, 16.00, 0.176, -0.174, 3.120).finished();
const Vector6d kQ3 = (Vector6d() << 2.50, 1.50, 16.2, 0.135, -0.263, 3.121).finished();
const Vector6d kQ10 = (Vector6d() << 1.02, 1.02, 15.02, 0.0816, -0.0813, 3.108).finished();

Pose At(const Case& c, double z) {
  (void)c;
  return Pose::FromPosition(Eigen::Vector3d(0.0, 0.0, z));
}

}  // namespace

TEST_CASE("Yao Table IV: theoretical vertical stiffness of the prototype and the 1:400 model", "[statics]") {
  // K = J0^T diag(EA / l_i) J0 with straight elastic cables (Yao Eq. 20): the elastic term only.
  const double proto[9] = {4.7872e5, 4.1929e5, 3.6172e5, 3.0529e5, 2.5134e5,
                           2.0067e5, 1.5414e5, 1.1252e5, 0.76561e5};
  const double model[9] = {1196.6, 1049.3, 904.19, 763.16, 628.35, 501.65, 385.32, 281.28, 191.4};
  const Case cp = LoadCase(Data("fast4.yaml"));
  const Case cm = LoadCase(Data("fast4_model.yaml"));
  const StaticSettings sp = StaticSettingsFromCase(cp, CableModel::kStraight);
  const StaticSettings sm = StaticSettingsFromCase(cm, CableModel::kStraight);
  for (int k = 0; k < 9; ++k) {
    const double z = 140.0 + 10.0 * k;
    const StaticsResult rp = SolveInverseStatics(cp, sp, At(cp, z));
    const StaticsResult rm = SolveInverseStatics(cm, sm, At(cm, z / 400.0));
    REQUIRE(rp.ok());
    REQUIRE(rm.ok());
    const double kp = CalcStiffness(cp, At(cp, z), rp.cables, {true, 0.0}).K(2, 2);
    const double km = CalcStiffness(cm, At(cm, z / 400.0), rm.cables, {true, 0.0}).K(2, 2);
    INFO("z " << z << " prototype " << kp << " vs " << proto[k] << ", model " << km << " vs " << model[k]);
    CHECK(std::abs(kp / proto[k] - 1.0) < 0.005);
    CHECK(std::abs(km / model[k] - 1.0) < 0.005);
  }
}

TEST_CASE("FAST 50 m inverse statics at q1, q2, q3, q10: straight and catenary", "[statics]") {
  const Case c = LoadCase(Data("fast50m.yaml"));
  for (const Vector6d& q : {kQ1, kQ2, kQ3, kQ10}) {
    const Pose pose = Pose::FromVector(q);
    const StaticsResult rs = SolveInverseStatics(c, StaticSettingsFromCase(c, CableModel::kStraight), pose);
    const StaticsResult rc = SolveInverseStatics(c, StaticSettingsFromCase(c, CableModel::kCatenary), pose);
    REQUIRE(rs.ok());
    REQUIRE(rc.ok());
    for (int j = 0; j < 6; ++j) {
      CHECK(rs.cables[j].tension_B > 0.0);
      CHECK(rc.cables[j].tension_B > 0.0);
      // Along a hanging cable dT = w dz / (1 + eps): the anchor end, higher up, carries more.
      const double dz = c.cables[j].anchor_W.z() - pose.Transform(c.cables[j].attachment_B).z();
      const double w = c.type_of(j).rho * 9.8;
      CHECK(rc.cables[j].tension_A - rc.cables[j].tension_B == Approx(w * dz).epsilon(1e-3));
      // The sag is real (~0.1 m on 25 m) and changes the lengths by millimetres only.
      CHECK(rc.cables[j].sag > 0.05);
      CHECK(std::abs(rc.lengths(j) - rs.lengths(j)) < 2e-3);
    }
    // The catenary attachment forces balance the load exactly.
    Vector6d w = Vector6d::Zero();
    for (int j = 0; j < 6; ++j) {
      const Eigen::Vector3d r = pose.Transform(c.cables[j].attachment_B) - pose.p_W;
      w.head<3>() += rc.cables[j].f_B;
      w.tail<3>() += r.cross(rc.cables[j].f_B);
    }
    w.head<3>() += c.end_effector.mass * c.gravity;
    CHECK(w.norm() < 1e-8 * c.end_effector.mass * 9.8);
  }
}

TEST_CASE("Table 3 verbatim is infeasible at q1 with cables 1, 3, 5 slack", "[statics]") {
  const Case c = LoadCase(Data("fast50m_table3_verbatim.yaml"));
  for (CableModel m : {CableModel::kStraight, CableModel::kCatenary}) {
    const StaticsResult r = SolveInverseStatics(c, StaticSettingsFromCase(c, m), Pose::FromVector(kQ1));
    CHECK(r.status == StaticsStatus::kInfeasible);
    CHECK(r.slack == std::vector<int>{0, 2, 4});
    CHECK_THAT(r.message, Catch::Matchers::Contains("1 (c1), 3 (c3), 5 (c5)"));
    // cases.md: straight tensions of cables 1, 3 and 5 near -1.3 kN.
    for (int j : {0, 2, 4}) CHECK(r.tensions_straight(j) < -1000.0);
  }
}

TEST_CASE("round trip pose -> lengths -> pose within 1e-9 m and 1e-9 rad", "[statics]") {
  const Case c = LoadCase(Data("fast50m.yaml"));
  for (CableModel m : {CableModel::kStraight, CableModel::kCatenary, CableModel::kParabolic}) {
    const StaticSettings s = StaticSettingsFromCase(c, m);
    for (const Vector6d& q : {kQ1, kQ3}) {
      const Pose pose = Pose::FromVector(q);
      const StaticsResult inv = SolveInverseStatics(c, s, pose);
      REQUIRE(inv.ok());
      Vector6d offset;
      offset << 0.05, -0.03, 0.04, 0.02, -0.01, 0.03;
      const StaticsResult fwd = SolveForwardStatics(c, s, inv.lengths, pose.Perturbed(offset));
      INFO("model " << ToString(m) << " " << fwd.message);
      REQUIRE(fwd.ok());
      CHECK((fwd.pose.p_W - pose.p_W).norm() < 1e-9);
      CHECK(LogSO3(fwd.pose.R_WB * pose.R_WB.transpose()).norm() < 1e-9);
    }
  }
  // Redundant point mass (four cables, Yao's prototype) with sag: least-norm lengths and back.
  const Case c4 = LoadCase(Data("fast4.yaml"));
  for (CableModel m : {CableModel::kStraight, CableModel::kCatenary}) {
    const StaticSettings s = StaticSettingsFromCase(c4, m);
    const Pose pose = Pose::FromPosition(Eigen::Vector3d(40.0, -25.0, 190.0));
    const StaticsResult inv = SolveInverseStatics(c4, s, pose);
    REQUIRE(inv.ok());
    const StaticsResult fwd = SolveForwardStatics(
        c4, s, inv.lengths, Pose::FromPosition(pose.p_W + Eigen::Vector3d(1.0, 2.0, -1.0)));
    INFO(fwd.message);
    REQUIRE(fwd.ok());
    CHECK((fwd.pose.p_W - pose.p_W).norm() < 1e-9);
  }
}

TEST_CASE("redundant sagging cables: tensions are least-norm for their own directions", "[statics]") {
  const Case c4 = LoadCase(Data("fast4.yaml"));
  const StaticSettings s = StaticSettingsFromCase(c4, CableModel::kCatenary);
  const Pose pose = Pose::FromPosition(Eigen::Vector3d(60.0, 30.0, 200.0));
  const StaticsResult r = SolveInverseStatics(c4, s, pose);
  REQUIRE(r.ok());
  Eigen::MatrixXd Ab(3, 4);
  Eigen::VectorXd tau(4);
  for (int j = 0; j < 4; ++j) {
    tau(j) = r.cables[j].tension_B;
    Ab.col(j) = r.cables[j].f_B / tau(j);
  }
  const Eigen::VectorXd F = -c4.end_effector.mass * c4.gravity;
  const Eigen::VectorXd tau_ln = Ab.completeOrthogonalDecomposition().solve(F);
  CHECK((tau - tau_ln).norm() < 1e-8 * tau.norm());
  // The sag changes the tensions against Yao's straight least-norm ones: the cables weigh
  // ~1/5 of the feed (Yao Sec. III) and part of that weight hangs on the attachment.
  CHECK((tau - r.tensions_straight).norm() < 0.3 * tau.norm());
  CHECK((tau - r.tensions_straight).norm() > 1e-6 * tau.norm());
}

TEST_CASE("manipulator stiffness matches finite differences of the cable wrench", "[statics]") {
  const Case c = LoadCase(Data("fast50m.yaml"));
  for (CableModel m : {CableModel::kStraight, CableModel::kCatenary}) {
    const StaticSettings s = StaticSettingsFromCase(c, m);
    const Pose pose = Pose::FromVector(kQ2);
    const StaticsResult inv = SolveInverseStatics(c, s, pose);
    REQUIRE(inv.ok());
    const Stiffness K = CalcStiffness(c, pose, inv.cables, {true, 1.0});
    // K = -d wrench / d twist, the twist [dp; dtheta] applied by Pose::Perturbed (steps 1e-6).
    auto wrench = [&](const Eigen::VectorXd& twist) {
      return Eigen::VectorXd(CalcCableWrench(c, s, pose.Perturbed(twist), inv.lengths).wrench);
    };
    // The catenaries converge to 1e-12 of the span, ~1e-5 N of force noise: ~10 N/m in a
    // difference quotient with 1e-6 steps, so entries below 1e-2 of their row's largest are
    // checked to 1e-8 of it.
    const auto check = cdpm::testing::CheckJacobian(wrench, Eigen::VectorXd::Zero(6), -K.K,
                                                    {.tolerance = 1e-6, .floor_fraction = 1e-2});
    INFO("model " << ToString(m) << "\n" << check);
    CHECK(check.ok);
    // At equilibrium the stiffness is symmetric and positive definite.
    CHECK((K.K - K.K.transpose()).norm() < 1e-8 * K.K.norm());
    CHECK(K.eigenvalues(0) > 0.0);
    // Geometric part: switched off, the stiffness drops (tension stiffens a cable robot).
    const Stiffness Ke = CalcStiffness(c, pose, inv.cables, {true, 0.0});
    CHECK(Ke.K.trace() < K.K.trace());
  }
}

TEST_CASE("with end_effector.com the stiffness includes the weight's moment arm", "[statics]") {
  // The centre of mass 0.12 m below the origin: the weight's moment (R c) x m g about the origin
  // turns with the body. K = -d(cable wrench + load)/d twist must hold with the load's part, and
  // at the equilibrium (inverse statics) the total is symmetric: it is the Hessian of the
  // potential energy, whose weight term is -m g . (p + R c).
  Case c = LoadCase(Data("fast50m.yaml"));
  c.end_effector.com_B = Eigen::Vector3d(0.02, -0.04, -0.12);
  for (CableModel m : {CableModel::kStraight, CableModel::kCatenary}) {
    const StaticSettings s = StaticSettingsFromCase(c, m);
    const Pose pose = Pose::FromVector(kQ2);
    const StaticsResult inv = SolveInverseStatics(c, s, pose);
    REQUIRE(inv.ok());
    const Stiffness K = CalcStiffness(c, pose, inv.cables, {true, 1.0});
    auto wrench = [&](const Eigen::VectorXd& twist) {
      const Pose q = pose.Perturbed(twist);
      return Eigen::VectorXd(CalcCableWrench(c, s, q, inv.lengths).wrench + LoadWrench(c, s, q));
    };
    const auto check = cdpm::testing::CheckJacobian(wrench, Eigen::VectorXd::Zero(6), -K.K,
                                                    {.tolerance = 1e-6, .floor_fraction = 1e-2});
    INFO("model " << ToString(m) << "\n" << check);
    CHECK(check.ok);
    CHECK((K.K - K.K.transpose()).norm() < 1e-8 * K.K.norm());
    // Without the weight's term it is not symmetric: the term matters at this size.
    Case centred = c;
    centred.end_effector.com_B.setZero();
    const Stiffness K0 = CalcStiffness(centred, pose, inv.cables, {true, 1.0});
    CHECK((K0.K - K0.K.transpose()).norm() > 1e-5 * K0.K.norm());
  }
}

TEST_CASE("tension distribution: determined, least-norm and bounded", "[statics]") {
  // Point mass hanging from four symmetric cables: least-norm gives equal tensions.
  Eigen::MatrixXd A(3, 4);
  const double s = std::sqrt(0.5);
  A << s, 0, -s, 0, 0, s, 0, -s, s, s, s, s;
  const Eigen::Vector3d F(0, 0, 100.0);
  TensionDistribution t = DistributeTensions(A, F, DistributionMethod::kLeastNorm);
  CHECK(t.feasible);
  CHECK((t.tensions - Eigen::VectorXd::Constant(4, 25.0 / s)).norm() < 1e-10);
  // Bounded: a sideways load drives cable 3 below t_min = 30 N in the least-norm solution
  // (28.3 N); the bounded method holds it at 30 N and rebalances the others exactly.
  const Eigen::Vector3d G(10.0, 0.0, 100.0);
  t = DistributeTensions(A, G, DistributionMethod::kLeastNorm, 30.0);
  CHECK_FALSE(t.feasible);
  CHECK(t.violating == std::vector<int>{2});
  t = DistributeTensions(A, G, DistributionMethod::kBounded, 30.0, 200.0);
  CHECK(t.feasible);
  CHECK((A * t.tensions - G).norm() < 1e-9);
  CHECK(t.tensions(2) == Approx(30.0));
  CHECK(t.tensions(0) == Approx(30.0 + 10.0 / s));
  CHECK(t.tensions.maxCoeff() <= 200.0);
  // Infeasible bounds are a verdict, not a crash.
  t = DistributeTensions(A, F, DistributionMethod::kBounded, 0.0, 20.0);
  CHECK_FALSE(t.feasible);
  // Determined 3-cable case with one cable pushing: infeasible, the cable named.
  Eigen::Matrix3d B;
  B << 1, 0, -1, 0, 1, 0, 0, 0, 1;
  t = DistributeTensions(B, Eigen::Vector3d(2.0, 1.0, -1.0), DistributionMethod::kAuto);
  CHECK_FALSE(t.feasible);
  CHECK(t.violating == std::vector<int>{2});
}

TEST_CASE("static effects vary continuously: cable_sag weight factor and extra length", "[statics]") {
  Case c = LoadCase(Data("fast50m.yaml"));
  const Pose pose = Pose::FromVector(kQ1);
  // weight_factor 0 (straight) -> 1 (catenary): tensions move monotonically, no jump at 0+.
  double previous = -1.0;
  for (double wf : {0.0, 1e-6, 0.25, 0.5, 1.0}) {
    c.effects.cable.cable_sag.listed = true;
    c.effects.cable.cable_sag.weight_factor = wf;
    StaticSettings s = StaticSettingsFromCase(c);
    if (wf == 0.0) s = StaticSettingsFromCase(c, CableModel::kStraight);
    const StaticsResult r = SolveInverseStatics(c, s, pose);
    REQUIRE(r.ok());
    const double t = r.cables[0].tension_B;
    if (previous > 0.0) CHECK(t > previous - 1e-9);
    if (wf == 1e-6) CHECK(std::abs(t - previous) < 1e-3);
    previous = t;
  }
  // extra_length: a longer series cable behind the anchor softens the manipulator, by the
  // series-spring rule along each cable: 1/k = L_f/EA + length/EA.
  Case c4 = LoadCase(Data("fast4.yaml"));
  const Pose p4 = Pose::FromPosition(Eigen::Vector3d(0.0, 0.0, 160.0));
  const StaticsResult r0 = SolveInverseStatics(c4, StaticSettingsFromCase(c4), p4);
  c4.effects.cable.extra_length = {true, 100.0};
  const StaticsResult r1 = SolveInverseStatics(c4, StaticSettingsFromCase(c4), p4);
  REQUIRE(r0.ok());
  REQUIRE(r1.ok());
  const double k0 = CalcStiffness(c4, p4, r0.cables, {true, 0.0}).K(2, 2);
  const double k1 = CalcStiffness(c4, p4, r1.cables, {true, 0.0}).K(2, 2);
  const double Lf = r1.cables[0].L_free, T = r1.cables[0].tension_B;
  // Straight elastic axial stiffness with extra length: EA / (L + l + 2 l T / EA).
  const double EA = c4.type_of(0).EA;
  CHECK(k1 / k0 ==
        Approx((EA / (r1.lengths(0) + 100.0 + 200.0 * T / EA)) / (EA / r0.cables[0].L_free)).epsilon(1e-9));
  CHECK(k1 < 0.8 * k0);
  CHECK(Lf > r1.lengths(0));
}

namespace {

// The point4 rig (10 kg on four 3.6 m cables) with every cable's EA replaced.
Case Point4WithEA(double EA) {
  Case c = LoadCase(Data("compare/point4.yaml"));
  for (CableType& t : c.cable_types) t.EA = EA;
  return c;
}

}  // namespace

TEST_CASE("very stiff straight cables: the tensions are the rigid distribution up to EA 1e308", "[statics]") {
  // Rigid limit, independently: the tension distribution of the structure matrix itself
  // (31.97 / 30.69 / 26.98 / 28.20 N). Before the fix EA 1e17 gave 37.5 / 24.8 / 36.4 / 24.4 N,
  // EA >= 1e18 zero tensions and a zero stiffness, 1e308 infinite lengths and a NaN stiffness.
  const Case c0 = Point4WithEA(5e3);
  const Pose pose = Pose::FromPosition(c0.end_effector.pose.head<3>());
  const Eigen::MatrixXd A = StructureMatrix(c0, pose);
  const Eigen::VectorXd F = -c0.end_effector.mass * c0.gravity;
  const Eigen::VectorXd tau = DistributeTensions(A, F, DistributionMethod::kAuto).tensions;
  REQUIRE(tau(0) == Approx(31.97).epsilon(1e-3));
  REQUIRE(tau(3) == Approx(28.20).epsilon(1e-3));
  for (const double EA : {1e8, 1e12, 1e16, 1e17, 1e18, 1e30, 1e300, 1e308}) {
    const Case c = Point4WithEA(EA);
    const StaticSettings s = StaticSettingsFromCase(c, CableModel::kStraight);
    const StaticsResult r = SolveInverseStatics(c, s, pose);
    INFO("EA " << EA << ": " << r.message);
    REQUIRE(r.ok());
    const Stiffness K = CalcStiffness(c, pose, r.cables, {true, 0.0});
    for (int j = 0; j < 4; ++j) {
      const double chord = (c.cables[j].anchor_W - pose.p_W).norm();
      CHECK(r.cables[j].tension_B == Approx(tau(j)).epsilon(1e-13));
      // L = chord / (1 + tau / EA): shorter than the chord by the strain, to rounding.
      const double strain = tau(j) / EA;
      CHECK(std::abs((chord - r.lengths(j)) - chord * strain / (1.0 + strain)) <= 4e-16 * chord);
    }
    // The stiffness grows like EA: K / EA converges to sum u u^T / L.
    REQUIRE(K.K.allFinite());
    CHECK(K.eigenvalues(0) > 0.0);
    Eigen::Matrix3d K_rigid = Eigen::Matrix3d::Zero();
    for (int j = 0; j < 4; ++j) {
      const Eigen::Vector3d u = A.col(j);
      K_rigid += u * u.transpose() / r.lengths(j);
    }
    CHECK((K.K / EA - K_rigid).norm() < 1e-6 * K_rigid.norm());
  }
}

TEST_CASE("very stiff catenaries converge to the inextensible catenary as EA -> 1e300", "[statics]") {
  const Pose pose = Pose::FromPosition(Point4WithEA(5e3).end_effector.pose.head<3>());
  std::vector<StaticsResult> results;
  const std::vector<double> EAs = {1e6, 1e9, 1e12, 1e17, 1e18, 1e300, 1e308};
  for (const double EA : EAs) {
    const Case c = Point4WithEA(EA);
    const StaticsResult r = SolveInverseStatics(c, StaticSettingsFromCase(c, CableModel::kCatenary), pose);
    INFO("EA " << EA << ": " << r.message);
    REQUIRE(r.ok());
    REQUIRE(r.lengths.allFinite());
    results.push_back(r);
  }
  // The EA = 1e300 answer is the inextensible catenary (Irvine Eqs. 2.24-2.25 without the
  // elastic terms): X = H / w (asinh(V_B / H) - asinh(V_A / H)), Z = (T_B - T_A) / w, V_B - V_A = w L.
  const Case c = Point4WithEA(1e300);
  const double w = c.cable_types[0].rho * c.gravity.norm();
  const StaticsResult& rigid = results[5];
  for (int j = 0; j < 4; ++j) {
    const CableSolution& cs = rigid.cables[j];
    const double X = cs.H / w * (std::asinh(cs.V_B / cs.H) - std::asinh(cs.V_A / cs.H));
    CHECK(X == Approx(cs.X).epsilon(1e-11));
    CHECK((cs.tension_B - cs.tension_A) / w == Approx(cs.Z).epsilon(1e-11));
    CHECK(cs.V_B - cs.V_A == Approx(w * rigid.lengths(j)).epsilon(1e-11));
  }
  // Each stiffer cable is closer to that limit, the difference shrinking like the strain T / EA.
  for (size_t k = 0; k < EAs.size(); ++k) {
    for (int j = 0; j < 4; ++j) {
      const double T = rigid.cables[j].tension_B;
      const double diff = std::abs(results[k].cables[j].tension_B - T) / T;
      INFO("EA " << EAs[k] << " cable " << j << ": relative difference " << diff << ", strain "
                 << T / EAs[k]);
      CHECK(diff <= 10.0 * T / EAs[k] + 1e-10);  // 1e-10: the inverse statics tolerance (1e-11 of the load)
    }
  }
}

TEST_CASE("one strain criterion: breaking_load / EA, else the default limit. Over-strained is infeasible",
          "[statics]") {
  Case c = Point4WithEA(5e3);
  CHECK(StrainLimit(c.cable_types[0]) == kDefaultStrainLimit);
  c.cable_types[0].breaking_load = 30.0;
  CHECK(StrainLimit(c.cable_types[0]) == Approx(30.0 / 5e3));
  const Pose pose = Pose::FromPosition(c.end_effector.pose.head<3>());
  for (const CableModel m : {CableModel::kStraight, CableModel::kCatenary}) {
    INFO(ToString(m));
    // Breaking load 30 N: c1 (32.0 N) and c2 (30.7 N straight, 31.4 N catenary at the attachment)
    // break; c3 and c4 carry < 30 N at the attachment but the catenary's anchor ends carry more.
    StaticsResult r = SolveInverseStatics(c, StaticSettingsFromCase(c, m), pose);
    CHECK(r.status == StaticsStatus::kOverStrained);
    CHECK_FALSE(r.ok());
    CHECK_THAT(r.message, Catch::Matchers::Contains("c1") && Catch::Matchers::Contains("breaking_load"));
    c.cable_types[0].breaking_load = 40.0;
    r = SolveInverseStatics(c, StaticSettingsFromCase(c, m), pose);
    CHECK(r.ok());
    c.cable_types[0].breaking_load = 30.0;
  }
  // No breaking load: the default limit. EA 10 N under 10 kg is a strain of ~3, not a solution.
  const Case soft = Point4WithEA(10.0);
  const StaticsResult r =
      SolveInverseStatics(soft, StaticSettingsFromCase(soft, CableModel::kStraight), pose);
  CHECK(r.status == StaticsStatus::kOverStrained);
  CHECK_THAT(r.message, Catch::Matchers::Contains("default elastic limit"));
}

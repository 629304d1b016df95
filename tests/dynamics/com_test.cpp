// end_effector.com: a centre of mass off the body frame's origin. The body frame stays the
// tracked frame; gravity acts at the centre of mass and the inertia is about it. Checked by
// physics, not by numbers of our own:
//  - equivalence: com = c with attachments a_j is the same body as com = 0 with attachments
//    a_j - c and the origin moved to the centre of mass (pose shifted by R c): statics, the
//    discretised equilibrium and a dynamic run (lumped, quasi_static) agree;
//  - a body hung from two points tilts until its centre of mass is below the line through them
//    (tan phi = c_y / c_z), in statics and in the dynamics' equilibrium;
//  - the compound pendulum about that line: omega^2 = m g d / (I_c + m d^2), from the modal
//    analysis (the dynamics' 6x6 mass matrix);
//  - without damping the energy (kinetic with the offset mass matrix, the weight at the centre
//    of mass) is conserved.
#include <cmath>
#include <string>
#include <vector>

#include <catch2/catch.hpp>

#include "cdpm/dynamics/cable_system.hpp"
#include "cdpm/dynamics/integrator.hpp"
#include "cdpm/dynamics/length_schedule.hpp"
#include "cdpm/dynamics/modal.hpp"
#include "cdpm/geometry/pose.hpp"
#include "cdpm/io/case_reader.hpp"
#include "cdpm/statics/inverse_statics.hpp"
#include "cdpm/statics/static_model.hpp"

using namespace cdpm;

namespace {

std::string Data(const std::string& name) { return std::string(CDPM_DATA_DIR) + "/" + name; }

const Eigen::Vector3d kCom(0.02, -0.04, -0.12);  // m, body frame (FAST 50 m's body: ~0.8 m across)

// FAST 50 m at rest (no drive) with the centre of mass at kCom (case 1), and the same body with
// its origin at the centre of mass (case 2): attachments a_j - c, pose shifted by R c.
struct Pair {
  Case c1, c2;
  Pose p1, p2;
};

Pair MakePair() {
  Pair p;
  p.c1 = LoadCase(Data("fast50m.yaml"));
  p.c1.drive = Drive{};
  p.c1.end_effector.com_B = kCom;
  p.c2 = p.c1;
  p.c2.end_effector.com_B.setZero();
  for (Cable& cable : p.c2.cables) cable.attachment_B -= kCom;
  p.p1 = Pose::FromVector(p.c1.end_effector.pose);
  p.p2 = p.p1;
  p.p2.p_W += p.p1.R_WB * kCom;
  p.c2.end_effector.pose.head<3>() = p.p2.p_W;
  return p;
}

// The pose of case 1 seen as case 2's: the body origin moved to the centre of mass.
Pose Shifted(const Pose& q) {
  Pose s = q;
  s.p_W += q.R_WB * kCom;
  return s;
}

double RotationAngle(const Eigen::Matrix3d& Ra, const Eigen::Matrix3d& Rb) {
  return Eigen::AngleAxisd(Ra.transpose() * Rb).angle();
}

// Two attachment points (-s, 0, 0) and (s, 0, 0) of the body frame, each held by two cables
// from anchors at y = -+0.4 m: the line through them is held, the body hangs about it.
std::string TwoPointRig(const std::string& com, double EA, const std::string& scheme, int nodes) {
  return "format: cdpm-case/1\nname: two-point hang\ngravity: [0, 0, -9.81]\n"
         "end_effector:\n  type: rigid_body\n  mass: 10.0\n  inertia: [0.05, 0.08, 0.1]\n"
         "  com: " +
         com +
         "\n  pose: [0, 0, 0, 0, 0, 0]\n"
         "cable_types:\n  rope: {EA: " +
         std::to_string(EA) +
         ", rho: 0.01}\n"
         "cables:\n"
         "  - {name: c1, type: rope, anchor: [-0.5, -0.4, 1.0], attachment: [-0.2, 0, 0], length: 1.1175}\n"
         "  - {name: c2, type: rope, anchor: [-0.5, 0.4, 1.0], attachment: [-0.2, 0, 0], length: 1.1175}\n"
         "  - {name: c3, type: rope, anchor: [0.5, -0.4, 1.0], attachment: [0.2, 0, 0], length: 1.1175}\n"
         "  - {name: c4, type: rope, anchor: [0.5, 0.4, 1.0], attachment: [0.2, 0, 0], length: 1.1175}\n"
         "discretization: {nodes: " +
         std::to_string(nodes) + ", scheme: " + scheme + ", quasi_static_cable_mass: none}\n";
}

}  // namespace

TEST_CASE("com: statics of a body with a centre-of-mass offset equal those of the shifted body",
          "[dynamics]") {
  const Pair p = MakePair();
  const StaticSettings s = StaticSettingsFromCase(p.c1);  // catenaries (cable_sag 1)
  REQUIRE(s.cable_model == CableModel::kCatenary);
  const StaticsResult r1 = SolveInverseStatics(p.c1, s, p.p1), r2 = SolveInverseStatics(p.c2, s, p.p2);
  INFO(r1.message << " / " << r2.message);
  REQUIRE(r1.ok());
  REQUIRE(r2.ok());
  const double Tmax = r1.tensions_straight.maxCoeff();
  for (int j = 0; j < p.c1.num_cables(); ++j) {
    CHECK(std::abs(r1.lengths(j) - r2.lengths(j)) < 1e-9);
    CHECK(std::abs(r1.cables[j].tension_A - r2.cables[j].tension_A) < 1e-8 * Tmax);
    CHECK(std::abs(r1.cables[j].tension_B - r2.cables[j].tension_B) < 1e-8 * Tmax);
  }
  // The offset matters: the body whose centre of mass is at its origin needs other lengths.
  Case centred = p.c1;
  centred.end_effector.com_B.setZero();
  const StaticsResult r0 = SolveInverseStatics(centred, s, p.p1);
  REQUIRE(r0.ok());
  CHECK((r0.lengths - r1.lengths).cwiseAbs().maxCoeff() > 1e-4);
  // Forward statics from those lengths, from a guess 2 cm and 0.02 rad away: the poses are the
  // same body's.
  Vector6d d;
  d << 0.02, -0.01, 0.015, 0.01, -0.02, 0.015;
  const StaticsResult f1 = SolveForwardStatics(p.c1, s, r1.lengths, p.p1.Perturbed(d));
  const StaticsResult f2 = SolveForwardStatics(p.c2, s, r1.lengths, p.p2.Perturbed(d));
  INFO(f1.message << " / " << f2.message);
  REQUIRE(f1.ok());
  REQUIRE(f2.ok());
  INFO("forward statics: origin " << (f1.pose.p_W - p.p1.p_W).norm() << " m from the inverse statics' pose");
  CHECK((f1.pose.p_W - p.p1.p_W).norm() < 1e-8);
  CHECK(RotationAngle(f1.pose.R_WB, p.p1.R_WB) < 1e-8);
  CHECK((Shifted(f1.pose).p_W - f2.pose.p_W).norm() < 1e-8);
  CHECK(RotationAngle(f1.pose.R_WB, f2.pose.R_WB) < 1e-8);
  // A pose path is the body frame's: with its waypoints shifted by R c, case 2's lengths at the
  // waypoints are case 1's (between them the two paths differ: each moves its own origin along a
  // straight segment).
  Vector6d step;
  step << 0.05, -0.03, 0.04, 0.02, -0.02, 0.01;
  auto path = [&](Case k, bool shift) {
    k.drive.kind = Drive::Kind::kPosePath;
    k.drive.pose_path.statics = CableModel::kCatenary;
    for (const double t : {0.0, 0.1}) {
      Vector6d w = p.c1.end_effector.pose + (t / 0.1) * step;
      if (shift) w.head<3>() += RotationFromEulerXYZ(w.tail<3>()) * kCom;
      k.drive.pose_path.waypoints.emplace_back(t, w);
    }
    return MakeLengthSchedule(k, r1.lengths, kPathSampling, 0.1);
  };
  const LengthSchedule s1 = path(p.c1, false), s2 = path(p.c2, true);
  for (const double t : {0.0, 0.1}) {
    INFO("t = " << t << " s: lengths " << s1.At(t).transpose() << " / " << s2.At(t).transpose());
    CHECK((s1.At(t) - s2.At(t)).cwiseAbs().maxCoeff() < 1e-9);
  }
  CHECK((s1.At(0.1) - s1.At(0.0)).cwiseAbs().maxCoeff() > 1e-3);  // the path moves the lengths
}

TEST_CASE("com: the dynamics of a body with a centre-of-mass offset equal those of the shifted body",
          "[dynamics]") {
  const Pair p = MakePair();
  const Eigen::VectorXd L = SolveInverseStatics(p.c1, StaticSettingsFromCase(p.c1), p.p1).lengths;
  REQUIRE(L.size() == p.c1.num_cables());
  for (const Scheme scheme : {Scheme::kLumped, Scheme::kQuasiStatic}) {
    DYNAMIC_SECTION(ToString(scheme)) {
      DynamicOptions o;
      o.nodes = 7;
      o.scheme = scheme;
      const CableSystem s1(p.c1, MakeLengthSchedule(p.c1, L), o), s2(p.c2, MakeLengthSchedule(p.c2, L), o);
      const EquilibriumResult e1 = s1.SolveEquilibrium(0.0, p.p1), e2 = s2.SolveEquilibrium(0.0, p.p2);
      INFO(e1.message << " / " << e2.message);
      REQUIRE(e1.ok());
      REQUIRE(e2.ok());
      const Pose q1 = s1.BodyPose(e1.y), q2 = s2.BodyPose(e2.y);
      INFO("equilibrium: shifted pose differs by " << (Shifted(q1).p_W - q2.p_W).norm() << " m, "
                                                   << RotationAngle(q1.R_WB, q2.R_WB) << " rad");
      CHECK((Shifted(q1).p_W - q2.p_W).norm() < 1e-9);
      CHECK(RotationAngle(q1.R_WB, q2.R_WB) < 1e-9);
      // Released with a twist: the origin's velocity v and omega in case 1, the centre of mass's
      // v + omega x R c in case 2.
      const Eigen::Vector3d v(0.1, -0.05, 0.05), w(0.05, -0.03, 0.04);
      Vector6d tw1, tw2;
      tw1 << v, w;
      tw2 << v + w.cross(q1.R_WB * kCom), w;
      Eigen::VectorXd y1 = e1.y, y2 = e2.y;
      s1.ApplyInitialOffset(y1, Vector6d::Zero(), tw1);
      s2.ApplyInitialOffset(y2, Vector6d::Zero(), tw2);
      std::vector<double> times;
      for (int k = 0; k <= 30; ++k) times.push_back(0.05 * k);
      IntegratorOptions io;
      io.kind = IntegratorKind::kArkodeErk;
      io.rtol = 1e-10;
      io.atol = 1e-12;
      auto run = [&](const CableSystem& sys, const Eigen::VectorXd& y0, std::vector<Eigen::VectorXd>& ys) {
        CableSystem::Workspace ws = sys.MakeWorkspace();
        return Integrate([&](double t, const Eigen::Ref<const Eigen::VectorXd>& yy,
                             Eigen::Ref<Eigen::VectorXd> yd) { return sys.EvalRhs(t, yy, yd, ws); },
                         0.0, y0, times,
                         [&](double, const Eigen::VectorXd& yy) {
                           ys.push_back(yy);
                           return true;
                         },
                         io);
      };
      std::vector<Eigen::VectorXd> ys1, ys2;
      const IntegrationOutcome o1 = run(s1, y1, ys1), o2 = run(s2, y2, ys2);
      INFO(o1.message << " / " << o2.message);
      REQUIRE(o1.ok());
      REQUIRE(o2.ok());
      REQUIRE(ys1.size() == times.size());
      REQUIRE(ys2.size() == times.size());
      CableSystem::Workspace w1 = s1.MakeWorkspace(), w2 = s2.MakeWorkspace();
      const int n = p.c1.num_cables();
      Eigen::VectorXd TA1(n), TB1(n), TA2(n), TB2(n);
      double dp = 0.0, dr = 0.0, dT = 0.0, motion = 0.0, turn = 0.0, Tscale = 0.0;
      for (std::size_t k = 0; k < times.size(); ++k) {
        const Pose a = s1.BodyPose(ys1[k]), b = s2.BodyPose(ys2[k]);
        dp = std::max(dp, (Shifted(a).p_W - b.p_W).norm());
        dr = std::max(dr, RotationAngle(a.R_WB, b.R_WB));
        motion = std::max(motion, (a.p_W - q1.p_W).norm());
        turn = std::max(turn, RotationAngle(a.R_WB, q1.R_WB));
        s1.EndTensions(times[k], ys1[k], TA1, TB1, w1);
        s2.EndTensions(times[k], ys2[k], TA2, TB2, w2);
        dT = std::max({dT, (TA1 - TA2).cwiseAbs().maxCoeff(), (TB1 - TB2).cwiseAbs().maxCoeff()});
        Tscale = std::max(Tscale, TA1.cwiseAbs().maxCoeff());
      }
      INFO("1.5 s: motion " << motion << " m, " << turn << " rad; differences " << dp << " m, " << dr
                            << " rad, tensions " << dT << " N of " << Tscale << " N");
      CHECK(motion > 2e-3);  // the run moves (the cables hold the body: a few mm)
      CHECK(turn > 2e-3);
      CHECK(dp < 1e-7);
      CHECK(dr < 1e-7);
      CHECK(dT < 1e-5 * Tscale);
    }
  }
}

TEST_CASE("com: a body hung from two points tilts until its centre of mass is below them", "[dynamics]") {
  // Centre of mass c = (0, c_y, c_z) off the line of the attachments (the body's x axis): by the
  // rig's mirror symmetry the line stays on the world x axis's vertical plane, and the cables'
  // forces, acting on the line, have no moment about it, so the weight has none either: the body
  // turns about x by phi with (R c)_y = c_y cos phi - c_z sin phi = 0, tan phi = c_y / c_z,
  // whatever the cables' stretch and sag.
  const double cy = 0.1, cz = -0.3;
  const double phi = std::atan(cy / cz);  // -0.3218 rad
  const Case c = ParseCase(TwoPointRig("[0, 0.1, -0.3]", 1e6, "lumped", 5), "two_point.yaml", ".");
  auto check = [&](const Pose& q) {
    const Eigen::Vector3d com_W = q.Transform(c.end_effector.com_B);
    const Eigen::AngleAxisd aa(q.R_WB);
    INFO("rotation " << aa.angle() << " rad about " << aa.axis().transpose() << "; closed form " << phi
                     << " rad about x; centre of mass at y = " << com_W.y()
                     << ", origin at y = " << q.p_W.y());
    CHECK(std::abs(q.p_W.y()) < 1e-9);
    CHECK(std::abs(com_W.y()) < 1e-9);
    CHECK(com_W.z() < q.p_W.z() - 0.3);  // below the line, |c| = 0.316 m
    const Eigen::Vector3d rv = aa.angle() * aa.axis();
    CHECK(std::abs(rv.x() - phi) < 1e-8);
    CHECK(std::abs(rv.y()) < 1e-8);
    CHECK(std::abs(rv.z()) < 1e-8);
  };
  SECTION("forward statics, straight and catenary cables") {
    // Without the weight's moment-arm term in the stiffness the Newton matrix would be singular
    // here: the cables give no stiffness about the line through their attachments.
    Eigen::VectorXd L = Eigen::VectorXd::Constant(4, 1.1175);
    for (const CableModel model : {CableModel::kStraight, CableModel::kCatenary}) {
      const StaticsResult r = SolveForwardStatics(c, StaticSettingsFromCase(c, model), L, Pose{});
      INFO(ToString(model) << ": " << r.message);
      REQUIRE(r.ok());
      check(r.pose);
    }
  }
  for (const Scheme scheme : {Scheme::kLumped, Scheme::kQuasiStatic}) {
    DYNAMIC_SECTION("equilibrium of the " << ToString(scheme) << " scheme") {
      DynamicOptions o;
      o.scheme = scheme;
      const CableSystem sys(c, MakeLengthSchedule(c, Eigen::VectorXd::Constant(4, 1.1175)), o);
      const EquilibriumResult e = sys.SolveEquilibrium(0.0, Pose{});
      INFO(e.message);
      REQUIRE(e.ok());
      check(sys.BodyPose(e.y));
    }
  }
}

TEST_CASE("com: the body swings about the line of its attachments as a compound pendulum", "[dynamics]") {
  // Centre of mass d = 0.25 m below the line through the two attachment points, which stiff
  // massless cables hold (quasi_static, no cable inertia): a compound pendulum about the line,
  // omega^2 = m g d / (I_xx + m d^2). The line is not fixed: its lateral stiffness k ~ 4e6 N/m
  // couples the swing to a sideways motion, a relative frequency error of order m omega^2 / k
  // ~ 1e-4.
  const double m = 10.0, g = 9.81, d = 0.25, Ixx = 0.05;
  const double omega = std::sqrt(m * g * d / (Ixx + m * d * d));
  const Case c = ParseCase(TwoPointRig("[0, 0, -0.25]", 1e7, "quasi_static", 5), "pendulum.yaml", ".");
  DynamicOptions o;
  o.scheme = Scheme::kQuasiStatic;
  const ModalAnalysis ma = CalcModes(c, 0.0, o, 0);
  INFO(ma.message);
  REQUIRE(ma.ok);
  REQUIRE(!ma.modes.empty());
  const Mode& first = ma.modes.front();
  Eigen::Index imax = 0;
  first.body_shape.cwiseAbs().maxCoeff(&imax);
  const double f = omega / (2.0 * M_PI);
  INFO("lowest mode " << first.frequency << " Hz, closed form " << f << " Hz; shape "
                      << first.body_shape.transpose() << "; body fraction " << first.body_fraction);
  CHECK(imax == 3);  // rotation about x
  CHECK(std::abs(first.frequency / f - 1.0) < 5e-4);
  CHECK(first.body_fraction == Approx(1.0).margin(1e-12));  // massless cables
  // (The next one, ~1.04 Hz, is the rig's own swing in the x-z plane: each attachment is held in
  // the plane of its two cables only, so the body can sway along x while turning about y. The
  // mirror symmetry keeps it apart from the swing about x.)
}

TEST_CASE("com: without damping the energy of a body with a centre-of-mass offset is conserved",
          "[dynamics]") {
  // Lumped scheme at fixed lengths: the energy with the offset body's kinetic energy (its 6x6
  // mass matrix about the origin) and the weight at its centre of mass is an invariant; a wrong
  // moment of the weight or a wrong mass matrix breaks it.
  const Pair p = MakePair();
  const Eigen::VectorXd L = SolveInverseStatics(p.c1, StaticSettingsFromCase(p.c1), p.p1).lengths;
  DynamicOptions o;
  o.nodes = 7;
  o.scheme = Scheme::kLumped;
  const CableSystem sys(p.c1, MakeLengthSchedule(p.c1, L), o);
  const EquilibriumResult e = sys.SolveEquilibrium(0.0, p.p1);
  INFO(e.message);
  REQUIRE(e.ok());
  CableSystem::Workspace ws = sys.MakeWorkspace(), we = sys.MakeWorkspace();
  const double E_eq = sys.Energy(0.0, e.y, we);
  Eigen::VectorXd y = e.y;
  Vector6d tw;
  tw << 0.1, -0.05, 0.05, 0.08, -0.05, 0.06;
  sys.ApplyInitialOffset(y, Vector6d::Zero(), tw);
  const double E0 = sys.Energy(0.0, y, we);
  std::vector<double> times;
  for (int k = 0; k <= 40; ++k) times.push_back(0.05 * k);
  IntegratorOptions io;
  io.kind = IntegratorKind::kArkodeErk;
  io.rtol = 1e-10;
  io.atol = 1e-12;
  double worst = 0.0;
  const IntegrationOutcome out =
      Integrate([&](double t, const Eigen::Ref<const Eigen::VectorXd>& yy,
                    Eigen::Ref<Eigen::VectorXd> yd) { return sys.EvalRhs(t, yy, yd, ws); },
                0.0, y, times,
                [&](double t, const Eigen::VectorXd& yy) {
                  worst = std::max(worst, std::abs(sys.Energy(t, yy, we) - E0));
                  return true;
                },
                io);
  INFO(out.message);
  REQUIRE(out.ok());
  INFO("energy put in " << E0 - E_eq << " J, worst change over 2 s " << worst << " J");
  CHECK(E0 - E_eq > 0.5);
  CHECK(worst < 1e-5 * (E0 - E_eq));
}

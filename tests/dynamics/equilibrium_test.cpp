// The static equilibrium of the discretised system (CableSystem::SolveEquilibrium /
// Equilibrate): banded per-cable solves whose storage is linear in the nodes, a robust start
// far from the answer, bounded work, and failures reported with their cause.
#include <cmath>
#include <string>

#include <catch2/catch.hpp>

#include "cdpm/dynamics/cable_system.hpp"
#include "cdpm/dynamics/length_schedule.hpp"
#include "cdpm/dynamics/simulation.hpp"
#include "cdpm/io/case_reader.hpp"
#include "cdpm/statics/inverse_statics.hpp"

using namespace cdpm;

namespace {

std::string Data(const std::string& name) { return std::string(CDPM_DATA_DIR) + "/" + name; }

// The body's acceleration at the state (m/s^2): zero at an equilibrium.
double BodyAcceleration(const CableSystem& sys, const Eigen::VectorXd& y) {
  CableSystem::Workspace ws = sys.MakeWorkspace();
  Eigen::VectorXd f(sys.size());
  REQUIRE(sys.EvalRhs(0.0, y, f, ws));
  return f.segment<3>(sys.body_offset() + 3).norm();
}

// One 30 m cable (EA 5e4 N, 0.1 kg/m) from the origin to a 10 kg point mass whose case pose is
// 3 m from the anchor: the cable is ten times its chord.
Case LongCable(Scheme scheme) {
  const std::string yaml =
      "format: cdpm-case/1\nname: long cable\ngravity: [0, 0, -9.81]\n"
      "end_effector: {type: point_mass, mass: 10.0, pose: [3.0, 0.0, 0.0]}\n"
      "cable_types: {rope: {EA: 5.0e4, rho: 0.1}}\n"
      "cables:\n  - {name: c1, type: rope, anchor: [0, 0, 0], length: 30.0}\n"
      "discretization: {nodes: 11, scheme: " +
      std::string(ToString(scheme)) + "}\n";
  return ParseCase(yaml, "long_cable.yaml", ".");
}

}  // namespace

TEST_CASE("equilibrium with thousands of nodes per cable: banded storage, linear in the nodes",
          "[dynamics]") {
  // Four 3.6 m cables at 2000 nodes each: 48 000 states. A dense Newton matrix per cable would
  // be (3 x 1998)^2 doubles = 290 MB each (with the former dense scratch, twice that); the band
  // is 3 x 1998 x (3 bw + 1) doubles, 1.2 MB for du2012.
  const Case c = LoadCase(Data("compare/point4.yaml"));
  for (const Scheme scheme : {Scheme::kLumped, Scheme::kDu2012}) {
    INFO(ToString(scheme));
    DynamicOptions o;
    o.scheme = scheme;
    o.nodes = 2000;
    const CableSystem sys(c, MakeLengthSchedule(c, InitialLengths(c, CableModel::kCatenary)), o);
    const EquilibriumResult eq = sys.SolveEquilibrium(0.0, Pose::FromPosition(c.end_effector.pose.head<3>()));
    INFO(eq.message);
    REQUIRE(eq.ok());
    const long unknowns = 3L * (o.nodes - 2);  // one cable's interior node coordinates
    const int bw = scheme == Scheme::kLumped ? 5 : 8;
    CHECK(eq.stats.matrix_entries == unknowns * (3 * bw + 1));
    CHECK(eq.stats.matrix_entries < 100L * o.nodes);
    CHECK(BodyAcceleration(sys, eq.y) < 1e-6 * 9.81);
    // The same body pose as at 5 nodes within the discretisation's effect on the sag (~mm).
    const CableSystem coarse(c, MakeLengthSchedule(c, InitialLengths(c, CableModel::kCatenary)));
    const EquilibriumResult eq5 =
        coarse.SolveEquilibrium(0.0, Pose::FromPosition(c.end_effector.pose.head<3>()));
    REQUIRE(eq5.ok());
    CHECK((sys.BodyPose(eq.y).p_W - coarse.BodyPose(eq5.y).p_W).norm() < 5e-3);
  }
}

TEST_CASE("equilibrium from a guess 0.11 m off on four 3.6 m cables", "[dynamics]") {
  // Regression: KINSOL stopped at its iteration limit in cable c1's node solve from the case's
  // pose, and cdpm_dyn exited 2 as if the input were bad. The start is now the straight-cable
  // equilibrium near the guess.
  Case c = LoadCase(Data("compare/point4.yaml"));
  const CableSystem sys(c, MakeLengthSchedule(c, InitialLengths(c, CableModel::kCatenary)));
  const EquilibriumResult near = sys.SolveEquilibrium(0.0, Pose::FromPosition({0.1, 0.05, 0.0}));
  INFO(near.message);
  REQUIRE(near.ok());
  for (const Eigen::Vector3d& guess : {Eigen::Vector3d(0.21, 0.05, 0.0), Eigen::Vector3d(0.1, -0.06, 0.0),
                                       Eigen::Vector3d(0.0, 0.0, 0.5), Eigen::Vector3d(-1.0, 1.0, -1.0)}) {
    const EquilibriumResult eq = sys.SolveEquilibrium(0.0, Pose::FromPosition(guess));
    INFO("guess " << guess.transpose() << ": " << eq.message);
    REQUIRE(eq.ok());
    // The same (unique) equilibrium.
    CHECK((sys.BodyPose(eq.y).p_W - sys.BodyPose(near.y).p_W).norm() < 1e-9);
  }
}

TEST_CASE("equilibrium of one 30 m cable over a 3 m chord: the mass hangs below the anchor", "[dynamics]") {
  // Regression: the wrench balance stalled at 1.13 of the weight (the cable slack at the guess).
  // Closed form: the body hangs straight below the anchor, and the cable stretches by
  // (M g L + rho g L^2 / 2) / EA.
  for (const Scheme scheme : {Scheme::kLumped, Scheme::kDu2012}) {
    INFO(ToString(scheme));
    const Case c = LongCable(scheme);
    const CableSystem sys(c, MakeLengthSchedule(c, Eigen::VectorXd::Constant(1, 30.0)));
    const EquilibriumResult eq = sys.SolveEquilibrium(0.0, Pose::FromPosition({3.0, 0.0, 0.0}));
    INFO(eq.message);
    REQUIRE(eq.ok());
    const Eigen::Vector3d p = sys.BodyPose(eq.y).p_W;
    const double EA = 5e4, rho = 0.1, L = 30.0, M = 10.0, g = 9.81;
    const double z = -(L + (M * g * L + 0.5 * rho * g * L * L) / EA);
    INFO("body at " << p.transpose() << ", expected z " << z);
    CHECK(std::hypot(p.x(), p.y()) < 1e-9);
    // Lumped: exact for the discrete chain too (element k carries the weight below it, the
    // half segment at the body included), to the solver's tolerance. du2012 measures strain as
    // (|r_s|^2 - 1) / 2 with T = EA eps / (1 + eps): its stretch differs at order eps ~ 2e-3.
    const double tol = scheme == Scheme::kLumped ? 1e-7 : 1e-2 * (-z - L);
    CHECK(std::abs(p.z() - z) < tol);
    CHECK(BodyAcceleration(sys, eq.y) < 1e-6 * g);
  }
}

TEST_CASE("an equilibrium the solver cannot find is a solver failure with its cause, not bad input",
          "[dynamics]") {
  // Starved of iterations the t = 0 solve fails: Simulate reports it in the outcome (cdpm_dyn:
  // exit 1, failed.json) instead of throwing cdpm::Error (exit 2).
  const Case c = LoadCase(Data("compare/point4.yaml"));
  SimulationSettings s = SimulationSettingsFromCase(c);
  s.t_end = 0.1;
  s.equilibrium.max_outer_iterations = 1;
  s.equilibrium.max_inner_iterations = 1;
  s.equilibrium.continuation_steps = 1;
  Trajectory tr;
  REQUIRE_NOTHROW(tr = Simulate(c, s));
  CHECK_FALSE(tr.outcome.ok());
  CHECK(tr.outcome.t_reached == 0.0);
  CHECK(tr.t.empty());
  CHECK_THAT(tr.outcome.message, Catch::Matchers::Contains("static equilibrium at t = 0"));
  CHECK_THAT(tr.outcome.message, Catch::Matchers::Contains("KINSol"));
}

TEST_CASE("the equilibrium's work is bounded: a spent budget is reported, not ground on", "[dynamics]") {
  const Case c = LoadCase(Data("fast50m.yaml"));
  const CableSystem sys(c, MakeLengthSchedule(c, InitialLengths(c, CableModel::kCatenary)));
  EquilibriumOptions opt;
  opt.max_cable_solves = 10;  // fewer than one wrench evaluation's difference quotients need
  const EquilibriumResult eq = sys.SolveEquilibrium(0.0, Pose::FromVector(c.end_effector.pose), opt);
  CHECK(eq.status == EquilibriumStatus::kBudgetExceeded);
  CHECK(eq.stats.cable_solves <= 11);
  CHECK_THAT(eq.message, Catch::Matchers::Contains("10 cable node solves"));
  // With the default budget it converges, in a handful of outer iterations.
  const EquilibriumResult ok = sys.SolveEquilibrium(0.0, Pose::FromVector(c.end_effector.pose));
  INFO(ok.message);
  REQUIRE(ok.ok());
  CHECK(ok.stats.outer_iterations < 20);
  CHECK(ok.stats.continuation_steps == 0);
}

TEST_CASE(
    "FAST 50 m, lumped, driven by a length table q1 -> q3: the static reference is found with bounded work",
    "[dynamics]") {
  // The shape of issue 11's hang, shortened: lengths from catenary inverse statics along
  // q1 -> q3 with cosine velocity ramps, at 100 Hz, then held; scheme lumped, 21 nodes. Every
  // reference solve must converge, each within a tenth of the default budget.
  Case c = LoadCase(Data("fast50m.yaml"));
  Vector6d q1, q3;
  q1 << 1.00, 1.00, 15.00, 0.0816, -0.0813, 3.108;
  q3 << 2.50, 1.50, 16.2, 0.135, -0.263, 3.121;
  const double T = 1.0, ramp = 0.25, v = 1.0 / (T - ramp);  // path parameter 0 -> 1 in T
  auto s_of = [&](double t) {
    auto up = [&](double u) { return v * (0.5 * u - ramp / (2.0 * M_PI) * std::sin(M_PI * u / ramp)); };
    if (t <= 0.0) return 0.0;
    if (t >= T) return 1.0;
    if (t < ramp) return up(t);
    if (t <= T - ramp) return up(ramp) + v * (t - ramp);
    return 1.0 - up(T - t);
  };
  const int K = 121;  // 0 .. 1.2 s at 100 Hz
  c.drive = Drive{};
  c.drive.kind = Drive::Kind::kLengths;
  c.drive.lengths.t.resize(K);
  c.drive.lengths.L.resize(K, c.num_cables());
  const StaticSettings st = StaticSettingsFromCase(c, CableModel::kCatenary);
  for (int k = 0; k < K; ++k) {
    const double t = 0.01 * k;
    const StaticsResult r = SolveInverseStatics(c, st, Pose::FromVector(q1 + s_of(t) * (q3 - q1)));
    REQUIRE(r.ok());
    c.drive.lengths.t(k) = t;
    c.drive.lengths.L.row(k) = r.lengths.transpose();
  }
  SimulationSettings s = SimulationSettingsFromCase(c);
  s.t_end = 1.2;
  s.model.scheme = Scheme::kLumped;
  const Trajectory tr = Simulate(c, s);
  INFO(tr.outcome.message << " / " << tr.static_reference_message);
  REQUIRE(tr.outcome.ok());
  CHECK(tr.static_reference_failures == 0);
  // The static pose at the end is q3 (the lengths were planned for it).
  const Eigen::VectorXd end = tr.static_pose.row(tr.static_pose.rows() - 1).transpose();
  CHECK((end.head<3>() - q3.head<3>()).norm() < 1e-3);
  // One reference solve mid-path, warm-started from the t = 0 equilibrium: bounded work.
  const CableSystem sys(c, MakeLengthSchedule(c, Eigen::VectorXd()), s.model);
  const EquilibriumResult eq0 = sys.SolveEquilibrium(0.0, Pose::FromVector(q1));
  REQUIRE(eq0.ok());
  const EquilibriumResult mid = sys.Equilibrate(0.5, eq0.y);
  INFO(mid.message);
  REQUIRE(mid.ok());
  CHECK(mid.stats.cable_solves < EquilibriumOptions{}.max_cable_solves / 10);
}

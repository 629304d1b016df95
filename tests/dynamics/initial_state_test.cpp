// initial_state.pose / pose_offset / velocity (issue 13, section 2): the given state is projected
// onto the cables (CableSystem::ConsistentState) and the nodes start on their static shapes, so
// the run starts without axial ringing; the pulley + pose_offset defect (an inconsistent t = 0
// cable state) is gone.
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <catch2/catch.hpp>

#include <Eigen/SVD>

#include "cdpm/dynamics/cable_system.hpp"
#include "cdpm/dynamics/integrator.hpp"
#include "cdpm/dynamics/simulation.hpp"
#include "cdpm/io/case_reader.hpp"

using namespace cdpm;

namespace {

// A small real rig (issue 13): a 2 kg platform on four 1.6 m cables from anchors 1.3 m above it,
// optionally over swivel pulleys per cable.
std::string SmallRig(const std::string& scheme, bool pulleys, const std::string& initial_state) {
  const char* anchors[4] = {"[0.8, 0.8, 1.5]", "[-0.8, 0.8, 1.5]", "[-0.8, -0.8, 1.5]", "[0.8, -0.8, 1.5]"};
  const char* attach[4] = {"[0.1, 0.1, 0.05]", "[-0.1, 0.1, 0.05]", "[-0.1, -0.1, 0.05]",
                           "[0.1, -0.1, 0.05]"};
  // Equal lengths: all four cables taut at the equilibrium (with 15 mm differences one hangs
  // slack, which du2012's node solve does not find: see the report of issue 13).
  const char* lengths[4] = {"1.595", "1.595", "1.595", "1.595"};
  std::string y =
      "format: cdpm-case/1\nname: small rig\ngravity: [0, 0, -9.81]\n"
      "end_effector:\n  type: rigid_body\n  mass: 2.0\n  inertia: [0.012, 0.012, 0.02]\n"
      "  pose: [0, 0, 0.2, 0, 0, 0]\n"
      "cable_types:\n  rope:\n    EA: 2.0e4\n    rho: 0.02\n"
      "discretization:\n  nodes: 11\n  scheme: " +
      scheme + "\ncables:\n";
  for (int j = 0; j < 4; ++j) {
    y += "  - name: c" + std::to_string(j + 1) + "\n    type: rope\n    anchor: " + anchors[j] +
         "\n    attachment: " + attach[j] + "\n    length: " + lengths[j] + "\n";
    if (pulleys) y += "    pulley: {radius: 0.025, axis: [0, 0, 1]}\n";
  }
  if (!initial_state.empty()) y += "initial_state:\n" + initial_state;
  return y;
}

Case Parse(const std::string& yaml) { return ParseCase(yaml, "small_rig.yaml", "."); }

CableSystem MakeSystem(const Case& c) {
  return CableSystem(c, MakeLengthSchedule(c, InitialLengths(c, CableModel::kCatenary)));
}

std::string Pose6(const Vector6d& q) {
  char buf[200];
  std::snprintf(buf, sizeof buf, "[%.17g, %.17g, %.17g, %.17g, %.17g, %.17g]", q(0), q(1), q(2), q(3), q(4),
                q(5));
  return buf;
}

// The attachment tensions over [0, t_end] from y0, every dt (arkode_erk, tight tolerances).
Eigen::MatrixXd TensionHistory(const CableSystem& sys, const Eigen::VectorXd& y0, double t_end, double dt) {
  CableSystem::Workspace ws = sys.MakeWorkspace(), out_ws = sys.MakeWorkspace();
  std::vector<double> times;
  for (int k = 0; k * dt <= t_end + 1e-12; ++k) times.push_back(k * dt);
  Eigen::MatrixXd T(static_cast<Eigen::Index>(times.size()), sys.num_cables());
  Eigen::VectorXd TA(sys.num_cables()), TB(sys.num_cables());
  Eigen::Index k = 0;
  IntegratorOptions io;
  io.kind = IntegratorKind::kArkodeErk;
  io.rtol = 1e-8;
  io.atol = 1e-10;
  const IntegrationOutcome out =
      Integrate([&](double t, const Eigen::Ref<const Eigen::VectorXd>& y,
                    Eigen::Ref<Eigen::VectorXd> yd) { return sys.EvalRhs(t, y, yd, ws); },
                0.0, y0, times,
                [&](double t, const Eigen::VectorXd& y) {
                  sys.EndTensions(t, y, TA, TB, out_ws);
                  T.row(k++) = TB.transpose();
                  return true;
                },
                io);
  REQUIRE(out.ok());
  return T;
}

// The axial ringing: max over [t_from, end - window] of |T - smooth(T)| relative to the static
// tension, worst cable, smooth() a triangular moving average over 2 x `window` (two passes of a
// centred box of `window`): it passes 95 % of the body's slow swing and rocking modes (0.5 to
// 3 Hz on the rig here) and 0.5 % of its axial bounce (21.5 Hz) and of the cables' faster modes,
// so the difference is the ringing.
double Ringing(const Eigen::MatrixXd& T, const Eigen::VectorXd& T_static, double dt, double t_from,
               double window) {
  const Eigen::Index h = static_cast<Eigen::Index>(std::lround(0.5 * window / dt)), K = T.rows();
  auto box = [&](const Eigen::VectorXd& x) {
    Eigen::VectorXd out = x;
    for (Eigen::Index k = h; k + h < K; ++k) out(k) = x.segment(k - h, 2 * h + 1).mean();
    return out;
  };
  double worst = 0.0;
  for (Eigen::Index j = 0; j < T.cols(); ++j) {
    const Eigen::VectorXd x = T.col(j), smooth = box(box(x));
    for (Eigen::Index k = static_cast<Eigen::Index>(std::lround(t_from / dt)); k + 2 * h < K; ++k)
      worst = std::max(worst, std::abs(x(k) - smooth(k)) / T_static(j));
  }
  return worst;
}

}  // namespace

TEST_CASE("initial state: a measured pose is projected onto the taut cables' chord lengths", "[dynamics]") {
  const Case c = Parse(SmallRig("du2012", false, ""));
  const CableSystem sys = MakeSystem(c);
  const EquilibriumResult eq = sys.SolveEquilibrium(0.0, Pose::FromVector(c.end_effector.pose));
  INFO(eq.message);
  REQUIRE(eq.ok());
  const Pose p_eq = sys.BodyPose(eq.y);
  std::vector<double> chord0;
  for (int j = 0; j < 4; ++j) chord0.push_back(sys.ChordLength(j, p_eq));

  // The equilibrium itself is consistent: not moved.
  const ConsistentStateResult same = sys.ConsistentState(0.0, eq.y, p_eq, Vector6d::Zero());
  REQUIRE(same.ok);
  CHECK(same.constraints == 4);
  CHECK(same.translation < 1e-12);
  CHECK(same.rotation < 1e-12);

  // The chords' Jacobian at the equilibrium (differences of ChordLength) in the projection's
  // metric (rotations times L_w): its null space holds the swings (lengths held to first
  // order), its row space the stretching motions. A measured pose 5 mm along a swing and 3 mm
  // along a stretch comes back by the 3 mm (to second order in the 5 mm: ~1e-5 m), to a pose
  // where every taut chord is the equilibrium's.
  const double Lw = same.length_scale;
  REQUIRE(Lw > 0.1);
  REQUIRE(Lw < 0.2);
  Eigen::MatrixXd B(4, 6);
  for (int k = 0; k < 6; ++k) {
    Vector6d dx = Vector6d::Zero();
    dx(k) = 1e-6 / (k < 3 ? 1.0 : Lw);
    for (int j = 0; j < 4; ++j)
      B(j, k) = (sys.ChordLength(j, p_eq.Perturbed(dx)) - sys.ChordLength(j, p_eq.Perturbed(-dx))) / 2e-6;
  }
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(B, Eigen::ComputeFullV);
  // Rank 3 on this symmetric rig (the four chords' gradients are dependent at the centre).
  REQUIRE(svd.singularValues()(2) > 1e-3);
  const Vector6d z_n = svd.matrixV().col(0), z_t = svd.matrixV().col(5);
  auto unweight = [&](const Vector6d& z) {
    Vector6d dx = z;
    dx.tail<3>() /= Lw;
    return dx;
  };
  const Pose given = p_eq.Perturbed(unweight(0.005 * z_t + 0.003 * z_n));
  const ConsistentStateResult cs = sys.ConsistentState(0.0, eq.y, given, Vector6d::Zero());
  REQUIRE(cs.ok);
  // (a) meets the chords exactly; (d) then stretches them by the tension change the swing
  // needs (~1 N on EA / L = 1.25e4 N/m: ~0.1 mm).
  CHECK(cs.constraint_residual < 1e-10);
  for (int j = 0; j < 4; ++j) CHECK(std::abs(sys.ChordLength(j, cs.pose) - chord0[j]) < 2e-4);
  const double moved = std::hypot(cs.translation, Lw * cs.rotation);
  INFO("moved " << moved);
  CHECK(std::abs(moved - 0.003) < 1e-4);
  const Pose swing = p_eq.Perturbed(unweight(0.005 * z_t));
  CHECK((cs.pose.p_W - swing.p_W).norm() < 1e-4);  // the swing is kept
  // The nearest: a consistent pose a little along the manifold from it is farther from the given.
  const ConsistentStateResult cs2 =
      sys.ConsistentState(0.0, eq.y, cs.pose.Perturbed(unweight(0.001 * z_t)), Vector6d::Zero());
  REQUIRE(cs2.ok);
  const double d2 = std::hypot((cs2.pose.p_W - given.p_W).norm(),
                               Lw * LogSO3(cs2.pose.R_WB * given.R_WB.transpose()).norm());
  CHECK(moved < d2);

  // The twist: a velocity straight up would stretch every cable; the projection keeps only
  // twists along which no taut chord changes (checked by differences of the chords), and a
  // twist that already keeps them is unchanged.
  Vector6d nu;
  nu << 0.05, -0.02, 0.1, 0.0, 0.0, 0.3;
  const ConsistentStateResult ct = sys.ConsistentState(0.0, eq.y, p_eq, nu);
  REQUIRE(ct.ok);
  const double h = 1e-6;
  for (int j = 0; j < 4; ++j) {
    const double rate = (sys.ChordLength(j, p_eq.Perturbed(h * ct.twist)) -
                         sys.ChordLength(j, p_eq.Perturbed(-h * ct.twist))) /
                        (2.0 * h);
    CHECK(std::abs(rate) < 1e-7);
  }
  CHECK(ct.velocity_change > 0.05);
  const ConsistentStateResult ct2 = sys.ConsistentState(0.0, eq.y, p_eq, ct.twist);
  CHECK((ct2.twist - ct.twist).norm() < 1e-6 * ct.twist.norm());  // difference Jacobians
  // The body in the state has that twist, the nodes i / n of the attachment's velocity.
  CHECK((sys.BodyTwist(ct.y) - ct.twist).norm() < 1e-12);
}

TEST_CASE("initial state: a point mass on four taut cables has one consistent pose, the equilibrium",
          "[dynamics]") {
  std::string yaml =
      "format: cdpm-case/1\nname: point\ngravity: [0, 0, -9.81]\n"
      "end_effector: {type: point_mass, mass: 2.0, pose: [0.02, 0.01, 0.2]}\n"
      "cable_types:\n  rope: {EA: 2.0e4, rho: 0.02}\n"
      "discretization: {nodes: 7, scheme: lumped}\ncables:\n"
      "  - {type: rope, anchor: [0.8, 0.8, 1.5], length: 1.60}\n"
      "  - {type: rope, anchor: [-0.8, 0.8, 1.5], length: 1.62}\n"
      "  - {type: rope, anchor: [-0.8, -0.8, 1.5], length: 1.61}\n"
      "  - {type: rope, anchor: [0.8, -0.8, 1.5], length: 1.60}\n";
  const Case c = ParseCase(yaml, "point.yaml", ".");
  const CableSystem sys = MakeSystem(c);
  const EquilibriumResult eq = sys.SolveEquilibrium(0.0, Pose::FromPosition(c.end_effector.pose.head<3>()));
  INFO(eq.message);
  REQUIRE(eq.ok());
  const Pose p_eq = sys.BodyPose(eq.y);
  // Four cables, three dof: the chords fix the position (their equilibrium values are met
  // there), so a measured position 1 cm off comes back to the equilibrium.
  const ConsistentStateResult cs = sys.ConsistentState(
      0.0, eq.y, Pose::FromPosition(p_eq.p_W + Eigen::Vector3d(0.01, 0.0, -0.005)), Vector6d::Zero());
  REQUIRE(cs.ok);
  CHECK(cs.constraints == 4);
  CHECK((cs.pose.p_W - p_eq.p_W).norm() < 1e-8);
  CHECK(std::abs(cs.translation - std::hypot(0.01, 0.005)) < 1e-8);
}

TEST_CASE("initial state: pose_offset and a measured pose over per-cable pulleys are consistent at t = 0",
          "[dynamics]") {
  // The defect of issue 13: the offset spread linearly along the equilibrium's nodes over swivel
  // pulleys left cables overstretched and slack at t = 0. Now the nodes are solved for the
  // body's pose: with pose_offset (kept as given: Du's initial pose error, the cables stretched)
  // the t = 0 tensions are those of the quasi_static model (catenaries over the same pulleys)
  // at that pose, no element is slack; with initial_state.pose the pose is projected first
  // (four cables on a point mass: back to the equilibrium, its tensions). The rig: a 2 kg
  // platform (point mass) on four 1.5-1.7 m cables over four swivel pulleys (pulley_test.cpp).
  const double radius[4] = {0.02, 0.025, 0.03, 0.035};
  const char* anchors[4] = {"[1, 0, 1.5]", "[0, 1, 1.5]", "[-1, 0, 1.5]", "[0, -1, 1.5]"};
  const char* axes[4] = {"[0, 0, 1]", "[0.1, 0, 1]", "[0, 0.1, 1]", "[0, 0, 1]"};
  auto rig = [&](const std::string& scheme, const std::string& initial_state) {
    std::string yaml =
        "format: cdpm-case/1\nname: four pulleys\ngravity: [0, 0, -9.81]\n"
        "end_effector:\n  type: point_mass\n  mass: 2.0\n  pose: [0.05, 0.02, 0.3]\n"
        "discretization:\n  nodes: 9\n  scheme: " +
        scheme + "\ninitial_state:\n" + initial_state +
        "cable_types:\n  rope:\n    EA: 2.0e4\n    rho: 0.02\ncables:\n";
    for (int j = 0; j < 4; ++j) {
      yaml += "  - type: rope\n    anchor: " + std::string(anchors[j]) +
              "\n    pulley: {radius: " + std::to_string(radius[j]) + ", axis: " + axes[j] + "}\n";
    }
    return ParseCase(yaml, "four_pulleys.yaml", ".");
  };
  auto first_sample = [](const Case& c) {
    SimulationSettings s = SimulationSettingsFromCase(c);
    s.t_end = 0.01;
    s.output_dt = 0.01;
    s.static_reference = false;
    return Simulate(c, s);
  };
  // Down and sideways: every cable stretched (an offset that slackens a cable over its pulley
  // leaves a slack, sagging cable whose node solve does not converge: see the report).
  const Eigen::Vector3d off(0.001, 0.001, -0.003);
  for (const char* scheme : {"lumped", "du2012"}) {
    INFO(scheme);
    const Case c = rig(scheme, "  pose_offset: [0.001, 0.001, -0.003]\n");
    const CableSystem sys = MakeSystem(c);
    CableSystem::Workspace ws = sys.MakeWorkspace();
    const EquilibriumResult eq = sys.SolveEquilibrium(0.0, Pose::FromPosition(c.end_effector.pose.head<3>()));
    INFO(eq.message);
    REQUIRE(eq.ok());
    Eigen::VectorXd TA(4), T_eq(4), T_old(4), T_qs(4);
    sys.EndTensions(0.0, eq.y, TA, T_eq, ws);
    const Eigen::Vector3d p1 = sys.BodyPose(eq.y).p_W + off;

    // The old construction (the linear spread of ApplyInitialOffset on the equilibrium's nodes).
    Eigen::VectorXd y_old = eq.y;
    Vector6d off6 = Vector6d::Zero();
    off6.head<3>() = off;
    sys.ApplyInitialOffset(y_old, off6, Vector6d::Zero());
    sys.EndTensions(0.0, y_old, TA, T_old, ws);
    const int slack_old = sys.SlackElements(0.0, y_old, ws);

    // The reference: quasi_static (elastic catenaries over the pulleys) at the offset pose.
    Case cq = c;
    cq.discretization.scheme = Scheme::kQuasiStatic;
    const CableSystem qs = MakeSystem(cq);
    CableSystem::Workspace wq = qs.MakeWorkspace();
    Eigen::VectorXd yq = Eigen::VectorXd::Zero(qs.size());
    yq.head<3>() = p1;
    qs.EndTensions(0.0, yq, TA, T_qs, wq);

    const Trajectory tr = first_sample(c);
    INFO(tr.outcome.message);
    REQUIRE(tr.outcome.ok());
    const Eigen::VectorXd T_new = tr.T_attach.row(0).transpose();
    CHECK((tr.pose.row(0).transpose() - p1).norm() < 1e-12);  // the offset is kept
    std::printf(
        "pulley + pose_offset (%s): T_eq [%.3f %.3f %.3f %.3f] N; at the offset pose: linear spread "
        "[%.3f %.3f %.3f %.3f] N, %d slack; node statics [%.3f %.3f %.3f %.3f] N, %d slack; quasi_static "
        "[%.3f %.3f %.3f %.3f] N\n",
        scheme, T_eq(0), T_eq(1), T_eq(2), T_eq(3), T_old(0), T_old(1), T_old(2), T_old(3), slack_old,
        T_new(0), T_new(1), T_new(2), T_new(3), tr.slack[0], T_qs(0), T_qs(1), T_qs(2), T_qs(3));
    CHECK(tr.slack[0] == 0);
    CHECK(((T_new - T_qs).array().abs() / T_qs.array()).maxCoeff() < 2e-3);
    // The old construction's error, for the record (2.5 %; with a sideways offset that slackens
    // cables, below, 0 / 0 / 72 / 0 N against 6-7 N and 24 slack elements).
    CHECK(((T_old - T_qs).array().abs() / T_qs.array()).maxCoeff() > 0.01);

    // A measured pose 2 cm off: projected back to the equilibrium (the chords fix a point mass on
    // four cables), with its tensions.
    char pose[96];
    std::snprintf(pose, sizeof pose, "  pose: [%.17g, %.17g, %.17g]\n", p1.x() + 0.015, p1.y(),
                  p1.z() + 0.01);
    Eigen::VectorXd y_side = eq.y, T_side(4);
    Vector6d side = Vector6d::Zero();
    side.head<3>() = p1 + Eigen::Vector3d(0.015, 0.0, 0.01) - sys.BodyPose(eq.y).p_W;
    sys.ApplyInitialOffset(y_side, side, Vector6d::Zero());
    sys.EndTensions(0.0, y_side, TA, T_side, ws);
    std::printf("  the same measured pose by the old linear spread: [%.3f %.3f %.3f %.3f] N, %d slack\n",
                T_side(0), T_side(1), T_side(2), T_side(3), sys.SlackElements(0.0, y_side, ws));
    const Trajectory tm = first_sample(rig(scheme, pose));
    INFO(tm.outcome.message);
    REQUIRE(tm.outcome.ok());
    REQUIRE(tm.initial_projection.has_value());
    const Eigen::VectorXd T_m = tm.T_attach.row(0).transpose();
    std::printf("pulley + measured pose (%s): moved %.4g m; T [%.3f %.3f %.3f %.3f] N, %d slack\n", scheme,
                tm.initial_projection->translation, T_m(0), T_m(1), T_m(2), T_m(3), tm.slack[0]);
    CHECK(tm.slack[0] == 0);
    CHECK(((T_m - T_eq).array().abs() / T_eq.array()).maxCoeff() < 1e-3);
    CHECK(tm.initial_projection->constraints == 4);
  }
}

TEST_CASE("release-only: initial state: a measured pose starts without axial ringing (du2012, lumped)",
          "[dynamics]") {
  // Lengths held, the platform let go from a measured pose 5 mm and 5 mrad off the equilibrium
  // in a swing direction: after 1 s the tension's fast part (Ringing: minus its 0.1 s triangular
  // moving average) is below 1 % of the static tension. The old linear spread of the nodes is shown beside
  // it.
  for (const char* scheme : {"du2012", "lumped"}) {
    INFO(scheme);
    const Case c0 = Parse(SmallRig(scheme, false, ""));
    const CableSystem sys0 = MakeSystem(c0);
    const EquilibriumResult eq = sys0.SolveEquilibrium(0.0, Pose::FromVector(c0.end_effector.pose));
    INFO(eq.message);
    REQUIRE(eq.ok());
    CableSystem::Workspace ws = sys0.MakeWorkspace();
    Eigen::VectorXd TA(4), T_eq(4);
    sys0.EndTensions(0.0, eq.y, TA, T_eq, ws);
    Vector6d off = Vector6d::Zero();
    off << 0.005, 0.0, 0.0, 0.0, 0.0, 0.005;
    const Pose measured = sys0.BodyPose(eq.y).Perturbed(off);

    const Case c = Parse(SmallRig(scheme, false, "  pose: " + Pose6(measured.ToVector()) + "\n"));
    const CableSystem sys = MakeSystem(c);
    const ConsistentStateResult cs = sys.ConsistentState(0.0, eq.y, measured, Vector6d::Zero());
    REQUIRE(cs.ok);
    const double dt = 1e-3;
    const Eigen::MatrixXd T_new_hist = TensionHistory(sys, cs.y, 2.0, dt);
    const double ring_new = Ringing(T_new_hist, T_eq, dt, 1.0, 0.05);
    // The old construction to the same body pose: the equilibrium's nodes spread linearly.
    Eigen::VectorXd y_old = eq.y;
    const Pose p_eq = sys.BodyPose(eq.y);
    Vector6d to_cs;
    to_cs << cs.pose.p_W - p_eq.p_W, LogSO3(cs.pose.R_WB * p_eq.R_WB.transpose());
    sys.ApplyInitialOffset(y_old, to_cs, Vector6d::Zero());
    const double ring_old = Ringing(TensionHistory(sys, y_old, 2.0, dt), T_eq, dt, 1.0, 0.05);
    std::printf(
        "ringing after 1 s (%s): consistent start %.3g %%, linear spread %.3g %% of the static tension;"
        " projection moved %.3g m, %.3g rad\n",
        scheme, 100 * ring_new, 100 * ring_old, cs.translation, cs.rotation);
    CHECK(ring_new < 0.01);
    // The same start through Simulate (initial_state.pose) is this state.
    SimulationSettings s = SimulationSettingsFromCase(c);
    s.t_end = 0.01;
    s.output_dt = 0.01;
    s.static_reference = false;
    const Trajectory tr = Simulate(c, s);
    REQUIRE(tr.outcome.ok());
    REQUIRE(tr.initial_projection.has_value());
    CHECK(std::abs(tr.initial_projection->translation - cs.translation) < 1e-9);
    CHECK((tr.pose.row(0).head<3>().transpose() - cs.pose.p_W).norm() < 1e-9);
  }
}

TEST_CASE("initial state: quasi_static projects the body only", "[dynamics]") {
  const Case c0 = Parse(SmallRig("quasi_static", false, ""));
  const CableSystem sys0 = MakeSystem(c0);
  const EquilibriumResult eq = sys0.SolveEquilibrium(0.0, Pose::FromVector(c0.end_effector.pose));
  INFO(eq.message);
  REQUIRE(eq.ok());
  const Pose p_eq = sys0.BodyPose(eq.y);
  Pose measured = p_eq;
  measured.p_W += Eigen::Vector3d(0.003, 0.0, 0.003);
  const Case c =
      Parse(SmallRig("quasi_static", false,
                     "  pose: " + Pose6(measured.ToVector()) + "\n  velocity: [0, 0, 0.05, 0, 0, 0]\n"));
  SimulationSettings s = SimulationSettingsFromCase(c);
  s.t_end = 0.01;
  s.output_dt = 0.01;
  s.static_reference = false;
  const Trajectory tr = Simulate(c, s);
  REQUIRE(tr.outcome.ok());
  REQUIRE(tr.initial_projection.has_value());
  const Pose p0 = Pose::FromVector(tr.pose.row(0).transpose());
  for (int j = 0; j < 4; ++j) CHECK(std::abs(sys0.ChordLength(j, p0) - sys0.ChordLength(j, p_eq)) < 2e-4);
  CHECK(tr.initial_projection->translation > 0.002);
  CHECK(tr.initial_projection->velocity_change > 0.03);  // an upward velocity stretches the cables
}

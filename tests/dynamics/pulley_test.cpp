// The pulley effect in the dynamics against closed-form tangent geometry: a mass hanging from a
// cable over a pulley, pulled sideways, is at rest exactly where the tangent from the wheel and
// the wrapped free length say (fixed and swivelling pulley); radius 0 is no pulley exactly.
#include <cmath>
#include <cstdio>
#include <string>

#include <catch2/catch.hpp>

#include "cdpm/cables/pulley.hpp"
#include "cdpm/dynamics/cable_system.hpp"
#include "cdpm/dynamics/simulation.hpp"
#include "cdpm/io/case_reader.hpp"
#include "cdpm/statics/inverse_statics.hpp"

using namespace cdpm;

namespace {

constexpr double kDeg = M_PI / 180.0;

std::string Vec(const Eigen::Vector3d& v) {  // full precision: the closed form is exact
  char buf[128];
  std::snprintf(buf, sizeof buf, "[%.17g, %.17g, %.17g]", v.x(), v.y(), v.z());
  return buf;
}

// One cable from the anchor at the origin to a 10 kg point mass, without gravity (so the cable
// is straight and the closed form exact): the "weight" m g is part of the external force. The
// case's pose, 10 m from the anchor at 30 degrees from the vertical towards +x, is the pulley's
// reference; with no gravity the fixed pulley's inflow direction is +z.
Case HangingOverPulley(const std::string& pulley, const Eigen::Vector3d& force, Scheme scheme) {
  const Eigen::Vector3d B_ref = 10.0 * Eigen::Vector3d(std::sin(30 * kDeg), 0.0, -std::cos(30 * kDeg));
  std::string yaml =
      "format: cdpm-case/1\nname: pulley\ngravity: [0, 0, 0]\n"
      "end_effector:\n  type: point_mass\n  mass: 10.0\n  pose: " +
      Vec(B_ref) +
      "\n"
      "cable_types:\n  t:\n    EA: 1.0e6\n    rho: 0.01\n"
      "cables:\n  - name: c1\n    type: t\n    anchor: [0, 0, 0]\n    length: 10.0\n"
      "discretization:\n  nodes: 11\n  scheme: " +
      std::string(ToString(scheme)) +
      "\n"
      "effects:\n  external_wrench: {force: " +
      Vec(force) + ", torque: [0, 0, 0]}\n";
  if (!pulley.empty()) yaml += "  pulley: " + pulley + "\n";
  return ParseCase(yaml, "pulley.yaml", ".");
}

// The largest node acceleration (relative to the cable's internal force scale T / (rho l)) and
// the body's acceleration (m/s^2) at rest with the body at B and the nodes evenly spaced on
// the straight line from the exit point T_exit to B.
struct Residual {
  double node = 0.0, body = 0.0;
};
Residual AtRest(const Case& c, const Eigen::Vector3d& T_exit, const Eigen::Vector3d& B, double tension) {
  const CableSystem sys(c, MakeLengthSchedule(c, Eigen::VectorXd::Constant(1, 10.0)));
  CableSystem::Workspace ws = sys.MakeWorkspace();
  Eigen::VectorXd y = Eigen::VectorXd::Zero(sys.size()), f(sys.size());
  const int n = sys.nodes(0) - 1;
  for (int i = 1; i < n; ++i) y.segment<3>(sys.node_offset(0) + 6 * (i - 1)) = T_exit + (B - T_exit) * i / n;
  y.segment<3>(sys.body_offset()) = B;
  REQUIRE(sys.EvalRhs(0.0, y, f, ws));
  Residual r;
  const double scale = tension / (c.type_of(0).rho * 10.0 / n);
  for (int i = 1; i < n; ++i)
    r.node = std::max(r.node, f.segment<3>(sys.node_offset(0) + 6 * (i - 1) + 3).norm() / scale);
  r.body = f.segment<3>(sys.body_offset() + 3).norm();
  return r;
}

}  // namespace

TEST_CASE("pulley: a hanging mass rests on the tangent from the wheel (closed form)", "[dynamics]") {
  // Pulled down by m g and sideways by m g tan(phi) at azimuth psi, the cable hangs at phi from the
  // vertical with tension T = m g / cos(phi). The cable comes up (+z) onto a wheel of radius r,
  // turns through beta = pi - phi and leaves at the tangent point T_x = C + r o, o = cos(phi) n
  // + sin(phi) z the outward normal, n the horizontal direction of the wheel's plane. At the
  // reference (phi = 30 deg, n = x) the exit point is the anchor, so C = -r o_ref; a fixed
  // wheel keeps C, a swivelling one turns about the vertical through the entry point C - r x.
  // The free length is L - r (beta - beta_ref) and the chord L_free (1 + T / EA).
  const double r = 0.1, L = 10.0, EA = 1e6, m = 10.0, g = 9.8, phi = 10 * kDeg;
  const Eigen::Vector3d o_ref(std::cos(30 * kDeg), 0.0, std::sin(30 * kDeg));
  const Eigen::Vector3d C_ref = -r * o_ref, entry = C_ref - r * Eigen::Vector3d::UnitX();
  for (const bool swivel : {false, true}) {
    for (const Scheme scheme : {Scheme::kLumped, Scheme::kDu2012}) {
      DYNAMIC_SECTION((swivel ? "swivel, " : "fixed, ") << ToString(scheme)) {
        const double psi = swivel ? 40 * kDeg : 0.0;
        const Eigen::Vector3d n(std::cos(psi), std::sin(psi), 0.0);
        const Eigen::Vector3d F = m * g * (std::tan(phi) * n - Eigen::Vector3d::UnitZ());
        const Eigen::Vector3d C = swivel ? Eigen::Vector3d(entry + r * n) : C_ref;
        const Eigen::Vector3d o = std::cos(phi) * n + std::sin(phi) * Eigen::Vector3d::UnitZ();
        const Eigen::Vector3d e = std::sin(phi) * n - std::cos(phi) * Eigen::Vector3d::UnitZ();
        const double tension = m * g / std::cos(phi);
        const double L_free = L - r * ((M_PI - phi) - (M_PI - 30 * kDeg));
        const Eigen::Vector3d B_closed = C + r * o + L_free * (1.0 + tension / EA) * e;
        const Eigen::Vector3d B_no_pulley = L * (1.0 + tension / EA) * e;

        const std::string pulley = swivel ? "{radius: 0.1, axis: [0, 0, 1]}" : "{radius: 0.1}";
        const Case with = HangingOverPulley(pulley, F, scheme), without = HangingOverPulley("", F, scheme);
        // The closed form is a rest state of the discretised system with the pulley ...
        const Residual at_closed = AtRest(with, C + r * o, B_closed, tension);
        CHECK(at_closed.node < 1e-9);
        CHECK(at_closed.body < 1e-6);  // of m g = 9.8 m/s^2
        // ... and without it the straight hanging cable is; neither is the other's.
        const Residual plain = AtRest(without, Eigen::Vector3d::Zero(), B_no_pulley, tension);
        CHECK(plain.node < 1e-9);
        CHECK(plain.body < 1e-6);
        CHECK(AtRest(with, C + r * o, B_no_pulley, tension).body > 1.0);
        CHECK(AtRest(without, Eigen::Vector3d::Zero(), B_closed, tension).body > 1.0);
        CHECK((B_closed - B_no_pulley).norm() > 0.006);  // the pulley moves the mass by 6 mm
      }
    }
  }
}

TEST_CASE("pulley: the exit point is the anchor at the reference, and radius 0 is no pulley", "[dynamics]") {
  const Eigen::Vector3d anchor(1.0, 2.0, 3.0), e_ref = Eigen::Vector3d(0.3, -0.2, -0.9).normalized();
  for (const bool swivel : {false, true}) {
    const PulleyGeometry P(0.2, anchor, e_ref, Eigen::Vector3d::UnitZ(), swivel);
    const PulleyGeometry::Exit ex = P.ExitToward(anchor + 7.0 * e_ref);
    CHECK((ex.T - anchor).norm() < 1e-12);
    CHECK(P.FreeLengthChange(ex) == Approx(0.0).margin(1e-12));
    // Wrap angle: the cable turns from +z to e_ref.
    CHECK(ex.wrap == Approx(std::acos(e_ref.z())).epsilon(1e-12));
  }
  // Radius 0 gives the same right-hand side bit for bit as no pulley.
  const Eigen::Vector3d F(5.0, 1.0, -98.0);
  const Case with = HangingOverPulley("{radius: 0.0, axis: [0, 0, 1]}", F, Scheme::kDu2012);
  const Case without = HangingOverPulley("", F, Scheme::kDu2012);
  const CableSystem a(with, MakeLengthSchedule(with, Eigen::VectorXd::Constant(1, 10.0)));
  CableSystem::Workspace ws_a = a.MakeWorkspace();
  const CableSystem b(without, MakeLengthSchedule(without, Eigen::VectorXd::Constant(1, 10.0)));
  CableSystem::Workspace ws_b = b.MakeWorkspace();
  Eigen::VectorXd y = Eigen::VectorXd::Zero(b.size());
  const int n = b.nodes(0) - 1;
  const Eigen::Vector3d B = without.end_effector.pose.head<3>();
  for (int i = 1; i < n; ++i) y.segment<3>(b.node_offset(0) + 6 * (i - 1)) = B * (1.0005 * i / n);
  y.segment<3>(b.body_offset()) = 1.0005 * B;
  y += 1e-3 * Eigen::VectorXd::LinSpaced(y.size(), -1.0, 1.0);
  Eigen::VectorXd fa(a.size()), fb(b.size());
  REQUIRE(a.EvalRhs(0.3, y, fa, ws_a));
  REQUIRE(b.EvalRhs(0.3, y, fb, ws_b));
  CHECK((fa - fb).cwiseAbs().maxCoeff() == 0.0);
}

TEST_CASE("pulley: a span end inside the wheel is flagged, not given a tangent", "[dynamics]") {
  const Eigen::Vector3d anchor(1.0, 2.0, 3.0), e_ref = Eigen::Vector3d(0.3, -0.2, -0.9).normalized();
  const Eigen::Vector3d a = Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d m = (-a - (-a).dot(e_ref) * e_ref).normalized();  // towards the wheel's centre
  const double r = 0.2;
  for (const bool swivel : {false, true}) {
    INFO("swivel " << swivel);
    const PulleyGeometry P(r, anchor, e_ref, a, swivel);
    CHECK(P.ExitToward(anchor + 7.0 * e_ref).outside);
    CHECK_FALSE(P.ExitToward(anchor + 0.5 * r * m).outside);  // halfway to the centre
  }
}

TEST_CASE("pulley: a per-cable pulley block gives the dynamics of the equivalent per-type pulleys",
          "[dynamics]") {
  // Four cables with four different swivel pulleys, once as four cable types with a pulley
  // each, once as one type with a `pulley:` block per cable (over a case-wide pulley that the
  // blocks replace): the same system, so the same trajectory to the last bit.
  const double radius[4] = {0.02, 0.025, 0.03, 0.035};
  const char* anchors[4] = {"[1, 0, 1.5]", "[0, 1, 1.5]", "[-1, 0, 1.5]", "[0, -1, 1.5]"};
  const char* axes[4] = {"[0, 0, 1]", "[0.1, 0, 1]", "[0, 0.1, 1]", "[0, 0, 1]"};
  const std::string head =
      "format: cdpm-case/1\nname: four pulleys\ngravity: [0, 0, -9.81]\n"
      "end_effector:\n  type: point_mass\n  mass: 2.0\n  pose: [0.05, 0.02, 0.3]\n"
      "discretization:\n  nodes: 5\n  scheme: lumped\n"
      "initial_state:\n  velocity: [0.05, -0.03, 0.0]\n"
      "simulation:\n  t_end: 0.5\n  output_dt: 0.01\n";
  std::string per_type = head + "cable_types:\n", per_cable = head +
                                                              "cable_types:\n  rope:\n    EA: 2.0e4\n"
                                                              "    rho: 0.02\ncables:\n";
  for (int j = 0; j < 4; ++j) {
    per_type += "  rope" + std::to_string(j + 1) + ":\n    EA: 2.0e4\n    rho: 0.02\n    effects:\n" +
                "      pulley: {radius: " + std::to_string(radius[j]) + ", axis: " + axes[j] + "}\n";
  }
  per_type += "cables:\n";
  for (int j = 0; j < 4; ++j) {
    per_type += "  - {type: rope" + std::to_string(j + 1) + ", anchor: " + anchors[j] + "}\n";
    per_cable += "  - type: rope\n    anchor: " + std::string(anchors[j]) +
                 "\n    pulley: {radius: " + std::to_string(radius[j]) + ", axis: " + axes[j] + "}\n";
  }
  per_cable += "effects:\n  pulley: {radius: 0.2}\n";
  const Case a = ParseCase(per_type, "per_type.yaml", "."), b = ParseCase(per_cable, "per_cable.yaml", ".");
  const Trajectory ta = Simulate(a, SimulationSettingsFromCase(a)),
                   tb = Simulate(b, SimulationSettingsFromCase(b));
  INFO(ta.outcome.message << " / " << tb.outcome.message);
  REQUIRE(ta.outcome.ok());
  REQUIRE(tb.outcome.ok());
  REQUIRE(ta.t.size() == tb.t.size());
  CHECK(ta.pose == tb.pose);
  CHECK(ta.T_anchor == tb.T_anchor);
  // And the pulleys act: without them the motion differs.
  Case none = b;
  for (Cable& cable : none.cables) cable.pulley.listed = false;
  none.effects.cable.pulley.listed = false;
  const Trajectory tn = Simulate(none, SimulationSettingsFromCase(none));
  REQUIRE(tn.outcome.ok());
  CHECK((tn.pose - tb.pose).cwiseAbs().maxCoeff() > 1e-5);
}

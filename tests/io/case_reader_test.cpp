// Case reader: the bundled case files load with the numbers of their sources, and every class
// of bad input is rejected with a message naming the file, the 1-based line and the key path.

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <string>

#include <unistd.h>
#include <catch2/catch.hpp>

#include "cdpm/core/error.hpp"
#include "cdpm/dynamics/integrator.hpp"
#include "cdpm/io/case_reader.hpp"
#include "test_support.hpp"

namespace {

namespace fs = std::filesystem;
using Catch::Matchers::Contains;

const std::string kDataDir = CDPM_DATA_DIR;
constexpr double kPi = std::numbers::pi;
constexpr const char* kFile = "base.yaml";

/// A small valid case: a rigid body on four cables. Tests derive bad cases from it by
/// replacing one unique piece of text.
const std::string kBase = R"(format: cdpm-case/1
name: base
source: tests/io/case_reader_test.cpp
gravity: [0, 0, -9.8]
end_effector:
  type: rigid_body
  mass: 10.0
  inertia: [1.0, 1.0, 1.5]
  pose: [0, 0, 1, 0.1, -0.1, 0.2]
cable_types:
  steel:
    EA: 1.0e5
    rho: 0.1
    diameter: 0.004
cables:
  - name: c1
    type: steel
    anchor: [-2, -2, 3]
    attachment: [-0.1, -0.1, 0.1]
  - name: c2
    type: steel
    anchor: [2, -2, 3]
    attachment: [0.1, -0.1, 0.1]
    nodes: 5
  - name: c3
    type: steel
    anchor: [2, 2, 3]
    attachment: [0.1, 0.1, 0.1]
  - name: c4
    type: steel
    anchor: [-2, 2, 3]
    attachment: [-0.1, 0.1, 0.1]
discretization:
  nodes: 11
  scheme: du2012
effects:
  cable_damping: {coefficient: 5.0}
simulation:
  t_end: 1.0
)";

/// The same for a point mass on two cables.
const std::string kPointBase = R"(format: cdpm-case/1
end_effector:
  type: point_mass
  mass: 1.0
  pose: [0, 0.5, 0]
cable_types:
  rope: {EA: 6.5e4, rho: 0.2}
cables:
  - {name: AB, type: rope, anchor: [-1, 1, 0]}
  - {name: BC, type: rope, anchor: [2, 1, 0]}
)";

/// text with the one occurrence of `from` replaced by `to`.
std::string Replace(const std::string& text, const std::string& from, const std::string& to) {
  const std::size_t at = text.find(from);
  REQUIRE(at != std::string::npos);
  REQUIRE(text.find(from, at + 1) == std::string::npos);
  return text.substr(0, at) + to + text.substr(at + from.size());
}

/// 1-based line of the first occurrence of `needle`.
int LineOf(const std::string& text, const std::string& needle) {
  const std::size_t at = text.find(needle);
  REQUIRE(at != std::string::npos);
  return 1 + static_cast<int>(std::count(text.begin(), text.begin() + static_cast<long>(at), '\n'));
}

cdpm::Case Parse(const std::string& text, const std::string& base_dir = ".") {
  return cdpm::ParseCase(text, kFile, base_dir);
}

/// The error names the file and line ("base.yaml:12:") and the key path.
#define REQUIRE_CASE_ERROR(text, key, line)                                                            \
  REQUIRE_THROWS_WITH(Parse(text), Contains(std::string(kFile) + ":" + std::to_string(line) + ": ") && \
                                       Contains(std::string("key '") + (key) + "'"))

using cdpm::testing::TempDir;

Eigen::Vector3d V(double x, double y, double z) { return {x, y, z}; }

cdpm::Vector6d Q(double x, double y, double z, double a, double b, double g) {
  cdpm::Vector6d q;
  q << x, y, z, a, b, g;
  return q;
}

}  // namespace

// ---------------------------------------------------------------- valid input

TEST_CASE("the base case parses", "[io]") {
  const cdpm::Case c = Parse(kBase);
  CHECK(c.path == kFile);
  CHECK(c.name == "base");
  CHECK(c.num_cables() == 4);
  CHECK(c.cables[1].anchor_W == V(2, -2, 3));
  CHECK(c.cables[0].nodes == 11);  // from discretization.nodes
  CHECK(c.cables[1].nodes == 5);   // per-cable override
  CHECK(c.type_of(2).diameter == 0.004);
  CHECK(c.effects.cable.cable_damping.listed);
  CHECK(c.effects.cable.cable_damping.coefficient == 5.0);
  CHECK_FALSE(c.effects.cable.pulley.listed);
  CHECK(c.drive.kind == cdpm::Drive::Kind::kNone);
  CHECK(c.simulation.listed);
  CHECK(c.simulation.output_dt == 0.01);  // default
  CHECK_FALSE(c.workspace.listed);
  CHECK(c.end_effector.inertia_B == Eigen::Matrix3d(V(1.0, 1.0, 1.5).asDiagonal()));
}

TEST_CASE("inertia with 6 values is [Ixx, Iyy, Izz, Ixy, Ixz, Iyz]", "[io]") {
  const cdpm::Case c =
      Parse(Replace(kBase, "inertia: [1.0, 1.0, 1.5]", "inertia: [1.0, 1.1, 1.5, 0.1, 0.2, 0.3]"));
  Eigen::Matrix3d I;
  I << 1.0, 0.1, 0.2, 0.1, 1.1, 0.3, 0.2, 0.3, 1.5;
  CHECK(c.end_effector.inertia_B == I);
}

TEST_CASE("end_effector.com is the centre of mass in the body frame, zero by default", "[io]") {
  CHECK(Parse(kBase).end_effector.com_B == V(0, 0, 0));
  const std::string with = Replace(kBase, "  inertia: [1.0, 1.0, 1.5]\n",
                                   "  inertia: [1.0, 1.0, 1.5]\n  com: [0.01, -0.02, -0.3]\n");
  CHECK(Parse(with).end_effector.com_B == V(0.01, -0.02, -0.3));
  SECTION("two numbers") {
    const std::string text = Replace(with, "com: [0.01, -0.02, -0.3]", "com: [0.01, -0.02]");
    REQUIRE_CASE_ERROR(text, "end_effector.com", LineOf(text, "com:"));
    REQUIRE_THROWS_WITH(Parse(text), Contains("expected a list of 3 numbers"));
  }
  SECTION("a scalar") {
    const std::string text = Replace(with, "com: [0.01, -0.02, -0.3]", "com: 0.3");
    REQUIRE_CASE_ERROR(text, "end_effector.com", LineOf(text, "com:"));
  }
  SECTION("non-finite") {
    const std::string text = Replace(with, "com: [0.01, -0.02, -0.3]", "com: [0.01, .nan, -0.3]");
    REQUIRE_CASE_ERROR(text, "end_effector.com[1]", LineOf(text, "com:"));
    REQUIRE_THROWS_WITH(Parse(text), Contains("expected a finite number"));
  }
}

TEST_CASE("every effect of formats.md section 2 is read", "[io]") {
  const std::string effects = R"(effects:
  cable_damping: {coefficient: 5.0}
  aero_drag: {air_density: 1.2, wind: [1, 0, 0], cable_cd: 1.1, body_cda: [0.1, 0.2, 0.3]}
  external_wrench: {force: [1, 2, 3], torque: [0.1, 0.2, 0.3]}
  pulley: {radius: 0.08, axis: [0, 0, 2]}
  length_offset: {L1: 0.01, L3: -0.02}
  extra_length: {length: 2.5}
  transport_terms: {enabled: true}
  cable_sag: {weight_factor: 0.5}
  geometric_stiffness: {factor: 1.0}
  sensor_bias: {x: 0.001, gamma: 0.0, T4: 2.0, P1: -1.0}
  sensor_latency: {seconds: 0.02}
  body_damping: {translational: [0.1, 0.2, 0.3], rotational: [0.01, 0.02, 0.03]}
  sensor_gain: {T1: 0.02, P2: 1.1}
  string_damping: {coefficient: 0.05}
  pulley_friction: {viscous: 2.0, coulomb: 0.1, velocity_scale: 0.002}
)";
  const std::string per_type = R"(    diameter: 0.004
    effects:
      cable_damping: {coefficient: 9.0}
      string_damping: {coefficient: 0.07}
      pulley_friction: {coulomb: 0.3}
      aero_drag: {air_density: 1.0, cable_cd: 1.0}
      pulley: {radius: 0.1}
      extra_length: {length: 1.0}
      cable_sag: {weight_factor: 0.25}
)";
  std::string text = Replace(kBase, "effects:\n  cable_damping: {coefficient: 5.0}\n", effects);
  text = Replace(text, "    diameter: 0.004\n", per_type);
  const cdpm::Case c = Parse(text);
  const cdpm::Effects& e = c.effects;
  CHECK(e.cable.aero_drag.air_density == 1.2);
  CHECK(e.cable.aero_drag.wind == V(1, 0, 0));
  CHECK(e.cable.aero_drag.body_cda == V(0.1, 0.2, 0.3));
  CHECK(e.external_wrench.torque == V(0.1, 0.2, 0.3));
  CHECK(e.cable.pulley.radius == 0.08);
  CHECK(*e.cable.pulley.axis == V(0, 0, 1));  // normalised
  REQUIRE(e.length_offset.size() == 2);
  CHECK(e.length_offset[1] == std::pair<int, double>(2, -0.02));
  CHECK(e.cable.extra_length.length == 2.5);
  CHECK(e.transport_terms.enabled);
  CHECK(e.cable.cable_sag.weight_factor == 0.5);
  CHECK(e.geometric_stiffness.factor == 1.0);
  REQUIRE(e.sensor_bias.size() == 4);
  CHECK(e.sensor_bias[2] == std::pair<std::string, double>("T4", 2.0));
  CHECK(e.sensor_latency.seconds == 0.02);
  CHECK(e.body_damping.listed);
  CHECK(e.body_damping.translational == V(0.1, 0.2, 0.3));
  CHECK(e.body_damping.rotational == V(0.01, 0.02, 0.03));
  REQUIRE(e.sensor_gain.size() == 2);
  CHECK(e.sensor_gain[1] == std::pair<std::string, double>("P2", 1.1));

  const cdpm::CableEffects resolved = cdpm::ResolveCableEffects(c, 0);
  CHECK(resolved.cable_damping.coefficient == 9.0);  // the type's wins
  CHECK(resolved.cable_sag.weight_factor == 0.25);
  CHECK(resolved.pulley.radius == 0.1);
  CHECK_FALSE(resolved.pulley.axis.has_value());
  CHECK(resolved.aero_drag.body_cda == V(0.1, 0.2, 0.3));
  CHECK(e.cable.string_damping.coefficient == 0.05);
  CHECK(e.cable.pulley_friction.viscous == 2.0);
  CHECK(e.cable.pulley_friction.velocity_scale == 0.002);
  CHECK(resolved.string_damping.coefficient == 0.07);
  // The type's friction replaces the case-wide one, its velocity_scale the default.
  CHECK(resolved.pulley_friction.viscous == 0.0);
  CHECK(resolved.pulley_friction.coulomb == 0.3);
  CHECK(resolved.pulley_friction.velocity_scale == 1e-3);
}

TEST_CASE("a cable's own pulley block is read and replaces the type's", "[io]") {
  std::string text =
      Replace(kBase, "    type: steel\n    anchor: [2, -2, 3]\n",
              "    type: steel\n    pulley: {radius: 0.03, axis: [0, 0, 5]}\n    anchor: [2, -2, 3]\n");
  text = Replace(text, "    diameter: 0.004\n",
                 "    diameter: 0.004\n    effects:\n      pulley: {radius: 0.01}\n");
  const cdpm::Case c = Parse(text);
  CHECK_FALSE(c.cables[0].pulley.listed);
  REQUIRE(c.cables[1].pulley.listed);
  CHECK(cdpm::ResolveCableEffects(c, 0).pulley.radius == 0.01);
  const cdpm::PulleyEffect p = cdpm::ResolveCableEffects(c, 1).pulley;
  CHECK(p.radius == 0.03);
  REQUIRE(p.axis.has_value());
  CHECK(*p.axis == V(0, 0, 1));  // normalised
}

TEST_CASE("drive: a length table relative to the case file", "[io]") {
  const TempDir dir("drive_lengths");
  dir.Write("inputs.csv", "t,L1,L2,L3,L4\n0,3,3,3,3\n1,3.1,3,3,3.2\n");
  const cdpm::Case c = Parse(kBase + "drive:\n  lengths: inputs.csv\n", dir.path.string());
  REQUIRE(c.drive.kind == cdpm::Drive::Kind::kLengths);
  CHECK(c.drive.lengths.path == (dir.path / "inputs.csv").string());
  CHECK(c.drive.lengths.t == Eigen::Vector2d(0, 1));
  CHECK(c.drive.lengths.L(1, 3) == 3.2);
}

TEST_CASE("initial_state.pose: an absolute measured pose, exclusive with pose_offset", "[io]") {
  const cdpm::Case c = Parse(kBase + "initial_state:\n  pose: [0.1, 0.2, 1.3, 0.01, 0.02, 0.03]\n");
  REQUIRE(c.initial_state.pose.has_value());
  CHECK(*c.initial_state.pose == Q(0.1, 0.2, 1.3, 0.01, 0.02, 0.03));
  CHECK_FALSE(Parse(kBase).initial_state.pose.has_value());
  {
    const std::string text =
        kBase + "initial_state:\n  pose_offset: [0, 0, 0.01, 0, 0, 0]\n  pose: [0.02, 0, 1, 0, 0, 0]\n";
    REQUIRE_CASE_ERROR(text, "initial_state.pose", LineOf(text, "pose: [0.02, 0, 1"));
    REQUIRE_THROWS_WITH(Parse(text), Contains("not both"));
  }
  {
    const std::string text = kBase + "initial_state:\n  pose: [0.02, 0, 1]\n";  // a rigid body needs 6
    REQUIRE_CASE_ERROR(text, "initial_state.pose", LineOf(text, "pose: [0.02, 0, 1]"));
  }
}

TEST_CASE("initial state and workspace sections", "[io]") {
  const std::string extra = R"(initial_state:
  equilibrium: false
  pose_offset: [0.02, 0.02, 0.02, 0, 0, 0]
  velocity: [0, 0, 0.1, 0, 0, 0.01]
workspace:
  region: {type: box, center: [0, 0, 1], size: [1, 1, 0.5]}
  orientation: {gamma: [-0.5, 0.5]}
  criteria: {min_tension: 10, safety_factor: 5, min_stiffness: 100, stiffness_direction: [0, 0, -3]}
  cable_model: catenary
  sampling: sobol
  samples: 64
  seed: 7
)";
  std::string text = Replace(kBase, "    diameter: 0.004\n", "    breaking_load: 3.0e4\n");
  const cdpm::Case c = Parse(text + extra);
  CHECK_FALSE(c.initial_state.equilibrium);
  CHECK(c.initial_state.velocity(5) == 0.01);
  const cdpm::Workspace& w = c.workspace;
  CHECK(w.listed);
  CHECK(w.region.type == cdpm::WorkspaceRegion::Type::kBox);
  CHECK(w.region.size == V(1, 1, 0.5));
  CHECK_FALSE(w.orientation_fixed);
  CHECK(w.angle_ranges(0, 0) == 0.1);  // alpha not given: fixed at the case pose's angle
  CHECK(w.angle_ranges(1, 0) == 0.1);
  CHECK(w.angle_ranges(0, 2) == -0.5);
  CHECK(*w.criteria.stiffness_direction == V(0, 0, -1));
  CHECK(*w.criteria.safety_factor == 5.0);
  CHECK(w.cable_model == cdpm::CableModel::kCatenary);
  CHECK(w.sampling == "sobol");
  CHECK(w.samples == 64);
  CHECK(w.seed == 7);
}

// ---------------------------------------------------------------- bundled cases

TEST_CASE("bundled case fast50m.yaml: Du et al. Tables 2-3 with the cases.md pairing", "[io]") {
  const cdpm::Case c = cdpm::LoadCase(kDataDir + "/fast50m.yaml");
  CHECK_FALSE(c.name.empty());
  CHECK_THAT(c.source, Contains("Du"));
  CHECK(c.gravity == V(0, 0, -9.8));
  CHECK(c.end_effector.type == cdpm::EndEffectorType::kRigidBody);
  CHECK(c.end_effector.mass == 120.0);
  CHECK(c.end_effector.inertia_B == Eigen::Matrix3d(V(33.97, 33.97, 54.34).asDiagonal()));
  const cdpm::Vector6d q1 = Q(1.00, 1.00, 15.00, 0.0816, -0.0813, 3.108);
  const cdpm::Vector6d q2 = Q(2.00, 2.00, 16.00, 0.176, -0.174, 3.120);
  CHECK(c.end_effector.pose == q1);
  REQUIRE(c.num_cables() == 6);
  CHECK(c.type_of(0).EA == 2.39e6);
  CHECK(c.type_of(5).rho == 0.14);
  // cases.md section 2: cable j's anchor is Table 3 row j, its attachment the row given there.
  const Eigen::Vector3d anchors[] = {V(-24.853, 0.016, 20.987),  V(-12.474, -21.492, 21.012),
                                     V(12.375, -21.519, 20.984), V(24.777, 0.006, 20.986),
                                     V(12.368, 21.490, 20.990),  V(-12.449, 21.500, 20.986)};
  const Eigen::Vector3d attachments[] = {V(-0.007, -0.206, 0.406), V(0.091, 0.517, -0.140),
                                         V(0.182, 0.097, 0.406),   V(-0.493, -0.179, -0.140),
                                         V(-0.175, 0.109, 0.406),  V(0.402, -0.337, -0.140)};
  for (int j = 0; j < 6; ++j) {
    CHECK(c.cables[j].name == "c" + std::to_string(j + 1));
    CHECK(c.cables[j].anchor_W == anchors[j]);
    CHECK(c.cables[j].attachment_B == attachments[j]);
    CHECK(c.cables[j].nodes == 21);
    CHECK_FALSE(c.cables[j].length.has_value());
  }
  CHECK(c.discretization.scheme == cdpm::Scheme::kDu2012);
  CHECK(c.effects.cable.cable_sag.listed);
  CHECK(c.effects.cable.cable_sag.weight_factor == 1.0);
  REQUIRE(c.drive.kind == cdpm::Drive::Kind::kPosePath);
  const auto& w = c.drive.pose_path.waypoints;
  REQUIRE(w.size() == 3);
  CHECK(w[0] == std::make_pair(0.0, q1));
  CHECK(w[1] == std::make_pair(10.0, q2));
  CHECK(w[2] == std::make_pair(14.0, q2));
  CHECK(c.drive.pose_path.statics == cdpm::CableModel::kCatenary);
  CHECK(c.initial_state.pose_offset.isZero(0.0));
  CHECK(c.simulation.t_end == 14.0);
  CHECK(c.simulation.output_dt == 0.01);
  CHECK(c.simulation.integrator == "auto");
  CHECK(c.simulation.rtol == 1e-6);
  CHECK(c.simulation.atol == 1e-9);
}

TEST_CASE("bundled case fast50m_table3_verbatim.yaml pairs pulley j with row j", "[io]") {
  const cdpm::Case verbatim = cdpm::LoadCase(kDataDir + "/fast50m_table3_verbatim.yaml");
  const cdpm::Case paired = cdpm::LoadCase(kDataDir + "/fast50m.yaml");
  REQUIRE(verbatim.num_cables() == 6);
  // Table 3 as extracted, attachment rows 1..6.
  const Eigen::Vector3d rows[] = {V(0.091, 0.517, -0.140),   V(-0.175, 0.109, 0.406),
                                  V(-0.493, -0.179, -0.140), V(-0.007, -0.206, 0.406),
                                  V(0.402, -0.337, -0.140),  V(0.182, 0.097, 0.406)};
  for (int j = 0; j < 6; ++j) {
    CHECK(verbatim.cables[j].attachment_B == rows[j]);
    CHECK(verbatim.cables[j].anchor_W == paired.cables[j].anchor_W);
  }
  CHECK(verbatim.end_effector.pose == paired.end_effector.pose);
  CHECK(verbatim.type_of(0).EA == paired.type_of(0).EA);
}

TEST_CASE("bundled case fast50m_initial_error.yaml: planned from q1, really at q10", "[io]") {
  const cdpm::Case c = cdpm::LoadCase(kDataDir + "/fast50m_initial_error.yaml");
  const cdpm::Vector6d q1 = Q(1.00, 1.00, 15.00, 0.0816, -0.0813, 3.108);
  const cdpm::Vector6d q3 = Q(2.50, 1.50, 16.2, 0.135, -0.263, 3.121);
  const cdpm::Vector6d q10 = Q(1.02, 1.02, 15.02, 0.0816, -0.0813, 3.108);
  CHECK(c.end_effector.pose == q1);
  CHECK(c.initial_state.pose_offset == Q(0.02, 0.02, 0.02, 0, 0, 0));
  CHECK((c.end_effector.pose + c.initial_state.pose_offset - q10).norm() < 1e-14);
  const auto& w = c.drive.pose_path.waypoints;
  REQUIRE(w.size() == 3);
  CHECK(w[0] == std::make_pair(0.0, q1));
  CHECK(w[1] == std::make_pair(10.0, q3));
  CHECK(w[2] == std::make_pair(14.0, q3));
  CHECK(c.cables[0].attachment_B == V(-0.007, -0.206, 0.406));
}

TEST_CASE("bundled case planar2.yaml: Du et al. Table 1", "[io]") {
  const cdpm::Case c = cdpm::LoadCase(kDataDir + "/planar2.yaml");
  CHECK_THAT(c.source, Contains("Table 1"));
  CHECK(c.end_effector.type == cdpm::EndEffectorType::kPointMass);
  CHECK(c.dof() == 3);
  CHECK(c.end_effector.mass == 1.0);
  CHECK(c.end_effector.pose == Q(0.00177, 0.50529, 0, 0, 0, 0));
  CHECK(c.gravity == V(0, -9.8, 0));
  REQUIRE(c.num_cables() == 2);
  CHECK(c.cables[0].name == "AB");
  CHECK(c.cables[0].anchor_W == V(-1, 1, 0));
  CHECK(c.cables[0].nodes == 8);
  CHECK(c.cables[1].name == "BC");
  CHECK(c.cables[1].anchor_W == V(2, 1, 0));
  CHECK(c.cables[1].nodes == 11);
  CHECK(c.type_of(0).EA == 6.5973e4);
  CHECK(c.type_of(1).rho == 0.204);
  REQUIRE(c.drive.kind == cdpm::Drive::Kind::kSine);
  REQUIRE(c.drive.sine.size() == 1);
  const cdpm::SineDrive& s = c.drive.sine[0];
  CHECK(s.cable == 1);
  CHECK(s.amplitude == -0.15);                             // pulling D shortens BC
  CHECK(2.0 * s.frequency == Approx(0.8).epsilon(1e-15));  // sin(0.8 pi t)
  CHECK(s.phase == 0.0);
  CHECK(c.simulation.t_end == 5.0);
}

TEST_CASE("bundled case fast4.yaml: Yao et al. four-cable prototype", "[io]") {
  const cdpm::Case c = cdpm::LoadCase(kDataDir + "/fast4.yaml");
  CHECK_THAT(c.source, Contains("Yao"));
  CHECK(c.end_effector.type == cdpm::EndEffectorType::kPointMass);
  CHECK(c.end_effector.mass == 30000.0);
  CHECK(c.end_effector.pose.head<3>() == V(0, 0, 180));
  REQUIRE(c.num_cables() == 4);
  for (int j = 0; j < 4; ++j) {
    const Eigen::Vector3d& a = c.cables[j].anchor_W;
    const double phi = std::atan2(a.y(), a.x());
    CHECK(std::hypot(a.x(), a.y()) == Approx(300.0).epsilon(1e-15));  // D = 600 m
    CHECK(phi == Approx(j * kPi / 2.0 - (j == 3 ? 2.0 * kPi : 0.0)).margin(1e-15));
    CHECK(a.z() == 265.0);
    CHECK(c.cables[j].nodes == 21);
  }
  const cdpm::CableType& d40 = c.type_of(0);
  CHECK(d40.EA == 2.628e8);
  CHECK(d40.rho == 7.716);
  CHECK(d40.diameter == 0.040);
  CHECK(d40.breaking_load == 1460.8e3);
  const cdpm::Workspace& w = c.workspace;
  REQUIRE(w.listed);
  CHECK(w.region.type == cdpm::WorkspaceRegion::Type::kCrown);
  CHECK(w.region.center == V(0, 0, 300));
  CHECK(w.region.radius == 160.0);
  CHECK(w.region.z_range == Eigen::Vector2d(140, 220));
  CHECK(w.region.surface);
  CHECK(w.orientation_fixed);
  CHECK(w.criteria.min_tension == 0.0);
  CHECK(w.criteria.max_tension_ratio == 3.0);
  CHECK(w.criteria.max_tension == 1460.8e3);
  CHECK(w.cable_model == cdpm::CableModel::kParabolic);
  CHECK(w.samples == 100000);
  CHECK(w.seed == 1);
}

TEST_CASE("bundled case fast4_model.yaml: the 1:400 similarity model", "[io]") {
  const cdpm::Case model = cdpm::LoadCase(kDataDir + "/fast4_model.yaml");
  const cdpm::Case prototype = cdpm::LoadCase(kDataDir + "/fast4.yaml");
  REQUIRE(model.num_cables() == 4);
  const double scale = 1.0 / 400.0;
  for (int j = 0; j < 4; ++j) {
    const Eigen::Vector3d& a = model.cables[j].anchor_W;
    CHECK(std::hypot(a.x(), a.y()) == Approx(0.75).epsilon(1e-15));  // D = 1.5 m
    CHECK(a.z() == 0.6625);                                          // h, Table III
    CHECK((a - scale * prototype.cables[j].anchor_W).norm() < 1e-15);
  }
  CHECK(model.type_of(0).EA * 160000.0 == Approx(2.628e8).epsilon(1e-15));  // EA 1:160000
  CHECK(model.type_of(0).rho == 0.024723);
  CHECK(model.type_of(0).diameter == 0.0001);
  CHECK(model.end_effector.mass == 0.1875);
  CHECK(model.end_effector.mass * 160000.0 == Approx(prototype.end_effector.mass));
  CHECK((model.end_effector.pose - scale * prototype.end_effector.pose).norm() < 1e-15);
  const cdpm::WorkspaceRegion& r = model.workspace.region;
  CHECK((r.center - scale * prototype.workspace.region.center).norm() < 1e-15);
  CHECK(r.radius == Approx(scale * prototype.workspace.region.radius).epsilon(1e-15));
  CHECK((r.z_range - scale * prototype.workspace.region.z_range).norm() < 1e-15);
}

// ---------------------------------------------------------------- bad input

TEST_CASE("unknown keys are errors", "[io]") {
  SECTION("top level") {
    const std::string text = Replace(kBase, "gravity:", "gravty:");
    REQUIRE_CASE_ERROR(text, "gravty", LineOf(text, "gravty"));
    REQUIRE_THROWS_WITH(Parse(text), Contains("the unknown key 'gravty'"));
  }
  SECTION("effect name inside effects") {
    const std::string text = Replace(kBase, "cable_damping:", "cable_dampng:");
    REQUIRE_CASE_ERROR(text, "effects.cable_dampng", LineOf(text, "cable_dampng"));
  }
  SECTION("parameter inside an effect") {
    const std::string text = Replace(kBase, "{coefficient: 5.0}", "{coeficient: 5.0}");
    REQUIRE_CASE_ERROR(text, "effects.cable_damping.coeficient", LineOf(text, "coeficient"));
  }
  SECTION("inside a cable") {
    const std::string text = Replace(kBase, "    nodes: 5\n", "    nodes: 5\n    lenght: 3.0\n");
    REQUIRE_CASE_ERROR(text, "cables[1].lenght", LineOf(text, "lenght"));
  }
  SECTION("an effect that is not a cable property, under a cable type") {
    const std::string text =
        Replace(kBase, "    diameter: 0.004\n", "    effects:\n      sensor_latency: {seconds: 0.1}\n");
    REQUIRE_CASE_ERROR(text, "cable_types.steel.effects.sensor_latency", LineOf(text, "sensor_latency"));
    REQUIRE_THROWS_WITH(Parse(text), Contains("not a cable property (give it under effects)"));
  }
  SECTION("body_cda is the end-effector's, not a cable type's") {
    const std::string text = Replace(
        kBase, "    diameter: 0.004\n",
        "    diameter: 0.004\n    effects:\n      aero_drag: {air_density: 1, body_cda: [1, 1, 1]}\n");
    REQUIRE_CASE_ERROR(text, "cable_types.steel.effects.aero_drag.body_cda", LineOf(text, "body_cda"));
  }
  SECTION("a key the workspace region type does not use") {
    const std::string text = kBase +
                             "workspace:\n  region:\n    type: box\n    center: [0, 0, 1]\n"
                             "    size: [1, 1, 1]\n    radius: 2\n";
    REQUIRE_CASE_ERROR(text, "workspace.region.radius", LineOf(text, "radius"));
  }
  SECTION("a duplicate key") {
    const std::string text = Replace(kBase, "    rho: 0.1\n", "    rho: 0.1\n    EA: 2.0e5\n");
    REQUIRE_CASE_ERROR(text, "cable_types.steel.EA", LineOf(text, "EA: 2.0e5"));
  }
}

TEST_CASE("wrong types are errors", "[io]") {
  SECTION("a word for a number") {
    const std::string text = Replace(kBase, "mass: 10.0", "mass: heavy");
    REQUIRE_CASE_ERROR(text, "end_effector.mass", LineOf(text, "mass:"));
    REQUIRE_THROWS_WITH(Parse(text), Contains("expected a number, found 'heavy'"));
  }
  SECTION("a quoted number is a string") {
    const std::string text = Replace(kBase, "EA: 1.0e5", "EA: \"1.0e5\"");
    REQUIRE_CASE_ERROR(text, "cable_types.steel.EA", LineOf(text, "EA:"));
  }
  SECTION("a map for a list") {
    const std::string text = Replace(kBase, "anchor: [2, 2, 3]", "anchor: {x: 2}");
    REQUIRE_CASE_ERROR(text, "cables[2].anchor", LineOf(text, "{x: 2}"));
  }
  SECTION("a fraction for an integer") {
    const std::string text = Replace(kBase, "nodes: 5", "nodes: 5.5");
    REQUIRE_CASE_ERROR(text, "cables[1].nodes", LineOf(text, "nodes: 5.5"));
  }
  SECTION("a word for a boolean") {
    const std::string text = kBase + "initial_state:\n  equilibrium: maybe\n";
    REQUIRE_CASE_ERROR(text, "initial_state.equilibrium", LineOf(text, "maybe"));
  }
  SECTION("a list element that is not a number") {
    const std::string text = Replace(kBase, "anchor: [2, 2, 3]", "anchor: [2, two, 3]");
    REQUIRE_CASE_ERROR(text, "cables[2].anchor[1]", LineOf(text, "two"));
  }
  SECTION("two YAML documents in one file") {
    const std::string text = kBase + "---\nformat: cdpm-case/1\n";
    REQUIRE_THROWS_WITH(Parse(text),
                        Contains(std::string(kFile) + ":") && Contains("expected one YAML document"));
  }
  SECTION("not YAML at all") {
    const std::string text = Replace(kBase, "gravity: [0, 0, -9.8]", "gravity: [0, 0, -9.8");
    REQUIRE_THROWS_WITH(Parse(text), Contains(std::string(kFile) + ":") && Contains("valid YAML"));
  }
}

TEST_CASE("wrong sizes are errors", "[io]") {
  SECTION("anchor with 2 numbers") {
    const std::string text = Replace(kBase, "anchor: [2, -2, 3]", "anchor: [2, -2]");
    REQUIRE_CASE_ERROR(text, "cables[1].anchor", LineOf(text, "[2, -2]"));
    REQUIRE_THROWS_WITH(Parse(text), Contains("base.yaml:" + std::to_string(LineOf(text, "[2, -2]")) +
                                              ": key 'cables[1].anchor': expected a list of 3 "
                                              "numbers, found a list of 2"));
  }
  SECTION("a rigid body pose with 3 numbers") {
    const std::string text = Replace(kBase, "pose: [0, 0, 1, 0.1, -0.1, 0.2]", "pose: [0, 0, 1]");
    REQUIRE_CASE_ERROR(text, "end_effector.pose", LineOf(text, "pose:"));
  }
  SECTION("a point mass pose with 6 numbers") {
    const std::string text = Replace(kPointBase, "pose: [0, 0.5, 0]", "pose: [0, 0.5, 0, 0, 0, 0]");
    REQUIRE_CASE_ERROR(text, "end_effector.pose", LineOf(text, "pose:"));
  }
  SECTION("inertia with 4 numbers") {
    const std::string text = Replace(kBase, "[1.0, 1.0, 1.5]", "[1.0, 1.0, 1.5, 0.0]");
    REQUIRE_CASE_ERROR(text, "end_effector.inertia", LineOf(text, "inertia:"));
  }
}

TEST_CASE("non-finite values are errors", "[io]") {
  SECTION(".nan in a list") {
    const std::string text = Replace(kBase, "attachment: [0.1, 0.1, 0.1]", "attachment: [0.1, .nan, 0.1]");
    REQUIRE_CASE_ERROR(text, "cables[2].attachment[1]", LineOf(text, ".nan"));
    REQUIRE_THROWS_WITH(Parse(text), Contains("expected a finite number"));
  }
  SECTION(".inf for a scalar") {
    const std::string text = Replace(kBase, "EA: 1.0e5", "EA: .inf");
    REQUIRE_CASE_ERROR(text, "cable_types.steel.EA", LineOf(text, "EA:"));
  }
  SECTION("an overflowing number") {
    const std::string text = Replace(kBase, "t_end: 1.0", "t_end: 1e999");
    REQUIRE_CASE_ERROR(text, "simulation.t_end", LineOf(text, "t_end"));
  }
}

TEST_CASE("non-physical values are errors, with the line of the key", "[io]") {
  SECTION("EA <= 0") {
    const std::string text = Replace(kBase, "EA: 1.0e5", "EA: 0");
    REQUIRE_CASE_ERROR(text, "cable_types.steel.EA", LineOf(text, "EA:"));
  }
  SECTION("rho < 0") {
    const std::string text = Replace(kBase, "rho: 0.1", "rho: -0.1");
    REQUIRE_CASE_ERROR(text, "cable_types.steel.rho", LineOf(text, "rho:"));
  }
  SECTION("mass <= 0") {
    const std::string text = Replace(kBase, "mass: 10.0", "mass: -10.0");
    REQUIRE_CASE_ERROR(text, "end_effector.mass", LineOf(text, "mass:"));
  }
  SECTION("nodes < 3 on a cable") {
    const std::string text = Replace(kBase, "nodes: 5", "nodes: 2");
    REQUIRE_CASE_ERROR(text, "cables[1].nodes", LineOf(text, "nodes: 2"));
  }
  SECTION("nodes < 3 for the discretization") {
    const std::string text = Replace(kBase, "nodes: 11", "nodes: 1");
    REQUIRE_CASE_ERROR(text, "discretization.nodes", LineOf(text, "nodes: 1"));
  }
  SECTION("an attachment at its anchor at the case pose") {
    // The body at anchor - attachment with no rotation puts c2's attachment on its anchor.
    const std::string text =
        Replace(kBase, "pose: [0, 0, 1, 0.1, -0.1, 0.2]", "pose: [1.9, -1.9, 2.9, 0, 0, 0]");
    REQUIRE_CASE_ERROR(text, "cables[1].attachment", LineOf(text, "attachment: [0.1, -0.1, 0.1]"));
  }
  SECTION("a point mass on an anchor") {
    const std::string text = Replace(kPointBase, "anchor: [2, 1, 0]", "anchor: [0, 0.5, 0]");
    REQUIRE_CASE_ERROR(text, "cables[1].anchor", LineOf(text, "[0, 0.5, 0]}"));
  }
  SECTION("inertia not positive definite") {
    const std::string text = Replace(kBase, "[1.0, 1.0, 1.5]", "[1.0, 1.0, 1.5, 2.0, 0.0, 0.0]");
    REQUIRE_CASE_ERROR(text, "end_effector.inertia", LineOf(text, "inertia:"));
    REQUIRE_THROWS_WITH(Parse(text), Contains("positive definite"));
  }
  SECTION("a weight factor above 1") {
    const std::string text =
        Replace(kBase, "  cable_damping: {coefficient: 5.0}\n", "  cable_sag:\n    weight_factor: 1.5\n");
    REQUIRE_CASE_ERROR(text, "effects.cable_sag.weight_factor", LineOf(text, "weight_factor"));
  }
  SECTION("a negative damping coefficient") {
    const std::string text = Replace(kBase, "{coefficient: 5.0}", "{coefficient: -5.0}");
    REQUIRE_CASE_ERROR(text, "effects.cable_damping.coefficient", LineOf(text, "coefficient"));
  }
  SECTION("a length offset for a cable that does not exist") {
    const std::string text = Replace(kBase, "  cable_damping: {coefficient: 5.0}\n",
                                     "  length_offset:\n    L1: 0.0\n    L5: 0.01\n");
    REQUIRE_CASE_ERROR(text, "effects.length_offset.L5", LineOf(text, "L5"));
  }
  SECTION("a length offset key that is not Lj") {
    const std::string text =
        Replace(kBase, "  cable_damping: {coefficient: 5.0}\n", "  length_offset: {L0: 0.01}\n");
    REQUIRE_CASE_ERROR(text, "effects.length_offset.L0", LineOf(text, "L0"));
  }
  SECTION("a per-cable pulley with a negative radius") {
    const std::string text = Replace(kBase, "    attachment: [0.1, -0.1, 0.1]\n",
                                     "    attachment: [0.1, -0.1, 0.1]\n    pulley:\n      radius: -0.02\n");
    REQUIRE_CASE_ERROR(text, "cables[1].pulley.radius", LineOf(text, "radius: -0.02"));
  }
  SECTION("a per-cable pulley with a zero axis") {
    const std::string text =
        Replace(kBase, "    attachment: [0.1, -0.1, 0.1]\n",
                "    attachment: [0.1, -0.1, 0.1]\n    pulley: {radius: 0.02, axis: [0, 0, 0]}\n");
    REQUIRE_CASE_ERROR(text, "cables[1].pulley.axis", LineOf(text, "pulley:"));
  }
  SECTION("a per-cable pulley with an unknown key") {
    const std::string text =
        Replace(kBase, "    attachment: [0.1, -0.1, 0.1]\n",
                "    attachment: [0.1, -0.1, 0.1]\n    pulley:\n      radius: 0.02\n      axle: [1, 0, 0]\n");
    REQUIRE_CASE_ERROR(text, "cables[1].pulley.axle", LineOf(text, "axle"));
  }
  SECTION("a per-cable pulley without a radius") {
    const std::string text =
        Replace(kBase, "    attachment: [0.1, -0.1, 0.1]\n",
                "    attachment: [0.1, -0.1, 0.1]\n    pulley:\n      axis: [1, 0, 0]\n");
    REQUIRE_CASE_ERROR(text, "cables[1].pulley.radius", LineOf(text, "pulley:"));
  }
  SECTION("a negative body damping coefficient") {
    const std::string text = Replace(kBase, "  cable_damping: {coefficient: 5.0}\n",
                                     "  body_damping:\n    translational: [0.1, -0.2, 0.3]\n");
    REQUIRE_CASE_ERROR(text, "effects.body_damping.translational", LineOf(text, "translational"));
  }
  SECTION("a zero sensor gain") {
    const std::string text =
        Replace(kBase, "  cable_damping: {coefficient: 5.0}\n", "  sensor_gain:\n    T1: 1.0\n    T2: 0\n");
    REQUIRE_CASE_ERROR(text, "effects.sensor_gain.T2", LineOf(text, "T2: 0"));
  }
  SECTION("a sensor gain for a column that is not measured") {
    const std::string text =
        Replace(kBase, "  cable_damping: {coefficient: 5.0}\n", "  sensor_gain:\n    T5: 1.0\n");
    REQUIRE_CASE_ERROR(text, "effects.sensor_gain.T5", LineOf(text, "T5"));
  }
  SECTION("a sensor bias for a column that is not measured") {
    const std::string text = Replace(kBase, "  cable_damping: {coefficient: 5.0}\n",
                                     "  sensor_bias:\n    x: 0.001\n    Q1: 0.0\n");
    REQUIRE_CASE_ERROR(text, "effects.sensor_bias.Q1", LineOf(text, "Q1"));
  }
  SECTION("a non-positive rtol") {
    const std::string text = Replace(kBase, "t_end: 1.0\n", "t_end: 1.0\n  rtol: 0\n");
    REQUIRE_CASE_ERROR(text, "simulation.rtol", LineOf(text, "rtol"));
  }
  SECTION("pose path times not strictly increasing") {
    const std::string text = kBase +
                             "drive:\n  pose_path:\n    waypoints:\n      - [0, [0, 0, 1, 0, 0, 0]]\n"
                             "      - [0, [0, 0, 1.1, 0, 0, 0]]\n";
    REQUIRE_CASE_ERROR(text, "drive.pose_path.waypoints[1]", LineOf(text, "[0, [0, 0, 1.1"));
  }
}

TEST_CASE("missing required keys are errors", "[io]") {
  SECTION("format") {
    const std::string text = Replace(kBase, "format: cdpm-case/1\n", "");
    REQUIRE_CASE_ERROR(text, "format", 1);
    REQUIRE_THROWS_WITH(Parse(text), Contains("(required)") && Contains("no such key"));
  }
  SECTION("end_effector.mass") {
    const std::string text = Replace(kBase, "  mass: 10.0\n", "");
    REQUIRE_CASE_ERROR(text, "end_effector.mass", LineOf(text, "end_effector:"));
  }
  SECTION("inertia of a rigid body") {
    const std::string text = Replace(kBase, "  inertia: [1.0, 1.0, 1.5]\n", "");
    REQUIRE_CASE_ERROR(text, "end_effector.inertia", LineOf(text, "end_effector:"));
  }
  SECTION("a cable's anchor") {
    const std::string text = Replace(kBase, "    anchor: [2, -2, 3]\n", "");
    REQUIRE_CASE_ERROR(text, "cables[1].anchor", LineOf(text, "- name: c2"));
  }
  SECTION("a cable's attachment on a rigid body") {
    const std::string text = Replace(kBase, "    attachment: [0.1, 0.1, 0.1]\n", "");
    REQUIRE_CASE_ERROR(text, "cables[2].attachment", LineOf(text, "- name: c3"));
  }
  SECTION("EA") {
    const std::string text = Replace(kBase, "    EA: 1.0e5\n", "");
    REQUIRE_CASE_ERROR(text, "cable_types.steel.EA", LineOf(text, "steel:"));
  }
  SECTION("cables") {
    const std::string text = kBase.substr(0, kBase.find("cables:")) + "simulation:\n  t_end: 1.0\n";
    REQUIRE_CASE_ERROR(text, "cables", 1);
  }
}

TEST_CASE("unknown enum values are errors", "[io]") {
  SECTION("end-effector type") {
    const std::string text = Replace(kBase, "type: rigid_body", "type: rigid");
    REQUIRE_CASE_ERROR(text, "end_effector.type", LineOf(text, "type: rigid"));
    REQUIRE_THROWS_WITH(Parse(text), Contains("expected one of rigid_body, point_mass, found 'rigid'"));
  }
  SECTION("scheme") {
    const std::string text = Replace(kBase, "scheme: du2012", "scheme: du2013");
    REQUIRE_CASE_ERROR(text, "discretization.scheme", LineOf(text, "scheme"));
  }
  SECTION("pose path statics") {
    const std::string text = kBase +
                             "drive:\n  pose_path:\n    waypoints: [[0, [0, 0, 1, 0, 0, 0]], "
                             "[1, [0, 0, 1.1, 0, 0, 0]]]\n    statics: curvy\n";
    REQUIRE_CASE_ERROR(text, "drive.pose_path.statics", LineOf(text, "curvy"));
  }
  SECTION("a cable type that does not exist") {
    const std::string text = Replace(kBase, "    type: steel\n    anchor: [2, 2, 3]",
                                     "    type: stainless\n    anchor: [2, 2, 3]");
    REQUIRE_CASE_ERROR(text, "cables[2].type", LineOf(text, "stainless"));
  }
  SECTION("a sine drive on a cable that does not exist") {
    const std::string text = kBase + "drive:\n  sine:\n    - {cable: c9, amplitude: 0.1, frequency: 1}\n";
    REQUIRE_CASE_ERROR(text, "drive.sine[0].cable", LineOf(text, "c9"));
  }
  SECTION("the format version") {
    const std::string text = Replace(kBase, "cdpm-case/1", "cdpm-case/2");
    REQUIRE_CASE_ERROR(text, "format", 1);
  }
  SECTION("an integrator that does not exist fails in the reader, with the known ones") {
    // Until the reader checked it, LoadCase passed and Simulate failed later without a line.
    const std::string text = Replace(kBase, "  t_end: 1.0\n", "  t_end: 1.0\n  integrator: cvode_adams\n");
    REQUIRE_CASE_ERROR(text, "simulation.integrator", LineOf(text, "cvode_adams"));
    std::string known = "expected one of auto";
    for (const cdpm::IntegratorInfo& k : cdpm::Integrators()) known += std::string(", ") + k.name;
    REQUIRE_THROWS_WITH(Parse(text), Contains(known + ", found 'cvode_adams'"));
  }
}

TEST_CASE("every integrator of the list and auto are accepted by the reader", "[io]") {
  const std::string with_auto = Replace(kBase, "  t_end: 1.0\n", "  t_end: 1.0\n  integrator: auto\n");
  CHECK(Parse(with_auto).simulation.integrator == "auto");
  for (const cdpm::IntegratorInfo& k : cdpm::Integrators()) {
    const std::string text =
        Replace(kBase, "  t_end: 1.0\n", "  t_end: 1.0\n  integrator: " + std::string(k.name) + "\n");
    CHECK(Parse(text).simulation.integrator == k.name);
  }
}

TEST_CASE("drive holds exactly one kind", "[io]") {
  const std::string text = kBase + "drive:\n  lengths: inputs.csv\n  sine: []\n";
  REQUIRE_CASE_ERROR(text, "drive", LineOf(text, "drive:"));
}

TEST_CASE("point-mass cases reject rigid-body keys", "[io]") {
  CHECK_NOTHROW(Parse(kPointBase));
  SECTION("inertia") {
    const std::string text = Replace(kPointBase, "  mass: 1.0\n", "  mass: 1.0\n  inertia: [1, 1, 1]\n");
    REQUIRE_CASE_ERROR(text, "end_effector.inertia", LineOf(text, "inertia"));
  }
  SECTION("com") {
    const std::string text = Replace(kPointBase, "  mass: 1.0\n", "  mass: 1.0\n  com: [0, 0, 0]\n");
    REQUIRE_CASE_ERROR(text, "end_effector.com", LineOf(text, "com:"));
    REQUIRE_THROWS_WITH(Parse(text), Contains("no com for a point_mass"));
  }
  SECTION("a nonzero attachment") {
    const std::string text =
        Replace(kPointBase, "anchor: [-1, 1, 0]}", "anchor: [-1, 1, 0], attachment: [0, 0.1, 0]}");
    REQUIRE_CASE_ERROR(text, "cables[0].attachment", LineOf(text, "attachment"));
  }
}

TEST_CASE("a bad length table names the case key and the CSV file and line", "[io]") {
  const TempDir dir("bad_lengths");
  const std::string text = kBase + "drive:\n  lengths: inputs.csv\n";
  const int line = LineOf(text, "lengths:");
  const std::string csv = (dir.path / "inputs.csv").string();
  auto require_error = [&](const std::string& table, const std::string& csv_detail) {
    dir.Write("inputs.csv", table);
    REQUIRE_THROWS_WITH(cdpm::ParseCase(text, kFile, dir.path.string()),
                        Contains(std::string(kFile) + ":" + std::to_string(line) + ": ") &&
                            Contains("key 'drive.lengths'") && Contains(csv + csv_detail));
  };
  require_error("t,L1,L2,L3,L4\n0,3,3,3,3\n1,3,x,3,3\n", ":3: key 'L2'");
  require_error("t,L1,L2,L3\n0,3,3,3\n1,3,3,3\n", ":1: expected the header t,L1,L2,L3,L4");
  require_error("t,L1,L2,L3,L4\n0,3,3,3,3\n0,3,3,3,3\n", ":3: key 't'");
  require_error("t,L1,L2,L3,L4\n0,3,3,3,3\n1,3,3,3\n", ":3: expected 5 cells");
  REQUIRE_THROWS_WITH(Parse(Replace(text, "inputs.csv", "missing.csv"), dir.path.string()),
                      Contains("missing.csv"));
}

TEST_CASE("LoadCase names an unreadable file", "[io]") {
  REQUIRE_THROWS_WITH(cdpm::LoadCase("/nonexistent/case.yaml"), Contains("/nonexistent/case.yaml"));
}

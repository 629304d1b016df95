// Case model: enum names, lookups, per-type effect resolution and Validate on cases built in
// code (no file: Validate names the key path and the case path, with no line).

#include <cmath>
#include <limits>
#include <string>

#include <catch2/catch.hpp>

#include "cdpm/core/error.hpp"
#include "cdpm/model/case.hpp"

namespace {

using Catch::Matchers::Contains;
using Catch::Matchers::StartsWith;

constexpr const char* kPath = "hand_built.yaml";

/// A valid rigid-body case: four cables from the corners of a 4 m square, 3 m up.
cdpm::Case MakeRigidCase() {
  cdpm::Case c;
  c.path = kPath;
  c.name = "hand built";
  c.gravity = Eigen::Vector3d(0.0, 0.0, -9.8);
  c.end_effector.type = cdpm::EndEffectorType::kRigidBody;
  c.end_effector.mass = 10.0;
  c.end_effector.inertia_B = Eigen::Vector3d(1.0, 1.0, 1.5).asDiagonal();
  c.end_effector.pose << 0.0, 0.0, 1.0, 0.1, -0.1, 0.2;
  cdpm::CableType steel;
  steel.name = "steel";
  steel.EA = 1e5;
  steel.rho = 0.1;
  c.cable_types.push_back(steel);
  const double sx[] = {-1.0, 1.0, 1.0, -1.0};
  const double sy[] = {-1.0, -1.0, 1.0, 1.0};
  for (int j = 0; j < 4; ++j) {
    cdpm::Cable cable;
    cable.name = "c" + std::to_string(j + 1);
    cable.type = 0;
    cable.anchor_W = Eigen::Vector3d(2.0 * sx[j], 2.0 * sy[j], 3.0);
    cable.attachment_B = Eigen::Vector3d(0.1 * sx[j], 0.1 * sy[j], 0.1);
    cable.nodes = 11;
    c.cables.push_back(cable);
  }
  return c;
}

cdpm::Case MakePointMassCase() {
  cdpm::Case c = MakeRigidCase();
  c.end_effector.type = cdpm::EndEffectorType::kPointMass;
  c.end_effector.inertia_B.setZero();
  c.end_effector.pose << 0.0, 0.0, 1.0, 0.0, 0.0, 0.0;
  for (cdpm::Cable& cable : c.cables) cable.attachment_B.setZero();
  return c;
}

/// The message of a hand-built case names the file, no line, and the key path.
#define REQUIRE_INVALID(c, key)          \
  REQUIRE_THROWS_WITH(cdpm::Validate(c), \
                      StartsWith(std::string(kPath) + ": ") && Contains(std::string("key '") + (key) + "'"))

}  // namespace

TEST_CASE("enum names round-trip and unknown names are rejected", "[model]") {
  using cdpm::CableModel;
  using cdpm::EndEffectorType;
  using cdpm::Scheme;
  for (const auto t : {EndEffectorType::kRigidBody, EndEffectorType::kPointMass}) {
    CHECK(cdpm::EndEffectorTypeFromString(cdpm::ToString(t)) == t);
  }
  for (const auto m : {CableModel::kStraight, CableModel::kParabolic, CableModel::kCatenary}) {
    CHECK(cdpm::CableModelFromString(cdpm::ToString(m)) == m);
  }
  for (const auto s : {Scheme::kDu2012, Scheme::kLumped}) {
    CHECK(cdpm::SchemeFromString(cdpm::ToString(s)) == s);
  }
  CHECK(std::string(cdpm::ToString(EndEffectorType::kPointMass)) == "point_mass");
  CHECK(std::string(cdpm::ToString(CableModel::kCatenary)) == "catenary");
  CHECK(std::string(cdpm::ToString(Scheme::kDu2012)) == "du2012");
  CHECK_FALSE(cdpm::EndEffectorTypeFromString("rigid").has_value());
  CHECK_FALSE(cdpm::CableModelFromString("Catenary").has_value());
  CHECK_FALSE(cdpm::SchemeFromString("").has_value());
}

TEST_CASE("FindCable finds by name", "[model]") {
  const cdpm::Case c = MakeRigidCase();
  CHECK(c.FindCable("c1") == 0);
  CHECK(c.FindCable("c4") == 3);
  CHECK(c.FindCable("c5") == -1);
  CHECK(c.num_cables() == 4);
  CHECK(c.dof() == 6);
  CHECK(MakePointMassCase().dof() == 3);
}

TEST_CASE("ResolveCableEffects: a per-type effect wins, else the case-wide one", "[model]") {
  cdpm::Case c = MakeRigidCase();
  cdpm::CableType dyneema = c.cable_types[0];
  dyneema.name = "dyneema";
  dyneema.effects.cable_damping = {true, 7.0};
  dyneema.effects.aero_drag.listed = true;
  dyneema.effects.aero_drag.air_density = 1.0;
  c.cable_types.push_back(dyneema);
  c.cables[1].type = 1;
  c.effects.cable.cable_damping = {true, 3.0};
  c.effects.cable.cable_sag = {true, 0.5};
  c.effects.cable.aero_drag.listed = true;
  c.effects.cable.aero_drag.air_density = 1.2;
  c.effects.cable.aero_drag.body_cda = Eigen::Vector3d(0.1, 0.2, 0.3);

  const cdpm::CableEffects own = cdpm::ResolveCableEffects(c, 1);
  CHECK(own.cable_damping.coefficient == 7.0);
  CHECK(own.cable_sag.weight_factor == 0.5);  // not listed per type: the case-wide one
  CHECK(own.aero_drag.air_density == 1.0);
  CHECK(own.aero_drag.body_cda == Eigen::Vector3d(0.1, 0.2, 0.3));  // the body's, kept
  const cdpm::CableEffects all = cdpm::ResolveCableEffects(c, 0);
  CHECK(all.cable_damping.coefficient == 3.0);
  CHECK(all.aero_drag.air_density == 1.2);
  CHECK_FALSE(all.pulley.listed);
}

TEST_CASE("Validate accepts valid cases", "[model]") {
  CHECK_NOTHROW(cdpm::Validate(MakeRigidCase()));
  CHECK_NOTHROW(cdpm::Validate(MakePointMassCase()));
}

TEST_CASE("Validate rejects non-physical parameters, naming the key", "[model]") {
  cdpm::Case c = MakeRigidCase();
  const double nan = std::numeric_limits<double>::quiet_NaN();

  SECTION("EA <= 0") {
    c.cable_types[0].EA = 0.0;
    REQUIRE_INVALID(c, "cable_types.steel.EA");
    c.cable_types[0].EA = -1.0;
    REQUIRE_THROWS_WITH(cdpm::Validate(c), Contains("expected a positive number (N), found -1"));
  }
  SECTION("rho < 0") {
    c.cable_types[0].rho = -0.1;
    REQUIRE_INVALID(c, "cable_types.steel.rho");
  }
  SECTION("rho = 0: a massless cable has no dynamics (it passed and then failed in KINSOL)") {
    c.cable_types[0].rho = 0.0;
    REQUIRE_INVALID(c, "cable_types.steel.rho");
  }
  SECTION("mass <= 0") {
    c.end_effector.mass = 0.0;
    REQUIRE_INVALID(c, "end_effector.mass");
  }
  SECTION("nodes < 3") {
    c.cables[2].nodes = 2;
    REQUIRE_INVALID(c, "cables[2].nodes");
    c = MakeRigidCase();
    c.discretization.nodes = 1;
    REQUIRE_INVALID(c, "discretization.nodes");
  }
  SECTION("attachment coinciding with its anchor at the case pose") {
    const cdpm::Pose pose = cdpm::Pose::FromVector(c.end_effector.pose);
    c.cables[2].anchor_W = pose.Transform(c.cables[2].attachment_B);
    REQUIRE_INVALID(c, "cables[2].attachment");
  }
  SECTION("point mass: an anchor at the mass") {
    c = MakePointMassCase();
    c.cables[1].anchor_W = c.end_effector.pose.head<3>();
    REQUIRE_INVALID(c, "cables[1].anchor");
  }
  SECTION("point mass: an attachment or angles") {
    c = MakePointMassCase();
    c.cables[0].attachment_B = Eigen::Vector3d(0.1, 0.0, 0.0);
    REQUIRE_INVALID(c, "cables[0].attachment");
    c = MakePointMassCase();
    c.end_effector.pose(4) = 0.1;
    REQUIRE_INVALID(c, "end_effector.pose");
  }
  SECTION("inertia not symmetric positive definite") {
    c.end_effector.inertia_B(0, 0) = -1.0;
    REQUIRE_INVALID(c, "end_effector.inertia");
    c = MakeRigidCase();
    c.end_effector.inertia_B(0, 1) = 0.5;  // not symmetric
    REQUIRE_INVALID(c, "end_effector.inertia");
    c = MakeRigidCase();
    c.end_effector.inertia_B(0, 1) = c.end_effector.inertia_B(1, 0) = 2.0;  // eigenvalue -1
    REQUIRE_THROWS_WITH(cdpm::Validate(c), Contains("positive definite"));
    c = MakeRigidCase();
    c.end_effector.inertia_B = Eigen::Vector3d(1.0, 1.0, 3.0).asDiagonal();  // 1 + 1 < 3
    REQUIRE_THROWS_WITH(cdpm::Validate(c), Contains("I1 + I2 >= I3"));
  }
  SECTION("non-finite values") {
    c.gravity.y() = nan;
    REQUIRE_INVALID(c, "gravity");
    c = MakeRigidCase();
    c.cables[3].anchor_W.z() = std::numeric_limits<double>::infinity();
    REQUIRE_INVALID(c, "cables[3].anchor");
    c = MakeRigidCase();
    c.effects.external_wrench.force.x() = nan;
    REQUIRE_INVALID(c, "effects.external_wrench.force");
  }
  SECTION("negative effect coefficients") {
    c.effects.cable.cable_damping = {true, -1.0};
    REQUIRE_INVALID(c, "effects.cable_damping.coefficient");
    c = MakeRigidCase();
    c.cable_types[0].effects.extra_length = {true, -0.5};
    REQUIRE_INVALID(c, "cable_types.steel.effects.extra_length.length");
    c = MakeRigidCase();
    c.effects.sensor_latency = {true, -0.01};
    REQUIRE_INVALID(c, "effects.sensor_latency.seconds");
  }
  SECTION("body damping: coefficients >= 0, no rotation for a point mass") {
    c.effects.body_damping = {true, Eigen::Vector3d(0.0, -1.0, 0.0), Eigen::Vector3d::Zero()};
    REQUIRE_INVALID(c, "effects.body_damping.translational");
    c = MakeRigidCase();
    c.effects.body_damping = {true, Eigen::Vector3d::Zero(), Eigen::Vector3d(0.0, 0.0, -0.1)};
    REQUIRE_INVALID(c, "effects.body_damping.rotational");
    c = MakePointMassCase();
    c.effects.body_damping = {true, Eigen::Vector3d(1.0, 1.0, 1.0), Eigen::Vector3d::Zero()};
    CHECK_NOTHROW(cdpm::Validate(c));
    c.effects.body_damping.rotational.z() = 0.1;
    REQUIRE_INVALID(c, "effects.body_damping.rotational");
  }
  SECTION("string damping and pulley friction: coefficients >= 0, a positive velocity scale") {
    c.effects.cable.string_damping = {true, -0.1};
    REQUIRE_INVALID(c, "effects.string_damping.coefficient");
    c = MakeRigidCase();
    c.cable_types[0].effects.pulley_friction = {true, -1.0, 0.0, 1e-3};
    REQUIRE_INVALID(c, "cable_types.steel.effects.pulley_friction.viscous");
    c = MakeRigidCase();
    c.effects.cable.pulley_friction = {true, 1.0, 0.5, 0.0};
    REQUIRE_INVALID(c, "effects.pulley_friction.velocity_scale");
    c = MakeRigidCase();
    c.cable_types[0].effects.pulley_friction = {true, 1.0, 0.5, 0.0};
    REQUIRE_INVALID(c, "cable_types.steel.effects.pulley_friction.velocity_scale");
    c = MakeRigidCase();
    c.effects.cable.pulley_friction = {true, 1.0, 0.5, 1e-3};
    c.effects.cable.string_damping = {true, 0.1};
    CHECK_NOTHROW(cdpm::Validate(c));
  }
  SECTION("sensor gains: finite, nonzero, on measured columns") {
    c.effects.sensor_gain = {{"T1", 0.0}};
    REQUIRE_INVALID(c, "effects.sensor_gain.T1");
    c.effects.sensor_gain = {{"T1", nan}};
    REQUIRE_INVALID(c, "effects.sensor_gain.T1");
    c.effects.sensor_gain = {{"T1", -0.5}, {"T1", 2.0}};  // a sign flip is a gain; twice is not
    REQUIRE_INVALID(c, "effects.sensor_gain.T1");
    c.effects.sensor_gain = {{"T1", -0.5}};
    CHECK_NOTHROW(cdpm::Validate(c));
  }
  SECTION("a per-cable pulley: radius >= 0, a unit axis") {
    c.cables[2].pulley = {true, -0.01, std::nullopt};
    REQUIRE_INVALID(c, "cables[2].pulley.radius");
    c.cables[2].pulley = {true, 0.01, Eigen::Vector3d(0.0, 0.0, 2.0)};
    REQUIRE_INVALID(c, "cables[2].pulley.axis");
  }
  SECTION("fractions outside [0, 1]") {
    c.effects.cable.cable_sag = {true, 1.5};
    REQUIRE_INVALID(c, "effects.cable_sag.weight_factor");
    c = MakeRigidCase();
    c.effects.geometric_stiffness = {true, -0.1};
    REQUIRE_INVALID(c, "effects.geometric_stiffness.factor");
  }
  SECTION("aero_drag on the cables needs a diameter") {
    c.effects.cable.aero_drag.listed = true;
    c.effects.cable.aero_drag.air_density = 1.2;
    c.effects.cable.aero_drag.cable_cd = 1.1;
    REQUIRE_INVALID(c, "cable_types.steel.diameter");
    c.cable_types[0].diameter = 0.006;
    CHECK_NOTHROW(cdpm::Validate(c));
  }
  SECTION("length offsets and sensor biases name existing cables and columns") {
    c.effects.length_offset = {{4, 0.01}};
    REQUIRE_INVALID(c, "effects.length_offset.L5");
    c = MakeRigidCase();
    c.effects.sensor_bias = {{"T4", 1.0}, {"gamma", 0.0}, {"T5", 1.0}};
    REQUIRE_INVALID(c, "effects.sensor_bias.T5");
    c = MakePointMassCase();
    c.effects.sensor_bias = {{"alpha", 0.0}};
    REQUIRE_INVALID(c, "effects.sensor_bias.alpha");
  }
  SECTION("simulation tolerances and times must be positive") {
    c.simulation.listed = true;
    c.simulation.t_end = 1.0;
    CHECK_NOTHROW(cdpm::Validate(c));
    c.simulation.rtol = 0.0;
    REQUIRE_INVALID(c, "simulation.rtol");
    c.simulation.rtol = 1e-6;
    c.simulation.output_dt = -0.01;
    REQUIRE_INVALID(c, "simulation.output_dt");
    c.simulation.output_dt = 0.01;
    c.simulation.t_end = 0.0;
    REQUIRE_INVALID(c, "simulation.t_end");
  }
}

TEST_CASE("Validate checks the drive", "[model]") {
  cdpm::Case c = MakeRigidCase();
  SECTION("length table: one column per cable, t strictly increasing, positive lengths") {
    c.drive.kind = cdpm::Drive::Kind::kLengths;
    c.drive.lengths.path = "inputs.csv";
    c.drive.lengths.t = Eigen::Vector3d(0.0, 1.0, 2.0);
    c.drive.lengths.L = Eigen::MatrixXd::Constant(3, 4, 3.0);
    CHECK_NOTHROW(cdpm::Validate(c));
    c.drive.lengths.L = Eigen::MatrixXd::Constant(3, 3, 3.0);
    REQUIRE_INVALID(c, "drive.lengths");
    REQUIRE_THROWS_WITH(cdpm::Validate(c), Contains("4 length columns"));
    c.drive.lengths.L = Eigen::MatrixXd::Constant(3, 4, 3.0);
    c.drive.lengths.t = Eigen::Vector3d(0.0, 1.0, 1.0);
    REQUIRE_THROWS_WITH(cdpm::Validate(c), Contains("strictly increasing"));
    c.drive.lengths.t = Eigen::Vector3d(0.0, 1.0, 2.0);
    c.drive.lengths.L(2, 1) = 0.0;
    REQUIRE_THROWS_WITH(cdpm::Validate(c), Contains("positive lengths"));
  }
  SECTION("pose path: t strictly increasing") {
    c.drive.kind = cdpm::Drive::Kind::kPosePath;
    c.drive.pose_path.waypoints = {{0.0, c.end_effector.pose}, {0.0, c.end_effector.pose}};
    REQUIRE_INVALID(c, "drive.pose_path.waypoints[1]");
  }
  SECTION("sine: an existing cable, once, and a positive frequency") {
    c.drive.kind = cdpm::Drive::Kind::kSine;
    c.drive.sine = {{1, 0.1, 0.5, 0.0}};
    CHECK_NOTHROW(cdpm::Validate(c));
    c.drive.sine = {{1, 0.1, 0.0, 0.0}};
    REQUIRE_INVALID(c, "drive.sine[0].frequency");
    c.drive.sine = {{1, 0.1, 0.5, 0.0}, {1, 0.2, 0.5, 0.0}};
    REQUIRE_INVALID(c, "drive.sine[1].cable");
    c.drive.sine = {{4, 0.1, 0.5, 0.0}};
    REQUIRE_INVALID(c, "drive.sine[0].cable");
  }
}

TEST_CASE("Validate checks the workspace", "[model]") {
  cdpm::Case c = MakePointMassCase();
  c.workspace.listed = true;
  c.workspace.region.type = cdpm::WorkspaceRegion::Type::kCrown;
  c.workspace.region.center = Eigen::Vector3d(0.0, 0.0, 3.0);
  c.workspace.region.radius = 1.0;
  c.workspace.region.z_range = Eigen::Vector2d(2.0, 2.5);
  CHECK_NOTHROW(cdpm::Validate(c));
  SECTION("a crown's heights must cut its sphere") {
    c.workspace.region.z_range = Eigen::Vector2d(4.5, 5.0);
    REQUIRE_INVALID(c, "workspace.region.z_range");
  }
  SECTION("criteria") {
    c.workspace.criteria.max_tension_ratio = 0.5;
    REQUIRE_INVALID(c, "workspace.criteria.max_tension_ratio");
    c.workspace.criteria.max_tension_ratio.reset();
    c.workspace.criteria.safety_factor = 3.0;  // needs a breaking load
    REQUIRE_INVALID(c, "cable_types.steel.breaking_load");
  }
  SECTION("a point mass has no orientation ranges") {
    c.workspace.orientation_fixed = false;
    REQUIRE_INVALID(c, "workspace.orientation");
  }
  SECTION("sampling names") {
    c.workspace.sampling = "sobolev";
    REQUIRE_INVALID(c, "workspace.sampling");
  }
}

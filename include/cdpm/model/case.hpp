#pragma once
/// @file
/// The case: the immutable description of one manipulator and what to do with it,
/// as read from a case file (../shared/spec/formats.md section 1; docs/formats.md).
/// Plain data, SI units, world frame z up unless `gravity` says otherwise. The reader
/// (cdpm/io/case_reader.hpp) validates every field; code that builds a Case by hand
/// can call Validate(case) for the same checks.

#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "cdpm/geometry/pose.hpp"

namespace cdpm {

enum class EndEffectorType { kRigidBody, kPointMass };
enum class CableModel { kStraight, kParabolic, kCatenary };
enum class Scheme { kDu2012, kLumped, kQuasiStatic };
/// Scheme quasi_static: how much of the cables' mass rides on the body as inertia (the weight is
/// always in the catenary): none, or lumped (rho L / 3 per cable at its attachment).
enum class QuasiStaticCableMass { kNone, kLumped };

const char* ToString(EndEffectorType t);
const char* ToString(CableModel m);
const char* ToString(Scheme s);
const char* ToString(QuasiStaticCableMass m);
/// Parse; return std::nullopt for an unknown name (callers raise the Error with context).
std::optional<EndEffectorType> EndEffectorTypeFromString(const std::string& s);
std::optional<CableModel> CableModelFromString(const std::string& s);
std::optional<Scheme> SchemeFromString(const std::string& s);
std::optional<QuasiStaticCableMass> QuasiStaticCableMassFromString(const std::string& s);

// ---------------------------------------------------------------- effects (formats.md §2)
// Every effect is off at its zero value; `listed` records whether the case named it.

/// Axial Kelvin-Voigt damping: tension = EA eps + coefficient d(eps)/dt (MoorDyn's BA).
struct CableDampingEffect {
  bool listed = false;
  double coefficient = 0.0; /* N s */
};
/// Transverse (string) damping: a viscous force -coefficient * l * P (v_i - v_chord,i) on every
/// interior node (l its unstretched length, v_chord,i the linear interpolation of the two end
/// velocities at the node, P the projector normal to the local chord r_{i+1} - r_{i-1}).
struct StringDampingEffect {
  bool listed = false;
  double coefficient = 0.0; /* N s/m^2, per unit unstretched length */
};
/// Friction on the cable's travel over the wheel at the anchor: F(v) = viscous v + coulomb
/// tanh(v / velocity_scale) along the anchor-side element, opposing v, with v = the reel rate
/// plus the elongation rate of the anchor-side element (the cable stored behind the wheel).
struct PulleyFrictionEffect {
  bool listed = false;
  double viscous = 0.0;          ///< N s/m
  double coulomb = 0.0;          ///< N
  double velocity_scale = 1e-3;  ///< m/s, regularisation of the Coulomb part
};
/// Quadratic drag on cable nodes (normal component) and on the end-effector.
struct AeroDragEffect {
  bool listed = false;
  double air_density = 0.0;                            ///< kg/m^3
  Eigen::Vector3d wind = Eigen::Vector3d::Zero();      ///< m/s, world frame
  double cable_cd = 0.0;                               ///< -, normal drag coefficient
  Eigen::Vector3d body_cda = Eigen::Vector3d::Zero();  ///< m^2, Cd * area per world axis
};
/// Constant wrench on the end-effector at its body-frame origin (the centroid unless
/// end_effector.com moves the centre of mass), world frame.
struct ExternalWrenchEffect {
  bool listed = false;
  Eigen::Vector3d force = Eigen::Vector3d::Zero();   ///< N
  Eigen::Vector3d torque = Eigen::Vector3d::Zero();  ///< N m
};
/// Viscous damping of the end-effector's motion, per body axis: force -R diag(translational) R^T v
/// on the body-frame origin (with its velocity v) and moment -R diag(rotational) omega_B (a point
/// mass: world axes, no moment).
struct BodyDampingEffect {
  bool listed = false;
  Eigen::Vector3d translational = Eigen::Vector3d::Zero();  ///< N s/m, body axes
  Eigen::Vector3d rotational = Eigen::Vector3d::Zero();     ///< N m s/rad, body axes
};
/// The cable leaves a pulley of this radius instead of a fixed point.
struct PulleyEffect {
  bool listed = false;
  double radius = 0.0;                  ///< m
  std::optional<Eigen::Vector3d> axis;  ///< swivel axis, world frame (unit vector)
};
/// Series compliance behind each anchor: an elastic straight massless stretch of this
/// unstretched length carrying the anchor tension (free span gains length * T / EA).
struct ExtraLengthEffect {
  bool listed = false;
  double length = 0.0; /* m */
};
/// Keep the s-dot^2 and s-double-dot terms of Du Eq. 8 that Eq. 9 drops.
struct TransportTermsEffect {
  bool listed = false;
  bool enabled = false;
};
/// Statics: fraction of the cable weight carried by the static cable model (0 straight, 1 catenary).
struct CableSagEffect {
  bool listed = false;
  double weight_factor = 0.0;
};
/// Statics: fraction of the tension-induced (geometric) stiffness included.
struct GeometricStiffnessEffect {
  bool listed = false;
  double factor = 0.0;
};
/// The sensor reads the true value this long ago.
struct SensorLatencyEffect {
  bool listed = false;
  double seconds = 0.0;
};

/// Effects that are a property of the cable and may be given per cable type
/// (cable_types.NAME.effects) as well as for all cables (effects).
struct CableEffects {
  CableDampingEffect cable_damping;
  AeroDragEffect aero_drag;  ///< only air_density, wind, cable_cd are used per cable
  PulleyEffect pulley;
  ExtraLengthEffect extra_length;
  CableSagEffect cable_sag;
  StringDampingEffect string_damping;
  PulleyFrictionEffect pulley_friction;
};

struct Effects {
  CableEffects cable;  ///< defaults for every cable
  ExternalWrenchEffect external_wrench;
  BodyDampingEffect body_damping;
  TransportTermsEffect transport_terms;
  GeometricStiffnessEffect geometric_stiffness;
  SensorLatencyEffect sensor_latency;
  /// length_offset: (cable index j, 0-based, offset in m), from keys L1..Ln.
  std::vector<std::pair<int, double>> length_offset;
  /// sensor_bias: (measured column name, offset in that column's unit).
  std::vector<std::pair<std::string, double>> sensor_bias;
  /// sensor_gain: (measured column name, gain); a column not listed has gain 1. A reading is
  /// gain * (true value, delayed by sensor_latency) + bias.
  std::vector<std::pair<std::string, double>> sensor_gain;
};

// ---------------------------------------------------------------- topology and parameters

struct CableType {
  std::string name;
  double EA = 0.0;                      ///< N, axial stiffness
  double rho = 0.0;                     ///< kg/m, unstretched linear density
  std::optional<double> diameter;       ///< m
  std::optional<double> breaking_load;  ///< N
  /// Per-type overrides: an effect listed here replaces the case-wide one for this type.
  CableEffects effects;
};

struct Cable {
  std::string name;
  int type = 0;                                            ///< index into Case::cable_types
  Eigen::Vector3d anchor_W = Eigen::Vector3d::Zero();      ///< m, world frame
  Eigen::Vector3d attachment_B = Eigen::Vector3d::Zero();  ///< m, body frame (zero for a point mass)
  std::optional<double> length;                            ///< m, unstretched free length at t = 0
  int nodes = 0;  ///< nodes incl. both ends (resolved: never 0 after reading)
  /// cables[j].pulley: this cable's own pulley (listed: replaces the pulley of its type and the
  /// case-wide one), so that every cable can have its swivel pulley without a type of its own.
  PulleyEffect pulley;
};

struct EndEffector {
  EndEffectorType type = EndEffectorType::kRigidBody;
  double mass = 0.0;                                    ///< kg
  Eigen::Matrix3d inertia_B = Eigen::Matrix3d::Zero();  ///< kg m^2, about the centre of mass, body axes
  /// m, body frame: the centre of mass (end_effector.com; zero for a point mass). The body frame
  /// (its pose, the attachments) is the tracked frame; gravity acts at com_B.
  Eigen::Vector3d com_B = Eigen::Vector3d::Zero();
  Vector6d pose = Vector6d::Zero();  ///< x y z alpha beta gamma of the body frame (point mass: angles 0)
};

struct Discretization {
  int nodes = 21;
  Scheme scheme = Scheme::kDu2012;
  /// Scheme quasi_static only (the others ignore it): the cables' inertia on the body.
  QuasiStaticCableMass quasi_static_cable_mass = QuasiStaticCableMass::kLumped;
};

// ---------------------------------------------------------------- drive, initial state, simulation

/// Cable-length table (formats.md §3): t strictly increasing, L(k, j) for cable j at t[k].
struct LengthTable {
  std::string path;  ///< as resolved (relative to the case file)
  Eigen::VectorXd t;
  Eigen::MatrixXd L;  ///< rows = samples, cols = cables
};

struct PosePath {
  std::vector<std::pair<double, Vector6d>> waypoints;  ///< (t, pose), t strictly increasing
  CableModel statics = CableModel::kCatenary;
};

/// Analytic length change L_j(t) = L_j(0) + amplitude sin(2 pi frequency t + phase).
struct SineDrive {
  int cable = 0;           ///< 0-based index
  double amplitude = 0.0;  ///< m (positive lengthens)
  double frequency = 0.0;  ///< Hz
  double phase = 0.0;      ///< rad
};

struct Drive {
  enum class Kind { kNone, kLengths, kPosePath, kSine };
  Kind kind = Kind::kNone;
  LengthTable lengths;
  PosePath pose_path;
  std::vector<SineDrive> sine;
};

/// The state at t = 0 (docs/formats.md, initial_state). `pose` (absolute, measured) or
/// `pose_offset` (from the t = 0 static equilibrium) and `velocity` are projected onto the
/// states consistent with the cables (CableSystem::ConsistentState) before the run starts.
struct InitialState {
  bool equilibrium = true;
  std::optional<Vector6d> pose;  ///< x y z alpha beta gamma (point mass: angles 0), absolute
  Vector6d pose_offset = Vector6d::Zero();
  Vector6d velocity = Vector6d::Zero();  ///< vx vy vz wx wy wz, world axes
};

struct Simulation {
  bool listed = false;
  double t_end = 0.0;
  double output_dt = 0.01;
  std::string integrator = "auto";
  double rtol = 1e-6;
  double atol = 1e-9;
};

// ---------------------------------------------------------------- workspace (cdpm_workspace)

struct WorkspaceRegion {
  enum class Type { kBox, kSphere, kCrown, kCylinder };
  Type type = Type::kBox;
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  double radius = 0.0;                                ///< sphere, crown, cylinder
  Eigen::Vector2d z_range = Eigen::Vector2d::Zero();  ///< crown, cylinder
  Eigen::Vector3d size = Eigen::Vector3d::Zero();     ///< box: edge lengths
  bool surface = false;                               ///< crown/sphere: surface only
};

struct WorkspaceCriteria {
  std::optional<double> min_tension;        ///< N
  std::optional<double> max_tension_ratio;  ///< eta0 (Yao Eq. 17)
  std::optional<double> max_tension;        ///< N
  std::optional<double> safety_factor;      ///< max tension = breaking_load / safety_factor
  std::optional<double> min_stiffness;      ///< N/m, smallest eigenvalue (or along stiffness_direction)
  std::optional<Eigen::Vector3d> stiffness_direction;
};

/// workspace.layout (cdpm_workspace design sweeps): the anchors are the tops of `count`
/// towers on a horizontal circle. Tower j (0-based) stands at azimuth phase + 2 pi j / count
/// and carries cable j, whose anchor is
///   (center.x + D/2 cos(phi_j), center.y + D/2 sin(phi_j), h)
/// (Yao et al. Fig. 3: D the diameter of the towers' circle, h the tower height, measured in
/// the world frame, whose origin is the bottom of the reflector for the FAST cases).
struct TowerLayout {
  bool listed = false;
  int count = 0;                                     ///< towers = cables
  double diameter = 0.0;                             ///< m, D
  double height = 0.0;                               ///< m, h: world z of every anchor
  double phase = 0.0;                                ///< rad, azimuth of tower 1 from world x
  Eigen::Vector2d center = Eigen::Vector2d::Zero();  ///< m, world x, y of the circle's centre
};

/// Anchor of cable j generated by a tower layout with diameter D and height h (m).
Eigen::Vector3d TowerAnchor(const TowerLayout& layout, int j, double D, double h);

/// One axis of a design sweep (workspace.sweep): a numeric case parameter and its values.
/// Parameters: `diameter` and `height` (D and h of workspace.layout), `cable_diameter`
/// (every cable type's diameter d, with rho, EA and breaking_load scaled by (d / d_ref)^2
/// from the type's own `diameter`), `mass` (the end-effector's). The axes form a grid
/// (Cartesian product), the first axis varying slowest.
struct SweepAxis {
  std::string parameter;
  std::vector<double> values;
};

/// Names accepted in workspace.cable_model (one name or a list, evaluated side by side).
inline constexpr const char* kWorkspaceModelNames = "straight, straight_payload, parabolic, catenary";

struct Workspace {
  bool listed = false;
  WorkspaceRegion region;
  /// Fixed orientation (the case pose's angles) unless ranges are given:
  /// angle_ranges.col(k) = [min, max] of alpha, beta, gamma.
  bool orientation_fixed = true;
  Eigen::Matrix<double, 2, 3> angle_ranges = Eigen::Matrix<double, 2, 3>::Zero();
  WorkspaceCriteria criteria;
  /// The cable physics of the first model in `models` (straight_payload is kStraight).
  CableModel cable_model = CableModel::kStraight;
  /// workspace.cable_model as given: one or more of kWorkspaceModelNames, in order
  /// (empty when the key is absent: `cable_model` alone, by its name).
  std::vector<std::string> models;
  TowerLayout layout;
  std::vector<SweepAxis> sweep;     ///< empty: no design sweep
  std::string sampling = "random";  ///< random | sobol | halton | grid
  long samples = 10000;
  unsigned long seed = 1;
};

// ---------------------------------------------------------------- the case

struct Case {
  std::string path;  ///< file it was read from ("" when built in code)
  std::string format = "cdpm-case/1";
  std::string name;
  std::string source;
  Eigen::Vector3d gravity = Eigen::Vector3d(0.0, 0.0, -9.81);
  EndEffector end_effector;
  std::vector<CableType> cable_types;
  std::vector<Cable> cables;
  Discretization discretization;
  Effects effects;
  Drive drive;
  InitialState initial_state;
  Simulation simulation;
  Workspace workspace;

  int num_cables() const { return static_cast<int>(cables.size()); }
  /// 6 for a rigid body, 3 for a point mass.
  int dof() const { return end_effector.type == EndEffectorType::kRigidBody ? 6 : 3; }
  const CableType& type_of(int j) const { return cable_types[cables[j].type]; }
  /// Index of the cable with this name, or -1.
  int FindCable(const std::string& name) const;
};

/// The cable effects in force for cable j: the per-type ones where listed, else the case-wide ones;
/// the cable's own `pulley` where listed.
CableEffects ResolveCableEffects(const Case& c, int j);

/// Checks everything the reader checks that does not need the YAML text (physical ranges,
/// sizes, attachment != anchor, inertia positive definite, ...). @throws cdpm::Error naming the key.
void Validate(const Case& c);

}  // namespace cdpm

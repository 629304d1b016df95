#include "cdpm/model/case.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <set>
#include <string>

#include <Eigen/Eigenvalues>

#include "case_validation.hpp"
#include "cdpm/core/error.hpp"
#include "cdpm/core/limits.hpp"
#include "cdpm/model/effect_registry.hpp"

namespace cdpm {

// ---------------------------------------------------------------- enum names

const char* ToString(EndEffectorType t) {
  switch (t) {
    case EndEffectorType::kRigidBody:
      return "rigid_body";
    case EndEffectorType::kPointMass:
      return "point_mass";
  }
  return "unknown";
}

const char* ToString(CableModel m) {
  switch (m) {
    case CableModel::kStraight:
      return "straight";
    case CableModel::kParabolic:
      return "parabolic";
    case CableModel::kCatenary:
      return "catenary";
  }
  return "unknown";
}

const char* ToString(Scheme s) {
  switch (s) {
    case Scheme::kDu2012:
      return "du2012";
    case Scheme::kLumped:
      return "lumped";
    case Scheme::kQuasiStatic:
      return "quasi_static";
  }
  return "unknown";
}

const char* ToString(QuasiStaticCableMass m) {
  switch (m) {
    case QuasiStaticCableMass::kNone:
      return "none";
    case QuasiStaticCableMass::kLumped:
      return "lumped";
  }
  return "unknown";
}

namespace {
// One table of names per enum: FromString inverts ToString, so the two cannot drift apart.
template <class Enum, std::size_t N>
std::optional<Enum> ParseEnum(const std::string& s, const Enum (&values)[N]) {
  for (const Enum v : values) {
    if (s == ToString(v)) return v;
  }
  return std::nullopt;
}
}  // namespace

std::optional<EndEffectorType> EndEffectorTypeFromString(const std::string& s) {
  static constexpr EndEffectorType kAll[] = {EndEffectorType::kRigidBody, EndEffectorType::kPointMass};
  return ParseEnum(s, kAll);
}

std::optional<CableModel> CableModelFromString(const std::string& s) {
  static constexpr CableModel kAll[] = {CableModel::kStraight, CableModel::kParabolic, CableModel::kCatenary};
  return ParseEnum(s, kAll);
}

std::optional<Scheme> SchemeFromString(const std::string& s) {
  static constexpr Scheme kAll[] = {Scheme::kDu2012, Scheme::kLumped, Scheme::kQuasiStatic};
  return ParseEnum(s, kAll);
}

std::optional<QuasiStaticCableMass> QuasiStaticCableMassFromString(const std::string& s) {
  static constexpr QuasiStaticCableMass kAll[] = {QuasiStaticCableMass::kNone, QuasiStaticCableMass::kLumped};
  return ParseEnum(s, kAll);
}

// ---------------------------------------------------------------- lookups

int Case::FindCable(const std::string& cable_name) const {
  for (int j = 0; j < num_cables(); ++j) {
    if (cables[j].name == cable_name) return j;
  }
  return -1;
}

// ResolveCableEffects walks the effect registry: src/model/effect_registry.cpp.

Eigen::Vector3d TowerAnchor(const TowerLayout& layout, int j, double D, double h) {
  constexpr double kTwoPi = 6.283185307179586476925286766559;
  const double phi = layout.phase + kTwoPi * j / std::max(layout.count, 1);
  return {layout.center.x() + 0.5 * D * std::cos(phi), layout.center.y() + 0.5 * D * std::sin(phi), h};
}

// ---------------------------------------------------------------- validation

namespace {

std::string FormatNumber(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.10g", v);
  return buf;
}

template <class Derived>
std::string FormatNumbers(const Eigen::DenseBase<Derived>& v) {
  std::string s = "[";
  for (Eigen::Index k = 0; k < v.size(); ++k) {
    if (k > 0) s += ", ";
    s += FormatNumber(static_cast<double>(v(k)));
  }
  return s + "]";
}

std::string Index(const std::string& list, std::size_t k) { return list + "[" + std::to_string(k) + "]"; }

constexpr double kUnitTolerance = 1e-9;  // |norm - 1| allowed for a direction

/// Walks a Case and throws at the first problem, naming the key path of the case file.
class Checker {
 public:
  Checker(const Case& c, const internal::LineOfKey& line_of_key) : c_(c), line_of_key_(line_of_key) {}

  void Run() const {
    if (c_.format != "cdpm-case/1") Fail("format", "'cdpm-case/1'", "'" + c_.format + "'");
    Finite("gravity", c_.gravity);
    CheckEndEffector();
    Nodes("discretization.nodes", c_.discretization.nodes);
    CheckCableTypes();
    CheckCables();
    CheckEffects();
    CheckDrive();
    CheckInitialState();
    if (c_.simulation.listed) CheckSimulation();
    if (c_.workspace.listed) CheckWorkspace();
  }

 private:
  [[noreturn]] void Fail(const std::string& key, const std::string& expected,
                         const std::string& found) const {
    throw Error(c_.path, line_of_key_ ? line_of_key_(key) : 0, key, expected, found);
  }

  void Finite(const std::string& key, double v) const {
    if (!std::isfinite(v)) Fail(key, "a finite number", FormatNumber(v));
  }
  template <class Derived>
  void Finite(const std::string& key, const Eigen::DenseBase<Derived>& v) const {
    for (Eigen::Index k = 0; k < v.size(); ++k) {
      if (!std::isfinite(v(k))) {
        Fail(key, "finite numbers",
             "the non-finite value " + FormatNumber(v(k)) + " at index " + std::to_string(k));
      }
    }
  }
  void Positive(const std::string& key, double v, const std::string& unit) const {
    Finite(key, v);
    if (!(v > 0.0)) Fail(key, "a positive number (" + unit + ")", FormatNumber(v));
  }
  void NonNegative(const std::string& key, double v, const std::string& unit) const {
    Finite(key, v);
    if (v < 0.0) Fail(key, "a number >= 0 (" + unit + ")", FormatNumber(v));
  }
  /// A value in [lo, hi] (`what`: what it is, with its unit).
  void InRange(const std::string& key, double v, double lo, double hi, const std::string& what) const {
    Finite(key, v);
    if (!(v >= lo && v <= hi)) {
      Fail(key, what + " in [" + FormatNumber(lo) + ", " + FormatNumber(hi) + "]", FormatNumber(v));
    }
  }
  /// Nodes per cable: limits::kMinNodes .. limits::kMaxNodesPerCable.
  void Nodes(const std::string& key, int nodes) const {
    if (nodes < limits::kMinNodes || nodes > limits::kMaxNodesPerCable) {
      Fail(key,
           "an integer in [" + std::to_string(limits::kMinNodes) + ", " +
               std::to_string(limits::kMaxNodesPerCable) + "] (nodes per cable, both ends included)",
           std::to_string(nodes));
    }
  }
  void Fraction(const std::string& key, double v) const {
    Finite(key, v);
    if (v < 0.0 || v > 1.0) Fail(key, "a number in [0, 1]", FormatNumber(v));
  }
  void UnitVector(const std::string& key, const Eigen::Vector3d& v) const {
    Finite(key, v);
    if (std::abs(v.norm() - 1.0) > kUnitTolerance) {
      Fail(key, "a unit vector", FormatNumbers(v) + " of norm " + FormatNumber(v.norm()));
    }
  }
  /// A point mass has no orientation: the angle part of a 6-vector must stay zero.
  void NoAngles(const std::string& key, const Vector6d& v, const char* what) const {
    if (c_.end_effector.type == EndEffectorType::kPointMass && !v.tail<3>().isZero(0.0)) {
      Fail(key, std::string("zero ") + what + " for a point_mass", FormatNumbers(v));
    }
  }
  bool IsPointMass() const { return c_.end_effector.type == EndEffectorType::kPointMass; }

  void CheckEndEffector() const {
    const EndEffector& ee = c_.end_effector;
    Positive("end_effector.mass", ee.mass, "kg");
    Finite("end_effector.pose", ee.pose);
    NoAngles("end_effector.pose", ee.pose, "angles");
    if (IsPointMass()) {
      if (!ee.com_B.isZero(0.0)) Fail("end_effector.com", "no com for a point_mass", FormatNumbers(ee.com_B));
      return;
    }
    Finite("end_effector.com", ee.com_B);

    const std::string key = "end_effector.inertia";
    const Eigen::Matrix3d& I = ee.inertia_B;
    Finite(key, I.reshaped());
    const double scale = std::max(1.0, I.cwiseAbs().maxCoeff());
    if ((I - I.transpose()).cwiseAbs().maxCoeff() > 1e-12 * scale) {
      Fail(key, "a symmetric matrix (kg m^2)", "Ixy, Ixz or Iyz differing from its transpose");
    }
    const Eigen::Vector3d lambda =
        Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(I, Eigen::EigenvaluesOnly).eigenvalues();  // ascending
    if (!(lambda(0) > 0.0)) {
      Fail(key, "a positive definite matrix (kg m^2)", "principal moments " + FormatNumbers(lambda));
    }
    // A real mass distribution has I1 + I2 >= I3 for its principal moments.
    if (lambda(0) + lambda(1) < lambda(2) * (1.0 - 1e-9)) {
      Fail(key, "principal moments with I1 + I2 >= I3 (any real rigid body)",
           "principal moments " + FormatNumbers(lambda));
    }
  }

  void CheckCableTypes() const {
    if (c_.cable_types.empty()) Fail("cable_types", "at least one cable type", "none");
    std::set<std::string> names;
    for (const CableType& t : c_.cable_types) {
      if (t.name.empty()) Fail("cable_types", "a non-empty cable type name", "an empty name");
      if (!names.insert(t.name).second) {
        Fail("cable_types", "unique cable type names", "'" + t.name + "' twice");
      }
      const std::string key = "cable_types." + t.name;
      Positive(key + ".EA", t.EA, "N");
      // Every cable model divides by the weight per length (catenary parameter EA / (rho g),
      // node masses rho l): a massless cable has no dynamics and no catenary.
      Positive(key + ".rho", t.rho, "kg/m");
      if (t.diameter) Positive(key + ".diameter", *t.diameter, "m");
      if (t.breaking_load) Positive(key + ".breaking_load", *t.breaking_load, "N");
      CheckEffectParams(key + ".effects", t.effects, /*per_type=*/true);
    }
  }

  void CheckCables() const {
    if (c_.cables.empty()) Fail("cables", "at least one cable", "none");
    if (c_.cables.size() > static_cast<std::size_t>(limits::kMaxCables)) {
      Fail("cables", "at most " + std::to_string(limits::kMaxCables) + " cables",
           std::to_string(c_.cables.size()));
    }
    const Pose pose = IsPointMass() ? Pose::FromPosition(c_.end_effector.pose.head<3>())
                                    : Pose::FromVector(c_.end_effector.pose);
    std::set<std::string> names;
    long long total_nodes = 0;
    for (std::size_t j = 0; j < c_.cables.size(); ++j) {
      const Cable& cable = c_.cables[j];
      const std::string key = Index("cables", j);
      if (cable.name.empty()) Fail(key + ".name", "a non-empty cable name", "an empty name");
      if (!names.insert(cable.name).second) {
        Fail(key + ".name", "a cable name not used before", "'" + cable.name + "' again");
      }
      if (cable.type < 0 || cable.type >= static_cast<int>(c_.cable_types.size())) {
        Fail(key + ".type", "an index into cable_types", std::to_string(cable.type));
      }
      Finite(key + ".anchor", cable.anchor_W);
      Finite(key + ".attachment", cable.attachment_B);
      if (IsPointMass() && !cable.attachment_B.isZero(0.0)) {
        Fail(key + ".attachment", "no attachment for a point_mass (the cable ends at the mass)",
             FormatNumbers(cable.attachment_B));
      }
      if (cable.length) Positive(key + ".length", *cable.length, "m");
      if (cable.pulley.listed) {
        NonNegative(key + ".pulley.radius", cable.pulley.radius, "m");
        if (cable.pulley.axis) UnitVector(key + ".pulley.axis", *cable.pulley.axis);
      }
      Nodes(key + ".nodes", cable.nodes);
      total_nodes += cable.nodes;
      if (total_nodes > limits::kMaxTotalNodes) {
        Fail(key + ".nodes",
             "at most " + std::to_string(limits::kMaxTotalNodes) + " nodes over all cables (memory)",
             std::to_string(total_nodes) + " up to this cable");
      }
      // A zero-length chord has no direction: no cable model is defined there.
      const Eigen::Vector3d p_W = pose.Transform(cable.attachment_B);
      const double chord = (p_W - cable.anchor_W).norm();
      if (chord <= 1e-9 * (1.0 + cable.anchor_W.norm())) {
        if (IsPointMass()) {
          Fail(key + ".anchor", "an anchor away from the point mass at end_effector.pose",
               "the anchor at the mass position " + FormatNumbers(p_W));
        }
        Fail(key + ".attachment",
             "an attachment away from the anchor at end_effector.pose (p + R d != anchor)",
             "the attachment at the anchor " + FormatNumbers(cable.anchor_W) + " (distance " +
                 FormatNumber(chord) + " m)");
      }
    }
    CheckReachableLengths(pose);
  }

  /// A free length no configuration can make taut: cable j's attachment is at most
  /// |a_j - a_k| + |d_j - d_k| + 1.1 L_k from its anchor for every other cable k with a given
  /// length (triangle inequality through cable k, stretched by at most 10 %). A free length
  /// above the smallest such reach is slack in every configuration: a typo or a unit error (the
  /// cable would hang in a loop below the body, where the node solves fail with a KINSOL
  /// message), caught before the solvers.
  void CheckReachableLengths(const Pose& pose) const {
    const auto n = c_.cables.size();
    for (std::size_t j = 0; j < n; ++j) {
      const Cable& cj = c_.cables[j];
      if (!cj.length) continue;
      double reach = std::numeric_limits<double>::infinity();
      std::size_t via = j;
      for (std::size_t k = 0; k < n; ++k) {
        const Cable& ck = c_.cables[k];
        if (k == j || !ck.length) continue;
        const double r = (cj.anchor_W - ck.anchor_W).norm() + (cj.attachment_B - ck.attachment_B).norm() +
                         1.1 * *ck.length;
        if (r < reach) {
          reach = r;
          via = k;
        }
      }
      if (!(*cj.length > reach)) continue;
      const double chord = (pose.Transform(cj.attachment_B) - cj.anchor_W).norm();
      Fail(Index("cables", j) + ".length",
           "a free length the cable can be taut at: at most " + FormatNumber(reach) +
               " m, the farthest its attachment gets from its anchor while cable " + c_.cables[via].name +
               " holds (anchor-attachment distance at end_effector.pose " + FormatNumber(chord) + " m)",
           FormatNumber(*cj.length) + " m");
    }
  }

  /// The parameters of every effect at one place of the case file: `prefix` is "effects" or
  /// "cable_types.NAME.effects" (per_type: parameters of the end-effector are not read there).
  template <class Owner>
  void CheckEffectParams(const std::string& prefix, const Owner& owner, bool per_type) const {
    Owner copy = owner;  // FieldsOf hands out pointers into a mutable object
    for (const EffectSpec& spec : EffectRegistry()) {
      if (per_type && !spec.cable_fields) continue;
      const EffectFields f = FieldsOf(spec, copy);
      for (std::size_t i = 0; i < spec.params.size(); ++i) {
        const EffectParam& p = spec.params[i];
        if (per_type && !p.per_type) continue;
        CheckEffectParam(prefix + "." + spec.key, p, f.params[i]);
      }
    }
  }

  void CheckEffectParam(const std::string& effect_key, const EffectParam& p, const EffectField& field) const {
    const std::string key = effect_key + "." + p.key;
    if (const auto* num = std::get_if<double*>(&field)) {
      switch (p.range) {
        case ParamRange::kNonNegative:
          NonNegative(key, **num, p.unit);
          break;
        case ParamRange::kFraction:
          Fraction(key, **num);
          break;
        default:
          Finite(key, **num);
          break;
      }
    } else if (const auto* vec = std::get_if<Eigen::Vector3d*>(&field)) {
      Finite(key, **vec);
      if (p.range == ParamRange::kNonNegative && (*vec)->minCoeff() < 0.0) {
        Fail(key, "numbers >= 0 (" + p.unit + ")", FormatNumbers(**vec));
      }
    } else if (const auto* dir = std::get_if<std::optional<Eigen::Vector3d>*>(&field)) {
      if (**dir) UnitVector(key, ***dir);
    } else if (const auto* cables = std::get_if<std::vector<std::pair<int, double>>*>(&field)) {
      const int n = c_.num_cables();
      std::set<int> seen;
      for (const auto& [j, value] : **cables) {
        const std::string k = effect_key + ".L" + std::to_string(j + 1);
        if (j < 0 || j >= n) {
          Fail(k, "a cable column L1..L" + std::to_string(n), "'L" + std::to_string(j + 1) + "'");
        }
        if (!seen.insert(j).second) Fail(k, "one value per cable", "a second one");
        Finite(k, value);
      }
    } else if (const auto* biases = std::get_if<std::vector<std::pair<std::string, double>>*>(&field)) {
      const int n = c_.num_cables();
      std::set<std::string> columns = {"x", "y", "z"};
      if (!IsPointMass()) columns.insert({"alpha", "beta", "gamma"});
      for (int j = 1; j <= n; ++j) {
        columns.insert("T" + std::to_string(j));
        columns.insert("P" + std::to_string(j));
      }
      std::set<std::string> seen;
      for (const auto& [column, value] : **biases) {
        const std::string k = effect_key + "." + column;
        if (columns.count(column) == 0) {
          Fail(k,
               std::string("a measured column (x, y, z") + (IsPointMass() ? "" : ", alpha, beta, gamma") +
                   ", T1..T" + std::to_string(n) + ", P1..P" + std::to_string(n) + ")",
               "'" + column + "'");
        }
        if (!seen.insert(column).second) Fail(k, "one value per column", "a second one");
        Finite(k, value);
      }
    }
  }

  /// EffectSpec::check reports through this.
  class Problems : public EffectProblems {
   public:
    explicit Problems(const Checker& checker) : checker_(checker) {}
    [[noreturn]] void Fail(const std::string& key, const std::string& expected,
                           const std::string& found) const override {
      checker_.Fail(key, expected, found);
    }

   private:
    const Checker& checker_;
  };

  void CheckEffects() const {
    CheckEffectParams("effects", c_.effects, /*per_type=*/false);
    const Problems problems(*this);
    for (const EffectSpec& spec : EffectRegistry()) {
      if (spec.check) spec.check(c_, problems);
    }
  }

  void CheckStrictlyIncreasing(const std::string& key, double t, double t_before) const {
    Finite(key, t);
    if (!(t > t_before)) {
      Fail(key, "strictly increasing times",
           "t = " + FormatNumber(t) + " after t = " + FormatNumber(t_before));
    }
  }

  void CheckDrive() const {
    const Drive& d = c_.drive;
    const int n = c_.num_cables();
    switch (d.kind) {
      case Drive::Kind::kNone:
        return;
      case Drive::Kind::kLengths: {
        const std::string key = "drive.lengths";
        const LengthTable& table = d.lengths;
        if (table.L.cols() != n) {
          Fail(key, "a table with " + std::to_string(n) + " length columns (one per cable)",
               std::to_string(table.L.cols()) + " columns in " + table.path);
        }
        if (table.t.size() != table.L.rows()) {
          Fail(key, "one time per row",
               std::to_string(table.t.size()) + " times for " + std::to_string(table.L.rows()) + " rows");
        }
        if (table.t.size() < 2) {
          Fail(key, "at least 2 samples", std::to_string(table.t.size()) + " in " + table.path);
        }
        Finite(key, table.t(0));
        for (Eigen::Index k = 1; k < table.t.size(); ++k) {
          CheckStrictlyIncreasing(key, table.t(k), table.t(k - 1));
        }
        Finite(key, table.L.reshaped());
        if (table.L.minCoeff() <= 0.0) {
          Fail(key, "positive lengths (m)", "the length " + FormatNumber(table.L.minCoeff()));
        }
        return;
      }
      case Drive::Kind::kPosePath: {
        const auto& waypoints = d.pose_path.waypoints;
        const std::string key = "drive.pose_path.waypoints";
        if (waypoints.size() < 2) {
          Fail(key, "at least 2 waypoints", std::to_string(waypoints.size()));
        }
        for (std::size_t k = 0; k < waypoints.size(); ++k) {
          const std::string item = Index(key, k);
          if (k == 0) {
            Finite(item, waypoints[k].first);
          } else {
            CheckStrictlyIncreasing(item, waypoints[k].first, waypoints[k - 1].first);
          }
          Finite(item, waypoints[k].second);
          NoAngles(item, waypoints[k].second, "angles");
        }
        // The path becomes a length table with a knot (an inverse statics) every 0.02 s.
        const double span = waypoints.back().first - waypoints.front().first;
        if (span > limits::kMaxPosePathSeconds) {
          Fail(Index(key, waypoints.size() - 1),
               "a path of at most " + FormatNumber(limits::kMaxPosePathSeconds) +
                   " s from the first waypoint to the last",
               FormatNumber(span) + " s");
        }
        return;
      }
      case Drive::Kind::kSine: {
        if (d.sine.empty()) Fail("drive.sine", "at least one sine term", "none");
        std::set<int> driven;
        for (std::size_t k = 0; k < d.sine.size(); ++k) {
          const SineDrive& s = d.sine[k];
          const std::string key = Index("drive.sine", k);
          if (s.cable < 0 || s.cable >= n) {
            Fail(key + ".cable", "a cable index 0.." + std::to_string(n - 1), std::to_string(s.cable));
          }
          if (!driven.insert(s.cable).second) {
            Fail(key + ".cable", "one sine term per cable",
                 "a second term for cable " + c_.cables[s.cable].name);
          }
          Finite(key + ".amplitude", s.amplitude);
          Positive(key + ".frequency", s.frequency, "Hz");
          Finite(key + ".phase", s.phase);
        }
        return;
      }
    }
  }

  void CheckInitialState() const {
    const InitialState& s = c_.initial_state;
    if (s.pose) {
      Finite("initial_state.pose", *s.pose);
      NoAngles("initial_state.pose", *s.pose, "angles");
      if (!s.pose_offset.isZero(0.0)) {
        Fail("initial_state.pose", "either pose (absolute) or pose_offset (from the equilibrium), not both",
             "both given");
      }
    }
    Finite("initial_state.pose_offset", s.pose_offset);
    NoAngles("initial_state.pose_offset", s.pose_offset, "angle offsets");
    Finite("initial_state.velocity", s.velocity);
    NoAngles("initial_state.velocity", s.velocity, "angular velocity");
  }

  void CheckSimulation() const {
    const Simulation& s = c_.simulation;
    Positive("simulation.t_end", s.t_end, "s");
    Positive("simulation.output_dt", s.output_dt, "s");
    if (s.integrator.empty()) Fail("simulation.integrator", "an integrator name", "''");
    InRange("simulation.rtol", s.rtol, limits::kMinRtol, limits::kMaxRtol, "a relative tolerance");
    InRange("simulation.atol", s.atol, limits::kMinAtol, limits::kMaxAtol, "an absolute tolerance");
  }

  void CheckWorkspace() const {
    const Workspace& w = c_.workspace;
    const WorkspaceRegion& r = w.region;
    const std::string key = "workspace.region";
    Finite(key + ".center", r.center);
    using Type = WorkspaceRegion::Type;
    if (r.type != Type::kBox) Positive(key + ".radius", r.radius, "m");
    if (r.type == Type::kCrown || r.type == Type::kCylinder) {
      Finite(key + ".z_range", r.z_range);
      if (!(r.z_range(0) < r.z_range(1))) {
        Fail(key + ".z_range", "[z_min, z_max] with z_min < z_max (m)", FormatNumbers(r.z_range));
      }
    }
    if (r.type == Type::kCrown &&
        (r.z_range(0) >= r.center.z() + r.radius || r.z_range(1) <= r.center.z() - r.radius)) {
      Fail(key + ".z_range", "heights that cut the sphere (between center z -+ radius)",
           FormatNumbers(r.z_range));
    }
    if (r.type == Type::kBox) {
      Finite(key + ".size", r.size);
      if (!(r.size.minCoeff() > 0.0)) {
        Fail(key + ".size", "positive edge lengths (m)", FormatNumbers(r.size));
      }
    }
    if (r.surface && r.type != Type::kSphere && r.type != Type::kCrown) {
      Fail(key + ".surface", "surface sampling only for a sphere or a crown", "true");
    }

    if (!w.orientation_fixed) {
      if (IsPointMass()) Fail("workspace.orientation", "'fixed' for a point_mass", "angle ranges");
      static const char* const kAngles[] = {"alpha", "beta", "gamma"};
      for (int k = 0; k < 3; ++k) {
        const std::string angle_key = std::string("workspace.orientation.") + kAngles[k];
        Finite(angle_key, w.angle_ranges.col(k));
        if (w.angle_ranges(0, k) > w.angle_ranges(1, k)) {
          Fail(angle_key, "[min, max] with min <= max (rad)", FormatNumbers(w.angle_ranges.col(k)));
        }
      }
    }

    const WorkspaceCriteria& cr = w.criteria;
    const std::string ck = "workspace.criteria";
    if (cr.min_tension) NonNegative(ck + ".min_tension", *cr.min_tension, "N");
    if (cr.max_tension_ratio) {
      Finite(ck + ".max_tension_ratio", *cr.max_tension_ratio);
      if (*cr.max_tension_ratio < 1.0) {
        Fail(ck + ".max_tension_ratio", "a ratio >= 1 (max/min tension)",
             FormatNumber(*cr.max_tension_ratio));
      }
    }
    if (cr.max_tension) {
      Positive(ck + ".max_tension", *cr.max_tension, "N");
      if (cr.min_tension && *cr.max_tension <= *cr.min_tension) {
        Fail(ck + ".max_tension", "a tension above min_tension (N)", FormatNumber(*cr.max_tension));
      }
    }
    if (cr.safety_factor) {
      Positive(ck + ".safety_factor", *cr.safety_factor, "-");
      for (const CableType& t : c_.cable_types) {
        if (!t.breaking_load) {
          Fail("cable_types." + t.name + ".breaking_load",
               "a breaking load (workspace.criteria.safety_factor needs it)", "none");
        }
      }
    }
    if (cr.min_stiffness) NonNegative(ck + ".min_stiffness", *cr.min_stiffness, "N/m");
    if (cr.stiffness_direction) UnitVector(ck + ".stiffness_direction", *cr.stiffness_direction);

    static const std::set<std::string> kSampling = {"random", "sobol", "halton", "grid"};
    if (kSampling.count(w.sampling) == 0) {
      Fail("workspace.sampling", "one of random, sobol, halton, grid", "'" + w.sampling + "'");
    }
    if (w.samples <= 0 || w.samples > limits::kMaxWorkspaceSamples) {
      Fail("workspace.samples",
           "a number of samples in [1, " + std::to_string(limits::kMaxWorkspaceSamples) + "]",
           std::to_string(w.samples));
    }
    CheckWorkspaceModels();
    if (w.layout.listed) CheckLayout();
    CheckSweep();
  }

  void CheckWorkspaceModels() const {
    static const std::set<std::string> kModels = {"straight", "straight_payload", "parabolic", "catenary"};
    const std::vector<std::string>& m = c_.workspace.models;
    for (std::size_t k = 0; k < m.size(); ++k) {
      const std::string key = m.size() == 1 ? "workspace.cable_model" : Index("workspace.cable_model", k);
      if (kModels.count(m[k]) == 0)
        Fail(key, std::string("one of ") + kWorkspaceModelNames, "'" + m[k] + "'");
      if (std::find(m.begin(), m.begin() + static_cast<std::ptrdiff_t>(k), m[k]) !=
          m.begin() + static_cast<std::ptrdiff_t>(k)) {
        Fail(key, "each cable model once", "'" + m[k] + "' again");
      }
    }
  }

  void CheckLayout() const {
    const TowerLayout& l = c_.workspace.layout;
    const std::string key = "workspace.layout";
    if (l.count != c_.num_cables()) {
      Fail(key + ".count", "one tower per cable (" + std::to_string(c_.num_cables()) + ")",
           std::to_string(l.count));
    }
    Positive(key + ".diameter", l.diameter, "m");
    Finite(key + ".height", l.height);
    Finite(key + ".phase", l.phase);
    Finite(key + ".center", l.center);
    // The case's anchors must be the layout's: a sweep regenerates them, and a file whose
    // anchors disagree with its own layout would sweep a different design from the one it shows.
    const double tol = 1e-6 * std::max(1.0, l.diameter);
    for (int j = 0; j < c_.num_cables(); ++j) {
      const Eigen::Vector3d a = TowerAnchor(l, j, l.diameter, l.height);
      if ((a - c_.cables[j].anchor_W).norm() > tol) {
        Fail(Index("cables", static_cast<std::size_t>(j)) + ".anchor",
             "the anchor " + FormatNumbers(a) + " that workspace.layout generates (tower " +
                 std::to_string(j + 1) + ")",
             FormatNumbers(c_.cables[j].anchor_W));
      }
    }
  }

  void CheckSweep() const {
    static const std::set<std::string> kParameters = {"diameter", "height", "cable_diameter", "mass"};
    const Workspace& w = c_.workspace;
    std::set<std::string> seen;
    // The designs are the grid of the axes' values: its size is checked before any is made.
    double designs = 1.0;
    std::string sizes;
    for (const SweepAxis& axis : w.sweep) {
      designs *= static_cast<double>(axis.values.size());
      sizes += (sizes.empty() ? "" : " x ") + std::to_string(axis.values.size());
    }
    if (designs > static_cast<double>(limits::kMaxDesigns)) {
      Fail("workspace.sweep",
           "at most " + std::to_string(limits::kMaxDesigns) + " designs (the product of the axes' values)",
           sizes + " = " + FormatNumber(designs));
    }
    const double models = static_cast<double>(std::max<std::size_t>(1, w.models.size()));
    const double evaluations =
        static_cast<double>(w.samples) * (w.sweep.empty() ? 1.0 : designs + 1.0) * models;
    if (evaluations > limits::kMaxPoseEvaluations) {
      Fail(w.sweep.empty() ? "workspace.samples" : "workspace.sweep",
           "at most " + FormatNumber(limits::kMaxPoseEvaluations) +
               " pose evaluations (samples x (designs + nominal) x cable models)",
           FormatNumber(evaluations));
    }
    for (const SweepAxis& axis : w.sweep) {
      const std::string key = "workspace.sweep." + axis.parameter;
      if (kParameters.count(axis.parameter) == 0) {
        Fail(key, "a sweep parameter: diameter, height, cable_diameter or mass", "'" + axis.parameter + "'");
      }
      if (!seen.insert(axis.parameter).second) Fail(key, "each parameter once", "it again");
      if (axis.values.empty()) Fail(key, "at least one value", "none");
      if ((axis.parameter == "diameter" || axis.parameter == "height") && !w.layout.listed) {
        Fail(key, "a workspace.layout (the anchors come from D and h)", "no layout");
      }
      for (std::size_t k = 0; k < axis.values.size(); ++k) {
        const std::string vk = Index(key, k);
        if (axis.parameter == "height") {
          Finite(vk, axis.values[k]);
        } else {
          Positive(vk, axis.values[k], axis.parameter == "mass" ? "kg" : "m");
        }
      }
      if (axis.parameter == "cable_diameter") {
        for (const CableType& t : c_.cable_types) {
          if (!t.diameter) {
            Fail("cable_types." + t.name + ".diameter",
                 "a reference diameter (workspace.sweep.cable_diameter scales rho and EA by (d / "
                 "diameter)^2)",
                 "none");
          }
        }
      }
    }
  }

  const Case& c_;
  const internal::LineOfKey& line_of_key_;
};

}  // namespace

void internal::ValidateCase(const Case& c, const LineOfKey& line_of_key) { Checker(c, line_of_key).Run(); }

void Validate(const Case& c) { internal::ValidateCase(c, nullptr); }

}  // namespace cdpm

#include "cdpm/model/effect_registry.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <type_traits>

#include "cdpm/core/error.hpp"

namespace cdpm {
namespace {

const char* const kAxes[3] = {"x", "y", "z"};

// ---------------------------------------------------------------- parameter shorthands

EffectParam Number(std::string key, std::string unit, ParamRange range, bool required, std::string doc) {
  EffectParam p;
  p.key = std::move(key);
  p.kind = ParamKind::kNumber;
  p.unit = std::move(unit);
  p.range = range;
  p.required = required;
  p.doc = std::move(doc);
  return p;
}

EffectParam Vector(std::string key, std::string components, std::string unit, ParamRange range,
                   std::string doc) {
  EffectParam p;
  p.key = std::move(key);
  p.kind = ParamKind::kVector3;
  p.components = std::move(components);
  p.unit = std::move(unit);
  p.range = range;
  p.doc = std::move(doc);
  return p;
}

EffectParam Flag(std::string key, std::string doc) {
  EffectParam p;
  p.key = std::move(key);
  p.kind = ParamKind::kBool;
  p.required = true;
  p.doc = std::move(doc);
  return p;
}

EffectParam Map(std::string key, ParamKind kind, std::string unit, std::string doc) {
  EffectParam p;
  p.key = std::move(key);
  p.kind = kind;
  p.unit = std::move(unit);
  p.doc = std::move(doc);
  return p;
}

EffectParam CaseWideOnly(EffectParam p) {
  p.per_type = false;
  return p;
}

// ---------------------------------------------------------------- fit helpers

EffectFit Fit(std::string parameter, double lo, double hi, double base) {
  EffectFit f;
  f.parameter = std::move(parameter);
  f.lo = lo;
  f.hi = hi;
  f.base = base;
  return f;
}

/// The candidate of a single-parameter effect, with its base read from the case.
std::vector<EffectFit> One(const Case& c, const char* key, const char* parameter, double lo, double hi) {
  const double base = EffectValue(c, *FindEffect(key), parameter);
  return {Fit(parameter, lo, hi, base)};
}

// ---------------------------------------------------------------- the table

std::vector<EffectSpec> BuildRegistry() {
  std::vector<EffectSpec> r;
  using R = ParamRange;

  {
    EffectSpec s;
    s.key = "cable_damping";
    // Not screened on the quasi_static scheme (quasi_static stays false): the damping it gives
    // there, along each chord, misses the cables' own axial modes, where it acts. On the FAST
    // 50 m benchmark (scripts/bench_compare.py, hidden 200 N s) its quasi-static fit lowered
    // chi^2 by nothing; the full model's takes the error from 20.7 to 0.71.
    s.structural = true;  // refitted globally (a large value is plausible)
    s.scope = EffectScope::kCaseOrCableType;
    s.subsystems = kDynamics;
    s.params = {Number("coefficient", "N s", R::kNonNegative, true, "axial damping coefficient")};
    s.physics =
        "axial internal (Kelvin-Voigt) damping: tension = EA eps + coefficient * d(eps)/dt, the same "
        "meaning as MoorDyn's BA";
    s.cable_fields = [](CableEffects& e) {
      return EffectFields{&e.cable_damping.listed, {&e.cable_damping.coefficient}};
    };
    s.compared = kDynamics;
    s.fit = [](const Case& c, const FitContext& x) {
      return One(c, "cable_damping", "coefficient", 0.0, 0.05 * x.ea_min);
    };
    r.push_back(std::move(s));
  }
  {
    EffectSpec s;
    s.key = "string_damping";
    s.cable_nodes_only = true;  // the quasi_static scheme has no nodes to damp
    s.scope = EffectScope::kCaseOrCableType;
    s.subsystems = kDynamics;
    s.params = {Number("coefficient", "N s/m^2", R::kNonNegative, true,
                       "transverse damping coefficient per unit unstretched length")};
    s.physics =
        "transverse (string) damping of the cable nodes (du2012, lumped; not the quasi_static scheme, "
        "which has no nodes): force -coefficient * l * P (v_i - v_chord) on interior node i (l its "
        "unstretched length, v_chord the linear interpolation of the two end velocities at the node, "
        "P the projector normal to the local chord r_{i+1} - r_{i-1}), its reaction on the body through "
        "the same interpolation; modal damping ratio coefficient / (2 rho omega) of a string mode; no "
        "force on a straight cable moving rigidly";
    s.cable_fields = [](CableEffects& e) {
      return EffectFields{&e.string_damping.listed, {&e.string_damping.coefficient}};
    };
    s.compared = kDynamics;
    s.fit = [](const Case& c, const FitContext& x) -> std::vector<EffectFit> {
      if (c.discretization.scheme == Scheme::kQuasiStatic) return {};
      // Up to 10 % of critical on the first string mode of the longest span at a tension of the
      // weight shared by the cables: omega_1 = (pi / span) sqrt(T / rho), c = 2 zeta rho omega_1.
      double rho = 0.0;
      for (const CableType& t : c.cable_types) rho = std::max(rho, t.rho);
      const double span = std::max(x.span, 1e-3);
      const double T = x.weight > 0.0 ? x.weight / std::max(c.num_cables(), 1) : 1e-3 * x.ea_min;
      const double hi = 0.2 * M_PI * std::sqrt(std::max(T, 0.0) * rho) / span;
      if (!(hi > 0.0)) return {};
      const double b = EffectValue(c, *FindEffect("string_damping"), "coefficient");
      return {Fit("coefficient", 0.0, std::max(hi, b), b)};
    };
    r.push_back(std::move(s));
  }
  {
    EffectSpec s;
    s.key = "pulley_friction";
    s.cable_nodes_only = true;  // acts on the anchor-side element's outer node
    s.scope = EffectScope::kCaseOrCableType;
    s.subsystems = kDynamics;
    s.params = {Number("viscous", "N s/m", R::kNonNegative, false, "viscous friction coefficient"),
                Number("coulomb", "N", R::kNonNegative, false, "Coulomb friction force"),
                Number("velocity_scale", "m/s", R::kNonNegative, false,
                       "regularisation of the Coulomb part, > 0 (default 0.001)")};
    s.physics =
        "friction on the cable's travel over the wheel at the anchor (du2012, lumped; not the "
        "quasi_static scheme): travel v = reel rate dL/dt + elongation rate of the anchor-side element "
        "(its unstretched length l + extra_length: the cable stored behind the wheel), friction "
        "F = viscous v + coulomb tanh(v / velocity_scale) along that element on its outer node, opposing "
        "v (reaction on the anchor); a dashpot in parallel with the anchor-side element, so give "
        "extra_length for the stored cable (without it the element is 1/(nodes-1) of the cable); the "
        "tension outputs stay the elements' tensions";
    s.cable_fields = [](CableEffects& e) {
      PulleyFrictionEffect& f = e.pulley_friction;
      return EffectFields{&f.listed, {&f.viscous, &f.coulomb, &f.velocity_scale}};
    };
    s.compared = kDynamics;
    s.fit = [](const Case& c, const FitContext& x) -> std::vector<EffectFit> {
      if (c.discretization.scheme == Scheme::kQuasiStatic) return {};
      // Up to critical damping of the bounce of the mass on one cable (k = EA / span), and a
      // Coulomb force of up to 10 % of the weight.
      const double span = std::max(x.span, 1e-3);
      const double hi_v = 2.0 * std::sqrt(std::max(x.ea_min, 0.0) / span * c.end_effector.mass);
      const EffectSpec& spec = *FindEffect("pulley_friction");
      std::vector<EffectFit> v;
      const double bv = EffectValue(c, spec, "viscous"), bc = EffectValue(c, spec, "coulomb");
      if (hi_v > 0.0) v.push_back(Fit("viscous", 0.0, std::max(hi_v, bv), bv));
      if (x.weight > 0.0) v.push_back(Fit("coulomb", 0.0, std::max(0.1 * x.weight, bc), bc));
      return v;
    };
    s.check = [](const Case& c, const EffectProblems& problems) {
      auto one = [&](const PulleyFrictionEffect& f, const std::string& where) {
        if (f.listed && !(f.velocity_scale > 0.0))
          problems.Fail(where + ".pulley_friction.velocity_scale", "a positive velocity (m/s)",
                        std::to_string(f.velocity_scale));
      };
      one(c.effects.cable.pulley_friction, "effects");
      for (const CableType& t : c.cable_types)
        one(t.effects.pulley_friction, "cable_types." + t.name + ".effects");
    };
    r.push_back(std::move(s));
  }
  {
    EffectSpec s;
    s.key = "aero_drag";
    s.scope = EffectScope::kCaseOrCableType;
    s.subsystems = kDynamics;
    s.params = {Number("air_density", "kg/m^3", R::kNonNegative, true, "density of the air"),
                Vector("wind", "[vx, vy, vz]", "m/s", R::kFinite, "wind velocity, world frame"),
                Number("cable_cd", "-", R::kNonNegative, false,
                       "normal drag coefficient of the cable (needs `diameter`)"),
                CaseWideOnly(Vector("body_cda", "[x, y, z]", "m^2", R::kNonNegative,
                                    "drag coefficient times area of the end-effector per world axis"))};
    s.physics =
        "quadratic drag on cable nodes (normal component, with `diameter`) and on the end-effector, "
        "relative to the wind";
    s.statics_instead = "carries no wind load (nor does the end-effector)";
    s.acts_at_rest = {"air_density", "wind"};
    s.cable_fields = [](CableEffects& e) {
      AeroDragEffect& d = e.aero_drag;
      return EffectFields{&d.listed, {&d.air_density, &d.wind, &d.cable_cd, &d.body_cda}};
    };
    s.compared = kDynamics;
    s.fit = [](const Case& c, const FitContext&) -> std::vector<EffectFit> {
      bool diameters = true;
      for (const CableType& t : c.cable_types) diameters = diameters && t.diameter.has_value();
      if (!diameters && !(c.effects.cable.aero_drag.body_cda.norm() > 0.0)) return {};
      return One(c, "aero_drag", "air_density", 0.0, 2000.0);
    };
    // A density alone drags nothing: a cylinder's normal drag coefficient where none is given.
    s.on_set = [](Effects& e) {
      if (!(e.cable.aero_drag.cable_cd > 0.0)) e.cable.aero_drag.cable_cd = 1.2;
    };
    s.check = [](const Case& c, const EffectProblems& problems) {
      // Drag on the cable nodes acts on the projected area: it needs the diameter.
      for (int j = 0; j < c.num_cables(); ++j) {
        const AeroDragEffect drag = ResolveCableEffects(c, j).aero_drag;
        const CableType& type = c.type_of(j);
        if (drag.air_density > 0.0 && drag.cable_cd > 0.0 && !type.diameter) {
          problems.Fail("cable_types." + type.name + ".diameter",
                        "a diameter (aero_drag on cable " + c.cables[j].name + " needs it)", "none");
        }
      }
    };
    r.push_back(std::move(s));
  }
  {
    EffectSpec s;
    s.key = "external_wrench";
    s.quasi_static = true;  // screened on the quasi_static scheme (the body feels all of it)
    s.structural = true;    // refitted globally (a large value is plausible)
    s.subsystems = kStatics | kDynamics;
    s.params = {Vector("force", "[Fx, Fy, Fz]", "N", R::kFinite, "force, world frame"),
                Vector("torque", "[Mx, My, Mz]", "N m", R::kFinite,
                       "torque about the body-frame origin (the centroid unless `end_effector.com` moves the "
                       "centre of mass), world frame")};
    s.physics =
        "constant wrench on the end-effector at its centroid, world frame (a steady wind load, an "
        "unmodelled attached mass); with `end_effector.com` it stays at the body-frame origin";
    s.case_fields = [](Effects& e) {
      return EffectFields{&e.external_wrench.listed, {&e.external_wrench.force, &e.external_wrench.torque}};
    };
    s.compared = kDynamics;
    s.fit = [](const Case& c, const FitContext& x) {
      std::vector<EffectFit> v;
      for (int a = 0; a < 3; ++a) {
        v.push_back(Fit(std::string("force_") + kAxes[a], -0.5 * x.weight, 0.5 * x.weight,
                        c.effects.external_wrench.force(a)));
      }
      if (c.dof() == 6) {
        for (int a = 0; a < 3; ++a) {
          v.push_back(Fit(std::string("torque_") + kAxes[a], -0.5 * x.weight * x.arm, 0.5 * x.weight * x.arm,
                          c.effects.external_wrench.torque(a)));
        }
      }
      return v;
    };
    r.push_back(std::move(s));
  }
  {
    EffectSpec s;
    s.key = "body_damping";
    s.quasi_static = true;  // screened on the quasi_static scheme (the body feels all of it)
    s.subsystems = kDynamics;
    s.params = {Vector("translational", "[cx, cy, cz]", "N s/m", R::kNonNegative,
                       "viscous coefficients of the body-frame origin's velocity along the body axes"),
                Vector("rotational", "[cx, cy, cz]", "N m s/rad", R::kNonNegative,
                       "viscous coefficients of the angular velocity about the body axes (rigid body)")};
    s.physics =
        "viscous damping of the end-effector's motion (joints, air, markers, whatever damps the rig "
        "besides its cables): force -R diag(translational) R^T v at the body-frame origin (v its "
        "velocity; the centroid unless `end_effector.com` is set) and moment -R diag(rotational) "
        "omega_B; a point mass uses world axes";
    s.case_fields = [](Effects& e) {
      return EffectFields{&e.body_damping.listed,
                          {&e.body_damping.translational, &e.body_damping.rotational}};
    };
    s.compared = kDynamics;
    s.fit = [](const Case& c, const FitContext& x) {
      // Up to critical damping of a pendulum of the largest span: real rigs sit at a few percent.
      const double g = c.gravity.norm() > 0.0 ? c.gravity.norm() : 9.81;
      const double hi = 2.0 * c.end_effector.mass * std::sqrt(g / std::max(x.span, 1e-3));
      std::vector<EffectFit> v;
      const BodyDampingEffect& e = c.effects.body_damping;
      // Per axis, and one coefficient on every axis (air on a compact body damps its swing in
      // every direction alike: a record of two pendulum modes cannot tell translational damping
      // along x from rotational damping about y, each damping one mode, but one isotropic
      // coefficient damps both; offered where the case's own coefficients are isotropic).
      const auto axes = [&](const std::string& key, const Eigen::Vector3d& given, double top) {
        for (int a = 0; a < 3; ++a) {
          const double b = e.listed ? given(a) : 0.0;
          v.push_back(Fit(key + "_" + kAxes[a], 0.0, std::max(top, b), b));
        }
        if (!e.listed || given.isConstant(given(0)))
          v.push_back(Fit(key, 0.0, std::max(top, e.listed ? given(0) : 0.0), e.listed ? given(0) : 0.0));
      };
      axes("translational", e.translational, hi);
      if (c.dof() == 6 && x.arm > 0.0) axes("rotational", e.rotational, hi * x.arm * x.arm);
      return v;
    };
    s.check = [](const Case& c, const EffectProblems& problems) {
      const BodyDampingEffect& e = c.effects.body_damping;
      if (e.listed && c.dof() == 3 && !e.rotational.isZero(0.0)) {
        problems.Fail("effects.body_damping.rotational", "no rotational damping for a point_mass (remove it)",
                      "a nonzero value");
      }
    };
    r.push_back(std::move(s));
  }
  {
    EffectSpec s;
    s.key = "cable_sag";
    s.scope = EffectScope::kCaseOrCableType;
    s.subsystems = kStatics;
    s.params = {Number("weight_factor", "-", R::kFraction, true, "fraction of the cable weight carried")};
    s.physics =
        "statics only: 0 = straight cables, 1 = elastic catenaries carrying the cable's full weight, "
        "between = that fraction of it (the dynamic cable always has its mass); a `--cable-model` "
        "option on an app overrides it";
    s.cable_fields = [](CableEffects& e) {
      return EffectFields{&e.cable_sag.listed, {&e.cable_sag.weight_factor}};
    };
    s.compared = kStatics;
    s.fit = [](const Case& c, const FitContext&) { return One(c, "cable_sag", "weight_factor", 0.0, 1.0); };
    r.push_back(std::move(s));
  }
  {
    EffectSpec s;
    s.key = "geometric_stiffness";
    s.subsystems = kStatics;
    s.params = {Number("factor", "-", R::kFraction, true, "fraction of the geometric stiffness included")};
    s.physics =
        "statics only: the fraction of the tension-induced (geometric) stiffness included in the "
        "stiffness matrix";
    s.case_fields = [](Effects& e) {
      return EffectFields{&e.geometric_stiffness.listed, {&e.geometric_stiffness.factor}};
    };
    s.compared = kStatics;
    s.fit = [](const Case& c, const FitContext&) {
      return One(c, "geometric_stiffness", "factor", 0.0, 1.0);
    };
    r.push_back(std::move(s));
  }
  {
    EffectSpec s;
    s.key = "extra_length";
    s.quasi_static = true;  // screened on the quasi_static scheme (the body feels all of it)
    s.structural = true;    // refitted globally (a large value is plausible)
    s.scope = EffectScope::kCaseOrCableType;
    s.subsystems = kStatics | kDynamics;
    s.params = {Number("length", "m", R::kNonNegative, true, "unstretched length behind the anchor")};
    s.physics =
        "an elastic, straight, massless stretch of cable behind each anchor (pulley to winch) "
        "carrying the same tension: series compliance length/EA";
    s.cable_fields = [](CableEffects& e) {
      return EffectFields{&e.extra_length.listed, {&e.extra_length.length}};
    };
    s.compared = kStatics | kDynamics;
    s.fit = [](const Case& c, const FitContext& x) {
      return One(c, "extra_length", "length", 0.0, x.dynamic ? x.span : 2.0 * x.span);
    };
    r.push_back(std::move(s));
  }
  {
    EffectSpec s;
    s.key = "pulley";
    s.quasi_static = true;  // screened on the quasi_static scheme (the body feels all of it)
    s.scope = EffectScope::kCaseOrCableType;
    s.subsystems = kDynamics;
    EffectParam axis;
    axis.key = "axis";
    axis.kind = ParamKind::kDirection;
    axis.range = R::kUnitVector;
    axis.components = "[x, y, z]";
    axis.doc = "swivel axis through the anchor, world frame";
    s.params = {Number("radius", "m", R::kNonNegative, true, "pulley radius"), axis};
    s.physics =
        "the cable wraps on a pulley of this radius instead of leaving a fixed point: the exit point "
        "moves with the cable direction and the wrapped length changes the free length; with `axis`, "
        "the pulley also swivels about that world-frame axis through the anchor";
    s.statics_instead = "leaves its anchor as a fixed point";
    s.acts_at_rest = {"radius"};
    s.cable_fields = [](CableEffects& e) {
      return EffectFields{&e.pulley.listed, {&e.pulley.radius, &e.pulley.axis}};
    };
    s.compared = kDynamics;
    s.fit = [](const Case& c, const FitContext& x) { return One(c, "pulley", "radius", 0.0, 0.05 * x.span); };
    r.push_back(std::move(s));
  }
  {
    EffectSpec s;
    s.key = "transport_terms";
    s.subsystems = kDynamics;
    s.params = {Flag("enabled", "keep the terms")};
    s.physics =
        "keep the terms of Du et al. Eq. 8 that Eq. 9 drops (s-dot squared, s-double-dot); scheme "
        "du2012 only";
    s.case_fields = [](Effects& e) {
      return EffectFields{&e.transport_terms.listed, {&e.transport_terms.enabled}};
    };
    s.compared = kDynamics;
    s.fit = [](const Case& c, const FitContext&) -> std::vector<EffectFit> {
      if (c.discretization.scheme != Scheme::kDu2012 || c.effects.transport_terms.enabled) return {};
      EffectFit f = Fit("enabled", 0.0, 1.0, 0.0);
      f.discrete = true;
      return {f};
    };
    r.push_back(std::move(s));
  }
  {
    EffectSpec s;
    s.key = "length_offset";
    s.quasi_static = true;  // screened on the quasi_static scheme (the body feels all of it)
    s.structural = true;    // refitted globally (a large value is plausible)
    s.subsystems = kDynamics;
    s.params = {Map("Lj", ParamKind::kCableMap, "m", "offset of cable j, e.g. `{L1: 0.0, L3: 0.0}`")};
    s.physics =
        "the true free length is the commanded one plus a constant offset (homing or calibration "
        "error of the winches)";
    s.case_fields = [](Effects& e) { return EffectFields{nullptr, {&e.length_offset}}; };
    s.compared = kDynamics;
    s.fit = [](const Case& c, const FitContext& x) {
      std::vector<EffectFit> v;
      for (int j = 0; j < c.num_cables(); ++j) {
        const std::string column = "L" + std::to_string(j + 1);
        const double b = EffectValue(c, *FindEffect("length_offset"), column);
        v.push_back(Fit(column, b - 0.05 * x.span, b + 0.05 * x.span, b));
      }
      return v;
    };
    r.push_back(std::move(s));
  }
  {
    EffectSpec s;
    s.key = "sensor_bias";
    s.subsystems = kSensors;
    s.params = {Map("column", ParamKind::kColumnMap, "the column's unit",
                    "offset of a measured column, e.g. `{x: 0.0, T1: 0.0}`")};
    s.physics = "the sensor reads the true value plus a constant offset";
    s.case_fields = [](Effects& e) { return EffectFields{nullptr, {&e.sensor_bias}}; };
    s.compared = kDynamics;
    s.fit = [](const Case& c, const FitContext& x) {
      std::vector<EffectFit> v;
      for (const auto& [column, range] : x.channels) {
        const double b = EffectValue(c, *FindEffect("sensor_bias"), column);
        EffectFit f = Fit(column, b - range, b + range, b);
        f.output_only = true;
        v.push_back(f);
      }
      return v;
    };
    r.push_back(std::move(s));
  }
  {
    EffectSpec s;
    s.key = "sensor_gain";
    s.subsystems = kSensors;
    s.params = {Map("column", ParamKind::kColumnMap, "-",
                    "gain of a measured column, nonzero; a column not listed has gain 1, e.g. "
                    "`{T1: 0.02}` for a motor torque (N m) read as T1 on a drum of radius 0.02 m")};
    s.physics =
        "the sensor reads gain times the true value (plus `sensor_bias`): a tension proxy such as a "
        "motor torque or current compared with the tension";
    s.case_fields = [](Effects& e) { return EffectFields{nullptr, {&e.sensor_gain}}; };
    s.compared = kDynamics;
    s.fit = [](const Case& c, const FitContext& x) {
      // Tension columns only (a proxy's scale); the gain is searched within a factor 2 of the case's.
      std::vector<EffectFit> v;
      for (const auto& channel : x.channels) {
        const std::string& column = channel.first;
        if (column.empty() || (column[0] != 'T' && column[0] != 'P')) continue;
        double b = 1.0;
        for (const auto& [k, g] : c.effects.sensor_gain) {
          if (k == column) b = g;
        }
        EffectFit f = Fit(column, std::min(0.5 * b, 2.0 * b), std::max(0.5 * b, 2.0 * b), b);
        f.output_only = true;
        v.push_back(f);
      }
      return v;
    };
    s.check = [](const Case& c, const EffectProblems& problems) {
      for (const auto& [column, g] : c.effects.sensor_gain) {
        if (g == 0.0) problems.Fail("effects.sensor_gain." + column, "a nonzero gain", "0");
      }
    };
    r.push_back(std::move(s));
  }
  {
    EffectSpec s;
    s.key = "sensor_latency";
    s.subsystems = kSensors;
    s.params = {Number("seconds", "s", R::kNonNegative, true, "delay")};
    s.physics = "the sensor reads the true value this long ago";
    s.case_fields = [](Effects& e) {
      return EffectFields{&e.sensor_latency.listed, {&e.sensor_latency.seconds}};
    };
    s.compared = kDynamics;
    s.fit = [](const Case& c, const FitContext& x) {
      const double b = EffectValue(c, *FindEffect("sensor_latency"), "seconds");
      EffectFit f = Fit("seconds", 0.0, std::max(b, std::min(0.5, 0.25 * x.duration)), b);
      f.output_only = true;
      return std::vector<EffectFit>{f};
    };
    r.push_back(std::move(s));
  }
  return r;
}

std::vector<CorrectionSpec> BuildCorrections() {
  std::vector<CorrectionSpec> r;
  r.push_back({"EA", "every cable type's EA scaled by 1 + x",
               [](const Case&, const FitContext&) {
                 return std::vector<EffectFit>{Fit("relative_change", -0.5, 0.5, 0.0)};
               },
               [](Case& k, const Case& base, const std::string&, double x) {
                 for (size_t i = 0; i < k.cable_types.size(); ++i)
                   k.cable_types[i].EA = base.cable_types[i].EA * (1.0 + x);
               },
               /*structural=*/true});
  r.push_back({"rho", "every cable type's rho scaled by 1 + x",
               [](const Case&, const FitContext&) {
                 return std::vector<EffectFit>{Fit("relative_change", -0.5, 1.0, 0.0)};
               },
               [](Case& k, const Case& base, const std::string&, double x) {
                 for (size_t i = 0; i < k.cable_types.size(); ++i)
                   k.cable_types[i].rho = base.cable_types[i].rho * (1.0 + x);
               }});
  r.push_back({"mass", "the end-effector's mass scaled by 1 + x",
               [](const Case&, const FitContext&) {
                 return std::vector<EffectFit>{Fit("relative_change", -0.5, 0.5, 0.0)};
               },
               [](Case& k, const Case& base, const std::string&, double x) {
                 k.end_effector.mass = base.end_effector.mass * (1.0 + x);
               },
               /*structural=*/true});
  r.push_back({"pose_offset_z",
               "the rig's true positions sit x above the modelled ones: anchors lowered by x",
               [](const Case&, const FitContext& x) {
                 return std::vector<EffectFit>{Fit("offset", -0.05 * x.span, 0.05 * x.span, 0.0)};
               },
               [](Case& k, const Case& base, const std::string&, double x) {
                 for (size_t i = 0; i < k.cables.size(); ++i)
                   k.cables[i].anchor_W.z() = base.cables[i].anchor_W.z() - x;
               }});
  r.push_back({"inertia", "a rigid body's inertia scaled by 1 + x (time series)",
               [](const Case& c, const FitContext& x) -> std::vector<EffectFit> {
                 if (!x.dynamic || c.dof() != 6) return {};
                 return {Fit("relative_change", -0.5, 0.5, 0.0)};
               },
               [](Case& k, const Case& base, const std::string&, double x) {
                 k.end_effector.inertia_B = base.end_effector.inertia_B * (1.0 + x);
               }});
  r.push_back({"com", "a rigid body's centre of mass end_effector.com, component x, y or z (m, body frame)",
               [](const Case& c, const FitContext& x) {
                 std::vector<EffectFit> v;
                 if (c.dof() != 6 || !(x.arm > 0.0)) return v;  // within the body's size
                 for (int a = 0; a < 3; ++a) {
                   const double b = c.end_effector.com_B(a);
                   v.push_back(Fit(kAxes[a], b - 0.5 * x.arm, b + 0.5 * x.arm, b));
                 }
                 return v;
               },
               [](Case& k, const Case&, const std::string& parameter, double x) {
                 for (int a = 0; a < 3; ++a) {
                   if (parameter == kAxes[a]) {
                     k.end_effector.com_B(a) = x;
                     return;
                   }
                 }
                 throw Error("", 0, "com", "a parameter x, y or z", "'" + parameter + "'");
               }});
  // With a measured initial_state.pose the offset moves that pose (x the change, m), else it is
  // initial_state.pose_offset itself (x its value, m).
  r.push_back({"initial_offset",
               "initial_state.pose_offset component x, y or z, or the change of initial_state.pose's "
               "(time series)",
               [](const Case& c, const FitContext& x) {
                 std::vector<EffectFit> v;
                 if (!x.dynamic) return v;
                 for (int a = 0; a < 3; ++a) {
                   const double b = c.initial_state.pose ? 0.0 : c.initial_state.pose_offset(a);
                   v.push_back(Fit(kAxes[a], b - 0.05 * x.span, b + 0.05 * x.span, b));
                 }
                 return v;
               },
               [](Case& k, const Case& base, const std::string& parameter, double x) {
                 for (int a = 0; a < 3; ++a) {
                   if (parameter == kAxes[a]) {
                     if (base.initial_state.pose)
                       (*k.initial_state.pose)(a) = (*base.initial_state.pose)(a) + x;
                     else
                       k.initial_state.pose_offset(a) = x;
                     return;
                   }
                 }
                 throw Error("", 0, "initial_offset", "a parameter x, y or z", "'" + parameter + "'");
               }});
  return r;
}

// ---------------------------------------------------------------- generic field access

/// Which parameter (index) and which part of it (vector component, map key) `parameter` names.
constexpr int kAllAxes = 3;  ///< Target::component of a vector named without an axis

struct Target {
  std::size_t index = 0;
  int component = -1;   ///< vectors: 0..2, or kAllAxes (the same value on x, y and z)
  std::string map_key;  ///< map kinds
  int cable = -1;       ///< kCableMap: 0-based cable index
};

std::optional<Target> FindTarget(const EffectSpec& spec, const std::string& parameter) {
  for (std::size_t i = 0; i < spec.params.size(); ++i) {
    const EffectParam& p = spec.params[i];
    switch (p.kind) {
      case ParamKind::kNumber:
      case ParamKind::kBool:
        if (parameter == p.key) return Target{i, -1, "", -1};
        break;
      case ParamKind::kVector3:
        for (int a = 0; a < 3; ++a) {
          if (parameter == p.key + "_" + kAxes[a]) return Target{i, a, "", -1};
        }
        if (parameter == p.key) return Target{i, kAllAxes, "", -1};  // one value on every axis
        break;
      case ParamKind::kDirection:
        break;
      case ParamKind::kCableMap: {
        int j = 0;
        if (parameter.size() >= 2 && parameter[0] == 'L' && parameter[1] != '0' &&
            parameter.find_first_not_of("0123456789", 1) == std::string::npos) {
          j = std::stoi(parameter.substr(1));
          return Target{i, -1, parameter, j - 1};
        }
        break;
      }
      case ParamKind::kColumnMap:
        if (!parameter.empty()) return Target{i, -1, parameter, -1};
        break;
    }
  }
  return std::nullopt;
}

Target RequireTarget(const EffectSpec& spec, const std::string& parameter) {
  if (const std::optional<Target> t = FindTarget(spec, parameter)) return *t;
  std::string names;
  for (const EffectParam& p : spec.params) {
    if (p.kind == ParamKind::kDirection) continue;
    names +=
        (names.empty() ? "" : ", ") + (p.kind == ParamKind::kVector3 ? p.key + "_x.." + p.key + "_z" : p.key);
  }
  throw Error("", 0, spec.key, "a parameter of " + spec.key + " (" + names + ")", "'" + parameter + "'");
}

template <class T>
bool Nonzero(const T& v) {
  if constexpr (std::is_same_v<T, double>) {
    return v != 0.0;
  } else if constexpr (std::is_same_v<T, bool>) {
    return v;
  } else if constexpr (std::is_same_v<T, Eigen::Vector3d>) {
    return !v.isZero(0.0);
  } else if constexpr (std::is_same_v<T, std::optional<Eigen::Vector3d>>) {
    return false;  // a direction does not switch an effect on
  } else {
    for (const auto& entry : v) {
      if (entry.second != 0.0) return true;
    }
    return false;
  }
}

bool FieldNonzero(const EffectField& f) {
  return std::visit([](auto* p) { return Nonzero(*p); }, f);
}

bool FieldsEqual(const EffectField& a, const EffectField& b) {
  CDPM_DEMAND(a.index() == b.index(), "effect fields of different kinds");
  return std::visit(
      [&b](auto* p) {
        using P = std::remove_pointer_t<decltype(p)>;
        return *p == *std::get<P*>(b);
      },
      a);
}

void CopyField(const EffectField& to, const EffectField& from) {
  CDPM_DEMAND(to.index() == from.index(), "effect fields of different kinds");
  std::visit(
      [&from](auto* p) {
        using P = std::remove_pointer_t<decltype(p)>;
        *p = *std::get<P*>(from);
      },
      to);
}

}  // namespace

// ---------------------------------------------------------------- lookups

const std::vector<EffectSpec>& EffectRegistry() {
  static const std::vector<EffectSpec> registry = BuildRegistry();
  return registry;
}

const EffectSpec* FindEffect(const std::string& key) {
  for (const EffectSpec& s : EffectRegistry()) {
    if (s.key == key) return &s;
  }
  return nullptr;
}

const std::vector<CorrectionSpec>& CorrectionRegistry() {
  static const std::vector<CorrectionSpec> registry = BuildCorrections();
  return registry;
}

const CorrectionSpec* FindCorrection(const std::string& name) {
  for (const CorrectionSpec& s : CorrectionRegistry()) {
    if (s.name == name) return &s;
  }
  return nullptr;
}

EffectFields FieldsOf(const EffectSpec& spec, Effects& all) {
  if (spec.cable_fields) return spec.cable_fields(all.cable);
  return spec.case_fields(all);
}

EffectFields FieldsOf(const EffectSpec& spec, CableEffects& type) {
  CDPM_DEMAND(spec.cable_fields != nullptr, spec.key + " is not a cable effect");
  return spec.cable_fields(type);
}

bool IsListed(const EffectFields& f) {
  if (f.listed) return *f.listed;
  for (const EffectField& p : f.params) {
    if (const auto* m = std::get_if<std::vector<std::pair<int, double>>*>(&p); m && !(*m)->empty())
      return true;
    if (const auto* m = std::get_if<std::vector<std::pair<std::string, double>>*>(&p); m && !(*m)->empty())
      return true;
  }
  return false;
}

bool IsActive(const EffectFields& f) {
  if (!IsListed(f)) return false;
  for (const EffectField& p : f.params) {
    if (FieldNonzero(p)) return true;
  }
  return false;
}

bool SameEffect(const EffectFields& a, const EffectFields& b) {
  const bool la = IsListed(a), lb = IsListed(b);
  if (la != lb) return false;
  if (!la) return true;
  for (std::size_t i = 0; i < a.params.size(); ++i) {
    if (!FieldsEqual(a.params[i], b.params[i])) return false;
  }
  return true;
}

bool SameEffects(const Case& a, const Case& b) {
  Case x = a, y = b;  // FieldsOf hands out pointers into a mutable object
  if (x.cable_types.size() != y.cable_types.size()) return false;
  for (const EffectSpec& s : EffectRegistry()) {
    if (!SameEffect(FieldsOf(s, x.effects), FieldsOf(s, y.effects))) return false;
    if (!s.cable_fields) continue;
    for (std::size_t t = 0; t < x.cable_types.size(); ++t) {
      if (!SameEffect(FieldsOf(s, x.cable_types[t].effects), FieldsOf(s, y.cable_types[t].effects)))
        return false;
    }
  }
  return true;
}

CableEffects ResolveCableEffects(const Case& c, int j) {
  CDPM_DEMAND(j >= 0 && j < c.num_cables(), "cable index out of range");
  CableEffects e = c.effects.cable;
  CableEffects own = c.type_of(j).effects;
  for (const EffectSpec& s : EffectRegistry()) {
    if (!s.cable_fields) continue;
    const EffectFields from = s.cable_fields(own);
    if (!IsListed(from)) continue;
    // The type's effect replaces the case-wide one, except for parameters that belong to the
    // end-effector (per_type = false, e.g. aero_drag.body_cda).
    const EffectFields to = s.cable_fields(e);
    *to.listed = true;
    for (std::size_t i = 0; i < s.params.size(); ++i) {
      if (s.params[i].per_type) CopyField(to.params[i], from.params[i]);
    }
  }
  if (c.cables[j].pulley.listed) e.pulley = c.cables[j].pulley;
  return e;
}

double EffectValue(const Case& c, const EffectSpec& spec, const std::string& parameter) {
  const Target t = RequireTarget(spec, parameter);
  Effects copy = c.effects;  // FieldsOf hands out pointers into a mutable object
  const EffectFields f = FieldsOf(spec, copy);
  if (f.listed && !*f.listed) return 0.0;
  const EffectField& field = f.params[t.index];
  if (const auto* num = std::get_if<double*>(&field)) return **num;
  if (const auto* flag = std::get_if<bool*>(&field)) return **flag ? 1.0 : 0.0;
  if (const auto* vec = std::get_if<Eigen::Vector3d*>(&field))
    return t.component == kAllAxes ? (*vec)->mean() : (**vec)(t.component);
  if (const auto* cables = std::get_if<std::vector<std::pair<int, double>>*>(&field)) {
    for (const auto& [j, v] : **cables) {
      if (j == t.cable) return v;
    }
    return 0.0;
  }
  if (const auto* columns = std::get_if<std::vector<std::pair<std::string, double>>*>(&field)) {
    for (const auto& [k, v] : **columns) {
      if (k == t.map_key) return v;
    }
    return 0.0;
  }
  CDPM_DEMAND(false, "not a fit parameter: " + spec.key + "." + parameter);
  return 0.0;
}

void SetEffectValue(Case& c, const EffectSpec& spec, const std::string& parameter, double x) {
  const Target t = RequireTarget(spec, parameter);
  const EffectFields f = FieldsOf(spec, c.effects);
  if (f.listed) *f.listed = true;
  const EffectField& field = f.params[t.index];
  if (const auto* num = std::get_if<double*>(&field)) {
    **num = x;
  } else if (const auto* flag = std::get_if<bool*>(&field)) {
    **flag = x > 0.5;
  } else if (const auto* vec = std::get_if<Eigen::Vector3d*>(&field)) {
    if (t.component == kAllAxes)
      (*vec)->setConstant(x);
    else
      (**vec)(t.component) = x;
  } else if (const auto* cables = std::get_if<std::vector<std::pair<int, double>>*>(&field)) {
    auto& entries = **cables;
    auto it = std::find_if(entries.begin(), entries.end(), [&](const auto& e) { return e.first == t.cable; });
    if (it != entries.end()) {
      it->second = x;
    } else {
      entries.emplace_back(t.cable, x);
    }
  } else if (const auto* columns = std::get_if<std::vector<std::pair<std::string, double>>*>(&field)) {
    auto& entries = **columns;
    auto it =
        std::find_if(entries.begin(), entries.end(), [&](const auto& e) { return e.first == t.map_key; });
    if (it != entries.end()) {
      it->second = x;
    } else {
      entries.emplace_back(t.map_key, x);
    }
  }
  // The value is the case-wide one: a per-type override would hide it on that type's cables.
  if (spec.cable_fields) {
    for (CableType& type : c.cable_types) *spec.cable_fields(type.effects).listed = false;
    // The per-cable pulley (cables[j].pulley) likewise.
    if (spec.key == "pulley") {
      for (Cable& cable : c.cables) cable.pulley.listed = false;
    }
  }
  if (spec.on_set) spec.on_set(c.effects);
}

void ApplyChange(Case& k, const Case& base, const std::string& name, const std::string& parameter, double x) {
  if (const EffectSpec* s = FindEffect(name)) {
    SetEffectValue(k, *s, parameter, x);
    return;
  }
  if (const CorrectionSpec* s = FindCorrection(name)) {
    s->apply(k, base, parameter, x);
    return;
  }
  std::string names;
  for (const EffectSpec& s : EffectRegistry()) names += (names.empty() ? "" : ", ") + s.key;
  for (const CorrectionSpec& s : CorrectionRegistry()) names += ", " + s.name;
  throw Error("", 0, name, "an effect or a parameter correction (" + names + ")", "'" + name + "'");
}

// ---------------------------------------------------------------- outputs

std::vector<std::string> StaticsIgnoredEffects(const Case& c) {
  std::vector<std::string> lines;
  auto acts = [](const EffectSpec& s, const EffectFields& f) {
    if (!IsListed(f)) return false;
    for (const std::string& key : s.acts_at_rest) {
      for (std::size_t i = 0; i < s.params.size(); ++i) {
        if (s.params[i].key == key && !FieldNonzero(f.params[i])) return false;
      }
    }
    return true;
  };
  for (const EffectSpec& s : EffectRegistry()) {
    if ((s.subsystems & kStatics) != 0 || s.statics_instead.empty()) continue;
    const std::string tail = " is not modelled by the statics; ";
    const std::string only = " (only cdpm_dyn models it)";
    if (!s.cable_fields) {
      Effects e = c.effects;
      if (acts(s, s.case_fields(e))) lines.push_back("effects." + s.key + tail + s.statics_instead + only);
      continue;
    }
    for (int j = 0; j < c.num_cables(); ++j) {
      CableEffects e = ResolveCableEffects(c, j);
      if (!acts(s, s.cable_fields(e))) continue;
      CableEffects own = c.type_of(j).effects;
      std::string where =
          IsListed(s.cable_fields(own)) ? "cable_types." + c.type_of(j).name + ".effects." : "effects.";
      if (s.key == "pulley" && c.cables[j].pulley.listed) where = "cables[" + std::to_string(j) + "].";
      lines.push_back(where + s.key + tail + "cable " + c.cables[j].name + " " + s.statics_instead + only);
    }
  }
  return lines;
}

void RemoveCableNodeEffects(Case& c) {
  for (const EffectSpec& s : EffectRegistry()) {
    if (!s.cable_nodes_only) continue;
    CDPM_DEMAND(s.cable_fields != nullptr, s.key + ": cable_nodes_only is for cable effects");
    auto unlist = [&](CableEffects& e) {
      const EffectFields f = s.cable_fields(e);
      CDPM_DEMAND(f.listed != nullptr, s.key + ": cable_nodes_only needs a listed flag");
      *f.listed = false;
    };
    unlist(c.effects.cable);
    for (CableType& t : c.cable_types) unlist(t.effects);
  }
}

std::string EffectsMarkdown() {
  auto subsystems = [](unsigned bits) {
    std::string s;
    if (bits & kStatics) s += "statics";
    if (bits & kDynamics) s += std::string(s.empty() ? "" : ", ") + "dynamics";
    if (bits & kSensors) s += std::string(s.empty() ? "" : ", ") + "sensors";
    return s.empty() ? std::string("-") : s;
  };
  auto range = [](const EffectParam& p) -> std::string {
    switch (p.range) {
      case ParamRange::kFinite:
        return p.kind == ParamKind::kBool ? "true/false" : "finite";
      case ParamRange::kNonNegative:
        return ">= 0";
      case ParamRange::kFraction:
        return "0..1";
      case ParamRange::kUnitVector:
        return "nonzero, normalised";
    }
    return "";
  };
  std::string md =
      "# Effects\n\n"
      "<!-- Generated from src/model/effect_registry.cpp (the effect registry); do not edit by hand.\n"
      "     The test \"model: docs/effects.md is the registry's table\" fails when this file is stale and\n"
      "     writes the current text to build/effects.md: copy that file here. -->\n\n"
      "Physical effects beyond the baseline model (formats.md section 2). Each is off when it is not\n"
      "listed or when its parameters are zero. A cable effect can be given for every cable under\n"
      "`effects` or per cable type under `cable_types.NAME.effects`, where it replaces the case-wide\n"
      "one for that type's cables (parameters marked case-wide only stay the case-wide ones). Units\n"
      "are SI. \"Modelled by\" names the parts of cdpm that include it: `cdpm_static` notes an effect\n"
      "that changes a static equilibrium but is not modelled by the statics. \"Fitted by\" names the\n"
      "comparisons of `cdpm_compare` that offer it as a candidate (static tables, time series).\n\n"
      "| key | where | parameters | modelled by | fitted by | physics |\n"
      "| --- | --- | --- | --- | --- | --- |\n";
  for (const EffectSpec& s : EffectRegistry()) {
    std::string params;
    for (const EffectParam& p : s.params) {
      std::string one = "`" + p.key + "`";
      if (p.kind == ParamKind::kVector3 || p.kind == ParamKind::kDirection) one += " " + p.components;
      std::string attrs;
      if (!p.unit.empty()) attrs += p.unit;
      const std::string r = range(p);
      if (!r.empty() && r != "finite") attrs += (attrs.empty() ? "" : ", ") + r;
      if (p.required) attrs += std::string(attrs.empty() ? "" : ", ") + "required";
      if (!p.per_type && s.scope == EffectScope::kCaseOrCableType)
        attrs += std::string(attrs.empty() ? "" : ", ") + "case-wide only";
      if (!attrs.empty()) one += " (" + attrs + ")";
      one += ": " + p.doc;
      params += (params.empty() ? "" : "; ") + one;
    }
    const std::string where =
        s.scope == EffectScope::kCase ? "`effects`" : "`effects`, `cable_types.NAME.effects`";
    std::string fitted;
    if (s.compared & kStatics) fitted += "static tables";
    if (s.compared & kDynamics) fitted += std::string(fitted.empty() ? "" : ", ") + "time series";
    if (fitted.empty()) fitted = "-";
    md += "| `" + s.key + "` | " + where + " | " + params + " | " + subsystems(s.subsystems) + " | " +
          fitted + " | " + s.physics + " |\n";
  }
  md +=
      "\nParameter corrections that `cdpm_compare` fits besides the effects (zero = the case as given):\n\n"
      "| name | what |\n| --- | --- |\n";
  for (const CorrectionSpec& s : CorrectionRegistry()) md += "| `" + s.name + "` | " + s.doc + " |\n";
  return md;
}

}  // namespace cdpm

// The effect registry: its table is complete and consistent with the model structs, it drives
// ResolveCableEffects, the candidates' apply and the docs table (docs/effects.md).

#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>
#include <string>

#include <catch2/catch.hpp>

#include "cdpm/core/error.hpp"
#include "cdpm/model/effect_registry.hpp"

namespace {

using cdpm::EffectRegistry;
using cdpm::EffectSpec;

}  // namespace

TEST_CASE("effect registry: every key of formats.md section 2, each once, with fields for every parameter",
          "[model]") {
  const std::set<std::string> formats = {"cable_damping",   "aero_drag",      "external_wrench",
                                         "pulley",          "length_offset",  "extra_length",
                                         "transport_terms", "cable_sag",      "geometric_stiffness",
                                         "sensor_bias",     "sensor_latency", "body_damping",
                                         "sensor_gain",     "string_damping", "pulley_friction"};
  std::set<std::string> keys;
  cdpm::Effects e;
  cdpm::CableEffects t;
  for (const EffectSpec& s : EffectRegistry()) {
    INFO(s.key);
    CHECK(keys.insert(s.key).second);
    CHECK(!s.params.empty());
    CHECK(!s.physics.empty());
    CHECK(s.subsystems != 0);
    // A cable effect lives in CableEffects (and may be given per type), the others in Effects.
    CHECK((s.cable_fields != nullptr) == (s.scope == cdpm::EffectScope::kCaseOrCableType));
    CHECK((s.cable_fields != nullptr) != (s.case_fields != nullptr));
    CHECK(cdpm::FieldsOf(s, e).params.size() == s.params.size());
    if (s.cable_fields) CHECK(cdpm::FieldsOf(s, t).params.size() == s.params.size());
    CHECK((s.compared == 0) == (s.fit == nullptr));
    // An effect starts off: not listed, and IsActive says so.
    CHECK_FALSE(cdpm::IsActive(cdpm::FieldsOf(s, e)));
  }
  for (const std::string& key : formats) CHECK(keys.count(key) == 1);  // the public keys stay
}

TEST_CASE("effect registry: SetEffectValue lists the effect case-wide and clears the per-type override",
          "[model]") {
  cdpm::Case c;
  c.cable_types.resize(2);
  c.cable_types[0].effects.cable_damping = {true, 7.0};
  c.cable_types[1].effects.pulley = {true, 0.1, std::nullopt};
  const EffectSpec& damping = *cdpm::FindEffect("cable_damping");
  cdpm::SetEffectValue(c, damping, "coefficient", 3.0);
  CHECK(c.effects.cable.cable_damping.listed);
  CHECK(c.effects.cable.cable_damping.coefficient == 3.0);
  CHECK_FALSE(c.cable_types[0].effects.cable_damping.listed);
  CHECK(c.cable_types[1].effects.pulley.listed);  // another effect's override stays
  CHECK(cdpm::EffectValue(c, damping, "coefficient") == 3.0);

  const EffectSpec& wrench = *cdpm::FindEffect("external_wrench");
  cdpm::SetEffectValue(c, wrench, "torque_y", -2.0);
  CHECK(c.effects.external_wrench.torque == Eigen::Vector3d(0.0, -2.0, 0.0));
  // A vector parameter named without an axis is one value on every axis (body_damping's
  // isotropic candidates); its value reads back as the mean.
  const EffectSpec& body = *cdpm::FindEffect("body_damping");
  cdpm::SetEffectValue(c, body, "translational", 0.12);
  CHECK(c.effects.body_damping.translational == Eigen::Vector3d::Constant(0.12));
  cdpm::SetEffectValue(c, body, "translational_z", 0.0);
  CHECK(cdpm::EffectValue(c, body, "translational") == Approx(0.08));
  CHECK(cdpm::EffectValue(c, body, "translational_x") == 0.12);
  CHECK(c.effects.body_damping.rotational.isZero(0.0));
  const EffectSpec& offset = *cdpm::FindEffect("length_offset");
  cdpm::SetEffectValue(c, offset, "L2", 0.01);
  cdpm::SetEffectValue(c, offset, "L2", 0.02);
  REQUIRE(c.effects.length_offset.size() == 1);
  CHECK(c.effects.length_offset[0] == std::pair<int, double>(1, 0.02));
  CHECK_THROWS_AS(cdpm::SetEffectValue(c, damping, "coeficient", 1.0), cdpm::Error);
  CHECK_THROWS_AS(cdpm::SetEffectValue(c, offset, "L0", 1.0), cdpm::Error);
  CHECK_THROWS_AS(cdpm::ApplyChange(c, c, "cable_dampng", "coefficient", 1.0), cdpm::Error);
}

TEST_CASE("effect registry: SameEffects sees a per-type override and ignores unlisted values", "[model]") {
  cdpm::Case a;
  a.cable_types.resize(1);
  cdpm::Case b = a;
  CHECK(cdpm::SameEffects(a, b));
  b.cable_types[0].effects.cable_damping.coefficient = 5.0;  // not listed: no effect
  CHECK(cdpm::SameEffects(a, b));
  b.cable_types[0].effects.cable_damping.listed = true;
  CHECK_FALSE(cdpm::SameEffects(a, b));
  a.effects.sensor_bias.emplace_back("x", 0.0);  // a listed map effect, even at zero
  b.cable_types[0].effects.cable_damping.listed = false;
  CHECK_FALSE(cdpm::SameEffects(a, b));
}

TEST_CASE("model: docs/effects.md is the registry's table", "[model]") {
  const std::string doc = std::string(CDPM_DATA_DIR) + "/../docs/effects.md";
  std::ifstream in(doc);
  const std::string text((std::istreambuf_iterator<char>(in)), {});
  const std::string want = cdpm::EffectsMarkdown();
  if (text != want) {
    const std::string fresh = std::string(CDPM_BINARY_DIR) + "/effects.md";
    std::ofstream(fresh) << want;
    FAIL(doc << " is stale (the effect registry changed): cp " << fresh << " " << doc);
  }
}

TEST_CASE("effect registry: the statics names what it ignores at rest, and only that", "[model]") {
  cdpm::Case c;
  c.cable_types.resize(2);
  c.cable_types[0].name = "steel";
  c.cable_types[1].name = "rope";
  c.cables.resize(2);
  c.cables[0].name = "c1";
  c.cables[1].name = "c2";
  c.cables[1].type = 1;
  CHECK(cdpm::StaticsIgnoredEffects(c).empty());
  c.effects.cable.cable_damping = {true, 5.0};  // no force at rest
  c.effects.cable.aero_drag.listed = true;
  c.effects.cable.aero_drag.air_density = 1.2;  // no wind: no force at rest either
  c.effects.cable.extra_length = {true, 1.0};   // modelled by the statics
  CHECK(cdpm::StaticsIgnoredEffects(c).empty());
  c.cable_types[1].effects.pulley = {true, 0.05, std::nullopt};
  c.effects.cable.aero_drag.wind = Eigen::Vector3d(3.0, 0.0, 0.0);
  const std::vector<std::string> notes = cdpm::StaticsIgnoredEffects(c);
  REQUIRE(notes.size() == 3);  // drag on both cables, the pulley on c2 only
  CHECK(notes[0].rfind("effects.aero_drag is not modelled by the statics; cable c1", 0) == 0);
  CHECK(notes[2].rfind("cable_types.rope.effects.pulley is not modelled by the statics; cable c2", 0) == 0);
}

TEST_CASE("effect registry: a cable's own pulley replaces its type's and the case-wide one", "[model]") {
  cdpm::Case c;
  c.cable_types.resize(1);
  c.cable_types[0].name = "rope";
  c.cables.resize(3);
  for (int j = 0; j < 3; ++j) c.cables[static_cast<size_t>(j)].name = "c" + std::to_string(j + 1);
  c.effects.cable.pulley = {true, 0.01, std::nullopt};
  c.cables[1].pulley = {true, 0.03, Eigen::Vector3d::UnitX()};
  CHECK(cdpm::ResolveCableEffects(c, 0).pulley.radius == 0.01);
  const cdpm::PulleyEffect own = cdpm::ResolveCableEffects(c, 1).pulley;
  CHECK(own.radius == 0.03);
  REQUIRE(own.axis.has_value());
  CHECK(*own.axis == Eigen::Vector3d::UnitX());
  c.cable_types[0].effects.pulley = {true, 0.02, std::nullopt};  // the type's replaces the case-wide
  CHECK(cdpm::ResolveCableEffects(c, 2).pulley.radius == 0.02);
  CHECK(cdpm::ResolveCableEffects(c, 1).pulley.radius == 0.03);  // the cable's own still wins
  // The statics note names the cable's own block.
  const std::vector<std::string> notes = cdpm::StaticsIgnoredEffects(c);
  REQUIRE(notes.size() == 3);
  CHECK(notes[1].rfind("cables[1].pulley is not modelled by the statics; cable c2", 0) == 0);
  // A fitted case-wide radius acts on every cable: the per-cable blocks are cleared too.
  cdpm::SetEffectValue(c, *cdpm::FindEffect("pulley"), "radius", 0.04);
  for (int j = 0; j < 3; ++j) CHECK(cdpm::ResolveCableEffects(c, j).pulley.radius == 0.04);
}

TEST_CASE("effect registry: body_damping and sensor_gain candidates", "[model]") {
  cdpm::Case c;
  c.end_effector.mass = 2.0;
  c.cable_types.resize(1);
  c.cables.resize(2);
  cdpm::FitContext x;
  x.dynamic = true;
  x.span = 1.5;
  x.arm = 0.1;
  x.channels = {{"x", 0.1}, {"T1", 5.0}, {"P2", 5.0}};
  const EffectSpec& damping = *cdpm::FindEffect("body_damping");
  std::vector<cdpm::EffectFit> fits = damping.fit(c, x);
  // Per body axis and one on every axis, translational and rotational (a rigid body).
  REQUIRE(fits.size() == 8);
  CHECK(fits[0].parameter == "translational_x");
  CHECK(fits[3].parameter == "translational");
  CHECK(fits[6].parameter == "rotational_z");
  CHECK(fits[7].parameter == "rotational");
  // Up to critical damping of a pendulum of the span: 2 m sqrt(g / span).
  CHECK(fits[0].hi == Approx(2.0 * 2.0 * std::sqrt(9.81 / 1.5)));
  CHECK(fits[3].hi == fits[0].hi);
  CHECK(fits[4].hi == Approx(fits[0].hi * 0.01));
  cdpm::SetEffectValue(c, damping, "rotational_y", 0.5);
  CHECK(c.effects.body_damping.listed);
  CHECK(c.effects.body_damping.rotational == Eigen::Vector3d(0.0, 0.5, 0.0));
  // Not isotropic any more: no one-coefficient rotational candidate (its base is not defined).
  fits = damping.fit(c, x);
  REQUIRE(fits.size() == 7);
  CHECK(fits[3].parameter == "translational");
  CHECK(fits[3].base == 0.0);
  c.end_effector.type = cdpm::EndEffectorType::kPointMass;
  CHECK(damping.fit(c, x).size() == 4);  // a point mass has no rotation

  const EffectSpec& gain = *cdpm::FindEffect("sensor_gain");
  c.effects.sensor_gain = {{"P2", 0.02}};
  fits = gain.fit(c, x);
  REQUIRE(fits.size() == 2);  // the tension columns only
  CHECK(fits[0].parameter == "T1");
  CHECK(fits[0].base == 1.0);  // a column not listed reads gain 1
  CHECK(fits[0].lo == 0.5);
  CHECK(fits[0].hi == 2.0);
  CHECK(fits[0].output_only);
  CHECK(fits[1].base == 0.02);
  cdpm::SetEffectValue(c, gain, "T1", 0.9);
  CHECK(cdpm::EffectValue(c, gain, "T1") == 0.9);
  CHECK(c.effects.sensor_gain.size() == 2);
}

TEST_CASE("effect registry: string_damping and pulley_friction candidates", "[model]") {
  cdpm::Case c;
  c.end_effector.mass = 2.0;
  c.cable_types.resize(1);
  c.cable_types[0].rho = 0.01;
  c.cables.resize(4);
  cdpm::FitContext x;
  x.dynamic = true;
  x.span = 1.5;
  x.weight = 2.0 * 9.81;
  x.ea_min = 2e4;
  const EffectSpec& strings = *cdpm::FindEffect("string_damping");
  std::vector<cdpm::EffectFit> fits = strings.fit(c, x);
  REQUIRE(fits.size() == 1);
  // 10 % of critical on the first string mode at the weight's share of tension: 2 zeta rho omega_1.
  const double T = 2.0 * 9.81 / 4.0, w1 = M_PI / 1.5 * std::sqrt(T / 0.01);
  CHECK(fits[0].hi == Approx(2.0 * 0.1 * 0.01 * w1));
  CHECK(fits[0].lo == 0.0);
  CHECK(fits[0].base == 0.0);
  const EffectSpec& friction = *cdpm::FindEffect("pulley_friction");
  fits = friction.fit(c, x);
  REQUIRE(fits.size() == 2);
  CHECK(fits[0].parameter == "viscous");
  CHECK(fits[0].hi == Approx(2.0 * std::sqrt(2e4 / 1.5 * 2.0)));  // critical for the bounce
  CHECK(fits[1].parameter == "coulomb");
  CHECK(fits[1].hi == Approx(0.1 * 2.0 * 9.81));
  cdpm::SetEffectValue(c, friction, "coulomb", 0.3);
  CHECK(c.effects.cable.pulley_friction.listed);
  CHECK(c.effects.cable.pulley_friction.coulomb == 0.3);
  CHECK(c.effects.cable.pulley_friction.velocity_scale == 1e-3);  // the documented default
  CHECK(cdpm::EffectValue(c, friction, "coulomb") == 0.3);
  // The quasi_static scheme models neither: no candidates.
  c.discretization.scheme = cdpm::Scheme::kQuasiStatic;
  CHECK(strings.fit(c, x).empty());
  CHECK(friction.fit(c, x).empty());
}

// The effect registry: its table is complete and consistent with the model structs, it drives
// ResolveCableEffects, the candidates' apply and the docs table (docs/effects.md).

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
  const std::set<std::string> formats = {
      "cable_damping",   "aero_drag", "external_wrench",     "pulley",      "length_offset", "extra_length",
      "transport_terms", "cable_sag", "geometric_stiffness", "sensor_bias", "sensor_latency"};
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

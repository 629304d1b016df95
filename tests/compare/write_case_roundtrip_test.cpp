// --write-case reproduces the fitted model: for every candidate cdpm_compare can report (static
// and dynamic lists), applying it to the case and writing the case with that change gives a
// file that reads back as the same model (issue 14 section 2).

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include <unistd.h>
#include <catch2/catch.hpp>

#include "cdpm/compare/dynamic_compare.hpp"
#include "cdpm/compare/static_compare.hpp"
#include "cdpm/io/case_reader.hpp"
#include "cdpm/io/case_writer.hpp"
#include "cdpm/model/effect_registry.hpp"

namespace {

std::string Data(const std::string& name) { return std::string(CDPM_DATA_DIR) + "/" + name; }

std::string ReadText(const std::string& path) {
  std::ifstream in(path);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

std::string Replace(std::string text, const std::string& what, const std::string& with) {
  const std::size_t at = text.find(what);
  REQUIRE(at != std::string::npos);
  return text.replace(at, what.size(), with);
}

/// The model as the physics sees it, field by field: every cable's resolved effects, the case-wide
/// effects and the parameters that candidates change.
void CheckSameModel(const cdpm::Case& a, const cdpm::Case& b) {
  REQUIRE(a.num_cables() == b.num_cables());
  for (int j = 0; j < a.num_cables(); ++j) {
    INFO("cable " << j);
    const cdpm::CableEffects x = cdpm::ResolveCableEffects(a, j), y = cdpm::ResolveCableEffects(b, j);
    CHECK(x.cable_damping.listed == y.cable_damping.listed);
    CHECK(x.cable_damping.coefficient == y.cable_damping.coefficient);
    CHECK(x.aero_drag.listed == y.aero_drag.listed);
    CHECK(x.aero_drag.air_density == y.aero_drag.air_density);
    CHECK(x.aero_drag.cable_cd == y.aero_drag.cable_cd);
    CHECK(x.aero_drag.wind == y.aero_drag.wind);
    CHECK(x.aero_drag.body_cda == y.aero_drag.body_cda);
    CHECK(x.pulley.listed == y.pulley.listed);
    CHECK(x.pulley.radius == y.pulley.radius);
    CHECK(x.pulley.axis.has_value() == y.pulley.axis.has_value());
    CHECK(x.extra_length.listed == y.extra_length.listed);
    CHECK(x.extra_length.length == y.extra_length.length);
    CHECK(x.cable_sag.listed == y.cable_sag.listed);
    CHECK(x.cable_sag.weight_factor == y.cable_sag.weight_factor);
    CHECK(a.cables[j].anchor_W == b.cables[j].anchor_W);
    CHECK(a.type_of(j).EA == b.type_of(j).EA);
    CHECK(a.type_of(j).rho == b.type_of(j).rho);
  }
  const cdpm::Effects& e = a.effects;
  const cdpm::Effects& f = b.effects;
  CHECK(e.external_wrench.force == f.external_wrench.force);
  CHECK(e.external_wrench.torque == f.external_wrench.torque);
  CHECK(e.transport_terms.enabled == f.transport_terms.enabled);
  CHECK(e.geometric_stiffness.listed == f.geometric_stiffness.listed);
  CHECK(e.geometric_stiffness.factor == f.geometric_stiffness.factor);
  CHECK(e.sensor_latency.seconds == f.sensor_latency.seconds);
  CHECK(e.length_offset == f.length_offset);
  CHECK(e.sensor_bias == f.sensor_bias);
  CHECK(e.sensor_gain == f.sensor_gain);
  CHECK(e.body_damping.listed == f.body_damping.listed);
  CHECK(e.body_damping.translational == f.body_damping.translational);
  CHECK(e.body_damping.rotational == f.body_damping.rotational);
  CHECK(a.end_effector.mass == b.end_effector.mass);
  CHECK(a.end_effector.inertia_B == b.end_effector.inertia_B);
  CHECK(a.end_effector.com_B == b.end_effector.com_B);
  CHECK(a.initial_state.pose_offset == b.initial_state.pose_offset);
}

void CheckEveryCandidate(const std::string& path, const std::vector<cdpm::Candidate>& candidates,
                         const std::string& dir) {
  const cdpm::Case original = cdpm::LoadCase(path);
  REQUIRE(!candidates.empty());
  for (const cdpm::Candidate& cd : candidates) {
    // A value away from the base and from the bounds (the bounds may be the base itself).
    const double x = cd.discrete ? cd.hi : cd.lo + 0.37 * (cd.hi - cd.lo);
    INFO(path << ": candidate " << cd.name << "." << cd.parameter << " = " << x);
    cdpm::Case fitted = original;
    cd.apply(fitted, x);
    const std::string out = dir + "/" + cd.name + "_" + cd.parameter + ".yaml";
    cdpm::WriteCaseWithChanges(path, {{cd.name, cd.parameter, x}}, out);
    const cdpm::Case back = cdpm::LoadCase(out);
    CheckSameModel(fitted, back);
    // Every effect of the registry, case-wide and per type, also those added after this test.
    CHECK(cdpm::SameEffects(fitted, back));
  }
}

}  // namespace

TEST_CASE("write-case round trip: every candidate, applied then written then read, is the same model",
          "[compare]") {
  const std::string dir =
      (std::filesystem::temp_directory_path() / ("cdpm_roundtrip_" + std::to_string(::getpid()))).string();
  std::filesystem::create_directories(dir);

  // point4 with per-type overrides of every cable effect (what the candidates must clear) and a
  // case-wide drag without a drag coefficient (the drag candidate then supplies one).
  std::string text = ReadText(Data("compare/point4.yaml"));
  text = Replace(text, "    diameter: 0.005\n",
                 "    diameter: 0.005\n"
                 "    effects:\n"
                 "      cable_damping: {coefficient: 2.0}\n"
                 "      aero_drag: {air_density: 1.0, cable_cd: 0.9}\n"
                 "      pulley: {radius: 0.01}\n"
                 "      extra_length: {length: 0.1}\n"
                 "      cable_sag: {weight_factor: 0.5}\n");
  text = Replace(text, "drive:\n",
                 "effects:\n"
                 "  aero_drag: {air_density: 0.0, cable_cd: 0.0}\n"
                 "  sensor_bias: {x: 0.001}\n"
                 "  sensor_gain: {T2: 1.1}\n"
                 "  body_damping: {translational: [0.5, 0.0, 0.0]}\n"
                 "drive:\n");
  // A cable with a pulley of its own (a fitted case-wide pulley must clear it).
  text = Replace(text, "anchor: [0.0, 2.0, 3.0]}", "anchor: [0.0, 2.0, 3.0], pulley: {radius: 0.015}}");
  text = Replace(text, "lengths: point4_lengths.csv", "lengths: " + Data("compare/point4_lengths.csv"));
  const std::string point4 = dir + "/point4_types.yaml";
  std::ofstream(point4) << text;
  const cdpm::Case p = cdpm::LoadCase(point4);
  const cdpm::DynamicTable measured = cdpm::ReadDynamicTable(Data("compare/point4_measured.csv"), p);
  CheckEveryCandidate(point4, cdpm::DynamicCandidates(p, measured), dir);
  CheckEveryCandidate(point4, cdpm::StaticCandidates(p), dir);

  // A rigid body (torques, inertia, six-component offsets), statics and dynamics.
  const cdpm::Case r = cdpm::LoadCase(Data("fast50m.yaml"));
  cdpm::DynamicTable series;
  series.t = Eigen::VectorXd::LinSpaced(5, 0.0, 1.0);
  series.channels = {"x", "gamma", "T1", "P6"};
  series.values = Eigen::MatrixXd::Random(5, 4);
  CheckEveryCandidate(Data("fast50m.yaml"), cdpm::DynamicCandidates(r, series), dir);
  CheckEveryCandidate(Data("fast50m.yaml"), cdpm::StaticCandidates(r), dir);
  std::filesystem::remove_all(dir);
}

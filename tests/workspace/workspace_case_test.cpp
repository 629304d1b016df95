// The case file's workspace keys added for cdpm_workspace (cable_model lists, layout, sweep):
// read as documented, and every bad input rejected naming the file, the line and the key.
#include <algorithm>
#include <string>

#include <catch2/catch.hpp>

#include "cdpm/core/error.hpp"
#include "cdpm/io/case_reader.hpp"
#include "cdpm/workspace/pose_evaluator.hpp"

namespace {

constexpr const char* kFile = "towers.yaml";

// Four towers of D = 600 m, h = 265 m (Yao's layout), a small crown.
const std::string kBase = R"(format: cdpm-case/1
end_effector: {type: point_mass, mass: 30000.0, pose: [0, 0, 180]}
cable_types:
  d40: {EA: 2.628e8, rho: 7.716, diameter: 0.040, breaking_load: 1460.8e3}
cables:
  - {type: d40, anchor: [300, 0, 265]}
  - {type: d40, anchor: [0, 300, 265]}
  - {type: d40, anchor: [-300, 0, 265]}
  - {type: d40, anchor: [0, -300, 265]}
workspace:
  layout: {type: towers, count: 4, diameter: 600, height: 265}
  region: {type: crown, center: [0, 0, 300], radius: 160, z_range: [140, 220], surface: true}
  cable_model: [straight, catenary]
  sweep:
    diameter: {from: 560, to: 640, steps: 5}
    height: [245, 265]
    cable_diameter: [0.036, 0.044]
)";

std::string Replace(std::string s, const std::string& from, const std::string& to) {
  const std::size_t at = s.find(from);
  REQUIRE(at != std::string::npos);
  REQUIRE(s.find(from, at + 1) == std::string::npos);
  return s.replace(at, from.size(), to);
}

int LineOf(const std::string& text, const std::string& what) {
  const std::size_t at = text.find(what);
  REQUIRE(at != std::string::npos);
  return 1 + static_cast<int>(std::count(text.begin(), text.begin() + static_cast<std::ptrdiff_t>(at), '\n'));
}

cdpm::Case Parse(const std::string& text) { return cdpm::ParseCase(text, kFile, "."); }

void RequireError(const std::string& text, const std::string& key, int line, const std::string& says = "") {
  try {
    Parse(text);
  } catch (const cdpm::Error& e) {
    INFO(e.what());
    CHECK(e.file() == kFile);
    CHECK(e.key() == key);
    CHECK(e.line() == line);
    if (!says.empty()) CHECK_THAT(e.what(), Catch::Matchers::Contains(says));
    return;
  }
  FAIL("no error for key " << key);
}

}  // namespace

TEST_CASE("workspace keys: cable model lists, tower layout, sweep grid", "[workspace]") {
  const cdpm::Case c = Parse(kBase);
  const cdpm::Workspace& w = c.workspace;
  CHECK(w.models == std::vector<std::string>{"straight", "catenary"});
  CHECK(w.cable_model == cdpm::CableModel::kStraight);
  CHECK(cdpm::WorkspaceModelsOf(w) ==
        std::vector<cdpm::WorkspaceModel>{cdpm::WorkspaceModel::kStraight, cdpm::WorkspaceModel::kCatenary});
  CHECK(w.layout.listed);
  CHECK(w.layout.count == 4);
  CHECK(w.layout.diameter == 600.0);
  CHECK(w.layout.height == 265.0);
  CHECK(w.layout.phase == 0.0);
  REQUIRE(w.sweep.size() == 3);
  CHECK(w.sweep[0].parameter == "diameter");
  CHECK(w.sweep[0].values == std::vector<double>{560, 580, 600, 620, 640});
  CHECK(w.sweep[1].values == std::vector<double>{245, 265});
  CHECK(w.sweep[2].parameter == "cable_diameter");
  // One name is still accepted, and straight_payload maps to the straight cable physics.
  const cdpm::Case p = Parse(Replace(kBase, "[straight, catenary]", "straight_payload"));
  CHECK(p.workspace.models == std::vector<std::string>{"straight_payload"});
  CHECK(p.workspace.cable_model == cdpm::CableModel::kStraight);
  // A phase and a centre move the towers.
  const std::string moved =
      Replace(Replace(kBase, "height: 265}", "height: 265, phase: 0.5, center: [10, -20]}"),
              "  - {type: d40, anchor: [300, 0, 265]}\n  - {type: d40, anchor: [0, 300, 265]}\n"
              "  - {type: d40, anchor: [-300, 0, 265]}\n  - {type: d40, anchor: [0, -300, 265]}\n",
              "  - {type: d40, anchor: [273.27475, 123.82766, 265]}\n"
              "  - {type: d40, anchor: [-133.82766, 243.27475, 265]}\n"
              "  - {type: d40, anchor: [-253.27475, -163.82766, 265]}\n"
              "  - {type: d40, anchor: [153.82766, -283.27475, 265]}\n");
  // 300 cos(0.5) = 263.27475 and 300 sin(0.5) = 143.82766: the listed anchors are off by the
  // centre (10, -20) and within 1e-6 D of the layout's, so this reads.
  const cdpm::Case m = Parse(moved);
  CHECK((cdpm::TowerAnchor(m.workspace.layout, 0, 600, 265) - Eigen::Vector3d(273.274769, 123.827662, 265))
            .norm() < 1e-5);
}

TEST_CASE("workspace keys: bad input names the file, the line and the key", "[workspace]") {
  SECTION("an unknown cable model in the list") {
    const std::string t = Replace(kBase, "[straight, catenary]", "[straight, elastica]");
    RequireError(t, "workspace.cable_model[1]", LineOf(t, "cable_model"), "straight_payload");
  }
  SECTION("a model twice") {
    const std::string t = Replace(kBase, "[straight, catenary]", "[catenary, catenary]");
    RequireError(t, "workspace.cable_model[1]", LineOf(t, "cable_model"), "once");
  }
  SECTION("an empty model list") {
    const std::string t = Replace(kBase, "[straight, catenary]", "[]");
    RequireError(t, "workspace.cable_model", LineOf(t, "cable_model"), "empty");
  }
  SECTION("a layout that is not towers") {
    const std::string t = Replace(kBase, "type: towers", "type: ring");
    RequireError(t, "workspace.layout.type", LineOf(t, "layout"), "'towers'");
  }
  SECTION("a tower count that is not the cable count") {
    const std::string t = Replace(kBase, "count: 4", "count: 3");
    RequireError(t, "workspace.layout.count", LineOf(t, "layout"), "one tower per cable");
  }
  SECTION("a layout key that does not exist") {
    const std::string t = Replace(kBase, "height: 265}", "height: 265, tilt: 1}");
    RequireError(t, "workspace.layout.tilt", LineOf(t, "layout"), "unknown key");
  }
  SECTION("anchors that are not the layout's") {
    const std::string t = Replace(kBase, "anchor: [-300, 0, 265]", "anchor: [-300, 0, 260]");
    RequireError(t, "cables[2].anchor", LineOf(t, "[-300, 0, 260]"), "workspace.layout generates");
  }
  SECTION("a negative tower diameter") {
    const std::string t = Replace(kBase, "diameter: 600", "diameter: -600");
    RequireError(t, "workspace.layout.diameter", LineOf(t, "layout"), "positive");
  }
  SECTION("an unknown sweep parameter") {
    const std::string t = Replace(kBase, "    height: [245, 265]", "    tower_width: [245, 265]");
    RequireError(t, "workspace.sweep.tower_width", LineOf(t, "tower_width"), "cable_diameter");
  }
  SECTION("a range with one step") {
    const std::string t = Replace(kBase, "steps: 5", "steps: 1");
    RequireError(t, "workspace.sweep.diameter.steps", LineOf(t, "steps"), "[2, 10000]");
  }
  SECTION("a range without its end") {
    const std::string t = Replace(kBase, "to: 640, ", "");
    RequireError(t, "workspace.sweep.diameter.to", LineOf(t, "from: 560"), "required");
  }
  SECTION("a word among the values") {
    const std::string t = Replace(kBase, "[245, 265]", "[245, high]");
    RequireError(t, "workspace.sweep.height[1]", LineOf(t, "[245, high]"), "a number");
  }
  SECTION("a non-positive cable diameter") {
    const std::string t = Replace(kBase, "[0.036, 0.044]", "[0.036, 0]");
    RequireError(t, "workspace.sweep.cable_diameter[1]", LineOf(t, "[0.036, 0]"), "positive");
  }
  SECTION("a cable diameter sweep without a reference diameter") {
    const std::string t = Replace(kBase, "rho: 7.716, diameter: 0.040,", "rho: 7.716,");
    RequireError(t, "cable_types.d40.diameter", LineOf(t, "d40: {"), "reference diameter");
  }
  SECTION("a tower sweep without a layout") {
    const std::string t =
        Replace(kBase, "  layout: {type: towers, count: 4, diameter: 600, height: 265}\n", "");
    RequireError(t, "workspace.sweep.diameter", LineOf(t, "    diameter: {"), "workspace.layout");
  }
  SECTION("a sweep that is not a map") {
    const std::string t =
        Replace(kBase,
                "  sweep:\n    diameter: {from: 560, to: 640, steps: 5}\n    height: [245, 265]\n"
                "    cable_diameter: [0.036, 0.044]\n",
                "  sweep: [diameter]\n");
    RequireError(t, "workspace.sweep", LineOf(t, "sweep"), "a map");
  }
}

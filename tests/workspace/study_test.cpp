// Studies: bit-identical results for any thread count and block size, exact merging of the
// per-design aggregates, the design grid and how a design changes the case.
#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include <catch2/catch.hpp>

#include "cdpm/io/case_reader.hpp"
#include "cdpm/workspace/study.hpp"

namespace {

using cdpm::PoseResult;
using cdpm::WorkspaceModel;

const std::string kDataDir = CDPM_DATA_DIR;

// Bitwise equality of every field (NaN-safe; padding bytes are not compared).
bool Same(const PoseResult& a, const PoseResult& b) {
  auto eq = [](double x, double y) { return std::memcmp(&x, &y, sizeof x) == 0; };
  bool same = a.index == b.index && a.status == b.status && a.feasible == b.feasible &&
              a.passed == b.passed && a.pass == b.pass && a.iterations == b.iterations &&
              eq(a.radius, b.radius) && eq(a.tension_min, b.tension_min) &&
              eq(a.tension_max, b.tension_max) && eq(a.tension_peak, b.tension_peak) && eq(a.eta, b.eta) &&
              eq(a.stiffness, b.stiffness);
  for (int k = 0; k < 6; ++k) same = same && eq(a.q[k], b.q[k]);
  for (int k = 0; k < cdpm::kMaxWorkspaceCables; ++k) same = same && eq(a.tensions[k], b.tensions[k]);
  return same;
}

bool Same(const cdpm::DesignStats& a, const cdpm::DesignStats& b) {
  return std::memcmp(&a, &b, sizeof a) == 0;  // plain data without padding: all 8-byte fields
}

// Collects the per-pose results a study streams out.
struct Collect : cdpm::PoseSink {
  std::vector<PoseResult> results;
  void BeginDesign(const cdpm::Case&, const cdpm::Design&, int) override {}
  void Write(const PoseResult* r, long n) override { results.insert(results.end(), r, r + n); }
  void EndDesign() override {}
};

}  // namespace

TEST_CASE("study: results are bit-identical for 1 and 2 threads and any block size", "[workspace]") {
  cdpm::Case c = cdpm::LoadCase(kDataDir + "/fast4.yaml");
  c.workspace.models = {"straight", "parabolic", "catenary"};
  c.workspace.sweep = {{"diameter", {560.0}}};
  const cdpm::StudyPlan plan = cdpm::MakeStudyPlan(c);
  cdpm::StudyOptions opt;
  opt.samples = 300;
  opt.seed = 17;
  std::vector<cdpm::StudyResult> results;
  std::vector<Collect> poses(3);
  int k = 0;
  for (const auto& [threads, block] : {std::pair{1, 1L << 16}, std::pair{2, 1L << 16}, std::pair{2, 47L}}) {
    opt.threads = threads;
    opt.block = block;
    cdpm::Communicator one;
    results.push_back(cdpm::RunStudy(c, plan, opt, one, &poses[static_cast<std::size_t>(k++)]));
  }
  REQUIRE(results[0].designs.size() == 6);  // 3 nominal + 3 models x 1 diameter
  REQUIRE(poses[0].results.size() == 3 * 300);
  for (int run = 1; run < 3; ++run) {
    INFO("run " << run);
    for (std::size_t d = 0; d < results[0].designs.size(); ++d) {
      CHECK(Same(results[0].designs[d].stats, results[static_cast<std::size_t>(run)].designs[d].stats));
    }
    REQUIRE(poses[static_cast<std::size_t>(run)].results.size() == poses[0].results.size());
    std::size_t differ = 0;
    for (std::size_t i = 0; i < poses[0].results.size(); ++i) {
      differ += !Same(poses[0].results[i], poses[static_cast<std::size_t>(run)].results[i]);
    }
    CHECK(differ == 0);
  }
  // The sink gets the poses in index order.
  for (std::size_t i = 0; i < 300; ++i) REQUIRE(poses[0].results[i].index == static_cast<std::int64_t>(i));
}

TEST_CASE("study: the aggregates merge exactly in any order", "[workspace]") {
  const cdpm::Case c = cdpm::LoadCase(kDataDir + "/fast4.yaml");
  const cdpm::PoseEvaluator ev(c, WorkspaceModel::kStraight);
  const cdpm::PoseSampler s(c.workspace, c.end_effector.pose, 1000, 2, cdpm::SamplingMethod::kHalton);
  std::vector<PoseResult> r(1000);
  cdpm::EvaluateSamples(ev, s, c.workspace.region, 0, 1000, 1, r.data());
  cdpm::DesignStats all, a, b, b_then_a;
  for (const PoseResult& p : r) all.Add(p);
  for (int i = 0; i < 1000; ++i) (i % 3 == 0 ? a : b).Add(r[static_cast<std::size_t>(i)]);
  cdpm::DesignStats ab = a;
  ab.Merge(b);
  b_then_a = b;
  b_then_a.Merge(a);
  CHECK(Same(all, ab));
  CHECK(Same(all, b_then_a));
  CHECK(all.samples == 1000);
  CHECK(all.max_eta_index >= 0);
  CHECK(r[static_cast<std::size_t>(all.max_eta_index)].eta == all.max_eta);
}

TEST_CASE("study: criteria_radius is the smallest radius of a failing sample", "[workspace]") {
  cdpm::Case c = cdpm::LoadCase(kDataDir + "/fast4.yaml");
  c.workspace.criteria.max_tension_ratio = 2.0;  // fails near the rim
  const cdpm::PoseEvaluator ev(c, WorkspaceModel::kStraight);
  const cdpm::PoseSampler s(c.workspace, c.end_effector.pose, 2000, 4, cdpm::SamplingMethod::kRandom);
  std::vector<PoseResult> r(2000);
  cdpm::EvaluateSamples(ev, s, c.workspace.region, 0, 2000, 2, r.data());
  cdpm::DesignStats st;
  for (const PoseResult& p : r) st.Add(p);
  REQUIRE(st.criteria > 0);
  REQUIRE(st.criteria < 2000);
  for (const PoseResult& p : r) {
    if (p.radius < st.criteria_radius) REQUIRE(p.pass == 1);
  }
  CHECK(st.criteria_radius > 0.0);
  CHECK(st.criteria_radius < 138.6);
}

TEST_CASE("designs: the sweep grid and what each design changes", "[workspace]") {
  cdpm::Case c = cdpm::LoadCase(kDataDir + "/fast4.yaml");
  REQUIRE(c.workspace.layout.listed);
  c.workspace.models = {"straight", "catenary"};
  c.workspace.sweep = {
      {"diameter", {560.0, 640.0}}, {"height", {245.0, 265.0, 285.0}}, {"cable_diameter", {0.044}}};
  const cdpm::StudyPlan plan = cdpm::MakeStudyPlan(c);
  REQUIRE(plan.designs.size() == 2 + 2 * 6);
  CHECK(plan.designs[0].nominal);
  CHECK(plan.designs[1].model == WorkspaceModel::kCatenary);
  CHECK(plan.nominal_values == std::vector<double>{600.0, 265.0, 0.040});
  // First axis slowest: (560, 245), (560, 265), (560, 285), (640, 245), ...
  CHECK(plan.designs[2].values == std::vector<double>{560.0, 245.0, 0.044});
  CHECK(plan.designs[3].values == std::vector<double>{560.0, 265.0, 0.044});
  CHECK(plan.designs[5].values == std::vector<double>{640.0, 245.0, 0.044});
  CHECK(plan.designs[8].model == WorkspaceModel::kCatenary);

  const cdpm::Case d = cdpm::ApplyDesign(c, plan, plan.designs[7]);  // 640 m, 285 m, 44 mm
  CHECK((d.cables[0].anchor_W - Eigen::Vector3d(320, 0, 285)).norm() < 1e-12);
  CHECK((d.cables[1].anchor_W - Eigen::Vector3d(0, 320, 285)).norm() < 1e-12);
  // rho and EA scale with d^2: the 44 mm cable of Yao's Table VII weighs 9.32 kg/m; d^2
  // scaling from 7.716 kg/m at 40 mm gives 9.336 kg/m (0.2 % more).
  CHECK(d.type_of(0).rho == Approx(7.716 * 1.21).epsilon(1e-14));
  CHECK(d.type_of(0).rho == Approx(9.32).epsilon(0.003));
  CHECK(d.type_of(0).EA == Approx(2.628e8 * 1.21).epsilon(1e-14));
  CHECK(*d.type_of(0).breaking_load == Approx(1460.8e3 * 1.21).epsilon(1e-14));
  CHECK(*d.type_of(0).diameter == 0.044);
  CHECK(d.workspace.region.radius == c.workspace.region.radius);  // the required workspace stays
  // A design that makes an invalid case is an error naming the sweep.
  cdpm::Case worse = c;
  worse.workspace.sweep = {{"mass", {30000.0}}};
  worse.workspace.sweep[0].values[0] = -1.0;
  const cdpm::StudyPlan worse_plan = cdpm::MakeStudyPlan(worse);
  REQUIRE_THROWS_WITH(cdpm::ApplyDesign(worse, worse_plan, worse_plan.designs.back()),
                      Catch::Matchers::Contains("workspace.sweep") && Catch::Matchers::Contains("mass = -1"));
}

// Yao et al. (2010), Table I, Fig. 6 and Table VI, reproduced on data/fast4.yaml: max eta over
// the required workspace per cable model, the smallest tower circle D with eta <= 3, the tower
// height's small influence, and max eta against the cable diameter.
//
// Tolerances come from the paper's own resolution, not from cdpm's output:
//  - D: "D should be more than 590 m" is read off Fig. 6(c). The paper's figures agree with each
//    other only to about 10 m: Table VI gives eta = 3.0 at D = 600 m although eta reaches 3 at
//    590 m, and eta changes by ~0.12 over 10 m of D (d eta / dD ~ -0.012 /m on this layout).
//    With the sweep's 5-10 m steps: |D_min - 590 m| <= 15 m.
//  - eta: Table VI rounds to 0.1 (+-0.05); the D inconsistency above is +-0.12 in eta; and the
//    table's spread 3.0-3.1 is for a quantity that cannot depend on d in the paper's own
//    algorithm (F of Eq. 13 is vertical, so Eq. 14 scales every tension alike): +-0.1.
//    Together |max eta - 3.0| <= 0.27 at the Table I design, and within [3.0 - 0.27, 3.1 + 0.27]
//    over d = 32..48 mm.
//  - h: Fig. 6(a) "almost no influence": max eta changes by less than 0.1 over h = 245..285 m,
//    and every pose meets eta <= 3 at every height.
// The samples: 512 Halton points of the focal surface (the same max eta as 1024 of them, within
// 0.003 of 20 000 random samples' on this case; 256 would miss the worst pose by 0.06). The `heavy` variant
// (ctest -L heavy) uses 100 000 random samples and 5 m steps over D = 540..660 m: docs/papers.md's numbers.
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include <catch2/catch.hpp>

#include "cdpm/io/case_reader.hpp"
#include "cdpm/workspace/study.hpp"

namespace {

using cdpm::WorkspaceModel;

cdpm::Case Fast4() { return cdpm::LoadCase(std::string(CDPM_DATA_DIR) + "/fast4.yaml"); }

struct Sweep {
  std::vector<double> values;
  std::vector<std::vector<cdpm::DesignStats>> stats;  // [model][value]
};

// Max-eta study of one sweep parameter for the models, `samples` of `sampling`.
// `breaking_load` false sets the cables' breaking load aside (the strain limit is then the
// default 10 %, and Yao's max_tension criterion of 1460.8 kN still applies).
Sweep Run(const std::string& parameter, const std::vector<double>& values,
          const std::vector<WorkspaceModel>& models, long samples, cdpm::SamplingMethod sampling,
          bool breaking_load = true) {
  cdpm::Case c = Fast4();
  if (!breaking_load) {
    for (cdpm::CableType& t : c.cable_types) t.breaking_load.reset();
  }
  c.workspace.sweep = {{parameter, values}};
  cdpm::StudyPlan plan = cdpm::MakeStudyPlan(c, models);
  // Only the swept designs (the case as written is one of the values where it matters).
  plan.designs.erase(std::remove_if(plan.designs.begin(), plan.designs.end(),
                                    [](const cdpm::Design& d) { return d.nominal; }),
                     plan.designs.end());
  cdpm::StudyOptions opt;
  opt.samples = samples;
  opt.sampling = sampling;
  opt.threads = 2;
  opt.stiffness = false;
  cdpm::Communicator one;
  const cdpm::StudyResult r = cdpm::RunStudy(c, plan, opt, one);
  Sweep s{values, std::vector<std::vector<cdpm::DesignStats>>(models.size())};
  for (const cdpm::DesignOutcome& d : r.designs) {
    const auto m = std::find(models.begin(), models.end(), d.design.model) - models.begin();
    s.stats[static_cast<std::size_t>(m)].push_back(d.stats);
    REQUIRE(d.stats.solver_failures() == 0);
  }
  return s;
}

double RatioPassFraction(const cdpm::DesignStats& s) {
  return static_cast<double>(s.passed[1]) / static_cast<double>(s.samples);
}

// The smallest swept D at which every sample meets eta <= 3 (and every larger one does too).
double SmallestD(const Sweep& s, std::size_t model) {
  double d_min = NAN;
  for (std::size_t k = s.values.size(); k-- > 0;) {
    if (RatioPassFraction(s.stats[model][k]) < 1.0) break;
    d_min = s.values[k];
  }
  return d_min;
}

const std::vector<WorkspaceModel> kAll = {WorkspaceModel::kStraight, WorkspaceModel::kStraightPayload,
                                          WorkspaceModel::kParabolic, WorkspaceModel::kCatenary};

}  // namespace

TEST_CASE("Yao Table I: max eta over the required workspace, each cable model", "[workspace]") {
  const Sweep s = Run("diameter", {600.0}, kAll, 512, cdpm::SamplingMethod::kHalton);
  const double straight = s.stats[0][0].max_eta, payload = s.stats[1][0].max_eta;
  const double parabolic = s.stats[2][0].max_eta, catenary = s.stats[3][0].max_eta;
  // Yao's F (Eq. 13) is vertical: Eq. 14 scales all tensions alike, so eta is the same with or
  // without the cables' weight and with the parabola's lengths.
  CHECK(payload == Approx(straight).epsilon(1e-12));
  CHECK(parabolic == Approx(straight).epsilon(1e-12));
  // Sagging cables tilt at the feed and unbalance the least-norm distribution further.
  CHECK(catenary > straight + 0.03);
  for (const double eta : {straight, catenary}) CHECK(eta == Approx(3.0).margin(0.27));
  for (std::size_t m = 0; m < kAll.size(); ++m) {
    CHECK(s.stats[m][0].criteria == s.stats[m][0].samples);  // Table I meets every criterion
  }
}

TEST_CASE("Yao Fig. 6(c): D must exceed about 590 m for eta <= 3", "[workspace]") {
  const Sweep s =
      Run("diameter", {570, 580, 585, 590, 600}, {WorkspaceModel::kStraight, WorkspaceModel::kCatenary}, 512,
          cdpm::SamplingMethod::kHalton);
  for (std::size_t m = 0; m < 2; ++m) {
    INFO("model " << m);
    // eta falls as the towers move out.
    for (std::size_t k = 1; k < s.values.size(); ++k)
      CHECK(s.stats[m][k].max_eta < s.stats[m][k - 1].max_eta);
    CHECK(RatioPassFraction(s.stats[m][0]) < 1.0);  // 570 m is too small
    CHECK(SmallestD(s, m) == Approx(590.0).margin(15.0));
  }
}

TEST_CASE("Yao Fig. 6(a): the tower height barely matters", "[workspace]") {
  // With the 40 mm cable's breaking load, two of the 512 samples at h = 245 m would break a
  // straight cable (1.46 MN with Yao's Eq. 13 weight): over_strained, not solutions, and their
  // eta drops out of max eta. Fig. 6(a) is about eta alone, so the spread is taken with the
  // breaking load set aside.
  const Sweep strong = Run("height", {245, 265, 285}, {WorkspaceModel::kStraight, WorkspaceModel::kCatenary},
                           512, cdpm::SamplingMethod::kHalton);
  const int kOver = static_cast<int>(cdpm::PoseStatus::kOverStrained);
  CHECK(strong.stats[0][0].status_count[kOver] > 0);
  CHECK(strong.stats[0][0].status_count[kOver] < 5);
  for (std::size_t k = 1; k < 3; ++k) CHECK(strong.stats[0][k].status_count[kOver] == 0);
  for (std::size_t k = 0; k < 3; ++k) CHECK(strong.stats[1][k].status_count[kOver] == 0);
  const Sweep s = Run("height", {245, 265, 285}, {WorkspaceModel::kStraight, WorkspaceModel::kCatenary}, 512,
                      cdpm::SamplingMethod::kHalton, false);
  for (std::size_t m = 0; m < 2; ++m) {
    double lo = INFINITY, hi = -INFINITY;
    for (const cdpm::DesignStats& st : s.stats[m]) {
      lo = std::min(lo, st.max_eta);
      hi = std::max(hi, st.max_eta);
      CHECK(RatioPassFraction(st) == 1.0);
    }
    CHECK(hi - lo < 0.1);
  }
}

TEST_CASE("Yao Table VI: max eta 3.0-3.1 for cable diameters 32-48 mm", "[workspace]") {
  const std::vector<double> d = {0.032, 0.036, 0.040, 0.044, 0.048};
  const Sweep yao = Run("cable_diameter", d, {WorkspaceModel::kStraight, WorkspaceModel::kParabolic}, 512,
                        cdpm::SamplingMethod::kHalton);
  // The catenary's 48 mm design is left out: at the rim its sag-consistent distribution is next
  // to a fold (a few poses in 1e5 have none, eta climbs steeply to them; docs/papers.md), so its max
  // eta depends on how close a sample comes to the fold (3.10 with 1024 Halton samples, 3.35
  // with 1e5 random ones).
  const Sweep cat = Run("cable_diameter", {d.begin(), d.end() - 1}, {WorkspaceModel::kCatenary}, 512,
                        cdpm::SamplingMethod::kHalton);
  for (const std::vector<cdpm::DesignStats>* model : {&yao.stats[0], &yao.stats[1], &cat.stats[0]}) {
    for (const cdpm::DesignStats& st : *model) {
      CHECK(st.max_eta >= 3.0 - 0.27);
      CHECK(st.max_eta <= 3.1 + 0.27);
    }
  }
  // In Yao's own model eta does not depend on d at all (see the first test).
  for (std::size_t m = 0; m < 2; ++m) {
    for (const cdpm::DesignStats& st : yao.stats[m])
      CHECK(st.max_eta == Approx(yao.stats[m][0].max_eta).epsilon(1e-12));
  }
  // With catenaries it does: heavier cables sag more at the low-tension end.
  for (std::size_t k = 1; k < cat.stats[0].size(); ++k)
    CHECK(cat.stats[0][k].max_eta > cat.stats[0][k - 1].max_eta);
}

TEST_CASE("Yao reproduction, 100 000 random samples per design (docs/papers.md's numbers)", "[.heavy]") {
  std::vector<double> D;
  for (double d = 540.0; d <= 660.0; d += 5.0) D.push_back(d);
  const Sweep s = Run("diameter", D, kAll, 100000, cdpm::SamplingMethod::kRandom);
  for (std::size_t m = 0; m < kAll.size(); ++m) {
    const std::size_t at600 = static_cast<std::size_t>(std::find(D.begin(), D.end(), 600.0) - D.begin());
    WARN(cdpm::ToString(kAll[m]) << ": max eta at D = 600 m " << s.stats[m][at600].max_eta
                                 << ", smallest D with eta <= 3 " << SmallestD(s, m) << " m");
    CHECK(s.stats[m][at600].max_eta == Approx(3.0).margin(0.27));
    CHECK(SmallestD(s, m) == Approx(590.0).margin(15.0));
  }
  const Sweep h =
      Run("height", {245, 255, 265, 275, 285}, {WorkspaceModel::kStraight, WorkspaceModel::kCatenary}, 100000,
          cdpm::SamplingMethod::kRandom);
  const Sweep d =
      Run("cable_diameter", {0.032, 0.036, 0.040, 0.044, 0.048},
          {WorkspaceModel::kStraight, WorkspaceModel::kCatenary}, 100000, cdpm::SamplingMethod::kRandom);
  for (std::size_t m = 0; m < 2; ++m) {
    for (std::size_t k = 0; k < 5; ++k) {
      WARN(cdpm::ToString(m == 0 ? WorkspaceModel::kStraight : WorkspaceModel::kCatenary)
           << ": h = " << h.values[k] << " m max eta " << h.stats[m][k].max_eta
           << "; d = " << 1000 * d.values[k] << " mm max eta " << d.stats[m][k].max_eta);
      if (m == 0 || k < 4) CHECK(d.stats[m][k].max_eta <= 3.1 + 0.27);  // 48 mm catenary: see above
      CHECK(RatioPassFraction(h.stats[m][k]) == 1.0);
    }
  }
}

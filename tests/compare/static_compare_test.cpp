// Static diagnosis on data with a hidden effect (made by the model itself, with seeded noise):
// the verdict names the effect, its fitted value is within 3 standard errors of the truth, the
// error after adding it is at the noise level; null data gives "none"; a confounded pair is
// reported as ambiguous.
#include <cmath>
#include <random>
#include <string>

#include <catch2/catch.hpp>

#include "cdpm/compare/static_compare.hpp"
#include "cdpm/core/error.hpp"
#include "cdpm/io/case_reader.hpp"

using namespace cdpm;

namespace {

std::string Data(const std::string& name) { return std::string(CDPM_DATA_DIR) + "/" + name; }

// A stiffness survey of the 1:400 model (Kxx, Kzz) over a small grid of poses.
StaticTable Survey(const Case& c) {
  StaticTable t;
  t.path = "synthetic";
  t.channels = {"Kxx", "Kzz", "T1"};
  for (double z : {0.36, 0.40, 0.44, 0.48, 0.52}) {
    for (double x : {-0.1, 0.0, 0.12}) {
      Vector6d q = Vector6d::Zero();
      q << x, 0.05 * x, z, 0, 0, 0;
      t.poses.push_back(q);
    }
  }
  t.values = PredictStatic(c, t);
  return t;
}

StaticTable Noisy(StaticTable t, const Eigen::VectorXd& sigma, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0.0, 1.0);
  for (Eigen::Index i = 0; i < t.values.rows(); ++i)
    for (Eigen::Index k = 0; k < t.values.cols(); ++k) t.values(i, k) += sigma(k) * n(rng);
  return t;
}

}  // namespace

TEST_CASE("static diagnosis finds a hidden geometric stiffness, and nothing in null data", "[compare]") {
  const Case base = LoadCase(Data("fast4_model.yaml"));
  const Eigen::Vector3d sigma(2.0, 2.0, 0.002);  // N/m, N/m, N
  // Null data: the model itself plus noise.
  StaticTable null_data = Noisy(Survey(base), sigma, 1);
  StaticDiagnosis d = DiagnoseStatic(base, null_data, sigma);
  INFO("null: error " << d.error << " verdict " << d.verdict);
  CHECK(d.error < 1.5);
  CHECK(d.verdict == "none");

  // Hidden: the full geometric (tension) stiffness.
  Case truth = base;
  truth.effects.geometric_stiffness = {true, 0.8};
  StaticTable data = Noisy(Survey(truth), sigma, 2);
  d = DiagnoseStatic(base, data, sigma);
  REQUIRE_FALSE(d.ranking.empty());
  INFO("hidden geometric 0.8: verdict " << d.verdict << ", fit " << d.ranking[0].value << " +- "
                                        << d.ranking[0].stderr_ << ", error " << d.error << " -> "
                                        << d.ranking[0].error_after);
  CHECK(d.verdict == "geometric_stiffness");
  CHECK(std::abs(d.ranking[0].value - 0.8) < 3.0 * d.ranking[0].stderr_);
  CHECK(d.ranking[0].error_after < 1.2);
  CHECK(d.error > 2.0);  // the hidden effect is well above the noise before it is added
}

TEST_CASE("static diagnosis: extra length against an EA change is reported as ambiguous", "[compare]") {
  // On a vertical stiffness line both only scale each cable's axial compliance: their
  // signatures are (nearly) the same, and the tool must say so instead of picking one.
  const Case base = LoadCase(Data("fast4_model.yaml"));
  Case truth = base;
  truth.effects.cable.extra_length = {true, 0.03};
  StaticTable t;
  t.path = "synthetic";
  t.channels = {"Kzz"};
  for (double z : {0.35, 0.375, 0.4, 0.425, 0.45, 0.475, 0.5, 0.525, 0.55}) {
    Vector6d q = Vector6d::Zero();
    q(2) = z;
    t.poses.push_back(q);
  }
  t.values = PredictStatic(truth, t);
  const Eigen::VectorXd sigma = Eigen::VectorXd::Constant(1, 3.0);
  t = Noisy(t, sigma, 3);
  const StaticDiagnosis d = DiagnoseStatic(base, t, sigma);
  for (const auto& f : d.ranking)
    INFO(f.name << " dchi2 " << f.delta_chi2 << " value " << f.value << " conf " << f.confounding);
  INFO("verdict " << d.verdict << " " << d.ranking[0].name << " " << d.ranking[0].delta_chi2 << " "
                  << d.ranking[1].name << " " << d.ranking[1].delta_chi2);
  CHECK(d.verdict == "ambiguous");
  const bool has_both =
      std::find(d.alternatives.begin(), d.alternatives.end(), "extra_length") != d.alternatives.end() &&
      std::find(d.alternatives.begin(), d.alternatives.end(), "EA") != d.alternatives.end();
  CHECK(has_both);
}

TEST_CASE("static tables: bad columns are named", "[compare]") {
  const Case base = LoadCase(Data("fast4_model.yaml"));
  CHECK_THROWS_WITH(ReadStaticTable(Data("fast4_model.yaml"), base),
                    Catch::Matchers::Contains("fast4_model.yaml"));
}

TEST_CASE("where a static model fails: the residual's correlation with pose, tension and inclination",
          "[compare]") {
  const Case c = LoadCase(Data("fast4_model.yaml"));
  SECTION("a residual that grows along x is attributed to x, not to z") {
    StaticTable t = Survey(c);
    const Eigen::VectorXd sigma = 0.01 * t.values.colwise().mean().cwiseAbs().transpose();
    const Eigen::MatrixXd model = t.values;
    t = Noisy(t, sigma, 7);
    for (Eigen::Index i = 0; i < t.values.rows(); ++i)
      for (Eigen::Index k = 0; k < t.values.cols(); ++k)
        t.values(i, k) += 5.0 * sigma(k) * t.poses[static_cast<size_t>(i)](0) / 0.12;
    const StaticWhere w = WhereStaticFails(c, t, model, sigma);
    REQUIRE(w.variables.size() == 6);  // x y z T_max T_min inclination_max
    INFO("r(x) " << w.correlation(0) << " r(z) " << w.correlation(2) << " strongest " << w.strongest);
    CHECK(w.correlation(0) > 0.9);
    CHECK(std::abs(w.correlation(2)) < 0.3);
    CHECK((w.strongest == "x" || w.strongest == "y"));  // y = 0.05 x on this grid
  }
  SECTION("Yao's Table V: the model is too stiff at the bottom and too soft at the top") {
    const StaticTable t = ReadStaticTable(Data("yao_table5.csv"), c);
    const Eigen::VectorXd sigma = ChannelNoise(t, {});
    const StaticWhere w = WhereStaticFails(c, t, PredictStatic(c, t), sigma);
    INFO("r(z) " << w.correlation(2) << " strongest " << w.strongest);
    CHECK(w.correlation(2) > 0.8);        // measured / model runs from 0.82 (z = 0.35 m) to 1.18 (0.55 m)
    CHECK(std::isnan(w.correlation(0)));  // x does not vary along the table
  }
}

TEST_CASE("static diagnosis: rows whose statics fail are left out by number, never scored", "[compare]") {
  const Case base = LoadCase(Data("fast4_model.yaml"));
  const Eigen::Vector3d sigma(2.0, 2.0, 0.002);
  Case truth = base;
  truth.effects.geometric_stiffness = {true, 0.8};
  const StaticTable good = Noisy(Survey(truth), sigma, 2);
  // The same table with a pose far outside the frame appended (no equilibrium there); its
  // measured values are a copy of row 1's. It was a residual of 1e6 per cell: error 2.9e5.
  StaticTable bad = good;
  Vector6d far = Vector6d::Zero();
  far << 50.0, 0.0, -40.0, 0, 0, 0;
  bad.poses.push_back(far);
  bad.values.conservativeResize(bad.values.rows() + 1, Eigen::NoChange);
  bad.values.row(bad.values.rows() - 1) = good.values.row(0);
  const StaticPrediction p = PredictStaticRows(base, bad);
  REQUIRE_FALSE(p.failure.back().empty());
  for (size_t i = 0; i + 1 < p.failure.size(); ++i) REQUIRE(p.failure[i].empty());

  const StaticDiagnosis dg = DiagnoseStatic(base, good, sigma);
  const StaticDiagnosis db = DiagnoseStatic(base, bad, sigma);
  REQUIRE(db.excluded.size() == 1);
  CHECK(db.excluded[0].row == 16);
  CHECK(db.excluded[0].line == 17);
  CHECK_FALSE(db.excluded[0].reason.empty());
  INFO("error without the bad row " << dg.error << ", with it " << db.error);
  CHECK(db.error == Approx(dg.error).epsilon(1e-12));
  CHECK(db.n == dg.n);
  CHECK(db.verdict == dg.verdict);
  REQUIRE_FALSE(db.ranking.empty());
  CHECK(db.ranking[0].value == Approx(dg.ranking[0].value).epsilon(1e-12));
  CHECK(std::isnan(db.model(15, 0)));

  // More than half of the rows failing (here all, then 9 of 16): the run stops, no verdict.
  StaticTable all_bad = bad;
  for (Vector6d& q : all_bad.poses) q = far;
  StaticTable most_bad = bad;
  for (size_t i = 0; i < 8; ++i) most_bad.poses[i] = far;
  for (const StaticTable* t : {&all_bad, &most_bad}) {
    try {
      DiagnoseStatic(base, *t, sigma);
      FAIL("no error for a table whose statics mostly fail");
    } catch (const Error& e) {
      CHECK(e.category() == ErrorCategory::kSolverFailure);
      CHECK_THAT(e.what(),
                 Catch::Matchers::Contains("of 16 rows") && Catch::Matchers::Contains("row 1 (line 2)"));
    }
  }
}

TEST_CASE(
    "static diagnosis: residuals that overflow or a zero noise estimate are bad input, not an error of inf",
    "[compare]") {
  const Case base = LoadCase(Data("fast4_model.yaml"));
  const Eigen::Vector3d sigma(2.0, 2.0, 0.002);
  StaticTable t = Noisy(Survey(base), sigma, 3);
  // A column on a scale 1e-300 of the model's, with a tiny noise level: every whitened residual
  // is finite, their squares are not.
  StaticTable scaled = t;
  scaled.values.col(0) *= 1e-300;
  const Eigen::Vector3d tiny(1e-300, 2.0, 0.002);
  try {
    DiagnoseStatic(base, scaled, tiny);
    FAIL("no error for residuals whose sum of squares overflows");
  } catch (const Error& e) {
    CHECK(e.category() == ErrorCategory::kBadInput);
    CHECK_THAT(e.what(), Catch::Matchers::Contains("finite sum of squares"));
  }
  // The noise estimate of that column: second differences underflow to zero.
  try {
    ChannelNoise(scaled, {});
    FAIL("no error for a noise estimate of zero");
  } catch (const Error& e) {
    CHECK(e.category() == ErrorCategory::kBadInput);
    CHECK(e.key() == "Kxx");
  }
}

TEST_CASE("static diagnosis finds a centre of mass off the body origin and its offset", "[compare]") {
  // FAST 50 m whose body's centre of mass is 2 cm off its origin along body x: its weight's moment
  // shifts the six tensions by ~20 N at noise 0.5 N. The model as given has com 0; the candidate
  // `com` (component x) must explain it and find 0.02 m.
  Case base = LoadCase(Data("fast50m.yaml"));
  base.drive = Drive{};
  Case truth = base;
  truth.end_effector.com_B = Eigen::Vector3d(0.02, 0.0, 0.0);
  StaticTable t;
  t.path = "synthetic";
  for (int j = 1; j <= 6; ++j) t.channels.push_back("T" + std::to_string(j));
  Vector6d q1, q2;
  q1 << 1.0, 1.0, 15.0, 0.0816, -0.0813, 3.108;
  q2 << 2.0, 2.0, 16.0, 0.176, -0.174, 3.120;
  for (double s : {0.0, 0.25, 0.5, 0.75, 1.0}) t.poses.push_back(q1 + s * (q2 - q1));
  t.values = PredictStatic(truth, t);
  const Eigen::VectorXd sigma = Eigen::VectorXd::Constant(6, 0.5);  // N
  t = Noisy(t, sigma, 3);
  const StaticDiagnosis d = DiagnoseStatic(base, t, sigma);
  REQUIRE_FALSE(d.ranking.empty());
  const auto& top = d.ranking[0];
  INFO("verdict " << d.verdict << ": " << top.name << "." << top.parameter << " = " << top.value << " +- "
                  << top.stderr_ << ", error " << d.error << " -> " << top.error_after);
  CHECK(d.verdict == "com");
  CHECK(top.parameter == "x");
  CHECK(std::abs(top.value - 0.02) < 3.0 * top.stderr_);
  CHECK(top.error_after < 1.5);
  CHECK(d.error > 10.0);
}

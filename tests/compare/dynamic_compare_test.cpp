// Dynamic diagnosis on time series with a hidden effect. The data are made by the library's own
// Simulate and sensor model (what cdpm_dyn writes) on data/compare/point4.yaml with the effect
// switched on at a known value, plus seeded Gaussian noise and missing cells; the diagnosis
// runs on the case without it. Truths are the generating values. Each hidden size is 3-10x
// the smallest detectable one, sqrt(threshold) / |signature| (printed by the tests: the
// signature norms were measured once on this case and the sizes chosen from them).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <random>
#include <string>

#include <catch2/catch.hpp>

#include "cdpm/compare/dynamic_compare.hpp"
#include "cdpm/compare/report.hpp"
#include "cdpm/core/error.hpp"
#include "cdpm/dynamics/modal.hpp"
#include "cdpm/dynamics/sensor.hpp"
#include "cdpm/io/case_reader.hpp"
#include "cdpm/model/effect_registry.hpp"

using namespace cdpm;

namespace {

std::string Data(const std::string& name) { return std::string(CDPM_DATA_DIR) + "/" + name; }

const std::vector<std::string> kChannels = {"x", "y", "z", "T1", "T2", "T3", "T4"};
// Noise: 0.2 mm on the position, 0.05 N on the load cells (about 0.15 % of the tension).
const Eigen::VectorXd& Sigma() {
  static const Eigen::VectorXd s =
      (Eigen::VectorXd(7) << 2e-4, 2e-4, 2e-4, 0.05, 0.05, 0.05, 0.05).finished();
  return s;
}

// What the rig's sensors record of `truth`: Simulate as cdpm_dyn runs it, the readings at the
// output times, noise, and a few missing cells (every 23rd sample of T2, the first 0.5 s of y).
DynamicTable Measure(const Case& truth, unsigned seed) {
  const SimulationSettings s = SimulationSettingsFromCase(truth);
  const Trajectory tr = Simulate(truth, s);
  REQUIRE(tr.outcome.ok());
  DynamicTable t;
  t.path = "synthetic";
  t.channels = kChannels;
  t.t = Eigen::Map<const Eigen::VectorXd>(tr.t.data(), static_cast<Eigen::Index>(tr.t.size()));
  t.values = SensorReadings(truth, tr, t.t, kChannels);
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0.0, 1.0);
  for (Eigen::Index i = 0; i < t.values.rows(); ++i)
    for (Eigen::Index k = 0; k < t.values.cols(); ++k) t.values(i, k) += Sigma()(k) * n(rng);
  for (Eigen::Index i = 0; i < t.values.rows(); i += 23) t.values(i, 4) = NAN;
  for (Eigen::Index i = 0; i < t.values.rows() && t.t(i) < 0.5; ++i) t.values(i, 1) = NAN;
  return t;
}

const Case& Base() {
  static const Case c = LoadCase(Data("compare/point4.yaml"));
  return c;
}

const CandidateFit* Find(const DynamicDiagnosis& d, const std::string& name, const std::string& parameter) {
  for (const CandidateFit& f : d.ranking) {
    if (f.name == name && (parameter.empty() || f.parameter == parameter)) return &f;
  }
  return nullptr;
}

DynamicDiagnosis Run(const DynamicTable& t, bool modes = false) {
  DynamicDiagnosisOptions o;
  o.modes = modes;
  const auto t0 = std::chrono::steady_clock::now();
  DynamicDiagnosis d = DiagnoseDynamic(Base(), t, Sigma(), o);
  const double sec = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  for (size_t k = 0; k < std::min<size_t>(6, d.ranking.size()); ++k) {
    const CandidateFit& f = d.ranking[k];
    UNSCOPED_INFO(f.name << "." << f.parameter << ": " << f.value << " +- " << f.stderr_ << ", dchi2 "
                         << f.delta_chi2 << ", error after " << f.error_after << ", conf " << f.confounding
                         << " (" << f.confounded_with << ")");
  }
  UNSCOPED_INFO("verdict " << d.verdict << ", error " << d.error << ", threshold " << d.significance_threshold
                           << ", " << d.model_evaluations << " runs in " << sec << " s");
  return d;
}

struct Hidden {
  std::string name, parameter;
  double truth;
  std::function<void(Case&)> apply;
};

void CheckFound(const Hidden& h, unsigned seed) {
  Case truth = Base();
  h.apply(truth);
  const DynamicDiagnosis d = Run(Measure(truth, seed));
  INFO("hidden " << h.name << "." << h.parameter << " = " << h.truth);
  REQUIRE_FALSE(d.ranking.empty());
  CHECK(d.verdict == h.name);
  const CandidateFit& f = d.ranking[0];
  CHECK(f.name == h.name);
  CHECK(f.parameter == h.parameter);
  CHECK(std::abs(f.value - h.truth) < 3.0 * f.stderr_);
  CHECK(f.error_after <= 1.2);
  // 3-10x the smallest detectable size: the value whose linear chi^2 drop, (x / se)^2,
  // reaches the significance threshold.
  const double smallest = std::sqrt(d.significance_threshold) * f.stderr_;
  INFO("smallest detectable " << smallest << ", truth / smallest " << h.truth / smallest << ", error "
                              << d.error << " -> " << f.error_after);
  CHECK(std::abs(h.truth) / smallest > 3.0);
  CHECK(std::abs(h.truth) / smallest < 10.0);
  CHECK(d.error > f.error_after);
}

}  // namespace

TEST_CASE("dynamic diagnosis: null data gives none at the noise level", "[compare]") {
  const DynamicDiagnosis d = Run(Measure(Base(), 11), /*modes=*/true);
  CHECK(d.verdict == "none");
  CHECK(d.error > 0.9);
  CHECK(d.error < 1.1);
  CHECK(d.steps.empty());
  // Where it fails: nothing; the residual is white in every channel except by chance.
  int white = 0;
  for (const ChannelDiagnostics& ch : d.channel) white += ch.white;
  CHECK(white >= 5);
  REQUIRE(d.modes.ok);
  CHECK(BodyModes(d.modes).size() >= 3);
  REQUIRE(d.windows.size() >= 2);
  CHECK(d.windows.front().name == "free");  // rest until the drive starts at 0.3 s
}

TEST_CASE("dynamic diagnosis: estimated noise is the generating sigma", "[compare]") {
  const DynamicTable t = Measure(Base(), 12);
  const Eigen::VectorXd s = DynamicNoise(t, {});
  for (Eigen::Index k = 0; k < s.size(); ++k) {
    INFO(t.channels[static_cast<size_t>(k)] << ": " << s(k) << " vs " << Sigma()(k));
    // 500 samples: the median estimate scatters by ~ 1.25 / sqrt(500) = 6 %.
    CHECK(std::abs(s(k) / Sigma()(k) - 1.0) < 0.2);
  }
}

TEST_CASE("release-only: dynamic diagnosis finds each hidden effect", "[compare]") {
  const std::vector<Hidden> hidden = {
      {"cable_damping", "coefficient", 0.07,
       [](Case& c) {
         c.effects.cable.cable_damping = {true, 0.07};
       }},
      {"external_wrench", "force_x", 0.025,
       [](Case& c) {
         c.effects.external_wrench = {true, {0.025, 0.0, 0.0}, {0, 0, 0}};
       }},
      {"length_offset", "L2", 4.5e-5,
       [](Case& c) {
         c.effects.length_offset = {{1, 4.5e-5}};
       }},
      {"sensor_bias", "T3", 0.04,
       [](Case& c) {
         c.effects.sensor_bias = {{"T3", 0.04}};
       }},
      {"sensor_latency", "seconds", 2e-4,
       [](Case& c) {
         c.effects.sensor_latency = {true, 2e-4};
       }},
      {"pulley", "radius", 0.022,
       [](Case& c) {
         c.effects.cable.pulley = {true, 0.022, std::nullopt};
       }},
      {"aero_drag", "air_density", 1.0,
       [](Case& c) {
         c.effects.cable.aero_drag.listed = true;
         c.effects.cable.aero_drag.air_density = 1.0;
         c.effects.cable.aero_drag.cable_cd = 1.2;
       }},
  };
  unsigned seed = 100;
  for (const Hidden& h : hidden) {
    SECTION(h.name) { CheckFound(h, seed); }
    ++seed;
  }
}

TEST_CASE("release-only: dynamic diagnosis finds hidden transport terms (boolean: probe)", "[compare]") {
  Case truth = Base();
  truth.effects.transport_terms = {true, true};
  const DynamicDiagnosis d = Run(Measure(truth, 31));
  REQUIRE_FALSE(d.ranking.empty());
  CHECK(d.verdict == "transport_terms");
  CHECK(d.ranking[0].value == 1.0);
  CHECK(d.ranking[0].error_after <= 1.2);
}

TEST_CASE("release-only: dynamic diagnosis names a mass error as a parameter", "[compare]") {
  Case truth = Base();
  truth.end_effector.mass *= 1.05;
  const DynamicDiagnosis d = Run(Measure(truth, 41));
  REQUIRE_FALSE(d.ranking.empty());
  CHECK(d.verdict == "mass");
  CHECK(d.ranking[0].is_parameter);
  CHECK(std::abs(d.ranking[0].value - 0.05) < 3.0 * d.ranking[0].stderr_);
  CHECK(d.ranking[0].error_after <= 1.2);
}

TEST_CASE("release-only: dynamic diagnosis: extra length against an EA change is ambiguous", "[compare]") {
  // Four cables of nearly equal length: a series compliance e / EA per cable and a relative
  // EA change x (compliance x L / EA) differ by the 3 % spread of L only (and by where along
  // the cable the compliance sits), cos^2 ~ 0.96 between their signatures. At 5x the smallest
  // detectable size the data cannot tell them apart; at 1000x (0.05 m) they can, and the tool
  // then names extra_length.
  Case truth = Base();
  truth.effects.cable.extra_length = {true, 2.5e-4};
  const DynamicDiagnosis d = Run(Measure(truth, 51));
  CHECK(d.verdict == "ambiguous");
  const bool both =
      std::find(d.alternatives.begin(), d.alternatives.end(), "extra_length") != d.alternatives.end() &&
      std::find(d.alternatives.begin(), d.alternatives.end(), "EA") != d.alternatives.end();
  CHECK(both);
  const CandidateFit* f = Find(d, "extra_length", "length");
  REQUIRE(f != nullptr);
  CHECK(std::abs(f->value - 2.5e-4) < 3.0 * f->stderr_);
  CHECK(f->error_after <= 1.2);
}

TEST_CASE("sensor model: latency delays and bias offsets the true values", "[compare]") {
  Case c = Base();
  const Trajectory tr = Simulate(c, SimulationSettingsFromCase(c));
  REQUIRE(tr.outcome.ok());
  Eigen::VectorXd t(3);
  t << 0.5, 1.0, 2.0;
  const Eigen::MatrixXd truth = SensorReadings(c, tr, t.array() - 0.03, {"x", "T1"});
  c.effects.sensor_latency = {true, 0.03};
  c.effects.sensor_bias = {{"T1", 0.7}};
  const Eigen::MatrixXd read = SensorReadings(c, tr, t, {"x", "T1"});
  CHECK((read.col(0) - truth.col(0)).cwiseAbs().maxCoeff() < 1e-15);
  CHECK((read.col(1) - truth.col(1) - Eigen::VectorXd::Constant(3, 0.7)).cwiseAbs().maxCoeff() < 1e-12);
  CHECK_THROWS_WITH(SensorReadings(c, tr, t, {"T9"}), Catch::Matchers::Contains("T9"));
}

TEST_CASE("sensor model: gain and bias read gain * true + bias per channel", "[compare]") {
  Case c = Base();
  const Trajectory tr = Simulate(c, SimulationSettingsFromCase(c));
  REQUIRE(tr.outcome.ok());
  const Eigen::VectorXd t =
      Eigen::Map<const Eigen::VectorXd>(tr.t.data(), static_cast<Eigen::Index>(tr.t.size()));
  const Eigen::MatrixXd truth = SensorReadings(c, tr, t, {"x", "T1", "T2"});
  // A torque proxy on T2 (drum radius 0.02 m, 0.1 N m of friction offset), T1 a load cell off by 3 %.
  c.effects.sensor_gain = {{"T2", 0.02}, {"T1", 1.03}};
  c.effects.sensor_bias = {{"T2", 0.1}};
  const Eigen::MatrixXd read = SensorReadings(c, tr, t, {"x", "T1", "T2"});
  CHECK((read.col(0) - truth.col(0)).cwiseAbs().maxCoeff() == 0.0);  // no gain listed: 1
  CHECK((read.col(1) - 1.03 * truth.col(1)).cwiseAbs().maxCoeff() < 1e-12);
  CHECK((read.col(2) - (0.02 * truth.col(2)).array().matrix() - Eigen::VectorXd::Constant(t.size(), 0.1))
            .cwiseAbs()
            .maxCoeff() < 1e-12);
  CHECK(HasSensorEffects(c));
  c.effects.sensor_bias.clear();
  c.effects.sensor_gain = {{"T1", 1.0}};
  CHECK_FALSE(HasSensorEffects(c));
}

TEST_CASE("dynamic diagnosis: a tension proxy's gain is recovered per channel", "[compare]") {
  // The record of T3 is a proxy read at 0.97 of the tension, with an offset the case knows; the
  // model with that gain reproduces the noise-free record exactly, and the fit on the noisy one
  // finds the gain.
  Case truth = Base();
  truth.effects.sensor_gain = {{"T3", 0.97}};
  truth.effects.sensor_bias = {{"T3", 0.2}};
  const Trajectory tr = Simulate(truth, SimulationSettingsFromCase(truth));
  REQUIRE(tr.outcome.ok());
  const Eigen::VectorXd t =
      Eigen::Map<const Eigen::VectorXd>(tr.t.data(), static_cast<Eigen::Index>(tr.t.size()));
  const Eigen::MatrixXd record = SensorReadings(truth, tr, t, kChannels);
  DynamicTable clean;
  clean.path = "synthetic";
  clean.channels = kChannels;
  clean.t = t;
  clean.values = record;
  const DynamicPrediction p = PredictDynamic(truth, clean, CompareSimulationSettings(truth, clean));
  REQUIRE(p.ok);
  CHECK((p.values - record).cwiseAbs().maxCoeff() < 1e-9 * record.cwiseAbs().maxCoeff());
  Case base = Base();
  base.effects.sensor_bias = {{"T3", 0.2}};
  DynamicDiagnosisOptions o;
  o.modes = false;
  o.candidates = {"sensor_gain"};
  const DynamicDiagnosis d = DiagnoseDynamic(base, Measure(truth, 71), Sigma(), o);
  REQUIRE_FALSE(d.ranking.empty());
  const CandidateFit& f = d.ranking[0];
  INFO(f.name << "." << f.parameter << " = " << f.value << " +- " << f.stderr_ << ", error " << d.error
              << " -> " << f.error_after);
  CHECK(d.verdict == "sensor_gain");
  CHECK(f.parameter == "T3");
  CHECK(std::abs(f.value - 0.97) < 3.0 * f.stderr_);
  CHECK(std::abs(f.value - 0.97) < 1e-3);
  CHECK(f.error_after <= 1.2);
}

TEST_CASE("release-only: dynamic diagnosis finds hidden body damping among all candidates", "[compare]") {
  // Damping of the mass's swing along world x (a point mass: body axes are world axes): about 6 %
  // of critical for the pendulum modes, the size a real rig's platform shows.
  Case truth = Base();
  truth.effects.body_damping = {true, Eigen::Vector3d(2.0, 0.0, 0.0), Eigen::Vector3d::Zero()};
  const DynamicDiagnosis d = Run(Measure(truth, 81));
  REQUIRE_FALSE(d.ranking.empty());
  const CandidateFit& f = d.ranking[0];
  CHECK(d.verdict == "body_damping");
  CHECK(f.parameter == "translational_x");
  CHECK(std::abs(f.value - 2.0) < 3.0 * f.stderr_);
  CHECK(std::abs(f.value / 2.0 - 1.0) < 0.1);
  CHECK(f.error_after <= 1.2);
}

// Release-only: 4 s in Release, 105 s under the sanitizers (two diagnoses with global refits); the
// dominance code runs in every dynamic diagnosis, so the sanitizer run still takes it.
TEST_CASE(
    "release-only: far above the noise: the report says where the misfit is and ranks by the share explained",
    "[compare]") {
  // A rig whose misfit none of the candidates offered can explain (body damping 10x the size above,
  // only `mass` and `EA` offered): the error stays far above the noise, and the dominance says
  // where the chi^2 is. The same record with nothing hidden is not flagged.
  Case truth = Base();
  truth.effects.body_damping = {true, Eigen::Vector3d(20.0, 0.0, 0.0), Eigen::Vector3d::Zero()};
  DynamicDiagnosisOptions o;
  o.modes = false;
  o.numerics = false;
  o.candidates = {"mass", "EA"};
  const DynamicDiagnosis d = DiagnoseDynamic(Base(), Measure(truth, 82), Sigma(), o);
  const Dominance& m = d.dominance;
  INFO("error " << d.error << ", best after " << m.best_error_after << ", forced " << m.forced_fraction
                << ", top channel " << (m.channels.empty() ? "" : m.channels[0].first));
  CHECK(m.far_above_noise);
  CHECK(m.best_error_after > 3.0);
  CHECK(m.best_error_after <= d.error);
  REQUIRE(m.channels.size() == kChannels.size());
  double sum = 0.0;
  for (size_t k = 0; k < m.channels.size(); ++k) {
    sum += m.channels[k].second;
    if (k > 0) CHECK(m.channels[k].second <= m.channels[k - 1].second);
  }
  CHECK(sum == Approx(1.0).epsilon(1e-9));
  CHECK(m.forced_fraction + m.free_fraction == Approx(1.0));
  // The damping acts along x: x or the tensions carry the misfit, not y.
  CHECK(m.channels[0].first != "y");
  CHECK(m.band.fraction > 0.0);
  const DynamicTable record = Measure(truth, 82);
  const std::string text =
      MakeDynamicReport(Base(), record, d, CompareInputs{"case", "record", {}, false}).text;
  CHECK_THAT(text, Catch::Matchers::Contains("far above the noise for every candidate"));
  CHECK_THAT(text, Catch::Matchers::Contains("by the share of the misfit they explain"));

  const DynamicDiagnosis null = DiagnoseDynamic(Base(), Measure(Base(), 83), Sigma(), o);
  CHECK_FALSE(null.dominance.far_above_noise);
  CHECK(null.dominance.best_error_after < 1.5);
}

TEST_CASE("dynamic windows: a record at constant lengths is one free window", "[compare]") {
  // The drive holds the lengths (the table's first row for the whole record) and the mass swings
  // after a push: free vibration throughout, with a free error, also when the length table
  // carries an encoder's jitter of +-1 resolution step (1e-5 m) and rounding.
  Case c = Base();
  const Eigen::RowVectorXd L0 = c.drive.lengths.L.row(0);
  c.drive.lengths.t = Eigen::VectorXd::LinSpaced(501, 0.0, 5.0);
  for (const bool jitter : {false, true}) {
    DYNAMIC_SECTION((jitter ? "jittering lengths" : "exactly constant lengths")) {
      c.drive.lengths.L = L0.replicate(501, 1);
      if (jitter) {
        std::mt19937 rng(5);
        std::uniform_int_distribution<int> step(-1, 1);
        for (Eigen::Index i = 0; i < c.drive.lengths.L.rows(); ++i)
          for (Eigen::Index j = 0; j < c.drive.lengths.L.cols(); ++j)
            c.drive.lengths.L(i, j) += 1e-5 * step(rng) + 1e-15 * static_cast<double>(i % 3);
      }
      c.initial_state.velocity << 0.05, -0.02, 0.0, 0.0, 0.0, 0.0;
      DynamicDiagnosisOptions o;
      o.modes = false;
      o.candidates = {"cable_damping"};
      const DynamicDiagnosis d = DiagnoseDynamic(c, Measure(c, 91), Sigma(), o);
      REQUIRE(d.windows.size() == 1);
      CHECK(d.windows[0].name == "free");
      CHECK(d.windows[0].t0 == 0.0);
      CHECK(d.windows[0].t1 == Approx(5.0));
      CHECK(std::isfinite(d.windows[0].error));
      for (const ChannelDiagnostics& ch : d.channel) {
        CHECK(std::isfinite(ch.free_nrms));
        CHECK(std::isnan(ch.forced_nrms));
      }
    }
  }
}

TEST_CASE("dynamic windows: the drive's moves are forced, its holds free", "[compare]") {
  // point4's table rests until 0.3 s, then moves the cables in strokes with holds between them
  // (all lengths constant) and holds from about 2 s: every sample of the table farther than
  // 0.06 s (the 0.05 s window and a sample) from a window boundary is in a forced window exactly
  // when some length changes next to it.
  const DynamicDiagnosis d = [] {
    DynamicDiagnosisOptions o;
    o.modes = false;
    o.candidates = {"cable_damping"};
    return DiagnoseDynamic(Base(), Measure(Base(), 92), Sigma(), o);
  }();
  for (const WindowError& w : d.windows) UNSCOPED_INFO(w.name << " " << w.t0 << " .. " << w.t1);
  REQUIRE(d.windows.size() >= 3);
  CHECK(d.windows.front().name == "free");
  CHECK(d.windows.back().name == "free");
  CHECK(d.windows.back().seconds > 2.5);
  for (size_t k = 1; k < d.windows.size(); ++k) CHECK(d.windows[k].name != d.windows[k - 1].name);
  const Eigen::MatrixXd& L = Base().drive.lengths.L;
  const Eigen::VectorXd& tl = Base().drive.lengths.t;
  int checked = 0;
  for (Eigen::Index i = 1; i + 1 < L.rows(); ++i) {
    const bool moves = (L.row(i + 1) - L.row(i)).cwiseAbs().maxCoeff() > 0.0 ||
                       (L.row(i) - L.row(i - 1)).cwiseAbs().maxCoeff() > 0.0;
    for (const WindowError& w : d.windows) {
      if (tl(i) < w.t0 + 0.06 || tl(i) > w.t1 - 0.06) continue;
      INFO("t = " << tl(i) << " in a " << w.name << " window, the table " << (moves ? "moves" : "holds"));
      CHECK((w.name == "forced") == moves);
      ++checked;
    }
  }
  CHECK(checked > 150);
}

TEST_CASE("modal analysis: hanging mass axial frequency and Kelvin-Voigt damping ratio", "[compare]") {
  // Fixed top, mass M at the bottom: (w L / c) tan(w L / c) = rho L / M, c = sqrt(EA / rho).
  const double EA = 1e5, rho = 1.0, L = 10.0, M = 20.0, g = 9.8, damping = 50.0;
  Case c;
  c.gravity = {0, 0, -g};
  c.end_effector.type = EndEffectorType::kPointMass;
  c.end_effector.mass = M;
  c.end_effector.pose << 0, 0, -L * 1.003, 0, 0, 0;
  CableType ty;
  ty.name = "t";
  ty.EA = EA;
  ty.rho = rho;
  c.cable_types.push_back(ty);
  Cable cb;
  cb.name = "c1";
  cb.anchor_W = {0, 0, 0};
  cb.length = L;
  cb.nodes = 41;
  c.cables.push_back(cb);
  c.discretization.nodes = 41;
  c.effects.cable.cable_damping = {true, damping};
  const double cw = std::sqrt(EA / rho), ratio = rho * L / M;
  double x = 0.5;
  for (int it = 0; it < 100; ++it)
    x -= (x * std::tan(x) - ratio) / (std::tan(x) + x / std::pow(std::cos(x), 2));
  const double f_exact = x * cw / L / (2.0 * M_PI);
  const ModalAnalysis m = CalcModes(c);
  INFO(m.message);
  REQUIRE(m.ok);
  // The axial mode: the body mode whose shape is along z.
  const Mode* axial = nullptr;
  for (const Mode& md : m.modes)
    if (!axial && md.body_fraction > 0.3 && std::abs(md.body_shape(2)) > 0.99) axial = &md;
  REQUIRE(axial != nullptr);
  INFO("axial " << axial->natural_frequency << " Hz vs " << f_exact << ", zeta " << axial->damping_ratio);
  CHECK(std::abs(axial->natural_frequency / f_exact - 1.0) < 0.01);
  // Kelvin-Voigt on the strain rate: zeta = c w / (2 EA) for the (nearly rigid-rod) mode.
  const double zeta = damping * 2.0 * M_PI * f_exact / (2.0 * EA);
  CHECK(std::abs(axial->damping_ratio / zeta - 1.0) < 0.1);
}

TEST_CASE("dynamic tables: bad columns and times are named", "[compare]") {
  CHECK_THROWS_WITH(ReadDynamicTable(Data("compare/point4_lengths.csv"), Base()),
                    Catch::Matchers::Contains("at least one measured column"));
}

TEST_CASE("outliers: a smooth noisy record loses no cell, isolated bad cells are found at their line",
          "[compare]") {
  // 20 s at 100 Hz of FAST-50m-like tensions: 172 N at 7.8 Hz and 95 N at 2.2 Hz on 6 kN, 3 N of
  // noise, and a pose-like channel of 5 mm at 0.4 Hz with 0.3 mm of noise.
  DynamicTable t;
  t.path = "m.csv";
  t.channels = {"x", "T1", "T2"};
  const Eigen::Index K = 2001;
  t.t = Eigen::VectorXd::LinSpaced(K, 0.0, 20.0);
  t.values.resize(K, 3);
  std::mt19937 rng(5);
  std::normal_distribution<double> n(0.0, 1.0);
  const double pi = 3.141592653589793;
  for (Eigen::Index i = 0; i < K; ++i) {
    const double s = t.t(i);
    t.values(i, 0) = 5e-3 * std::sin(2 * pi * 0.4 * s) + 3e-4 * n(rng);
    t.values(i, 1) = 6000 + 172 * std::sin(2 * pi * 7.8 * s) + 95 * std::sin(2 * pi * 2.2 * s) + 3 * n(rng);
    t.values(i, 2) = 6000 + 172 * std::cos(2 * pi * 7.8 * s + 1) + 3 * n(rng);
  }
  t.values(700, 2) = NAN;  // a missing cell is not an outlier and does not hide its neighbours'
  DynamicTable clean = t;
  const Eigen::VectorXd sigma = DynamicNoise(t, {});
  CHECK(ExcludeOutliers(clean, sigma).empty());

  DynamicTable bad = t;
  bad.values(1234, 1) += 100.0;  // 33 noise levels: a load-cell glitch
  bad.values(702, 2) = 1e160;    // a corrupted cell next to the missing one
  bad.values(0, 0) = 1e308;      // the first row, only one-sided neighbours
  bad.values(K - 1, 1) = -5000;  // the last row
  const Eigen::VectorXd sigma_bad = DynamicNoise(bad, {});
  for (Eigen::Index k = 0; k < 3; ++k) CHECK(std::abs(sigma_bad(k) / sigma(k) - 1.0) < 0.02);
  const std::vector<OutlierCell> out = ExcludeOutliers(bad, sigma_bad);
  REQUIRE(out.size() == 4);
  std::vector<std::pair<int, std::string>> found;
  for (const OutlierCell& o : out) found.emplace_back(o.line, o.channel);
  std::sort(found.begin(), found.end());
  const std::vector<std::pair<int, std::string>> expected = {
      {2, "x"}, {704, "T2"}, {1236, "T1"}, {static_cast<int>(K) + 1, "T1"}};
  for (const auto& [line, col] : found) UNSCOPED_INFO("outlier at line " << line << " " << col);
  CHECK(found == expected);
  for (const OutlierCell& o : out) CHECK(o.score > 10.0);
  CHECK(std::isnan(bad.values(1234, 1)));
  CHECK(std::isnan(bad.values(0, 0)));
  // Everything else is untouched.
  int changed = 0;
  for (Eigen::Index i = 0; i < K; ++i)
    for (Eigen::Index k = 0; k < 3; ++k)
      changed += std::isfinite(t.values(i, k)) && !(bad.values(i, k) == t.values(i, k));
  CHECK(changed == 4);

  // Many bad cells are not outliers but a channel unlike the model's kind of signal.
  DynamicTable many = t;
  for (Eigen::Index i = 10; i < K; i += 80) many.values(i, 1) += 100.0;  // 25 cells, limit 20
  try {
    ExcludeOutliers(many, sigma);
    FAIL("25 bad cells of 2001 were accepted as outliers");
  } catch (const Error& e) {
    CHECK_THAT(e.what(), Catch::Matchers::Contains("m.csv:1: key 'T1'"));
    CHECK_THAT(e.what(), Catch::Matchers::Contains("at most 20 isolated outliers"));
  }
}

TEST_CASE("release-only: outliers: one corrupted cell changes no verdict", "[compare]") {
  // The null record and a hidden cable damping record, each with one cell corrupted: a 100 N
  // spike on a tension of about 30 N (2000 noise levels) and a 1e160 in another run.
  Case damped = Base();
  damped.effects.cable.cable_damping = {true, 0.07};
  for (const bool hidden : {false, true}) {
    INFO((hidden ? "hidden cable_damping" : "null record"));
    const DynamicTable clean = Measure(hidden ? damped : Base(), 31);
    for (const double bad : {100.0, 1e160}) {
      INFO("corrupted by " << bad);
      DynamicTable t = clean;
      t.values(t.values.rows() / 2, 3) += bad;
      const std::vector<OutlierCell> out = ExcludeOutliers(t, DynamicNoise(t, {}));
      REQUIRE(out.size() == 1);
      CHECK(out[0].line == static_cast<int>(t.values.rows() / 2) + 2);
      CHECK(out[0].channel == "T1");
      const DynamicDiagnosis d = Run(t);
      CHECK(d.verdict == (hidden ? "cable_damping" : "none"));
      if (hidden) {
        REQUIRE_FALSE(d.ranking.empty());
        CHECK(std::abs(d.ranking[0].value - 0.07) < 3.0 * d.ranking[0].stderr_);
      }
    }
  }
  // Kept in, the 1e160 cell gives no verdict but an error naming why.
  DynamicTable t = Measure(Base(), 31);
  t.values(t.values.rows() / 2, 3) += 1e160;
  CHECK_THROWS_WITH(Run(t), Catch::Matchers::Contains("finite sum of squares"));
}

namespace {
Case Lumped(int nodes) {
  Case c = Base();
  c.discretization.scheme = Scheme::kLumped;
  c.discretization.nodes = nodes;
  for (Cable& cb : c.cables) cb.nodes = nodes;
  return c;
}
}  // namespace

// Excluded from the sanitizer run (its name starts with "release-only:"): two runs at 33 and 65 nodes.
TEST_CASE("release-only: the lumped 33-node generator of the numerics test is converged", "[compare]") {
  const Case fine = Lumped(33), finer = Lumped(65);
  const Trajectory a = Simulate(fine, SimulationSettingsFromCase(fine));
  const Trajectory b = Simulate(finer, SimulationSettingsFromCase(finer));
  REQUIRE(a.outcome.ok());
  REQUIRE(b.outcome.ok());
  const Eigen::VectorXd tt =
      Eigen::Map<const Eigen::VectorXd>(a.t.data(), static_cast<Eigen::Index>(a.t.size()));
  const Eigen::MatrixXd ra = SensorReadings(fine, a, tt, kChannels),
                        rb = SensorReadings(finer, b, tt, kChannels);
  for (Eigen::Index k = 0; k < ra.cols(); ++k) {
    const double rms =
        std::sqrt((ra.col(k) - rb.col(k)).squaredNorm() / static_cast<double>(ra.rows())) / Sigma()(k);
    INFO(kChannels[static_cast<size_t>(k)] << ": 33 vs 65 nodes " << rms << " noise units RMS");
    CHECK(rms < 1.0);
  }
}

TEST_CASE("release-only: numerics: a record of a converged model is no effect for a coarse one",
          "[compare]") {
  // The rig simulated by cdpm's other scheme (lumped) at 33 nodes per cable, diagnosed with the
  // case's own du2012 at 5 nodes. The generator is converged well below what is tested: at 65
  // nodes its readings move by at most 0.6 noise units RMS (the tensions; checked below), the
  // 5-node model by tens (the test above).

  const Case fine = Lumped(33);
  const DynamicTable t = Measure(fine, 41);
  DynamicDiagnosisOptions o;
  o.modes = false;
  const DynamicDiagnosis d = DiagnoseDynamic(Base(), t, Sigma(), o);
  INFO("verdict " << d.verdict << ", error " << d.error << ", numerics " << d.numerics.rms << " RMS, worst "
                  << d.numerics.worst << " (" << d.numerics.worst_channel << "), suggested nodes "
                  << d.numerics.suggested_nodes);
  REQUIRE(d.numerics.ok);
  CHECK(d.numerics.nodes == 5);
  CHECK(d.numerics.refined_nodes == 9);
  CHECK(d.numerics.worst > 10.0);  // the 5-node model moves by tens of noise units on refinement
  CHECK(d.numerics.suggested_nodes > 9);
  CHECK(d.verdict == "none");
  CHECK(d.numerics_limited);
  CHECK(d.steps.empty());
  REQUIRE_FALSE(d.ranking.empty());
  CHECK(d.ranking[0].name == "discretisation");
  // Second order: the 5-node model's error is ~4/3 of its change on halving the elements.
  CHECK(d.ranking[0].value > 1.1);
  CHECK(d.ranking[0].value < 1.8);
  // Without the estimate the same record names an effect that is not there (issue 12's first row).
  o.numerics = false;
  const DynamicDiagnosis blind = DiagnoseDynamic(Base(), t, Sigma(), o);
  CHECK(blind.verdict != "none");
  CHECK_FALSE(blind.numerics_limited);

  // A real effect well above the numerical error is still named: mass +5 % in the same generator.
  Case heavy = fine;
  heavy.end_effector.mass *= 1.05;
  o.numerics = true;
  const DynamicDiagnosis dm = DiagnoseDynamic(Base(), Measure(heavy, 42), Sigma(), o);
  REQUIRE_FALSE(dm.ranking.empty());
  INFO("mass record: verdict " << dm.verdict << ", " << dm.ranking[0].name << " " << dm.ranking[0].value);
  CHECK(dm.verdict == "mass");
  CHECK_FALSE(dm.numerics_limited);
  // Fitted by the 5-node model, whose own error biases it (+5.9 %): within 25 % of the truth.
  CHECK(std::abs(dm.ranking[0].value / 0.05 - 1.0) < 0.25);
}

TEST_CASE("release-only: --auto-nodes refines a coarse case until its own error is below the noise",
          "[compare]") {
  // The numerics test's record (lumped, 33 nodes, converged to 0.6 noise units), diagnosed with the
  // same scheme at 5 nodes (tens of noise units of its own error). With auto_nodes the diagnosis
  // first refines the case to the suggested resolution and estimates again; the baseline error
  // then falls to what the record holds. (du2012 converges more slowly than the second order the
  // suggestion assumes: at 41 nodes it is still 1.4 noise units from its refinement.)
  const DynamicTable t = Measure(Lumped(33), 41);
  DynamicDiagnosisOptions o;
  o.modes = false;
  o.candidates = {"mass", "EA"};
  const DynamicDiagnosis coarse = DiagnoseDynamic(Lumped(5), t, Sigma(), o);
  o.auto_nodes = 29;
  const DynamicDiagnosis d = DiagnoseDynamic(Lumped(5), t, Sigma(), o);
  INFO("coarse: error " << coarse.error << ", numerics worst " << coarse.numerics.worst << ", suggested "
                        << coarse.numerics.suggested_nodes);
  INFO("auto: " << d.numerics.auto_from << " -> " << d.numerics.nodes << " nodes (" << d.numerics.auto_stop
                << "), error " << d.error << ", numerics worst " << d.numerics.worst << ", verdict "
                << d.verdict);
  REQUIRE(d.numerics.ok);
  CHECK(d.numerics.auto_from == 5);
  CHECK(d.numerics.nodes >= std::min(29, coarse.numerics.suggested_nodes));
  CHECK(d.numerics.worst < 1.0);  // at 5 nodes: 34
  CHECK(d.error < 0.2 * coarse.error);
  CHECK(d.error < 1.5);
  CHECK(d.verdict == "none");
  // The cap holds: never more nodes than asked for.
  o.auto_nodes = 9;
  const DynamicDiagnosis capped = DiagnoseDynamic(Lumped(5), t, Sigma(), o);
  CHECK(capped.numerics.nodes == 9);
  CHECK(capped.numerics.auto_stop.find("node cap") != std::string::npos);
}

TEST_CASE("release-only: dynamic diagnosis finds hidden cable losses: string damping and pulley friction",
          "[compare]") {
  // Each loss hidden in the record (string damping at 0.43 of its candidate's upper bound, a
  // Coulomb friction of 0.8 N at every pulley, 8 % of its bound), the diagnosis run on the case
  // without it among the damping candidates (the other losses are its confounders).
  struct Hidden {
    std::string name, parameter;
    double value;
  };
  const Hidden hidden[] = {{"string_damping", "coefficient", 0.12}, {"pulley_friction", "coulomb", 0.8}};
  const Hidden& h = hidden[GENERATE(0, 1)];
  INFO(h.name << "." << h.parameter << " = " << h.value);
  Case truth = Base();
  SetEffectValue(truth, *FindEffect(h.name), h.parameter, h.value);
  DynamicDiagnosisOptions o;
  o.modes = false;
  o.candidates = {"string_damping", "pulley_friction", "cable_damping", "body_damping"};
  const DynamicDiagnosis d = DiagnoseDynamic(Base(), Measure(truth, 97), Sigma(), o);
  REQUIRE_FALSE(d.ranking.empty());
  for (size_t k = 0; k < std::min<size_t>(4, d.ranking.size()); ++k) {
    const CandidateFit& f = d.ranking[k];
    UNSCOPED_INFO(f.name << "." << f.parameter << ": " << f.value << " +- " << f.stderr_ << ", dchi2 "
                         << f.delta_chi2 << ", error after " << f.error_after << ", conf " << f.confounding
                         << " (" << f.confounded_with << ")");
  }
  UNSCOPED_INFO("verdict " << d.verdict << ", error " << d.error << ", " << d.model_evaluations << " runs");
  const CandidateFit& f = d.ranking[0];
  CHECK(d.verdict == h.name);
  CHECK(f.parameter == h.parameter);
  CHECK(std::abs(f.value - h.value) < 3.0 * f.stderr_);
  CHECK(std::abs(f.value / h.value - 1.0) < 0.1);
  CHECK(f.error_after <= 1.2);
}

// Excluded from the sanitizer run (its name starts with "release-only:"): two diagnoses of ~250
// and ~90 runs. Issue 12 section 1: a large effect makes chi^2 far from quadratic over the range.
TEST_CASE("release-only: a 30 % EA loss is found by the global refit, not by the local one", "[compare]") {
  // The rig with EA -30 %, simulated by the other scheme (lumped, 33 nodes per cable: converged,
  // see the test above), diagnosed with the case's du2012 at 5 nodes and its EA. At the case's EA
  // the linear screen ranks EA far below the damping candidates (its score is ~1e-3 of theirs),
  // so the local diagnosis never refits it and ends at a damping bound (no verdict); EA is a
  // structural correction, refitted globally whatever its score.
  Case truth = Lumped(33);
  for (CableType& t : truth.cable_types) t.EA *= 0.7;
  const DynamicTable t = Measure(truth, 61);
  DynamicDiagnosisOptions o;
  o.modes = false;
  const DynamicDiagnosis g = DiagnoseDynamic(Base(), t, Sigma(), o);
  o.global_grid = 0;
  const DynamicDiagnosis l = DiagnoseDynamic(Base(), t, Sigma(), o);
  REQUIRE_FALSE(g.ranking.empty());
  REQUIRE_FALSE(l.ranking.empty());
  const CandidateFit* ea = Find(g, "EA", "relative_change");
  const CandidateFit* ea_local = Find(l, "EA", "relative_change");
  REQUIRE(ea != nullptr);
  REQUIRE(ea_local != nullptr);
  INFO("global: verdict " << g.verdict << ", " << g.ranking[0].name << " " << g.ranking[0].value << ", error "
                          << g.error << " -> " << g.ranking[0].error_after << ", " << g.model_evaluations
                          << " runs; local: verdict " << l.verdict << ", " << l.ranking[0].name << " "
                          << l.ranking[0].value << ", EA " << ea_local->value << " (refitted "
                          << ea_local->refitted << "), " << l.model_evaluations << " runs");
  CHECK(g.verdict == "EA");
  CHECK(g.ranking[0].name == "EA");
  CHECK(ea->global);
  CHECK(ea->significant);
  CHECK(std::abs(ea->value / -0.3 - 1.0) < 0.1);
  // The local diagnosis misses it.
  CHECK(l.verdict != "EA");
  CHECK_FALSE(ea_local->refitted);
  CHECK(std::abs(ea_local->value / -0.3 - 1.0) > 0.1);
}

// The shared diagnosis (cdpm/compare/diagnosis.hpp) on a linear model with known answers: the
// "model" reads two numbers off the case (the end-effector pose's x and y) and predicts
// x * s1 + y * s2 for fixed signatures s1, s2 over N cells; the measurement is built from them
// with unit Gaussian noise. The global refit is tested on a nonlinear one, a sine whose
// frequency is the candidate (chi^2 multimodal in it). No simulation: each property is exact
// and the tests take milliseconds.
#include <cmath>
#include <map>
#include <random>
#include <set>
#include <string>
#include <vector>

#include <catch2/catch.hpp>

#include "cdpm/compare/diagnosis.hpp"
#include "cdpm/io/case_reader.hpp"

using namespace cdpm;

namespace {

constexpr int kN = 2000;

Eigen::VectorXd Signature(double f, double phase) {
  Eigen::VectorXd s(kN);
  for (int i = 0; i < kN; ++i) s(i) = 0.2 * std::sin(f * i + phase);
  return s;
}

struct Linear {
  Eigen::VectorXd s1 = Signature(0.013, 0.0), s2 = Signature(0.031, 1.0), y;
  Linear(const Eigen::VectorXd& truth, unsigned seed) {
    std::mt19937 rng(seed);
    std::normal_distribution<double> n(0.0, 1.0);
    y = truth;
    for (int i = 0; i < kN; ++i) y(i) += n(rng);
  }
  ResidualFunction Residuals() const {
    return [this](const Case& c) {
      ResidualSet rs;
      rs.r = y - c.end_effector.pose(0) * s1 - c.end_effector.pose(1) * s2;
      return rs;
    };
  }
  static std::vector<Candidate> Candidates(double hi) {
    return {
        MakeCandidate("a", "p", 0.0, hi, false, 0.0, [](Case& c, double v) { c.end_effector.pose(0) = v; }),
        MakeCandidate("b", "q", 0.0, hi, false, 0.0, [](Case& c, double v) { c.end_effector.pose(1) = v; })};
  }
};

}  // namespace

TEST_CASE("diagnosis: a fit at the bound of its range is reported and is not the verdict", "[compare]") {
  const Linear m(Signature(0.013, 0.0) * 5.0, 1);  // the truth, 5, is outside [0, 1]
  DiagnosisOptions o;
  Diagnosis d = Diagnose(Case{}, Linear::Candidates(1.0), m.Residuals(), o);
  REQUIRE_FALSE(d.ranking.empty());
  CHECK(d.ranking[0].name == "a");
  CHECK(d.ranking[0].value == Approx(1.0));
  CHECK(d.ranking[0].at_bound);
  CHECK(d.ranking[0].significant);
  CHECK(d.verdict == "none");
  CHECK(d.bound_limited == "a.p");
  CHECK(d.steps.empty());
  // Within a range that holds it, the same record names it, fitted to its value.
  d = Diagnose(Case{}, Linear::Candidates(10.0), m.Residuals(), o);
  CHECK(d.verdict == "a");
  CHECK_FALSE(d.ranking[0].at_bound);
  CHECK(std::abs(d.ranking[0].value - 5.0) < 3.0 * d.ranking[0].stderr_);
  CHECK(d.bound_limited.empty());
}

TEST_CASE("diagnosis: a step is named only when it also predicts the held-out cells", "[compare]") {
  const Eigen::VectorXd s1 = Signature(0.013, 0.0);
  std::vector<char> held(kN, 0);
  for (int i = 1400; i < kN; ++i) held[static_cast<size_t>(i)] = 1;  // the last 30 %
  DiagnosisOptions o;
  o.holdout = held;
  // An effect present throughout: confirmed, the held-out error falls to the noise.
  {
    const Linear m(s1 * 2.0, 2);
    const Diagnosis d = Diagnose(Case{}, Linear::Candidates(10.0), m.Residuals(), o);
    INFO("held-out error " << d.holdout_error_before << " -> " << d.holdout_error_after);
    CHECK(d.verdict == "a");
    CHECK_FALSE(d.holdout_rejected);
    CHECK(d.holdout_cells == 600);
    CHECK(d.holdout_error_after < d.holdout_error_before);
    CHECK(d.holdout_error_after < 1.1);
  }
  // A misfit that looks like the effect in the first 70 % and its opposite later (not this
  // effect): significant on the whole record (fitted ~0.4 x 2), but refitted on the first part
  // it predicts the rest worse than the baseline does. No verdict.
  {
    Eigen::VectorXd truth = s1 * 2.0;
    truth.tail(600) *= -1.0;
    const Linear m(truth, 3);
    const Diagnosis d = Diagnose(Case{}, Linear::Candidates(10.0), m.Residuals(), o);
    INFO("held-out error " << d.holdout_error_before << " -> " << d.holdout_error_after);
    REQUIRE_FALSE(d.ranking.empty());
    CHECK(d.ranking[0].significant);
    CHECK(d.holdout_rejected);
    CHECK(d.holdout_error_after > d.holdout_error_before);
    CHECK(d.verdict == "none");
  }
}

TEST_CASE("diagnosis: a misfit that refinement explains names no effect", "[compare]") {
  // The model's change on refinement (numerical_signature) looks like candidate a's: the
  // residual, made of it, is not an effect.
  const Eigen::VectorXd s1 = Signature(0.013, 0.0), s2 = Signature(0.031, 1.0);
  const Eigen::VectorXd num = 0.9 * s1 + 0.3 * s2;
  const Linear m(num * 1.33, 4);
  DiagnosisOptions o;
  o.numerical_signature = num;
  const Diagnosis d = Diagnose(Case{}, Linear::Candidates(10.0), m.Residuals(), o);
  REQUIRE_FALSE(d.ranking.empty());
  CHECK(d.ranking[0].name == "discretisation");
  CHECK(std::abs(d.ranking[0].value - 1.33) < 3.0 * d.ranking[0].stderr_);
  CHECK(d.verdict == "none");
  CHECK(d.numerics_limited);
  CHECK(d.steps.empty());
  // Without it, the same residual is named a (partly explained).
  o.numerical_signature.resize(0);
  const Diagnosis blind = Diagnose(Case{}, Linear::Candidates(10.0), m.Residuals(), o);
  CHECK(blind.verdict == "a");
}

namespace {

// An offset a (1), a gain b on a signal with a mean (g = 1 + 0.3 sin), a third effect c
// (h = sin + cos 2x); measured: b = 1, c = -0.3 with unit noise.
struct OffsetGain {
  Eigen::VectorXd one = Eigen::VectorXd::Ones(kN), g = Eigen::VectorXd(kN), h = Eigen::VectorXd(kN), y;
  explicit OffsetGain(unsigned seed) {
    for (int i = 0; i < kN; ++i) {
      g(i) = 1.0 + 0.3 * std::sin(0.05 * i);
      h(i) = std::sin(0.05 * i) + std::cos(0.1 * i);
    }
    std::mt19937 rng(seed);
    std::normal_distribution<double> noise(0.0, 1.0);
    y = 1.0 * g - 0.3 * h;
    for (int i = 0; i < kN; ++i) y(i) += noise(rng);
  }
  ResidualFunction Residuals() const {
    return [this](const Case& c) {
      ResidualSet rs;
      rs.r = y - c.end_effector.pose(0) * one - c.end_effector.pose(1) * g - c.end_effector.pose(2) * h;
      return rs;
    };
  }
  static std::vector<Candidate> Candidates() {
    return {MakeCandidate("a", "offset", 0.0, 3.0, false, 0.0,
                          [](Case& c, double v) { c.end_effector.pose(0) = v; }),
            MakeCandidate("b", "gain", 0.0, 3.0, false, 0.0,
                          [](Case& c, double v) { c.end_effector.pose(1) = v; }),
            MakeCandidate("c", "amplitude", -1.0, 1.0, false, 0.0,
                          [](Case& c, double v) { c.end_effector.pose(2) = v; })};
  }
};

}  // namespace

TEST_CASE("diagnosis: stepwise swaps a step for a rival that fits better once the others are in",
          "[compare]") {
  // a is an offset, b a gain on a signal with a mean (1 + 0.3 sin), c a third effect. The truth
  // is b = 1 with c = -0.3, which cancels b's oscillating part: the record looks like an offset,
  // so forward selection takes a first (its score beats b's), then c. With both in, b fits
  // exactly where a leaves 0.15 (sin - cos) unexplained: the swap must put b in a's place.
  const OffsetGain m(7);
  const ResidualFunction residuals = m.Residuals();
  const std::vector<Candidate> cands = OffsetGain::Candidates();
  DiagnosisOptions o;
  o.stepwise = true;
  o.max_steps = 2;
  const Diagnosis d = Diagnose(Case{}, cands, residuals, o);
  REQUIRE(d.ranking.size() >= 2);
  CHECK(d.ranking[0].name == "a");  // the forward choice
  REQUIRE(d.steps.size() == 2);
  CHECK(d.steps[0].name == "b");
  CHECK(d.steps[0].replaced == "a.offset");
  CHECK(std::abs(d.steps[0].value - 1.0) < 3.0 * d.steps[0].stderr_);
  CHECK(d.steps[1].name == "c");
  CHECK(std::abs(d.steps[1].value + 0.3) < 3.0 * d.steps[1].stderr_);
  CHECK(d.steps[1].error == Approx(1.0).epsilon(0.05));  // at the noise
}

TEST_CASE("diagnosis: a step the later ones made redundant is dropped", "[compare]") {
  // The same three, unlimited steps: a, c, then b; jointly a goes to ~0 and is dropped.
  const OffsetGain m(8);
  const ResidualFunction residuals = m.Residuals();
  const std::vector<Candidate> cands = OffsetGain::Candidates();
  DiagnosisOptions o;
  o.stepwise = true;
  const Diagnosis d = Diagnose(Case{}, cands, residuals, o);
  REQUIRE(d.steps.size() == 2);
  for (const DiagnosisStep& s : d.steps) CHECK(s.name != "a");
  CHECK(d.fitted.end_effector.pose(0) == 0.0);
  CHECK(std::abs(d.fitted.end_effector.pose(1) - 1.0) < 0.05);
  CHECK(std::abs(d.fitted.end_effector.pose(2) + 0.3) < 0.05);
}

namespace {

// Two rivals a (signature u + w) and b (u - w), and a third effect c (w + v); u, v, w orthogonal,
// |w|^2 = 0.1 |u|^2 (cos^2(a, b) = 0.67). The record is b = 1, c = 1: y = u + v, which has no w,
// so a and b are tied on the first ranking (the noise is made orthogonal to w too: the tie is
// exact whatever the seed). Only with c in do they differ: {b, c} fits exactly, {a, c} leaves
// about 2w (chi^2 ~ 4 |w|^2 = 144). `same`: b's signature is a's (they can never be told apart).
struct Rivals {
  Eigen::VectorXd u, v, w, y;
  bool same = false;
  Rivals(unsigned seed, bool same_signature) : same(same_signature) {
    u = Signature(0.013, 0.0) * 3.0;
    v = Signature(0.031, 1.0) * 2.0;
    w = Signature(0.047, 0.5);
    for (const Eigen::VectorXd* e : {&u, &v}) w -= (w.dot(*e) / e->squaredNorm()) * *e;
    w *= std::sqrt(0.1 * u.squaredNorm()) / w.norm();
    std::mt19937 rng(seed);
    std::normal_distribution<double> n(0.0, 1.0);
    Eigen::VectorXd noise(kN);
    for (int i = 0; i < kN; ++i) noise(i) = n(rng);
    noise -= (noise.dot(w) / w.squaredNorm()) * w;
    y = (same ? Sa() : Sb()) + (w + v) + noise;
  }
  Eigen::VectorXd Sa() const { return u + w; }
  Eigen::VectorXd Sb() const { return same ? Sa() : Eigen::VectorXd(u - w); }
  ResidualFunction Residuals() const {
    return [this](const Case& c) {
      ResidualSet rs;
      rs.r = y - c.end_effector.pose(0) * Sa() - c.end_effector.pose(1) * Sb() -
             c.end_effector.pose(2) * (w + v);
      return rs;
    };
  }
  static std::vector<Candidate> Candidates() {
    return {
        MakeCandidate("a", "p", -3.0, 3.0, false, 0.0, [](Case& c, double x) { c.end_effector.pose(0) = x; }),
        MakeCandidate("b", "q", -3.0, 3.0, false, 0.0, [](Case& c, double x) { c.end_effector.pose(1) = x; }),
        MakeCandidate("c", "r", -3.0, 3.0, false, 0.0,
                      [](Case& c, double x) { c.end_effector.pose(2) = x; })};
  }
};

}  // namespace

TEST_CASE("diagnosis: stepwise goes on after an ambiguous step and lets the later steps decide it",
          "[compare]") {
  for (unsigned seed : {11u, 12u, 13u}) {
    INFO("seed " << seed);
    const Rivals m(seed, false);
    DiagnosisOptions o;
    const Diagnosis first = Diagnose(Case{}, Rivals::Candidates(), m.Residuals(), o);
    // Without stepwise: the tie is all the record shows.
    REQUIRE(first.verdict == "ambiguous");
    CHECK(first.steps.empty());
    o.stepwise = true;
    const Diagnosis d = Diagnose(Case{}, Rivals::Candidates(), m.Residuals(), o);
    // Forward: a (or b), c, then the other of a and b; a is then redundant and dropped, and b
    // (what the tie was about) is the verdict, decided: {a, c} leaves ~144 more chi^2.
    REQUIRE(d.steps.size() == 2);
    CHECK(d.verdict == "b");
    CHECK(d.alternatives.empty());
    std::map<std::string, const DiagnosisStep*> by;
    for (const DiagnosisStep& s : d.steps) by[s.name] = &s;
    REQUIRE(by.count("b"));
    REQUIRE(by.count("c"));
    CHECK(by["b"]->alternatives.empty());
    CHECK(by["b"]->removal_delta_chi2 > by["c"]->removal_delta_chi2);
    CHECK(std::abs(by["b"]->value - 1.0) < 3.0 * by["b"]->stderr_);
    CHECK(std::abs(by["c"]->value - 1.0) < 3.0 * by["c"]->stderr_);
    CHECK(d.steps.back().error == Approx(1.0).epsilon(0.05));
    CHECK(d.fitted.end_effector.pose(0) == 0.0);  // a is not in the fitted case
  }
}

TEST_CASE("diagnosis: stepwise names the rivals the data cannot tell apart and still adds the rest",
          "[compare]") {
  const Rivals m(14, true);  // a and b have the same signature
  DiagnosisOptions o;
  o.stepwise = true;
  const Diagnosis d = Diagnose(Case{}, Rivals::Candidates(), m.Residuals(), o);
  REQUIRE(d.steps.size() == 2);
  CHECK(d.verdict == "ambiguous");
  CHECK(std::set<std::string>(d.alternatives.begin(), d.alternatives.end()) ==
        std::set<std::string>{"a", "b"});
  const DiagnosisStep& s = d.steps[0];
  CHECK((s.name == "a" || s.name == "b"));
  REQUIRE(s.alternatives.size() == 1);
  const StepAlternative& alt = s.alternatives[0];
  CHECK(alt.name == (s.name == "a" ? "b" : "a"));
  // Both at the truth (1), with the same error: nothing in the record prefers one.
  CHECK(std::abs(s.value - 1.0) < 3.0 * s.stderr_);
  CHECK(std::abs(alt.value - 1.0) < 3.0 * alt.stderr_);
  CHECK(alt.error == Approx(d.steps.back().error).epsilon(1e-6));
  CHECK(d.steps[1].name == "c");
  CHECK(std::abs(d.steps[1].value - 1.0) < 3.0 * d.steps[1].stderr_);
  CHECK(d.steps[1].error == Approx(1.0).epsilon(0.05));
}

TEST_CASE("diagnosis: significance counts the residuals' autocorrelation (effective sample size)",
          "[compare]") {
  // Nothing is missing, but the residual is AR(1) noise (rho 0.95, unit variance): its scatter
  // along a slow signature is S(omega) = (1 - rho^2) / (1 - 2 rho cos omega + rho^2) = 38.6 times
  // white noise's. Judged as 2000 independent cells a slow candidate is "significant" in most
  // records; judged with the series' autocovariance in about 5 % (Bonferroni over both).
  const double rho = 0.95;
  auto slow = [](double w, double phase) {
    Eigen::VectorXd s(kN);
    for (int i = 0; i < kN; ++i) s(i) = 0.2 * std::sin(w * i + phase);
    return s;
  };
  const Eigen::VectorXd s1 = slow(0.005, 0.3), s2 = slow(0.008, 1.1);
  int named_white = 0, named_series = 0;
  double inflation_sum = 0.0;
  int inflation_n = 0;
  for (unsigned seed = 1; seed <= 20; ++seed) {
    std::mt19937 rng(seed);
    std::normal_distribution<double> n(0.0, 1.0);
    Eigen::VectorXd y(kN);
    y(0) = n(rng);
    for (int i = 1; i < kN; ++i) y(i) = rho * y(i - 1) + std::sqrt(1.0 - rho * rho) * n(rng);
    const ResidualFunction residuals = [&](const Case& c) {
      ResidualSet rs;
      rs.r = y - c.end_effector.pose(0) * s1 - c.end_effector.pose(1) * s2;
      return rs;
    };
    const std::vector<Candidate> cands = {
        MakeCandidate("a", "p", -50.0, 50.0, false, 0.0,
                      [](Case& c, double v) { c.end_effector.pose(0) = v; }),
        MakeCandidate("b", "q", -50.0, 50.0, false, 0.0,
                      [](Case& c, double v) { c.end_effector.pose(1) = v; })};
    DiagnosisOptions o;
    const Diagnosis white = Diagnose(Case{}, cands, residuals, o);
    named_white += white.verdict != "none";
    o.series.assign(kN, 0);
    const Diagnosis series = Diagnose(Case{}, cands, residuals, o);
    named_series += series.verdict != "none";
    for (const CandidateFit& f : series.ranking) {
      if (f.inflation > 1.0) {
        inflation_sum += f.inflation;
        ++inflation_n;
      }
    }
  }
  INFO("named as white: " << named_white << " of 20, with the series: " << named_series << ", mean inflation "
                          << inflation_sum / std::max(1, inflation_n) << " over " << inflation_n);
  CHECK(named_white >= 10);
  CHECK(named_series <= 3);
  REQUIRE(inflation_n > 5);
  CHECK(inflation_sum / inflation_n > 20.0);
  CHECK(inflation_sum / inflation_n < 60.0);
}

TEST_CASE("diagnosis: white residuals are not inflated", "[compare]") {
  const Linear m(Signature(0.013, 0.0) * 0.5, 3);  // a detectable a = 0.5 in unit white noise
  DiagnosisOptions o;
  o.series.assign(kN, 0);
  const Diagnosis d = Diagnose(Case{}, Linear::Candidates(1.0), m.Residuals(), o);
  REQUIRE_FALSE(d.ranking.empty());
  CHECK(d.verdict == "a");
  CHECK(d.ranking[0].inflation < 1.3);
}

namespace {

// A frequency shift: y(t) = sin(2 pi f (1 + x) t) over 4 cycles (N samples of [0, 1) s, f = 4
// Hz), measured at x = 0.3 with noise 0.3; the candidate's range [-0.5, 0.5] holds the truth,
// the base value is 0. chi^2(x) has a minimum every ~1 / (f T) = 0.25 in x: at the base value
// the model is 1.2 cycles out of phase, the slope is nearly orthogonal to the residual (score
// ~0), and Gauss-Newton from 0 stays in the local minimum next to it.
constexpr int kFreqN = 400;
constexpr double kFreq = 4.0, kFreqSigma = 0.3, kFreqTruth = 0.3;

Eigen::VectorXd Sine(double x) {
  Eigen::VectorXd v(kFreqN);
  for (int i = 0; i < kFreqN; ++i) v(i) = std::sin(2.0 * M_PI * kFreq * (1.0 + x) * i / kFreqN);
  return v;
}

struct FrequencyShift {
  Eigen::VectorXd y;
  explicit FrequencyShift(unsigned seed) : y(Sine(kFreqTruth)) {
    std::mt19937 rng(seed);
    std::normal_distribution<double> n(0.0, kFreqSigma);
    for (int i = 0; i < kFreqN; ++i) y(i) += n(rng);
  }
  // Candidate "f": the shift x (pose x); "amp": an amplitude error b, y = (1 + b) sin(..) (pose y).
  ResidualFunction Residuals() const {
    return [this](const Case& c) {
      ResidualSet rs;
      rs.r = (y - (1.0 + c.end_effector.pose(1)) * Sine(c.end_effector.pose(0))) / kFreqSigma;
      return rs;
    };
  }
  static Candidate Shift(bool global) {
    Candidate cd =
        MakeCandidate("f", "x", -0.5, 0.5, true, 0.0, [](Case& c, double v) { c.end_effector.pose(0) = v; });
    cd.global = global;
    return cd;
  }
  static Candidate Amplitude() {
    return MakeCandidate("amp", "b", -2.0, 2.0, true, 0.0,
                         [](Case& c, double v) { c.end_effector.pose(1) = v; });
  }
};

const CandidateFit* FindFit(const Diagnosis& d, const std::string& name) {
  for (const CandidateFit& f : d.ranking)
    if (f.name == name) return &f;
  return nullptr;
}

}  // namespace

TEST_CASE("diagnosis: a global candidate is found where the local fit stops in a wrong minimum",
          "[compare]") {
  for (unsigned seed : {21u, 22u, 23u}) {
    const FrequencyShift m(seed);
    DiagnosisOptions o;  // grid = 0: the expensive-model path
    o.global_grid = 6;
    const Diagnosis g = Diagnose(Case{}, {FrequencyShift::Shift(true)}, m.Residuals(), o);
    const Diagnosis l = Diagnose(Case{}, {FrequencyShift::Shift(false)}, m.Residuals(), o);
    o.global_grid = 0;  // off: the flag alone does nothing
    const Diagnosis off = Diagnose(Case{}, {FrequencyShift::Shift(true)}, m.Residuals(), o);
    REQUIRE(g.ranking.size() == 1);
    REQUIRE(l.ranking.size() == 1);
    REQUIRE(off.ranking.size() == 1);
    const CandidateFit &fg = g.ranking[0], &fl = l.ranking[0], &fo = off.ranking[0];
    INFO("seed " << seed << ": chi2 at the base " << g.chi2 << ", global " << fg.value << " +- " << fg.stderr_
                 << " (error " << fg.error_after << ", " << g.model_evaluations << " runs), local "
                 << fl.value << " (error " << fl.error_after << ", " << l.model_evaluations
                 << " runs), score " << fl.score);
    CHECK(fg.global);
    CHECK(fg.refitted);
    CHECK(std::abs(fg.value - kFreqTruth) < 0.1 * kFreqTruth);
    CHECK(std::abs(fg.value - kFreqTruth) < 4.0 * fg.stderr_);
    CHECK(fg.significant);
    CHECK(g.verdict == "f");
    CHECK(fg.error_after < 1.1);  // the noise level: the truth explains everything
    // Local only: refitted (the only candidate leads) but far from the truth, the misfit left.
    CHECK_FALSE(fl.global);
    CHECK(fl.refitted);
    CHECK(std::abs(fl.value - kFreqTruth) > 0.1);
    CHECK(fl.error_after > 2.0);
    CHECK(fo.value == Approx(fl.value));
    CHECK_FALSE(fo.global);
    // Every run of the global search is counted: the grid's 7 points (0, already known, not
    // run again, the linear estimate added) and Gauss-Newton's.
    int runs = 0;
    const ResidualFunction base = m.Residuals();
    const ResidualFunction counted = [&](const Case& c) {
      ++runs;
      return base(c);
    };
    o.global_grid = 6;
    const Diagnosis gc = Diagnose(Case{}, {FrequencyShift::Shift(true)}, counted, o);
    CHECK(gc.model_evaluations == runs);
    CHECK(runs >= 2 + 7);  // the case, the screening step, the grid
    CHECK(gc.ranking[0].value == fg.value);
  }
}

TEST_CASE("diagnosis: a global candidate below the max_refits cap by score is still refitted", "[compare]") {
  // The shift (the truth) has a score of ~0 at its base value; an amplitude error (the decoy:
  // b = -1 removes the modelled sine, about half the chi^2) scores far higher. With one refit
  // allowed, the local diagnosis refits the decoy only and names it; the global flag refits the
  // shift too, which explains all of it.
  const FrequencyShift m(31);
  DiagnosisOptions o;
  o.max_refits = 1;
  o.min_refits = 1;
  auto run = [&](bool global) {
    return Diagnose(Case{}, {FrequencyShift::Amplitude(), FrequencyShift::Shift(global)}, m.Residuals(), o);
  };
  const Diagnosis l = run(false), g = run(true);
  const CandidateFit *ls = FindFit(l, "f"), *la = FindFit(l, "amp"), *gs = FindFit(g, "f");
  REQUIRE(ls != nullptr);
  REQUIRE(la != nullptr);
  REQUIRE(gs != nullptr);
  INFO("scores: shift " << ls->score << ", amplitude " << la->score << "; local verdict " << l.verdict
                        << ", global verdict " << g.verdict << ", shift " << gs->value << " +- "
                        << gs->stderr_);
  CHECK(ls->score < la->score);  // ranked below the cap
  CHECK_FALSE(ls->refitted);
  CHECK(la->refitted);
  CHECK(l.verdict == "amp");
  CHECK(gs->refitted);
  CHECK(gs->global);
  CHECK(std::abs(gs->value - kFreqTruth) < 0.1 * kFreqTruth);
  CHECK(gs->significant);
  CHECK(g.verdict == "f");
  CHECK(g.ranking[0].name == "f");
}

TEST_CASE("diagnosis: the registry's structural effects and corrections are global candidates", "[compare]") {
  // The flags the global refit relies on (issue 12: large damping, load, length, stiffness and
  // mass errors), as RegistryCandidates hands them to the diagnosis of a time series.
  const Case c = LoadCase(std::string(CDPM_DATA_DIR) + "/compare/point4.yaml");
  FitContext ctx;
  ctx.dynamic = true;
  ctx.span = 3.6;
  ctx.weight = 98.1;
  ctx.ea_min = c.cable_types[0].EA;
  ctx.duration = 5.0;
  ctx.channels = {{"x", 0.1}, {"T1", 10.0}};
  const std::set<std::string> structural = {
      "cable_damping", "external_wrench", "extra_length", "length_offset", "EA", "mass"};
  std::set<std::string> seen;
  for (const Candidate& cd : RegistryCandidates(c, ctx)) {
    INFO(cd.name << "." << cd.parameter);
    CHECK(cd.global == (structural.count(cd.name) > 0));
    if (cd.global) seen.insert(cd.name);
  }
  CHECK(seen == structural);
}

namespace {

// A frequency shift over 40 cycles: y(t) = sin(2 pi 40 (1 + x) t), 4000 samples of [0, 1) s, noise
// 0.3, truth x = 0.03 in [-0.5, 0.5]. chi^2(x) has a basin every ~1 / 40 = 0.025 in x, narrower
// than the global grid's steps (1/6): the grid's best point (0) is in the wrong basin. On the
// first 1/8 of the record (5 cycles) the basins are 0.2 wide and 0 is in the truth's. Optional
// candidate "c": m = (1 - c) sin(..x..) + c y_true, which at c = 1 explains the record to the noise.
constexpr int kDriftN = 4000;
constexpr double kDriftSigma = 0.3, kDriftTruth = 0.03;

Eigen::VectorXd Drift(double x) {
  Eigen::VectorXd v(kDriftN);
  for (int i = 0; i < kDriftN; ++i) v(i) = std::sin(2.0 * M_PI * 40.0 * (1.0 + x) * i / kDriftN);
  return v;
}

struct PhaseDrift {
  Eigen::VectorXd truth = Drift(kDriftTruth), y;
  explicit PhaseDrift(unsigned seed) : y(truth) {
    std::mt19937 rng(seed);
    std::normal_distribution<double> n(0.0, kDriftSigma);
    for (int i = 0; i < kDriftN; ++i) y(i) += n(rng);
  }
  ResidualFunction Residuals() const {
    return [this](const Case& c) {
      const double k = c.end_effector.pose(1);
      ResidualSet rs;
      rs.r = (y - (1.0 - k) * Drift(c.end_effector.pose(0)) - k * truth) / kDriftSigma;
      return rs;
    };
  }
  static std::vector<Candidate> Candidates(bool with_c) {
    std::vector<Candidate> v = {
        MakeCandidate("f", "x", -0.5, 0.5, true, 0.0, [](Case& c, double x) { c.end_effector.pose(0) = x; })};
    v[0].global = true;
    if (with_c)
      v.push_back(MakeCandidate("c", "k", 0.0, 2.0, false, 0.0,
                                [](Case& c, double x) { c.end_effector.pose(1) = x; }));
    return v;
  }
};

}  // namespace

TEST_CASE("diagnosis: continuation in record length finds a basin the grid steps over, and waits for it",
          "[compare]") {
  const PhaseDrift m(31);
  DiagnosisOptions o;
  o.global_grid = 6;
  // Alone: the grid and Gauss-Newton stop in a wrong basin; the continuation finds the truth.
  o.continuation = false;
  const Diagnosis off = Diagnose(Case{}, PhaseDrift::Candidates(false), m.Residuals(), o);
  o.continuation = true;
  const Diagnosis on = Diagnose(Case{}, PhaseDrift::Candidates(false), m.Residuals(), o);
  const CandidateFit* f_off = FindFit(off, "f");
  const CandidateFit* f_on = FindFit(on, "f");
  REQUIRE(f_off);
  REQUIRE(f_on);
  INFO("without " << f_off->value << " (error " << f_off->error_after << ", " << off.model_evaluations
                  << " runs), with " << f_on->value << " +- " << f_on->stderr_ << " (error "
                  << f_on->error_after << ", " << on.model_evaluations << " runs)");
  CHECK(std::abs(f_off->value - kDriftTruth) > 0.01);
  CHECK(f_off->error_after > 1.2);
  CHECK(std::abs(f_on->value - kDriftTruth) < 3.0 * f_on->stderr_);
  CHECK(f_on->error_after < 1.1);
  CHECK(on.verdict == "f");
  // With a candidate that explains the record to the noise, the continuation does not run: the
  // same runs and the same fit of f as without it.
  o.continuation = false;
  const Diagnosis c_off = Diagnose(Case{}, PhaseDrift::Candidates(true), m.Residuals(), o);
  o.continuation = true;
  const Diagnosis c_on = Diagnose(Case{}, PhaseDrift::Candidates(true), m.Residuals(), o);
  REQUIRE(FindFit(c_on, "c"));
  CHECK(FindFit(c_on, "c")->error_after < 1.2);
  CHECK(c_on.model_evaluations == c_off.model_evaluations);
  CHECK(FindFit(c_on, "f")->value == FindFit(c_off, "f")->value);
  CHECK(c_on.verdict == "c");
}

namespace {

// Six candidates, each a sine of its own frequency read off the case's pose(k), k < 6; the
// measurement holds 3 of the first. The surrogate is the same model with every signature either
// scaled by 1.05 (faithful: the shape is the full model's) or replaced by a sine of another
// frequency (unfaithful).
struct Six {
  std::vector<Eigen::VectorXd> s, s_sur;
  Eigen::VectorXd y;
  Six(bool faithful, unsigned seed) {
    for (int k = 0; k < 6; ++k) {
      s.push_back(Signature(0.011 + 0.007 * k, 0.3 * k));
      s_sur.push_back(faithful ? Eigen::VectorXd(1.05 * s.back()) : Signature(0.053 + 0.005 * k, 1.0 + k));
    }
    std::mt19937 rng(seed);
    std::normal_distribution<double> n(0.0, 1.0);
    y = 3.0 * s[0];
    for (int i = 0; i < kN; ++i) y(i) += n(rng);
  }
  ResidualFunction Model(const std::vector<Eigen::VectorXd>& sig, int* runs) const {
    return [this, &sig, runs](const Case& c) {
      if (runs) ++*runs;
      ResidualSet rs;
      rs.r = y;
      for (int k = 0; k < 6; ++k) rs.r -= c.end_effector.pose(k) * sig[static_cast<size_t>(k)];
      return rs;
    };
  }
  static std::vector<Candidate> Candidates() {
    std::vector<Candidate> v;
    for (int k = 0; k < 6; ++k) {
      v.push_back(MakeCandidate(std::string(1, static_cast<char>('a' + k)), "p", -10.0, 10.0, false, 0.0,
                                [k](Case& c, double x) { c.end_effector.pose(k) = x; }));
      v.back().surrogate = true;
    }
    return v;
  }
};

}  // namespace

TEST_CASE("diagnosis: a surrogate whose signatures are the full model's screens, the full model decides",
          "[compare]") {
  for (const unsigned seed : {3u, 4u, 5u}) {
    INFO("seed " << seed);
    const Six m(true, seed);
    int full_plain = 0, full_sur = 0, sur_runs = 0;
    DiagnosisOptions o;
    o.global_grid = 6;
    const Diagnosis plain = Diagnose(Case{}, Six::Candidates(), m.Model(m.s, &full_plain), o);
    o.surrogate = m.Model(m.s_sur, &sur_runs);
    const Diagnosis d = Diagnose(Case{}, Six::Candidates(), m.Model(m.s, &full_sur), o);
    CHECK(d.surrogate_used);
    CHECK(d.surrogate_fidelity > 0.99);
    REQUIRE_FALSE(d.ranking.empty());
    CHECK(d.verdict == "a");
    CHECK(plain.verdict == "a");
    // The leader is the full model's refit: the same value as without the surrogate, within
    // its standard error (a fit at 1.05x the signature would be 5 % low: 3 / 1.05).
    CHECK_FALSE(d.ranking[0].surrogate);
    CHECK(std::abs(d.ranking[0].value - plain.ranking[0].value) < 0.1 * d.ranking[0].stderr_);
    CHECK(std::abs(d.ranking[0].value - 3.0) < 3.0 * d.ranking[0].stderr_);
    // The others stay on the surrogate, never significant; the full model ran less.
    for (const CandidateFit& f : d.ranking)
      if (f.surrogate) CHECK_FALSE(f.significant);
    CHECK(d.surrogate_evaluations > 0);
    CHECK(full_sur < full_plain);
    CHECK(d.model_evaluations < plain.model_evaluations);
  }
}

TEST_CASE("diagnosis: a surrogate whose signatures differ is checked and not used", "[compare]") {
  const Six m(false, 6);
  int sur_runs = 0;
  DiagnosisOptions o;
  o.global_grid = 6;
  const Diagnosis plain = Diagnose(Case{}, Six::Candidates(), m.Model(m.s, nullptr), o);
  o.surrogate = m.Model(m.s_sur, &sur_runs);
  const Diagnosis d = Diagnose(Case{}, Six::Candidates(), m.Model(m.s, nullptr), o);
  CHECK_FALSE(d.surrogate_used);
  CHECK(d.surrogate_fidelity < 0.5);
  CHECK(d.surrogate_probes.find(", ") != std::string::npos);  // two probes (one per thread, at least 2)
  // Every candidate then on the full model: the same ranking, values and verdict as without it.
  REQUIRE(d.ranking.size() == plain.ranking.size());
  CHECK(d.verdict == plain.verdict);
  CHECK(d.verdict == "a");
  for (size_t i = 0; i < d.ranking.size(); ++i) {
    CHECK(d.ranking[i].name == plain.ranking[i].name);
    CHECK(d.ranking[i].value == Approx(plain.ranking[i].value).margin(1e-9));
    CHECK_FALSE(d.ranking[i].surrogate);
  }
}

TEST_CASE(
    "diagnosis: once a leader explains the record, global searches run only for its rivals and second "
    "effects",
    "[compare]") {
  // Six linear signatures; a..f global, one leader allowed (a, by score). "g" moves a and c
  // together (signature s0 + 0.7 s2: cos^2 0.67 with a's), a possible alternative of a.
  auto candidates = [] {
    std::vector<Candidate> v = Six::Candidates();
    v.push_back(MakeCandidate("g", "p", -10.0, 10.0, false, 0.0, [](Case& c, double x) {
      c.end_effector.pose(0) = x;
      c.end_effector.pose(2) = 0.7 * x;
    }));
    for (Candidate& cd : v) {
      cd.surrogate = false;
      cd.global = true;
    }
    return v;
  };
  DiagnosisOptions o;
  o.global_grid = 6;
  o.max_refits = 1;
  o.min_refits = 1;
  for (const int threads : {1, 2}) {
    INFO("threads " << threads);
    o.threads = threads;
    // The record is 3 s0 + noise: a's refit explains it to the noise.
    const Six m(true, 7);
    int runs = 0;
    const Diagnosis d = Diagnose(Case{}, candidates(), m.Model(m.s, &runs), o);
    CHECK(d.verdict == "a");
    CHECK(d.explained_by == "a.p");
    CHECK(d.refit_skipped == 5);
    for (const CandidateFit& f : d.ranking) {
      INFO(f.name << ": refitted " << f.refitted << ", skipped " << f.refit_skipped);
      if (f.name == "a" || f.name == "g") {
        CHECK(f.refitted);  // the leader, and the one that could be its alternative
        CHECK_FALSE(f.refit_skipped);
      } else if (f.name != "discretisation") {
        CHECK(f.refit_skipped);
        CHECK_FALSE(f.refitted);
        CHECK_FALSE(f.significant);
      }
    }
    const CandidateFit* a = FindFit(d, "a");
    REQUIRE(a != nullptr);
    CHECK(std::abs(a->value - 3.0) < 3.0 * a->stderr_);
    // Two searches ran (7 grid points, the base value's known, and Gauss-Newton's few), not six:
    // the case, the screening's 7 runs, then at most 2 x 10.
    CHECK(runs <= 1 + 7 + 2 * 10);
    // Leaders are always refitted (all of them leaders here): nothing skipped, the same answer.
    o.max_refits = -1;
    o.leader_fraction = 0.0;
    const Diagnosis all = Diagnose(Case{}, candidates(), m.Model(m.s, nullptr), o);
    o.max_refits = 1;
    o.leader_fraction = 0.2;
    CHECK(all.refit_skipped == 0);
    CHECK(all.explained_by == "a.p");
    CHECK(all.verdict == "a");
    CHECK(FindFit(all, "a")->value == Approx(a->value).epsilon(1e-6));
    // A second effect (2 s1, delta chi^2 ~160 against a threshold of ~11): the leader a explains
    // the record to error ~1.04, but b would be significant on what a leaves: b keeps its search.
    Six two(true, 8);
    two.y += 2.0 * two.s[1];
    const Diagnosis t = Diagnose(Case{}, candidates(), two.Model(two.s, nullptr), o);
    CHECK(t.explained_by == "a.p");
    CHECK(t.refit_skipped == 4);
    const CandidateFit* b = FindFit(t, "b");
    REQUIRE(b != nullptr);
    CHECK(b->refitted);
    CHECK(b->global);
    CHECK_FALSE(b->refit_skipped);
    CHECK(b->significant);
    CHECK(std::abs(b->value - 2.0) < 3.0 * b->stderr_);
    // A leader that leaves the record above the noise (3 s0 + 8 s1 + 8 s2: b or c leads and leaves
    // error ~1.57) explains nothing: no search is skipped.
    Six three(true, 9);
    three.y += 8.0 * three.s[1] + 8.0 * three.s[2];
    const Diagnosis u = Diagnose(Case{}, candidates(), three.Model(three.s, nullptr), o);
    CHECK(u.explained_by.empty());
    CHECK(u.refit_skipped == 0);
    for (const CandidateFit& f : u.ranking)
      if (f.name != "discretisation") CHECK(f.refitted);
  }
}

TEST_CASE("diagnosis: a candidate whose model runs fail is reported with the failure, not ranked silently",
          "[compare]") {
  // Six::Model, but any run with c's parameter set fails as a solver would.
  const Six m(true, 10);
  const ResidualFunction full = m.Model(m.s, nullptr);
  const ResidualFunction failing = [&](const Case& c) {
    if (c.end_effector.pose(2) != 0.0) return ResidualSet{{}, false, "the integrator failed at t = 1.5 s"};
    return full(c);
  };
  DiagnosisOptions o;
  o.global_grid = 6;
  std::vector<Candidate> cands = Six::Candidates();
  for (Candidate& cd : cands) cd.surrogate = false;
  cands[2].global = true;  // its grid's points fail too
  const Diagnosis d = Diagnose(Case{}, cands, failing, o);
  CHECK(d.verdict == "a");
  const CandidateFit* c = FindFit(d, "c");
  REQUIRE(c != nullptr);
  CHECK(c->failed_runs >= 2);  // the screening's step and its 10 % probe at least
  CHECK(c->failure.find("the integrator failed at t = 1.5 s") != std::string::npos);
  CHECK(c->signature.norm() == 0.0);
  CHECK_FALSE(c->significant);
  CHECK(d.failed_runs >= c->failed_runs);
  for (const CandidateFit& f : d.ranking)
    if (f.name != "c") CHECK(f.failed_runs == 0);
}

TEST_CASE("diagnosis: a rival leader that cannot come near the fit that explains the record stops early",
          "[compare]") {
  // Record 30 s0 (+ noise; optionally + 30 s2, which no candidate explains). Candidates: a (the
  // amplitude of s0, linear) and r, a nonlinear one, 0.3 p s0 + p^2 s1: the same signature at
  // p = 0 (score as high: the second leader), but it can take out a few % of the misfit at most.
  for (const bool explained : {true, false}) {
    INFO("explained " << explained);
    Six m(true, 11);
    m.y += 27.0 * m.s[0] + (explained ? 0.0 : 30.0) * m.s[2];  // Six puts 3 s0 in already
    const ResidualFunction model = [&](const Case& c) {
      const double a = c.end_effector.pose(0), p = c.end_effector.pose(3);
      ResidualSet rs;
      rs.r = m.y - (a + 0.3 * p) * m.s[0] - p * p * m.s[1];
      return rs;
    };
    const std::vector<Candidate> cands = {
        MakeCandidate("a", "p", -100.0, 100.0, false, 0.0,
                      [](Case& c, double x) { c.end_effector.pose(0) = x; }),
        MakeCandidate("r", "p", -10.0, 10.0, false, 0.0,
                      [](Case& c, double x) { c.end_effector.pose(3) = x; })};
    DiagnosisOptions o;
    o.threads = 2;
    const Diagnosis d = Diagnose(Case{}, cands, model, o);
    const CandidateFit *a = FindFit(d, "a"), *r = FindFit(d, "r");
    REQUIRE(a != nullptr);
    REQUIRE(r != nullptr);
    INFO("a " << a->value << " error " << a->error_after << "; r " << r->value << " error "
              << r->error_after);
    CHECK(a->refitted);
    CHECK(r->refitted);
    CHECK(d.verdict == "a");
    if (explained) CHECK(std::abs(a->value - 30.0) < 3.0 * a->stderr_);  // (30 s2 leaks into it else)
    CHECK(d.explained_by == (explained ? "a.p" : ""));
    CHECK(r->out_of_reach == explained);
    CHECK_FALSE(a->out_of_reach);
    CHECK(r->error_after > 3.0);  // far from the noise where it stopped, and where it converged
  }
}

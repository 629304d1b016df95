#include "cdpm/compare/dynamic_compare.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <complex>
#include <cstdio>
#include <future>
#include <limits>

#include "cdpm/core/error.hpp"
#include "cdpm/core/limits.hpp"
#include "cdpm/dynamics/length_schedule.hpp"
#include "cdpm/dynamics/sensor.hpp"
#include "cdpm/io/csv.hpp"
#include "cdpm/model/effect_registry.hpp"

namespace cdpm {
namespace {

const char* kPoseCols[6] = {"x", "y", "z", "alpha", "beta", "gamma"};

// A time for a message: all its digits that matter ("1e-09", not std::to_string's "0.000000").
std::string TimeText(double t) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.10g s", t);
  return buf;
}

double Median(std::vector<double> v) {
  if (v.empty()) return NAN;
  const size_t m = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + static_cast<long>(m), v.end());
  return v[m];
}

// Pearson correlation of a and b over the entries where both are finite, b shifted by `lag`
// samples (a[i] against b[i - lag]).
double LaggedCorrelation(const Eigen::VectorXd& a, const Eigen::VectorXd& b, int lag) {
  double sa = 0, sb = 0, saa = 0, sbb = 0, sab = 0;
  int n = 0;
  for (Eigen::Index i = 0; i < a.size(); ++i) {
    const Eigen::Index j = i - lag;
    if (j < 0 || j >= b.size() || !std::isfinite(a(i)) || !std::isfinite(b(j))) continue;
    sa += a(i);
    sb += b(j);
    saa += a(i) * a(i);
    sbb += b(j) * b(j);
    sab += a(i) * b(j);
    ++n;
  }
  if (n < 3) return 0.0;
  const double va = saa - sa * sa / n, vb = sbb - sb * sb / n;
  return va > 0.0 && vb > 0.0 ? (sab - sa * sb / n) / std::sqrt(va * vb) : 0.0;
}

// Time derivative of samples by central differences.
Eigen::VectorXd Rate(const std::vector<double>& t, const Eigen::VectorXd& v) {
  const Eigen::Index n = v.size();
  Eigen::VectorXd d = Eigen::VectorXd::Zero(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const Eigen::Index a = std::max<Eigen::Index>(0, i - 1), b = std::min<Eigen::Index>(n - 1, i + 1);
    if (b > a) d(i) = (v(b) - v(a)) / (t[static_cast<size_t>(b)] - t[static_cast<size_t>(a)]);
  }
  return d;
}

}  // namespace

DynamicTable ReadDynamicTable(const std::string& path, const Case& c) {
  return DynamicTableFromCsv(ReadCsv(path), c);
}

DynamicTable DynamicTableFromCsv(const CsvTable& csv, const Case& c) {
  const std::string& path = csv.path;
  DynamicTable t;
  t.path = path;
  if (csv.columns.empty() || csv.columns[0] != "t")
    throw Error(path, 1, csv.columns.empty() ? "" : csv.columns[0],
                "'t' as the first column of a time series",
                "'" + (csv.columns.empty() ? std::string() : csv.columns[0]) + "'");
  const int n = c.num_cables();
  std::vector<int> idx;
  for (size_t k = 1; k < csv.columns.size(); ++k) {
    const std::string& name = csv.columns[k];
    bool measured = CableColumnIndex(name, 'T', n) || CableColumnIndex(name, 'P', n);
    for (int p = 0; p < c.dof(); ++p) measured = measured || name == kPoseCols[p];
    if (measured) {
      t.channels.push_back(name);
      idx.push_back(static_cast<int>(k));
      continue;
    }
    // cdpm_dyn's trajectory columns that are not measurements.
    bool own = CableColumnIndex(name, 'L', n) || name == "vib_trans" || name == "vib_rot" ||
               name == "slack_elements";
    for (int p = 0; p < c.dof(); ++p) own = own || name == std::string(kPoseCols[p]) + "_static";
    if (own) continue;
    throw Error(path, 1, name,
                std::string("t, then measurement columns x, y, z") +
                    (c.dof() == 6 ? ", alpha, beta, gamma" : "") + ", T1..T" + std::to_string(n) + ", P1..P" +
                    std::to_string(n),
                "'" + name + "'");
  }
  if (t.channels.empty()) throw Error(path, 1, "", "at least one measured column", "t only");
  const Eigen::Index K = csv.values.rows();
  if (K < 4) throw Error(path, 1, "t", "at least 4 samples after the header", std::to_string(K));
  if (K > limits::kMaxDynamicTableSamples) {
    throw Error(path, static_cast<int>(limits::kMaxDynamicTableSamples) + 2, "t",
                "a time series of at most " + std::to_string(limits::kMaxDynamicTableSamples) + " samples",
                std::to_string(K) + " samples");
  }
  t.t = csv.values.col(0);
  for (Eigen::Index i = 0; i < K; ++i) {
    if (std::isnan(t.t(i))) throw Error(path, static_cast<int>(i) + 2, "t", "a time", "an empty cell");
    if (i > 0 && !(t.t(i) > t.t(i - 1)))
      throw Error(path, static_cast<int>(i) + 2, "t", "strictly increasing times",
                  TimeText(t.t(i)) + " after " + TimeText(t.t(i - 1)));
  }
  if (t.t(0) < 0.0) throw Error(path, 2, "t", "times >= 0 (the run starts at t = 0)", TimeText(t.t(0)));
  // The model runs from 0 to the last time with an output every median spacing (or finer):
  // bound the number of its output samples before anything runs.
  {
    std::vector<double> dts;
    for (Eigen::Index i = 1; i < K; ++i) dts.push_back(t.t(i) - t.t(i - 1));
    const double outputs = t.t(K - 1) / Median(dts);
    if (!(outputs <= static_cast<double>(limits::kMaxCompareOutputSamples))) {
      char found[160];
      std::snprintf(found, sizeof found, "times up to %.6g s with a median spacing of %.3g s: %.3g samples",
                    t.t(K - 1), Median(dts), outputs);
      throw Error(path, static_cast<int>(K) + 1, "t",
                  "times whose median spacing gives at most " +
                      std::to_string(limits::kMaxCompareOutputSamples) +
                      " model output samples from t = 0 to the last time",
                  found);
    }
  }
  t.values.resize(K, static_cast<Eigen::Index>(idx.size()));
  for (size_t k = 0; k < idx.size(); ++k) t.values.col(static_cast<Eigen::Index>(k)) = csv.values.col(idx[k]);
  return t;
}

Case FreezeCommandedLengths(const Case& c) {
  Case k = c;
  const Eigen::VectorXd L0 = InitialLengths(c, CableModel::kCatenary);
  for (int j = 0; j < c.num_cables(); ++j) k.cables[j].length = L0(j);
  if (c.drive.kind == Drive::Kind::kPosePath) {
    Case no_offset = c;
    no_offset.effects.length_offset.clear();
    const LengthSchedule sched = MakeLengthSchedule(no_offset, L0);
    // The knots MakeLengthSchedule uses (every 0.02 s): the same spline, now as a table.
    const auto& wp = c.drive.pose_path.waypoints;
    const double t0 = wp.front().first, t1 = wp.back().first;
    const int K = std::max(2, static_cast<int>(std::ceil((t1 - t0) / 0.02)) + 1);
    LengthTable table;
    table.path = "(pose path of " + c.path + ")";
    table.t.resize(K);
    table.L.resize(K, c.num_cables());
    for (int i = 0; i < K; ++i) {
      table.t(i) = (i == K - 1) ? t1 : t0 + i * (t1 - t0) / (K - 1);
      table.L.row(i) = sched.At(table.t(i)).transpose();
    }
    k.drive.kind = Drive::Kind::kLengths;
    k.drive.lengths = table;
  }
  return k;
}

SimulationSettings CompareSimulationSettings(const Case& c, const DynamicTable& t) {
  SimulationSettings s = SimulationSettingsFromCase(c);
  s.t_end = t.t(t.t.size() - 1);
  std::vector<double> dts;
  for (Eigen::Index i = 1; i < t.t.size(); ++i) dts.push_back(t.t(i) - t.t(i - 1));
  const double dt = Median(dts);
  if (!(s.output_dt > 0.0) || dt < s.output_dt) s.output_dt = dt;
  s.static_reference = false;
  return s;
}

DynamicPrediction PredictDynamic(const Case& c, const DynamicTable& t, const SimulationSettings& s) {
  DynamicPrediction p;
  try {
    p.trajectory = Simulate(c, s);
  } catch (const Error& e) {
    p.message = e.what();
    return p;
  }
  if (!p.trajectory.outcome.ok()) {
    p.message = p.trajectory.outcome.message;
    return p;
  }
  p.values = SensorReadings(c, p.trajectory, t.t, t.channels);
  p.ok = p.values.allFinite();
  if (!p.ok) p.message = "non-finite model values";
  return p;
}

Eigen::VectorXd DynamicNoise(const DynamicTable& t, const std::map<std::string, double>& given) {
  Eigen::VectorXd sigma(static_cast<Eigen::Index>(t.channels.size()));
  for (size_t k = 0; k < t.channels.size(); ++k) {
    const auto e = static_cast<Eigen::Index>(k);
    const auto it = given.find(t.channels[k]);
    if (it != given.end()) {
      sigma(e) = it->second;
      continue;
    }
    std::vector<double> d3;
    for (Eigen::Index i = 3; i < t.values.rows(); ++i) {
      const double a = t.values(i, e), b = t.values(i - 1, e), c = t.values(i - 2, e), d = t.values(i - 3, e);
      if (std::isfinite(a) && std::isfinite(b) && std::isfinite(c) && std::isfinite(d))
        d3.push_back(std::abs(a - 3 * b + 3 * c - d));
    }
    // Whole-column problems: named at the header line, where the column is, with the rows.
    const std::string rows = "lines 2-" + std::to_string(t.values.rows() + 1);
    if (d3.size() < 4)
      throw Error(t.path, 1, t.channels[k],
                  "at least 4 runs of 4 consecutive samples to estimate its noise (or a given noise level)",
                  std::to_string(d3.size()) + " such runs in " + rows);
    sigma(e) = 1.4826 * Median(d3) / std::sqrt(20.0);
    if (!(sigma(e) > 0.0))
      throw Error(t.path, 1, t.channels[k], "a noisy channel (or a given noise level)",
                  "third differences of zero in " + rows + ": noise-free data");
  }
  return sigma;
}

namespace {

// How far x[i] lies from the cubic through its four nearest finite neighbours in time (two on
// each side where they are there, else more on one side; within 6 samples), in units of that
// difference's spread for white noise of level 1, sqrt(1 + sum of the squared Lagrange weights):
// sqrt(70 / 36) for the centred stencil on uniform times, sqrt(71) for a one-sided one. Uses the
// times, so gaps and jittered timestamps are fine. 0 when there are not four neighbours. In long
// double, whose range keeps the weighted sums finite for any finite double.
double OutlierScore(const DynamicTable& t, Eigen::Index k, Eigen::Index i) {
  using LD = long double;
  const Eigen::MatrixXd& v = t.values;
  const Eigen::Index K = v.rows();
  if (!std::isfinite(v(i, k))) return 0.0;
  Eigen::Index left[4], right[4];
  int nl_all = 0, nr_all = 0;
  for (Eigen::Index j = i - 1; j >= std::max<Eigen::Index>(0, i - 6) && nl_all < 4; --j)
    if (std::isfinite(v(j, k))) left[nl_all++] = j;
  for (Eigen::Index j = i + 1; j <= std::min(K - 1, i + 6) && nr_all < 4; ++j)
    if (std::isfinite(v(j, k))) right[nr_all++] = j;
  int nl = std::min(2, nl_all), nr = std::min(2, nr_all);
  while (nl + nr < 4 && nl < nl_all) ++nl;
  while (nl + nr < 4 && nr < nr_all) ++nr;
  if (nl + nr < 4) return 0.0;
  Eigen::Index nodes[4];
  for (int q = 0; q < nl; ++q) nodes[q] = left[q];
  for (int q = 0; q < nr; ++q) nodes[nl + q] = right[q];
  LD pred = 0, w2 = 0;
  for (int q = 0; q < 4; ++q) {
    LD w = 1;
    for (int m = 0; m < 4; ++m)
      if (m != q) w *= (LD{t.t(i)} - t.t(nodes[m])) / (LD{t.t(nodes[q])} - t.t(nodes[m]));
    pred += w * v(nodes[q], k);
    w2 += w * w;
  }
  const LD e = std::abs(LD{v(i, k)} - pred) / std::sqrt(1 + w2);
  return static_cast<double>(std::min<LD>(e, std::numeric_limits<double>::max()));
}

}  // namespace

std::vector<OutlierCell> ExcludeOutliers(DynamicTable& t, const Eigen::VectorXd& sigma, double threshold) {
  CDPM_DEMAND(sigma.size() == t.values.cols(), "one noise level per channel");
  constexpr double kBig = std::numeric_limits<double>::max();
  std::vector<OutlierCell> out;
  const Eigen::Index K = t.values.rows();
  for (Eigen::Index k = 0; k < t.values.cols(); ++k) {
    const double sk = sigma(k);
    if (!(sk > 0.0) || !std::isfinite(sk)) continue;
    Eigen::VectorXd score(K);
    auto score_at = [&](Eigen::Index i) { return std::min(OutlierScore(t, k, i) / sk, kBig); };
    for (Eigen::Index i = 0; i < K; ++i) score(i) = score_at(i);
    const long finite = static_cast<long>(t.values.col(k).array().isFinite().count());
    const long allowed =
        std::max(1L, static_cast<long>(limits::kMaxOutlierFraction * static_cast<double>(finite)));
    long removed = 0;
    for (;;) {
      Eigen::Index worst = 0;
      score.maxCoeff(&worst);
      if (!(score(worst) > threshold)) break;
      // A bad cell also moves its neighbours' scores (through their stencils): blame the cell of
      // the five around the worst whose removal leaves the smallest largest score nearby.
      const Eigen::Index lo = std::max<Eigen::Index>(0, worst - 6), hi = std::min(K - 1, worst + 6);
      Eigen::Index blame = worst;
      double best = kBig;
      for (Eigen::Index j = std::max<Eigen::Index>(0, worst - 2); j <= std::min(K - 1, worst + 2); ++j) {
        const double saved = t.values(j, k);
        if (!std::isfinite(saved)) continue;
        t.values(j, k) = NAN;
        double rest = 0.0;
        for (Eigen::Index i = lo; i <= hi; ++i) rest = std::max(rest, score_at(i));
        t.values(j, k) = saved;
        if (rest < best) {
          best = rest;
          blame = j;
        }
      }
      if (++removed > allowed) {
        char expected[160], found[200];
        std::snprintf(
            expected, sizeof expected,
            "a channel with at most %ld isolated outliers (%g %% of its cells) against its noise level",
            allowed, limits::kMaxOutlierFraction * 100.0);
        std::snprintf(found, sizeof found,
                      "more than %ld cells further than %g noise units from the cubic through their "
                      "neighbours, the first at line %d",
                      allowed, threshold, out.back().line);
        throw Error(t.path, 1, t.channels[static_cast<size_t>(k)], expected, found);
      }
      out.push_back({static_cast<int>(blame) + 2, t.channels[static_cast<size_t>(k)], t.values(blame, k),
                     score(blame)});
      t.values(blame, k) = NAN;
      for (Eigen::Index i = std::max<Eigen::Index>(0, blame - 6); i <= std::min(K - 1, blame + 6); ++i)
        score(i) = score_at(i);
    }
  }
  return out;
}

std::vector<Candidate> DynamicCandidates(const Case& c, const DynamicTable& t) {
  FitContext ctx;
  ctx.dynamic = true;
  ctx.ea_min = 1e300;
  for (int j = 0; j < c.num_cables(); ++j) {
    ctx.span = std::max(ctx.span, (c.cables[j].anchor_W - c.end_effector.pose.head<3>()).norm());
    ctx.ea_min = std::min(ctx.ea_min, c.type_of(j).EA);
  }
  ctx.weight = c.end_effector.mass * c.gravity.norm();
  for (const Cable& cb : c.cables) ctx.arm = std::max(ctx.arm, cb.attachment_B.norm());
  ctx.duration = t.t(t.t.size() - 1) - t.t(0);
  for (size_t k = 0; k < t.channels.size(); ++k) {
    const Eigen::VectorXd values = t.values.col(static_cast<Eigen::Index>(k));
    double lo = 1e300, hi = -1e300;
    for (Eigen::Index i = 0; i < values.size(); ++i) {
      if (std::isfinite(values(i))) {
        lo = std::min(lo, values(i));
        hi = std::max(hi, values(i));
      }
    }
    ctx.channels.emplace_back(t.channels[k],
                              std::max(hi - lo, 1e-3 * std::max(std::abs(hi), std::abs(lo))) + 1e-12);
  }
  std::vector<Candidate> v = RegistryCandidates(c, ctx);
  // Finite-difference steps: large enough that the integrator's error (rtol) does not swamp the
  // difference, small enough to stay linear: 1e-3 of the range.
  for (Candidate& cd : v) cd.step = 1e-3 * (cd.hi - cd.lo);
  return v;
}

namespace {

// The whitened residual matrix (NaN = missing).
Eigen::MatrixXd WhitenedResiduals(const DynamicTable& t, const Eigen::MatrixXd& model,
                                  const Eigen::VectorXd& sigma) {
  const Eigen::Index K = t.values.rows(), C = t.values.cols();
  Eigen::MatrixXd R = Eigen::MatrixXd::Constant(K, C, NAN);
  for (Eigen::Index i = 0; i < K; ++i)
    for (Eigen::Index k = 0; k < C; ++k)
      if (std::isfinite(t.values(i, k))) R(i, k) = (t.values(i, k) - model(i, k)) / sigma(k);
  return R;
}

// Inputs: the drive's length rates and the model's body velocity, at the measurement times.
struct ModelInputs {
  std::vector<std::string> names;
  std::vector<Eigen::VectorXd> series;
  /// Per sample, the largest change of a cable's length over a short window around it (m) in
  /// units of that cable's threshold (see MovingScore): above 1, the drive moves there.
  Eigen::VectorXd moving;
};

// How much cable j's commanded length moves around each measurement time, relative to what a
// length that does not move would show: the change over a window of w = max(0.05 s, 4 samples)
// centred on the sample, against a threshold of the largest of
//  - 1 % of the largest such change of any cable (the old rule: a rate above 1 % of its peak),
//  - the length table's noise: 6 sqrt(2) sigma, sigma = median |third difference| / sqrt(20)
//    (1.48 MAD of white noise), so a jittering encoder record is not "forced",
//  - twice its resolution (the smallest nonzero step between samples: a quantised constant
//    toggles by one step) and a rounding floor of 1e-9 (1 m + |L|).
// A constant-length record has no forced sample at all.
Eigen::MatrixXd WindowedLengthChange(const Trajectory& tr, const DynamicTable& t, Eigen::VectorXd* floors) {
  const Eigen::Index K = t.values.rows(), n = tr.lengths.cols();
  Eigen::MatrixXd change = Eigen::MatrixXd::Zero(K, n);
  floors->setZero(n);
  if (K < 2 || tr.t.size() < 2) return change;
  const double dt = (t.t(K - 1) - t.t(0)) / static_cast<double>(K - 1);
  const double half = 0.5 * std::max(0.05, 4.0 * dt);
  const double t_lo = tr.t.front(), t_hi = tr.t.back();
  std::vector<double> d3;
  for (Eigen::Index j = 0; j < n; ++j) {
    const Eigen::VectorXd L = tr.lengths.col(j);
    for (Eigen::Index i = 0; i < K; ++i) {
      const double a = std::clamp(t.t(i) - half, t_lo, t_hi), b = std::clamp(t.t(i) + half, t_lo, t_hi);
      change(i, j) = std::abs(InterpolateHermite(tr.t, L, b) - InterpolateHermite(tr.t, L, a));
    }
    double step = 0.0;
    d3.clear();
    for (Eigen::Index k = 0; k + 1 < L.size(); ++k) {
      const double d = std::abs(L(k + 1) - L(k));
      if (d > 0.0 && (step == 0.0 || d < step)) step = d;
      if (k + 3 < L.size()) d3.push_back(std::abs(L(k + 3) - 3.0 * L(k + 2) + 3.0 * L(k + 1) - L(k)));
    }
    double sigma = 0.0;
    if (!d3.empty()) {
      std::nth_element(d3.begin(), d3.begin() + static_cast<std::ptrdiff_t>(d3.size() / 2), d3.end());
      sigma = 1.4826 * d3[d3.size() / 2] / std::sqrt(20.0);
    }
    (*floors)(j) =
        std::max({6.0 * std::sqrt(2.0) * sigma, 2.0 * step, 1e-9 * (1.0 + L.cwiseAbs().maxCoeff())});
  }
  return change;
}

ModelInputs InputsAtSamples(const Case& c, const Trajectory& tr, const DynamicTable& t) {
  const Eigen::Index K = t.values.rows();
  ModelInputs in;
  for (int j = 0; j < c.num_cables(); ++j) {
    const Eigen::VectorXd rate = Rate(tr.t, tr.lengths.col(j));
    Eigen::VectorXd at(K);
    for (Eigen::Index i = 0; i < K; ++i) at(i) = InterpolateHermite(tr.t, rate, t.t(i));
    in.names.push_back("dL" + std::to_string(j + 1) + "/dt");
    in.series.push_back(at);
  }
  for (int a = 0; a < 3; ++a) {
    const Eigen::VectorXd vel = Rate(tr.t, tr.pose.col(a));
    Eigen::VectorXd at(K);
    for (Eigen::Index i = 0; i < K; ++i) at(i) = InterpolateHermite(tr.t, vel, t.t(i));
    in.names.push_back(std::string("v") + kPoseCols[a]);
    in.series.push_back(at);
  }
  Eigen::VectorXd floors;
  const Eigen::MatrixXd change = WindowedLengthChange(tr, t, &floors);
  const double peak = change.size() ? change.maxCoeff() : 0.0;
  in.moving = Eigen::VectorXd::Zero(K);
  for (Eigen::Index j = 0; j < change.cols(); ++j) {
    const double threshold = std::max(0.01 * peak, floors(j));
    in.moving = in.moving.cwiseMax(change.col(j) / threshold);
  }
  return in;
}

// Per sample: 1 in a forced window (the drive moves a cable there, ModelInputs::moving), 0 in a
// free one.
std::vector<int> ForcedSamples(const DynamicTable& t, const ModelInputs& in) {
  const Eigen::Index K = t.values.rows();
  std::vector<int> forced(static_cast<size_t>(K), 0);
  for (Eigen::Index i = 0; i < K; ++i) forced[static_cast<size_t>(i)] = in.moving(i) > 1.0;
  // A rate hovering at the threshold (the end of a ramp) would cut slivers of a few samples:
  // runs shorter than 0.1 s join the window before them.
  for (size_t i0 = 0, i = 1; i <= forced.size(); ++i) {
    if (i < forced.size() && forced[i] == forced[i0]) continue;
    if (i0 > 0 && t.t(static_cast<Eigen::Index>(i - 1)) - t.t(static_cast<Eigen::Index>(i0)) < 0.1)
      for (size_t q = i0; q < i; ++q) forced[q] = forced[i0 - 1];
    i0 = i;
  }
  return forced;
}

// Forced and free windows as contiguous spans, with their error.
std::vector<WindowError> Windows(const DynamicTable& t, const Eigen::MatrixXd& R,
                                 const std::vector<int>& forced) {
  const Eigen::Index K = R.rows(), C = R.cols();
  std::vector<WindowError> out;
  Eigen::Index i0 = 0;
  for (Eigen::Index i = 1; i <= K; ++i) {
    if (i < K && forced[static_cast<size_t>(i)] == forced[static_cast<size_t>(i0)]) continue;
    WindowError w;
    w.name = forced[static_cast<size_t>(i0)] ? "forced" : "free";
    w.t0 = t.t(i0);
    w.t1 = t.t(i - 1);
    w.seconds = (i < K ? t.t(i) : t.t(K - 1)) - t.t(i0);
    double s2 = 0.0;
    for (Eigen::Index r = i0; r < i; ++r)
      for (Eigen::Index k = 0; k < C; ++k)
        if (std::isfinite(R(r, k))) {
          s2 += R(r, k) * R(r, k);
          ++w.cells;
        }
    w.error = w.cells ? std::sqrt(s2 / w.cells) : NAN;
    out.push_back(w);
    i0 = i;
  }
  return out;
}

// Per channel: rms, forced / free, whiteness, cross-correlation with the inputs.
std::vector<ChannelDiagnostics> PerChannel(const DynamicTable& t, const Eigen::MatrixXd& R,
                                           const Eigen::VectorXd& sigma, const std::vector<int>& forced,
                                           const ModelInputs& inputs, double dt) {
  const Eigen::Index K = R.rows(), C = R.cols();
  // Lags up to 0.5 s, but never beyond the record (no overlap is left there): a table sampled
  // every 1e-9 s would otherwise ask for 5e8 lags of a few hundred samples each.
  const int max_lag = static_cast<int>(
      std::clamp(std::round(0.5 / dt), 1.0, static_cast<double>(std::max<Eigen::Index>(1, K - 1))));
  std::vector<ChannelDiagnostics> out;
  for (Eigen::Index k = 0; k < C; ++k) {
    ChannelDiagnostics ch;
    ch.channel = t.channels[static_cast<size_t>(k)];
    ch.sigma = sigma(k);
    double s2 = 0, sf = 0, sr = 0;
    int n = 0, nf = 0, nr = 0;
    for (Eigen::Index i = 0; i < K; ++i) {
      if (!std::isfinite(R(i, k))) continue;
      s2 += R(i, k) * R(i, k);
      ++n;
      if (forced[static_cast<size_t>(i)]) {
        sf += R(i, k) * R(i, k);
        ++nf;
      } else {
        sr += R(i, k) * R(i, k);
        ++nr;
      }
    }
    ch.nrms = n ? std::sqrt(s2 / n) : NAN;
    ch.rms = ch.nrms * sigma(k);
    ch.forced_nrms = nf ? std::sqrt(sf / nf) : NAN;
    ch.free_nrms = nr ? std::sqrt(sr / nr) : NAN;
    const Eigen::VectorXd r = R.col(k);
    ch.lag1 = LaggedCorrelation(r, r, 1);
    for (int lag = 1; lag <= 10; ++lag) {
      const double rho = LaggedCorrelation(r, r, lag);
      ch.ljung_box += n * (n + 2.0) * rho * rho / std::max(1, n - lag);
    }
    ch.white = ch.ljung_box < 18.31;  // chi^2(10), 95 %
    for (size_t q = 0; q < inputs.series.size(); ++q) {
      if (!(inputs.series[q].cwiseAbs().maxCoeff() > 0.0)) continue;
      for (int lag = -max_lag; lag <= max_lag; ++lag) {
        const double rho = LaggedCorrelation(r, inputs.series[q], lag);
        if (std::abs(rho) > std::abs(ch.xcorr)) {
          ch.xcorr = rho;
          ch.xcorr_input = inputs.names[q];
          ch.xcorr_lag = lag * dt;
        }
      }
    }
    out.push_back(ch);
  }
  return out;
}

// Spectrum of the residuals (missing cells as zeros; the grid is taken as uniform at the
// median step): bands of octaves and the strongest peaks against the model's body modes.
void ResidualSpectrum(const Eigen::MatrixXd& R, double dt, int cells, const std::vector<Mode>& body,
                      std::vector<BandError>* bands, std::vector<SpectralPeak>* peaks_out) {
  const Eigen::Index K = R.rows(), C = R.cols();
  const Eigen::Index nf = K / 2;
  Eigen::VectorXd power = Eigen::VectorXd::Zero(nf + 1);
  std::vector<std::complex<double>> twiddle(static_cast<size_t>(K));  // exp(-2 pi i m / K)
  for (Eigen::Index m = 0; m < K; ++m)
    twiddle[static_cast<size_t>(m)] =
        std::polar(1.0, -2.0 * M_PI * static_cast<double>(m) / static_cast<double>(K));
  for (Eigen::Index k = 0; k < C; ++k) {
    for (Eigen::Index f = 0; f <= nf; ++f) {
      std::complex<double> acc = 0.0;
      for (Eigen::Index i = 0; i < K; ++i) {
        if (std::isfinite(R(i, k))) acc += R(i, k) * twiddle[static_cast<size_t>((f * i) % K)];
      }
      // One-sided power, normalised so that the sum over f equals sum_i r_i^2.
      const double scale = (f == 0 || (K % 2 == 0 && f == nf)) ? 1.0 : 2.0;
      power(f) += scale * std::norm(acc) / static_cast<double>(K);
    }
  }
  const double total = power.sum();
  const double df = 1.0 / (static_cast<double>(K) * dt), fnyq = 0.5 / dt;
  for (double lo = 0.0, hi = std::max(2.0 * df, 0.125); lo < fnyq; lo = hi, hi *= 2.0) {
    BandError b;
    b.f_lo = lo;
    b.f_hi = std::min(hi, fnyq);
    double p = 0.0;
    for (Eigen::Index f = 0; f <= nf; ++f) {
      const double fr = static_cast<double>(f) * df;
      if (fr >= lo && (fr < hi || (hi >= fnyq && fr <= fnyq + 1e-12))) p += power(f);
    }
    b.fraction = total > 0.0 ? p / total : 0.0;
    b.error = std::sqrt(p / std::max(1, cells));
    bands->push_back(b);
  }
  std::vector<Eigen::Index> peaks;
  for (Eigen::Index f = 1; f < nf; ++f) {
    if (power(f) >= power(f - 1) && power(f) >= power(f + 1)) peaks.push_back(f);
  }
  std::sort(peaks.begin(), peaks.end(), [&](Eigen::Index a, Eigen::Index b) { return power(a) > power(b); });
  for (size_t q = 0; q < std::min<size_t>(3, peaks.size()); ++q) {
    SpectralPeak pk;
    const Eigen::Index f = peaks[q];
    pk.frequency = static_cast<double>(f) * df;
    pk.fraction = total > 0.0 ? (power(f - 1) + power(f) + power(f + 1)) / total : 0.0;
    for (const Mode& m : body) {
      if (std::isnan(pk.nearest_mode) ||
          std::abs(m.frequency - pk.frequency) < std::abs(pk.nearest_mode - pk.frequency))
        pk.nearest_mode = m.frequency;
    }
    if (std::isfinite(pk.nearest_mode)) pk.ratio = pk.frequency / pk.nearest_mode;
    peaks_out->push_back(pk);
  }
}

// Evidence timeline of the leader: cumulative chi^2 drop over the samples.
void EvidenceTimeline(const std::vector<std::pair<Eigen::Index, Eigen::Index>>& cells, Eigen::Index K,
                      DynamicDiagnosis& d) {
  d.evidence = Eigen::VectorXd::Zero(K);
  if (d.ranking.empty() || d.ranking[0].residual_after.size() != static_cast<Eigen::Index>(cells.size()))
    return;
  const CandidateFit& lead = d.ranking[0];
  d.evidence_of = lead.name + "." + lead.parameter;
  Eigen::VectorXd per_row = Eigen::VectorXd::Zero(K);
  for (size_t q = 0; q < cells.size(); ++q) {
    const auto e = static_cast<Eigen::Index>(q);
    per_row(cells[q].first) +=
        d.residual(e) * d.residual(e) - lead.residual_after(e) * lead.residual_after(e);
  }
  double acc = 0.0;
  for (Eigen::Index i = 0; i < K; ++i) d.evidence(i) = (acc += per_row(i));
}

}  // namespace

namespace {

// The case with every element halved (2 n - 1 nodes per cable) and rtol, atol / 10.
NumericsEstimate EstimateNumerics(const Case& c, const DynamicTable& t, const Eigen::VectorXd& sigma,
                                  const SimulationSettings& s, const DynamicPrediction& before,
                                  const std::vector<std::pair<Eigen::Index, Eigen::Index>>& cells) {
  const auto wall0 = std::chrono::steady_clock::now();
  NumericsEstimate ne;
  const bool quasi_static = c.discretization.scheme == Scheme::kQuasiStatic;
  Case fine = c;
  long long total = 0;
  for (Cable& cb : fine.cables) {
    ne.nodes = std::max(ne.nodes, cb.nodes);
    if (!quasi_static) cb.nodes = 2 * cb.nodes - 1;
    ne.refined_nodes = std::max(ne.refined_nodes, cb.nodes);
    total += cb.nodes;
  }
  if (!quasi_static) fine.discretization.nodes = 2 * fine.discretization.nodes - 1;
  if (ne.refined_nodes > limits::kMaxNodesPerCable || total > limits::kMaxTotalNodes) {
    ne.message = "twice the nodes exceeds the node limits";
    return ne;
  }
  SimulationSettings sf = s;
  sf.rtol = std::max(s.rtol / 10.0, 1e-13);
  sf.atol = s.atol / 10.0;
  ne.rtol = s.rtol;
  ne.refined_rtol = sf.rtol;
  const DynamicPrediction p = PredictDynamic(fine, t, sf);
  if (!p.ok) {
    ne.message = "the refined run failed: " + p.message;
    return ne;
  }
  const Eigen::Index C = t.values.cols();
  ne.signature.resize(static_cast<Eigen::Index>(cells.size()));
  Eigen::VectorXd s2 = Eigen::VectorXd::Zero(C), mx = Eigen::VectorXd::Zero(C);
  Eigen::VectorXi n = Eigen::VectorXi::Zero(C);
  for (size_t q = 0; q < cells.size(); ++q) {
    const auto [i, k] = cells[q];
    const double d = (p.values(i, k) - before.values(i, k)) / sigma(k);
    ne.signature(static_cast<Eigen::Index>(q)) = d;
    s2(k) += d * d;
    mx(k) = std::max(mx(k), std::abs(d));
    ++n(k);
  }
  for (Eigen::Index k = 0; k < C; ++k) {
    ChannelNumerics ch;
    ch.channel = t.channels[static_cast<size_t>(k)];
    ch.rms = n(k) ? std::sqrt(s2(k) / n(k)) : 0.0;
    ch.max = mx(k);
    if (ch.rms >= ne.worst) {
      ne.worst = ch.rms;
      ne.worst_channel = ch.channel;
    }
    ne.channels.push_back(ch);
  }
  ne.rms = cells.empty() ? 0.0 : ne.signature.norm() / std::sqrt(static_cast<double>(cells.size()));
  if (quasi_static) {
    ne.suggested_nodes = 0;
  } else {
    // Baseline error ~ 4/3 of the change (second order); elements scale it by (n / N)^2.
    // Capped at the node limit before the cast: an infinite or huge change (a channel whose noise
    // is near the smallest double) must not overflow the int.
    const double e = 4.0 / 3.0 * ne.worst;
    const double nn = 1.0 + std::ceil((ne.nodes - 1) * std::sqrt(e / 0.2));
    ne.suggested_nodes = e <= 0.2                                                 ? ne.nodes
                         : !(nn < static_cast<double>(limits::kMaxNodesPerCable)) ? limits::kMaxNodesPerCable
                                                                                  : static_cast<int>(nn);
  }
  ne.ok = true;
  ne.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  return ne;
}

}  // namespace

namespace {

// Where the baseline's chi^2 lies (per channel, forced / free, strongest band) and whether any fit
// came near the noise (error <= 3).
Dominance Dominate(const Eigen::MatrixXd& R, const std::vector<int>& forced, const DynamicDiagnosis& d) {
  Dominance m;
  double total = 0.0, in_forced = 0.0;
  std::vector<double> per(static_cast<size_t>(R.cols()), 0.0);
  for (Eigen::Index i = 0; i < R.rows(); ++i)
    for (Eigen::Index k = 0; k < R.cols(); ++k) {
      const double r = R(i, k);
      if (!std::isfinite(r)) continue;
      per[static_cast<size_t>(k)] += r * r;
      total += r * r;
      if (static_cast<size_t>(i) < forced.size() && forced[static_cast<size_t>(i)]) in_forced += r * r;
    }
  if (total > 0.0) {
    for (size_t k = 0; k < per.size() && k < d.channels.size(); ++k)
      m.channels.emplace_back(d.channels[k], per[k] / total);
    std::sort(m.channels.begin(), m.channels.end(),
              [](const auto& a, const auto& b) { return a.second > b.second; });
    m.forced_fraction = in_forced / total;
    m.free_fraction = 1.0 - m.forced_fraction;
  }
  for (const BandError& b : d.bands)
    if (b.fraction > m.band.fraction) m.band = b;
  double best = d.error;
  for (const CandidateFit& f : d.ranking)
    if (f.name != "discretisation" && std::isfinite(f.error_after)) best = std::min(best, f.error_after);
  for (const auto& s : d.steps)
    if (std::isfinite(s.error)) best = std::min(best, s.error);
  m.best_error_after = best;
  m.far_above_noise = best > 3.0;
  return m;
}

// c with every cable's elements refined by (to - 1) / (from - 1), from the largest nodes per cable.
Case WithNodes(const Case& c, int from, int to) {
  Case r = c;
  const double f = static_cast<double>(to - 1) / static_cast<double>(std::max(1, from - 1));
  auto scale = [&](int n) { return std::max(n, 1 + static_cast<int>(std::lround((n - 1) * f))); };
  for (Cable& cb : r.cables) cb.nodes = scale(cb.nodes);
  r.discretization.nodes = scale(r.discretization.nodes);
  return r;
}

}  // namespace

DynamicDiagnosis DiagnoseDynamic(const Case& c_in, const DynamicTable& t, const Eigen::VectorXd& sigma,
                                 const DynamicDiagnosisOptions& opt) {
  const auto wall0 = std::chrono::steady_clock::now();
  Case c = FreezeCommandedLengths(c_in);
  const SimulationSettings s = CompareSimulationSettings(c, t);
  const Eigen::Index K = t.values.rows(), C = t.values.cols();
  // Cell order: sample-major (row i, channel k) over measured cells.
  std::vector<std::pair<Eigen::Index, Eigen::Index>> cells;
  for (Eigen::Index i = 0; i < K; ++i)
    for (Eigen::Index k = 0; k < C; ++k)
      if (std::isfinite(t.values(i, k))) cells.emplace_back(i, k);
  auto whiten = [&](const Eigen::MatrixXd& m) {
    Eigen::VectorXd r(static_cast<Eigen::Index>(cells.size()));
    for (size_t q = 0; q < cells.size(); ++q) {
      const auto [i, k] = cells[q];
      r(static_cast<Eigen::Index>(q)) = (t.values(i, k) - m(i, k)) / sigma(k);
    }
    return r;
  };
  auto residuals_of = [&](const DynamicPrediction& p) {
    ResidualSet rs;
    rs.ok = p.ok;
    rs.message = p.message;
    if (p.ok) rs.r = whiten(p.values);
    return rs;
  };
  DynamicPrediction before;  // the case as given (run below): Diagnose's first calls are with c itself
  const ResidualFunction residuals = [&](const Case& k) {
    return residuals_of(&k == &c && before.ok ? before : PredictDynamic(k, t, s));
  };

  // The surrogate of the screening (DiagnosisOptions::surrogate): the same case on the
  // quasi_static scheme, its own integrator choice. Only the changes a candidate makes are taken
  // from it, so the effects it cannot run (EffectSpec::cable_nodes_only) are left out of it.
  SimulationSettings s_qs = s;
  s_qs.integrator = "auto";
  const ResidualFunction quasi_static = [&](const Case& k) {
    Case q = k;
    q.discretization.scheme = Scheme::kQuasiStatic;
    RemoveCableNodeEffects(q);
    return residuals_of(PredictDynamic(q, t, s_qs));
  };

  // Sensor candidates reuse the current model's trajectory: only the readings change.
  Trajectory physics;
  bool physics_ok = false;
  std::string physics_message;
  auto set_physics = [&](const Case& k) {
    if (&k == &c && before.ok) {
      physics_ok = true;
      physics = before.trajectory;
      return;
    }
    const DynamicPrediction p = PredictDynamic(k, t, s);
    physics_ok = p.ok;
    physics_message = p.message;
    physics = p.trajectory;
  };
  const ResidualFunction output_residuals = [&](const Case& k) {
    ResidualSet rs;
    rs.ok = physics_ok;
    rs.message = physics_message;
    if (physics_ok) rs.r = whiten(SensorReadings(k, physics, t.t, t.channels));
    return rs;
  };

  DynamicDiagnosis d;
  auto run0 = std::chrono::steady_clock::now();
  before = PredictDynamic(c, t, s);
  double run_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - run0).count();
  if (!before.ok)
    throw Error(c.path, 0, "", "a model run of the case as given", before.message,
                ErrorCategory::kSolverFailure);
  DiagnosisOptions o;
  if (opt.numerics && opt.auto_nodes <= 0) {
    // Beside the first ranking, on a thread of its own (DiagnosisOptions::numerics).
    o.numerics = [&, progress = opt.progress]() -> Eigen::VectorXd {
      if (progress)
        progress("numerics: the baseline again with twice the nodes and rtol / 10 (beside the screening)");
      d.numerics = EstimateNumerics(c, t, sigma, s, before, cells);
      if (progress) progress("numerics: done");
      return d.numerics.ok ? d.numerics.signature : Eigen::VectorXd();
    };
  } else if (opt.numerics) {
    if (opt.progress) opt.progress("numerics: the baseline again with twice the nodes and rtol / 10");
    d.numerics = EstimateNumerics(c, t, sigma, s, before, cells);
    // --auto-nodes: refine to the suggested resolution (within the node and time limits), re-estimate.
    const int from = d.numerics.nodes;
    std::string stop;
    const int cap = std::min(opt.auto_nodes, (limits::kMaxNodesPerCable + 1) / 2);
    for (int round = 0; opt.auto_nodes > 0 && d.numerics.ok; ++round) {
      const NumericsEstimate& ne = d.numerics;
      if (ne.suggested_nodes <= ne.nodes) {
        stop = "converged: the model's own error is below 0.2 noise units";
        break;
      }
      if (ne.nodes >= cap) {
        stop = "the node cap (" + std::to_string(cap) + " nodes per cable)";
        break;
      }
      if (round == 3) {
        stop = "three refinements";
        break;
      }
      int to = std::min(ne.suggested_nodes, cap);
      const double per_node2 = run_seconds / (static_cast<double>(ne.nodes) * ne.nodes);
      if (per_node2 * to * to > opt.auto_nodes_seconds) {
        to = std::max(ne.nodes, static_cast<int>(std::sqrt(opt.auto_nodes_seconds / per_node2)));
        char budget[64];
        std::snprintf(budget, sizeof budget, "the time budget (%g s per model run)", opt.auto_nodes_seconds);
        stop = budget;
        if (to <= ne.nodes) break;
      }
      if (opt.progress)
        opt.progress("numerics: refining the case to " + std::to_string(to) +
                     " nodes per cable (--auto-nodes)");
      const Case refined = WithNodes(c, ne.nodes, to);
      run0 = std::chrono::steady_clock::now();
      DynamicPrediction p = PredictDynamic(refined, t, s);
      if (!p.ok) {
        stop = "the run at " + std::to_string(to) + " nodes failed: " + p.message;
        break;
      }
      run_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - run0).count();
      c = refined;
      before = std::move(p);
      d.numerics = EstimateNumerics(c, t, sigma, s, before, cells);
      if (!stop.empty()) break;  // the time budget held it short: no further round
    }
    if (opt.auto_nodes > 0) {
      d.numerics.auto_from = d.numerics.nodes != from ? from : 0;
      d.numerics.auto_stop = stop;
    }
  }
  if (d.numerics.ok) o.numerical_signature = d.numerics.signature;
  // Out of sample: the steps are refitted on the first 70 % of the record and must predict the rest.
  const double t_split = t.t(0) + 0.7 * (t.t(K - 1) - t.t(0));
  o.holdout.reserve(cells.size());
  for (const auto& [i, k] : cells) o.holdout.push_back(t.t(i) > t_split ? 1 : 0);
  // Each channel is a series: significance counts the residuals' autocorrelation.
  o.series.reserve(cells.size());
  for (const auto& [i, k] : cells) o.series.push_back(static_cast<int>(k));
  o.set_physics = set_physics;
  o.output_residuals = output_residuals;
  o.candidates = opt.candidates;
  o.stepwise = opt.stepwise;
  o.max_steps = opt.max_steps;
  o.progress = opt.progress;
  o.grid = 0;
  o.global_grid = opt.global_grid;
  o.continuation = true;  // the cells are sample-major
  o.threads = opt.threads;
  if (opt.quasi_static_screening && c.discretization.scheme != Scheme::kQuasiStatic)
    o.surrogate = quasi_static;
  static_cast<Diagnosis&>(d) = Diagnose(c, DynamicCandidates(c, t), residuals, o);  // d.numerics stays
  d.channels = t.channels;
  d.sigma = sigma;

  d.model = before.values;
  // The fitted model's readings (every cell, the unmeasured ones too), beside the analyses below;
  // with no step it is the case as given.
  std::future<DynamicPrediction> after;
  if (!d.steps.empty())
    after = std::async(std::launch::async, [&] { return PredictDynamic(d.fitted, t, s); });
  else
    d.model_after = before.values;

  // ---- where it fails.
  const Eigen::MatrixXd R = WhitenedResiduals(t, d.model, sigma);
  const ModelInputs inputs = InputsAtSamples(c, before.trajectory, t);
  const std::vector<int> forced = ForcedSamples(t, inputs);
  d.windows = Windows(t, R, forced);
  std::vector<double> dts;
  for (Eigen::Index i = 1; i < K; ++i) dts.push_back(t.t(i) - t.t(i - 1));
  const double dt = Median(dts);
  d.channel = PerChannel(t, R, sigma, forced, inputs, dt);
  if (opt.modes) {
    try {
      d.modes = CalcModes(c, 0.0, s.model, 60);
    } catch (const Error& e) {
      d.modes.ok = false;
      d.modes.message = e.what();
    }
  }
  ResidualSpectrum(R, dt, d.n, d.modes.ok ? BodyModes(d.modes) : std::vector<Mode>{}, &d.bands, &d.peaks);
  EvidenceTimeline(cells, K, d);
  d.dominance = Dominate(R, forced, d);
  if (after.valid()) {
    const DynamicPrediction a = after.get();
    d.model_after = a.ok ? a.values : Eigen::MatrixXd::Constant(K, C, NAN);
  }
  d.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  return d;
}

}  // namespace cdpm

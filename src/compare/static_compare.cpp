#include "cdpm/compare/static_compare.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "cdpm/core/error.hpp"
#include "cdpm/io/csv.hpp"
#include "cdpm/statics/inverse_statics.hpp"
#include "cdpm/statics/stiffness.hpp"

namespace cdpm {
namespace {

const char* kPoseCols[6] = {"x", "y", "z", "alpha", "beta", "gamma"};
const char* kStiffCols[6] = {"Kxx", "Kyy", "Kzz", "Kxy", "Kxz", "Kyz"};
const int kStiffIdx[6][2] = {{0, 0}, {1, 1}, {2, 2}, {0, 1}, {0, 2}, {1, 2}};

double Chi2(const Eigen::MatrixXd& meas, const Eigen::MatrixXd& model, const Eigen::VectorXd& sigma, int* count) {
  double s = 0.0;
  int n = 0;
  for (Eigen::Index i = 0; i < meas.rows(); ++i) {
    for (Eigen::Index k = 0; k < meas.cols(); ++k) {
      if (std::isnan(meas(i, k))) continue;
      const double r = std::isnan(model(i, k)) ? 1e6 : (meas(i, k) - model(i, k)) / sigma(k);
      s += r * r;
      ++n;
    }
  }
  if (count) *count = n;
  return s;
}

// Golden-section minimisation of a unimodal-enough function on [lo, hi] (evaluates a grid
// first so a non-unimodal chi^2 does not trap it in a far local minimum).
double Minimise(const std::function<double(double)>& f, double lo, double hi, double* fmin) {
  const int grid = 9;
  double best_x = lo, best_f = std::numeric_limits<double>::infinity();
  for (int k = 0; k <= grid; ++k) {
    const double x = lo + (hi - lo) * k / grid, v = f(x);
    if (v < best_f) { best_f = v; best_x = x; }
  }
  double a = std::max(lo, best_x - (hi - lo) / grid), b = std::min(hi, best_x + (hi - lo) / grid);
  const double g = 0.5 * (std::sqrt(5.0) - 1.0);
  double c = b - g * (b - a), d = a + g * (b - a), fc = f(c), fd = f(d);
  for (int it = 0; it < 60 && (b - a) > 1e-10 * (hi - lo); ++it) {
    if (fc < fd) { b = d; d = c; fd = fc; c = b - g * (b - a); fc = f(c); }
    else { a = c; c = d; fc = fd; d = a + g * (b - a); fd = f(d); }
  }
  const double x = fc < fd ? c : d, fx = std::min(fc, fd);
  if (fx < best_f) { best_f = fx; best_x = x; }
  *fmin = best_f;
  return best_x;
}

}  // namespace

StaticTable ReadStaticTable(const std::string& path, const Case& c) {
  const CsvTable csv = ReadCsv(path);
  StaticTable t;
  t.path = path;
  const int npose = c.dof() == 6 ? 6 : 3;
  std::vector<int> pose_idx(npose, -1);
  for (int k = 0; k < npose; ++k) {
    pose_idx[k] = csv.ColumnIndex(kPoseCols[k]);
    if (pose_idx[k] < 0) throw Error(path, 1, kPoseCols[k], "a pose column for every row of a static table", "none");
  }
  std::vector<int> chan_idx;
  for (size_t k = 0; k < csv.columns.size(); ++k) {
    const std::string& name = csv.columns[k];
    bool is_pose = false;
    for (int p = 0; p < 6; ++p) is_pose = is_pose || name == kPoseCols[p];
    if (is_pose) {
      if (npose == 3 && (name == "alpha" || name == "beta" || name == "gamma"))
        throw Error(path, 1, name, "no orientation columns for a point mass", "'" + name + "'");
      continue;
    }
    bool known = false;
    for (const char* s : kStiffCols) known = known || name == s;
    if (name.size() >= 2 && (name[0] == 'T' || name[0] == 'P' || name[0] == 'L')) {
      try {
        const int j = std::stoi(name.substr(1));
        known = known || (j >= 1 && j <= c.num_cables() && std::to_string(j) == name.substr(1));
      } catch (...) {
      }
    }
    if (!known) {
      throw Error(path, 1, name, "T1..Tn, P1..Pn, L1..Ln or Kxx, Kyy, Kzz, Kxy, Kxz, Kyz (n = " +
                  std::to_string(c.num_cables()) + ")", "'" + name + "'");
    }
    t.channels.push_back(name);
    chan_idx.push_back(static_cast<int>(k));
  }
  if (t.channels.empty()) throw Error(path, 1, "", "at least one measured column", "pose columns only");
  t.values.resize(csv.values.rows(), static_cast<Eigen::Index>(t.channels.size()));
  for (Eigen::Index i = 0; i < csv.values.rows(); ++i) {
    Vector6d q = Vector6d::Zero();
    for (int k = 0; k < npose; ++k) {
      q(k) = csv.values(i, pose_idx[k]);
      if (std::isnan(q(k))) throw Error(path, static_cast<int>(i) + 2, kPoseCols[k], "a value", "an empty cell");
    }
    t.poses.push_back(q);
    for (size_t k = 0; k < chan_idx.size(); ++k) t.values(i, static_cast<Eigen::Index>(k)) = csv.values(i, chan_idx[k]);
  }
  return t;
}

Eigen::MatrixXd PredictStatic(const Case& c, const StaticTable& t) {
  const StaticSettings s = StaticSettingsFromCase(c);
  Eigen::MatrixXd out = Eigen::MatrixXd::Constant(static_cast<Eigen::Index>(t.poses.size()),
                                                  static_cast<Eigen::Index>(t.channels.size()), NAN);
  for (size_t i = 0; i < t.poses.size(); ++i) {
    const Pose pose = c.dof() == 6 ? Pose::FromVector(t.poses[i]) : Pose::FromPosition(t.poses[i].head<3>());
    const StaticsResult r = SolveInverseStatics(c, s, pose);
    if (!r.ok()) continue;
    const Stiffness K = CalcStiffness(c, pose, r.cables, {true, s.geometric_factor});
    for (size_t k = 0; k < t.channels.size(); ++k) {
      const std::string& ch = t.channels[k];
      double v = NAN;
      for (int m = 0; m < 6; ++m) {
        if (ch == kStiffCols[m]) v = K.K(kStiffIdx[m][0], kStiffIdx[m][1]);
      }
      if (std::isnan(v)) {
        const int j = std::stoi(ch.substr(1)) - 1;
        v = ch[0] == 'T' ? r.cables[j].tension_A : ch[0] == 'P' ? r.cables[j].tension_B : r.lengths(j);
      }
      out(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(k)) = v;
    }
  }
  return out;
}

Eigen::VectorXd ChannelNoise(const StaticTable& t, const std::map<std::string, double>& given) {
  Eigen::VectorXd sigma(static_cast<Eigen::Index>(t.channels.size()));
  for (size_t k = 0; k < t.channels.size(); ++k) {
    const auto it = given.find(t.channels[k]);
    if (it != given.end()) {
      sigma(static_cast<Eigen::Index>(k)) = it->second;
      continue;
    }
    std::vector<double> v;
    for (Eigen::Index i = 0; i < t.values.rows(); ++i) {
      if (!std::isnan(t.values(i, static_cast<Eigen::Index>(k)))) v.push_back(t.values(i, static_cast<Eigen::Index>(k)));
    }
    double s2 = 0.0;
    int n = 0;
    for (size_t i = 2; i < v.size(); ++i, ++n) s2 += std::pow(v[i] - 2.0 * v[i - 1] + v[i - 2], 2);
    if (n == 0) throw Error(t.path, 0, t.channels[k], "three or more values to estimate its noise (or --noise)", std::to_string(v.size()));
    sigma(static_cast<Eigen::Index>(k)) = std::sqrt(s2 / n / 6.0);
  }
  return sigma;
}

std::vector<StaticCandidate> StaticCandidates(const Case& c) {
  // A length scale of the rig for the extra length and the pose offset ranges.
  double span = 0.0;
  for (const Cable& cb : c.cables) span = std::max(span, (cb.anchor_W - c.end_effector.pose.head<3>()).norm());
  std::vector<StaticCandidate> v;
  v.push_back({"cable_sag", "weight_factor", 0.0, 1.0, false, [](Case& k, double x) {
                 k.effects.cable.cable_sag = {true, x};
                 for (CableType& t : k.cable_types) t.effects.cable_sag.listed = false;
               }});
  v.push_back({"geometric_stiffness", "factor", 0.0, 1.0, false,
               [](Case& k, double x) { k.effects.geometric_stiffness = {true, x}; }});
  v.push_back({"extra_length", "length", 0.0, 2.0 * span, false, [](Case& k, double x) {
                 k.effects.cable.extra_length = {true, x};
                 for (CableType& t : k.cable_types) t.effects.extra_length.listed = false;
               }});
  v.push_back({"EA", "relative_change", -0.5, 0.5, true, [](Case& k, double x) {
                 for (CableType& t : k.cable_types) t.EA *= 1.0 + x;
               }});
  v.push_back({"rho", "relative_change", -0.5, 1.0, true, [](Case& k, double x) {
                 for (CableType& t : k.cable_types) t.rho *= 1.0 + x;
               }});
  v.push_back({"mass", "relative_change", -0.5, 0.5, true,
               [](Case& k, double x) { k.end_effector.mass *= 1.0 + x; }});
  v.push_back({"pose_offset_z", "offset", -0.05 * span, 0.05 * span, true, [](Case& k, double x) {
                 // The rig's true positions sit dz above the modelled ones: shift the anchors down.
                 for (Cable& cb : k.cables) cb.anchor_W.z() -= x;
               }});
  return v;
}

StaticDiagnosis DiagnoseStatic(const Case& c, const StaticTable& t, const Eigen::VectorXd& sigma,
                               const StaticDiagnosisOptions& opt) {
  StaticDiagnosis d;
  d.channels = t.channels;
  d.sigma = sigma;
  std::vector<StaticCandidate> all = StaticCandidates(c);
  std::vector<StaticCandidate> cands;
  for (const auto& cd : all) {
    if (opt.candidates.empty() || std::find(opt.candidates.begin(), opt.candidates.end(), cd.name) != opt.candidates.end())
      cands.push_back(cd);
  }
  for (const std::string& name : opt.candidates) {
    bool found = false;
    for (const auto& cd : all) found = found || cd.name == name;
    if (!found) {
      std::string list;
      for (const auto& cd : all) list += (list.empty() ? "" : ", ") + cd.name;
      throw Error("", 0, "--candidates", "one of " + list, "'" + name + "'");
    }
  }
  // Bonferroni: a candidate is significant when its chi^2 drop beats the 95 % point of a
  // chi^2(1) over all candidates tried: P(chi^2_1 > x) = 0.05 / k.
  const double p = 0.05 / std::max<size_t>(1, cands.size());
  {
    double lo = 0.0, hi = 50.0;  // solve erfc(sqrt(x/2)) = p by bisection
    for (int it = 0; it < 100; ++it) {
      const double mid = 0.5 * (lo + hi);
      (std::erfc(std::sqrt(mid / 2.0)) > p ? lo : hi) = mid;
    }
    d.significance_threshold = 0.5 * (lo + hi);
  }

  Case current = c;
  auto chi2_of = [&](const Case& k, int* n) { return Chi2(t.values, PredictStatic(k, t), sigma, n); };
  int n_meas = 0;
  d.model = PredictStatic(current, t);
  const double chi2_0 = Chi2(t.values, d.model, sigma, &n_meas);
  d.error = std::sqrt(chi2_0 / std::max(1, n_meas));
  d.channel_rms.resize(sigma.size());
  d.channel_nrms.resize(sigma.size());
  for (Eigen::Index k = 0; k < sigma.size(); ++k) {
    double s = 0.0;
    int n = 0;
    for (Eigen::Index i = 0; i < t.values.rows(); ++i) {
      if (std::isnan(t.values(i, k)) || std::isnan(d.model(i, k))) continue;
      s += std::pow(t.values(i, k) - d.model(i, k), 2);
      ++n;
    }
    d.channel_rms(k) = n ? std::sqrt(s / n) : NAN;
    d.channel_nrms(k) = d.channel_rms(k) / sigma(k);
  }

  auto rank = [&](const Case& base, std::vector<StaticCandidate>& pool, double chi2_base) {
    std::vector<CandidateFit> fits;
    const Eigen::MatrixXd m0 = PredictStatic(base, t);
    std::vector<Eigen::VectorXd> signatures;
    for (const StaticCandidate& cd : pool) {
      if (opt.progress) opt.progress("fitting " + cd.name);
      CandidateFit f;
      f.name = cd.name;
      f.parameter = cd.parameter;
      f.is_parameter = cd.is_parameter;
      // Signature (whitened sensitivity) at zero; a probe at 10 % of the range where the slope
      // at zero vanishes (e.g. a quadratic effect).
      auto predict_at = [&](double x) {
        Case k = base;
        cd.apply(k, x);
        return PredictStatic(k, t);
      };
      double h = 1e-4 * (cd.hi - cd.lo);
      Eigen::MatrixXd m1 = predict_at(std::clamp(h, cd.lo, cd.hi));
      Eigen::VectorXd sig(t.values.size());
      auto fill_sig = [&](double step) {
        Eigen::Index q = 0;
        for (Eigen::Index i = 0; i < t.values.rows(); ++i)
          for (Eigen::Index k = 0; k < t.values.cols(); ++k, ++q)
            sig(q) = std::isnan(t.values(i, k)) ? 0.0 : (m1(i, k) - m0(i, k)) / step / sigma(k);
      };
      fill_sig(h);
      if (!(sig.norm() > 1e-9) || !sig.allFinite()) {
        h = 0.1 * (cd.hi - cd.lo);
        m1 = predict_at(std::clamp(h, cd.lo, cd.hi));
        fill_sig(h);
      }
      Eigen::VectorXd r(t.values.size());
      {
        Eigen::Index q = 0;
        for (Eigen::Index i = 0; i < t.values.rows(); ++i)
          for (Eigen::Index k = 0; k < t.values.cols(); ++k, ++q)
            r(q) = std::isnan(t.values(i, k)) ? 0.0 : (t.values(i, k) - m0(i, k)) / sigma(k);
      }
      const double jj = sig.squaredNorm();
      f.score = jj > 0.0 ? std::pow(sig.dot(r), 2) / jj : 0.0;
      signatures.push_back(sig.allFinite() ? sig : Eigen::VectorXd::Zero(sig.size()));
      // Bounded refit.
      double chi2_min = 0.0;
      auto obj = [&](double x) {
        Case k = base;
        cd.apply(k, x);
        return chi2_of(k, nullptr);
      };
      f.value = Minimise(obj, cd.lo, cd.hi, &chi2_min);
      const double e = 0.01 * (cd.hi - cd.lo);
      const double a = obj(std::max(cd.lo, f.value - e)), b = obj(std::min(cd.hi, f.value + e));
      const double curv = (a - 2.0 * chi2_min + b) / (e * e);
      f.stderr_ = curv > 0.0 ? std::sqrt(2.0 / curv) : NAN;
      f.error_after = std::sqrt(chi2_min / std::max(1, n_meas));
      f.delta_chi2 = chi2_base - chi2_min;
      f.bic = chi2_min + std::log(std::max(1, n_meas));
      f.significant = f.delta_chi2 > d.significance_threshold;
      fits.push_back(f);
    }
    for (size_t i = 0; i < fits.size(); ++i) {
      for (size_t j = 0; j < fits.size(); ++j) {
        if (i == j) continue;
        const double ni = signatures[i].norm(), nj = signatures[j].norm();
        if (!(ni > 0.0) || !(nj > 0.0)) continue;
        const double c2 = std::pow(signatures[i].dot(signatures[j]) / (ni * nj), 2);
        if (c2 > fits[i].confounding) {
          fits[i].confounding = c2;
          fits[i].confounded_with = fits[j].name;
        }
      }
    }
    std::stable_sort(fits.begin(), fits.end(), [](const CandidateFit& x, const CandidateFit& y) {
      return x.delta_chi2 > y.delta_chi2;
    });
    return fits;
  };

  d.ranking = rank(current, cands, chi2_0);
  // Verdict: the leader if significant; ambiguous when the runner-up explains nearly as much
  // (chi^2 within 2) with a nearly identical signature (cos^2 > 0.9).
  auto verdict = [&](const std::vector<CandidateFit>& fits, std::string* v, std::vector<std::string>* alts) {
    alts->clear();
    if (fits.empty() || !fits[0].significant) {
      *v = "none";
      return;
    }
    *v = fits[0].name;
    for (size_t k = 1; k < fits.size(); ++k) {
      if (fits[k].significant && fits[0].delta_chi2 - fits[k].delta_chi2 < 2.0 &&
          (fits[0].confounded_with == fits[k].name || fits[k].confounded_with == fits[0].name) &&
          std::max(fits[0].confounding, fits[k].confounding) > 0.9) {
        if (alts->empty()) alts->push_back(fits[0].name);
        alts->push_back(fits[k].name);
      }
    }
    if (!alts->empty()) *v = "ambiguous";
  };
  verdict(d.ranking, &d.verdict, &d.alternatives);

  d.fitted = current;
  if (d.verdict != "none" && d.verdict != "ambiguous") {
    std::vector<CandidateFit> fits = d.ranking;
    double chi2 = chi2_0;
    std::vector<StaticCandidate> pool = cands;
    while (!fits.empty() && fits[0].significant) {
      const CandidateFit best = fits[0];
      const auto it = std::find_if(pool.begin(), pool.end(), [&](const StaticCandidate& s) { return s.name == best.name; });
      it->apply(current, best.value);
      chi2 -= best.delta_chi2;
      d.steps.push_back({best.name, best.parameter, best.value, best.error_after});
      pool.erase(it);
      if (!opt.stepwise || pool.empty()) break;
      fits = rank(current, pool, chi2);
    }
    d.fitted = current;
  }
  return d;
}

}  // namespace cdpm

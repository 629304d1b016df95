#include "cdpm/compare/diagnosis.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <exception>
#include <future>
#include <limits>
#include <map>
#include <mutex>
#include <thread>

#include <Eigen/QR>
#include <Eigen/SVD>

#include "cdpm/core/error.hpp"

namespace cdpm {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr const char* kDiscretisation = "discretisation";

std::string FitLabel(const CandidateFit& f) {
  return f.parameter.empty() ? f.name : f.name + "." + f.parameter;
}

// Golden-section minimisation on [lo, hi] after a grid (so a non-unimodal chi^2 does not trap
// it in a far local minimum).
double MinimiseOnGrid(const std::function<double(double)>& f, double lo, double hi, int grid, double* fmin) {
  double best_x = lo, best_f = kInf;
  for (int k = 0; k <= grid; ++k) {
    const double x = lo + (hi - lo) * k / grid, v = f(x);
    if (v < best_f) {
      best_f = v;
      best_x = x;
    }
  }
  double a = std::max(lo, best_x - (hi - lo) / grid), b = std::min(hi, best_x + (hi - lo) / grid);
  const double g = 0.5 * (std::sqrt(5.0) - 1.0);
  double c = b - g * (b - a), d = a + g * (b - a), fc = f(c), fd = f(d);
  for (int it = 0; it < 60 && (b - a) > 1e-10 * (hi - lo); ++it) {
    if (fc < fd) {
      b = d;
      d = c;
      fd = fc;
      c = b - g * (b - a);
      fc = f(c);
    } else {
      a = c;
      c = d;
      fc = fd;
      d = a + g * (b - a);
      fd = f(d);
    }
  }
  const double x = fc < fd ? c : d, fx = std::min(fc, fd);
  if (fx < best_f) {
    best_f = fx;
    best_x = x;
  }
  *fmin = best_f;
  return best_x;
}

// The model runs of a ranking that failed (a solver failure, non-finite residuals), by candidate:
// reported (CandidateFit::failed_runs), never silent. Shared by the threads' evaluators.
struct FailureLog {
  std::mutex m;
  std::map<std::string, std::pair<int, std::string>> by_label;  // name.parameter -> count, last message
  void Add(const std::string& label, const std::string& message) {
    const std::lock_guard<std::mutex> lock(m);
    auto& [count, last] = by_label[label];
    ++count;
    last = message;
  }
};

struct Evaluator {
  const Case* base = nullptr;
  const ResidualFunction* f = nullptr;
  const ResidualFunction* output = nullptr;  // for output_only candidates (may be empty)
  int* count = nullptr;
  std::atomic<int>* live = nullptr;  // every thread's runs as they happen (progress messages)
  // DiagnosisOptions::surrogate for Candidate::surrogate ones (null: the full model for all):
  // r0 + s(k) - s0, r0 the full model's residuals at *base and s0 the surrogate's.
  const ResidualFunction* sur = nullptr;
  const Eigen::VectorXd* sur0 = nullptr;
  const Eigen::VectorXd* r0 = nullptr;
  std::atomic<int>* sur_count = nullptr;
  // GaussNewtonRefit may run the next Jacobian's point beside a trial step (more than one
  // thread allowed: a long refit that runs alone then uses a second core).
  bool speculate = false;
  FailureLog* failures = nullptr;
  // Residuals with the candidate at x (NaN-free or ok = false).
  ResidualSet At(const Candidate& cd, double x) const {
    Case k = *base;
    cd.apply(k, x);
    const bool shortcut = cd.output_only && output && *output;
    const bool cheap = !shortcut && cd.surrogate && sur;
    if (cheap) {
      ++*sur_count;
    } else if (!shortcut) {
      ++*count;
      if (live) ++*live;
    }
    ResidualSet r = shortcut ? (*output)(k) : cheap ? (*sur)(k) : (*f)(k);
    if (cheap && r.ok) {
      if (r.r.size() == r0->size())
        r.r = *r0 + (r.r - *sur0);
      else
        r = {{}, false, "the surrogate model's residuals have the wrong size"};
    }
    if (r.ok && !r.r.allFinite()) {
      r.ok = false;
      r.message = "non-finite residuals";
    }
    if (!r.ok && failures) {
      char at[64];
      std::snprintf(at, sizeof at, "%s%.6g: ", cheap ? "quasi-static model at " : "at ", x);
      // The key FitLabel gives the candidate's fit (Rank matches the two).
      failures->Add(cd.parameter.empty() ? cd.name : cd.name + "." + cd.parameter, at + r.message);
    }
    return r;
  }
  double Chi2(const Candidate& cd, double x) const {
    const ResidualSet r = At(cd, x);
    return r.ok ? r.r.squaredNorm() : kInf;
  }
  // The same, with every candidate on the full model.
  Evaluator Full() const {
    Evaluator e = *this;
    e.sur = nullptr;
    return e;
  }
};

// Runs body(i, evaluator) for i < n on up to `threads` threads (0: the hardware's), each with
// its own copy of `ev` counting into its own counter; the counts are added to ev's at the end.
// The model evaluations are independent (every run builds its own system and solver).
// Exceptions are rethrown on the calling thread.
template <class Body>
void ParallelFor(size_t n, int threads, const Evaluator& ev, const Body& body) {
  size_t nt = threads > 0 ? static_cast<size_t>(threads) : std::max(1u, std::thread::hardware_concurrency());
  nt = std::min(nt, n);
  if (nt <= 1) {
    for (size_t i = 0; i < n; ++i) body(i, ev);
    return;
  }
  std::atomic<size_t> next{0};
  std::vector<int> counts(nt, 0);
  std::vector<std::exception_ptr> errors(nt);
  std::vector<std::thread> pool;
  for (size_t w = 0; w < nt; ++w) {
    pool.emplace_back([&, w] {
      Evaluator mine = ev;
      mine.count = &counts[w];
      try {
        for (size_t i = next++; i < n; i = next++) body(i, mine);
      } catch (...) {
        errors[w] = std::current_exception();
        next = n;
      }
    });
  }
  for (std::thread& t : pool) t.join();
  for (size_t w = 0; w < nt; ++w) *ev.count += counts[w];
  for (const std::exception_ptr& e : errors)
    if (e) std::rethrow_exception(e);
}

// d(model)/dx whitened = -d r / dx, one-sided within the bounds; empty when the step fails.
Eigen::VectorXd Signature(const Evaluator& ev, const Candidate& cd, double x, const Eigen::VectorXd& r_x,
                          double h) {
  const double dir = x + h <= cd.hi ? 1.0 : -1.0;
  if (dir < 0.0 && x - h < cd.lo) return {};
  const ResidualSet r1 = ev.At(cd, x + dir * h);
  if (!r1.ok) return {};
  return -(r1.r - r_x) / (dir * h);
}

}  // namespace

void CheckFiniteResiduals(const Eigen::VectorXd& r) {
  Eigen::Index worst = -1;
  for (Eigen::Index q = 0; q < r.size(); ++q) {
    if (!std::isfinite(r(q))) {
      worst = q;
      break;
    }
  }
  // Finite cells whose squares overflow (a column on a scale 1e-300 of the model's, a noise
  // level below the number range) give chi^2 = inf: an error of inf is no comparison either.
  if (worst < 0 && std::isfinite(r.squaredNorm())) return;
  if (worst < 0) r.cwiseAbs().maxCoeff(&worst);
  char found[160];
  std::snprintf(found, sizeof found, "whitened residual %g at cell %ld of %ld (chi^2 %g)", r(worst),
                static_cast<long>(worst) + 1, static_cast<long>(r.size()), r.squaredNorm());
  throw Error("", 0, "",
              "measured values and noise levels whose whitened residuals (measured - model) / sigma have a "
              "finite sum of squares",
              found, ErrorCategory::kBadInput);
}

namespace {

// Bounded Gauss-Newton on several candidates at once (booleans held fixed), from `values`, at
// most `iterations`; standard errors from (J^T J)^-1. False when no model run succeeded (values
// unchanged). r_start (optional): the residuals at `values`, known already (one run saved).
// held (optional, one flag per cell): those cells are left out of the fit (zero in the normal
// equations and in chi^2), and *r_out still has them (the held-out check needs no further run).
bool JointRefit(const Case& c, const std::vector<Candidate>& cands, const ResidualFunction& residuals,
                std::vector<double>* values, std::vector<double>* se, Eigen::VectorXd* r_out, int* count,
                int iterations = 4, const Eigen::VectorXd* r_start = nullptr,
                const std::vector<char>* held = nullptr, const Eigen::MatrixXd* J_start = nullptr) {
  const size_t m = cands.size();
  auto build = [&](const std::vector<double>& x) {
    Case k = c;
    for (size_t i = 0; i < m; ++i) cands[i].apply(k, x[i]);
    return k;
  };
  auto fitted = [&](Eigen::VectorXd r) {
    if (held)
      for (Eigen::Index q = 0; q < r.size(); ++q)
        if ((*held)[static_cast<size_t>(q)]) r(q) = 0.0;
    return r;
  };
  // *r: all the cells; *rf: those fitted.
  auto eval = [&](const std::vector<double>& x, Eigen::VectorXd* r, Eigen::VectorXd* rf) {
    ++*count;
    const ResidualSet rs = residuals(build(x));
    if (!rs.ok || !rs.r.allFinite()) return false;
    if (held && held->size() != static_cast<size_t>(rs.r.size())) return false;
    *r = rs.r;
    *rf = fitted(rs.r);
    return true;
  };
  std::vector<double> x = *values;
  Eigen::VectorXd r, rf;
  if (r_start && (!held || held->size() == static_cast<size_t>(r_start->size()))) {
    r = *r_start;
    rf = fitted(r);
  } else if (!eval(x, &r, &rf)) {
    return false;
  }
  se->assign(m, NAN);
  Eigen::MatrixXd J;
  for (int it = 0; it < iterations; ++it) {
    J = Eigen::MatrixXd::Zero(r.size(), static_cast<Eigen::Index>(m));
    if (it == 0 && J_start && J_start->rows() == r.size() &&
        J_start->cols() == static_cast<Eigen::Index>(m)) {
      J = *J_start;
      if (held)
        for (Eigen::Index q = 0; q < r.size(); ++q)
          if ((*held)[static_cast<size_t>(q)]) J.row(q).setZero();
    } else {
      for (size_t i = 0; i < m; ++i) {
        const Candidate& cd = cands[i];
        if (cd.discrete) continue;
        const double h = cd.step > 0.0 ? cd.step : 1e-4 * (cd.hi - cd.lo);
        const double dir = x[i] + h <= cd.hi ? 1.0 : -1.0;
        std::vector<double> xh = x;
        xh[i] += dir * h;
        Eigen::VectorXd rh, rhf;
        if (eval(xh, &rh, &rhf)) J.col(static_cast<Eigen::Index>(i)) = -(rhf - rf) / (dir * h);
      }
    }
    const Eigen::VectorXd dx = J.colPivHouseholderQr().solve(rf);
    // As GaussNewtonRefit: a step predicted to move the model by less than tol (noise units,
    // the square root of the chi^2 it would gain) is not run (the model's own noise decides it).
    const double tol = std::max(0.05, std::sqrt(1e-6 * rf.squaredNorm()));
    if ((J * dx).norm() < tol) break;
    bool improved = false;
    double scale = 1.0, moved = 0.0;
    for (int bt = 0; bt < 4 && !improved; ++bt, scale *= 0.5) {
      std::vector<double> xn = x;
      for (size_t i = 0; i < m; ++i) {
        if (!cands[i].discrete)
          xn[i] = std::clamp(x[i] + scale * dx(static_cast<Eigen::Index>(i)), cands[i].lo, cands[i].hi);
      }
      Eigen::VectorXd rn, rnf;
      if (eval(xn, &rn, &rnf) && rnf.squaredNorm() < rf.squaredNorm()) {
        Eigen::VectorXd step(static_cast<Eigen::Index>(m));
        for (size_t i = 0; i < m; ++i) step(static_cast<Eigen::Index>(i)) = xn[i] - x[i];
        moved = (J * step).norm();
        x = xn;
        r = rn;
        rf = rnf;
        improved = true;
      }
    }
    if (!improved || moved < tol) break;
  }
  const Eigen::MatrixXd JtJ = J.transpose() * J;
  const Eigen::MatrixXd cov = JtJ.completeOrthogonalDecomposition().pseudoInverse();
  for (size_t i = 0; i < m; ++i) {
    const double v = cov(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(i));
    (*se)[i] = cands[i].discrete || !(v > 0.0) ? NAN : std::sqrt(v);
  }
  *values = x;
  *r_out = r;
  return true;
}

}  // namespace

Candidate MakeCandidate(std::string name, std::string parameter, double lo, double hi, bool is_parameter,
                        double base, std::function<void(Case&, double)> apply) {
  Candidate cd;
  cd.name = std::move(name);
  cd.parameter = std::move(parameter);
  cd.lo = lo;
  cd.hi = hi;
  cd.is_parameter = is_parameter;
  cd.base = base;
  cd.apply = std::move(apply);
  return cd;
}

// ParameterCandidates: src/compare/candidates.cpp (from the correction registry).

std::vector<Candidate> SelectCandidates(const std::vector<Candidate>& all,
                                        const std::vector<std::string>& names) {
  if (names.empty()) return all;
  std::vector<Candidate> out;
  for (const std::string& name : names) {
    bool found = false;
    for (const Candidate& cd : all) {
      if (cd.name == name) {
        out.push_back(cd);
        found = true;
      }
    }
    if (!found) {
      std::string list;
      for (const Candidate& cd : all) {
        if (list.find(cd.name) == std::string::npos) list += (list.empty() ? "" : ", ") + cd.name;
      }
      throw Error("", 0, "candidates", "one of " + list, "'" + name + "'");
    }
  }
  return out;
}

double SignificanceThreshold(int candidates) {
  const double p = 0.05 / std::max(1, candidates);
  double lo = 0.0, hi = 100.0;  // P(chi^2_1 > x) = erfc(sqrt(x / 2)) = p, by bisection
  for (int it = 0; it < 100; ++it) {
    const double mid = 0.5 * (lo + hi);
    (std::erfc(std::sqrt(mid / 2.0)) > p ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

namespace {

// One ranking of `pool` on the model `current` (residuals r0), the state its steps share.
struct Ranking {
  const std::vector<Candidate>& pool;
  const Eigen::VectorXd& r0;
  const DiagnosisOptions& opt;
  double chi2_0 = 0.0, ln_n = 0.0;
  double significance_threshold = 0.0;  // the first ranking's (leaders are chosen against it)
  int n = 0, step = 1;
  Eigen::MatrixXd Qb;  // orthonormal basis of the signatures fitted already (projected out)
  std::vector<CandidateFit> fits;
  std::vector<double> chi2_probe;
  // Global refits left above the noise: the continuation's start (ContinuationStart; see
  // ContinueRefits), one residual vector each.
  std::vector<std::pair<double, Eigen::VectorXd>> continuation_start;
  // DiagnosisOptions::surrogate in use: leaders and global candidates get the cheap stage only
  // (a fit on the surrogate, or the linear estimate of a candidate it does not model), `pending`
  // until PromoteSurrogateFits refits the best of them with the full model.
  bool cheap_stage = false;
  std::vector<char> pending;
  // The leader with the largest delta chi^2 of those whose full-model refit explains the record
  // (error <= kExplainedError); -1: none (or not known yet: the leaders are refitted first).
  int explainer = -1;
  std::mutex progress_mutex;
  const std::atomic<int>* runs = nullptr;      // model runs of the whole diagnosis so far
  const std::atomic<int>* sur_runs = nullptr;  // surrogate runs of this ranking
  int sur_before = 0;                          // and of the rankings before it

  Ranking(const std::vector<Candidate>& pool_, const Eigen::VectorXd& r0_, const DiagnosisOptions& opt_)
      : pool(pool_),
        r0(r0_),
        opt(opt_),
        fits(pool_.size()),
        chi2_probe(pool_.size(), kInf),
        continuation_start(pool_.size()),
        pending(pool_.size(), 0) {}

  void Progress(const std::string& msg) {
    if (!opt.progress) return;
    const std::lock_guard<std::mutex> lock(progress_mutex);
    std::string done;
    if (runs) done = std::to_string(runs->load()) + " model runs";
    if (runs && sur_runs) done += " (+" + std::to_string(sur_before + sur_runs->load()) + " quasi-static)";
    opt.progress((runs ? done + " done; " : std::string()) + msg);
  }
  Eigen::VectorXd Project(const Eigen::VectorXd& s) const { return s - Qb * (Qb.transpose() * s); }
  double ErrorOf(double chi2) const { return std::sqrt(chi2 / std::max(1, n)); }
};

// CandidateFit::inflation: s^T P s / s^T s, P the residual's autocorrelation within each series
// (lags up to a fifth of the series, at most 400, Bartlett-weighted so that P stays positive),
// floored at 1. The shape of the residual, not its size: chi^2 stays measured against the noise,
// and N / inflation is the effective number of independent cells along s (a residual that is
// large but white does not hide a candidate; one whose rest is another missing effect of the
// same frequency would, were its size counted). O(cells x lags).
double Inflation(const Eigen::VectorXd& s, const Eigen::VectorXd& e, const std::vector<int>& series) {
  if (series.size() != static_cast<size_t>(s.size()) || e.size() != s.size()) return 1.0;
  std::vector<std::vector<Eigen::Index>> cells;
  for (size_t q = 0; q < series.size(); ++q) {
    const size_t c = static_cast<size_t>(std::max(0, series[q]));
    if (c >= cells.size()) cells.resize(c + 1);
    cells[c].push_back(static_cast<Eigen::Index>(q));
  }
  double num = 0.0, den = 0.0;
  for (const std::vector<Eigen::Index>& idx : cells) {
    const Eigen::Index n = static_cast<Eigen::Index>(idx.size());
    if (n == 0) continue;
    const Eigen::Index lags = std::min<Eigen::Index>(n / 5, 400);
    double c0 = 0.0;
    for (Eigen::Index i = 0; i < n; ++i) c0 += e(idx[i]) * e(idx[i]);
    if (!(c0 > 0.0)) continue;
    for (Eigen::Index k = 0; k <= lags; ++k) {
      double ce = 0.0, as = 0.0;
      for (Eigen::Index i = 0; i + k < n; ++i) {
        ce += e(idx[i]) * e(idx[i + k]);
        as += s(idx[i]) * s(idx[i + k]);
      }
      ce /= c0;
      const double w = k == 0 ? 1.0 : 2.0 * (1.0 - static_cast<double>(k) / static_cast<double>(lags + 1));
      num += w * ce * as;
      if (k == 0) den += as;
    }
  }
  return den > 0.0 ? std::max(1.0, num / den) : 1.0;
}

Eigen::MatrixXd OrthonormalBasis(const std::vector<Eigen::VectorXd>& sigs, Eigen::Index rows) {
  Eigen::MatrixXd B(rows, static_cast<Eigen::Index>(sigs.size()));
  for (size_t k = 0; k < sigs.size(); ++k) B.col(static_cast<Eigen::Index>(k)) = sigs[k];
  const Eigen::HouseholderQR<Eigen::MatrixXd> qr_b(B);
  return B.cols() ? Eigen::MatrixXd(qr_b.householderQ() * Eigen::MatrixXd::Identity(B.rows(), B.cols()))
                  : Eigen::MatrixXd(rows, 0);
}

// Screening of candidate i: its signature (derivative or probe) and score.
void Screen(Ranking& rk, size_t i, const Evaluator& ev) {
  const Candidate& cd = rk.pool[i];
  CandidateFit& f = rk.fits[i];
  const Eigen::VectorXd& r0 = rk.r0;
  rk.Progress("step " + std::to_string(rk.step) + ": screening " + std::to_string(i + 1) + "/" +
              std::to_string(rk.pool.size()) + ", " + std::to_string(rk.pool.size() - i - 1) +
              " candidates (about a run each) left: " + cd.name + "." + cd.parameter);
  f.name = cd.name;
  f.parameter = cd.parameter;
  f.is_parameter = cd.is_parameter;
  f.surrogate = cd.surrogate && ev.sur;
  f.value = cd.base;
  f.stderr_ = NAN;
  f.delta_chi2 = 0.0;
  f.error_after = rk.ErrorOf(rk.chi2_0);
  f.bic = rk.chi2_0 + rk.ln_n;
  Eigen::VectorXd s;
  if (cd.discrete) {
    const ResidualSet r1 = ev.At(cd, cd.hi);
    f.probe = true;
    if (r1.ok) {
      s = -(r1.r - r0) / (cd.hi - cd.base);
      rk.chi2_probe[i] = r1.r.squaredNorm();
      f.residual_after = r1.r;
    }
  } else {
    const double h = cd.step > 0.0 ? cd.step : 1e-4 * (cd.hi - cd.lo);
    s = Signature(ev, cd, cd.base, r0, h);
    // Zero slope at the base value (quadratic effect): a probe at 10 % of the range.
    if (s.size() == 0 || !(s.norm() > 1e-9)) {
      const double hp = 0.1 * (cd.hi - cd.lo);
      s = Signature(ev, cd, cd.base, r0, hp);
      f.probe = true;
    }
  }
  if (s.size() == 0) s = Eigen::VectorXd::Zero(r0.size());
  f.signature = s;
  const Eigen::VectorXd sp = rk.Project(s);
  const double jj = sp.squaredNorm();
  f.score = jj > 0.0 ? std::pow(sp.dot(r0), 2) / jj : 0.0;
  if (cd.discrete) f.score = std::max(0.0, rk.chi2_0 - rk.chi2_probe[i]);
}

// A candidate that is not a leader keeps the linear estimate of its screening.
void KeepLinearEstimate(Ranking& rk, const Candidate& cd, CandidateFit& f) {
  const double jj = f.signature.squaredNorm();
  if (jj > 0.0 && !cd.discrete) f.value = std::clamp(cd.base + f.signature.dot(rk.r0) / jj, cd.lo, cd.hi);
  f.delta_chi2 = f.score;
  f.error_after = rk.ErrorOf(std::max(0.0, rk.chi2_0 - f.score));
  f.bic = rk.chi2_0 - f.score + rk.ln_n;
  if (jj > 0.0 && !cd.discrete) f.stderr_ = 1.0 / std::sqrt(jj);
}

// Bounded Gauss-Newton from *x (residuals *r_x, Jacobian J0 there: the signature at the base
// value, or one taken at a global start), with backtracking; sets f.stderr_ when the last
// Jacobian was taken at the final value. Converged when a step (taken, or predicted by the
// Jacobian) moves less than `tol` standard errors, tol = max(0.05, sqrt(1e-6 chi^2)): chi^2 is
// then within tol^2 of its minimum, 0.0025 near the noise level and a millionth of it for a
// candidate that leaves a misfit of many noise units (whose standard error means little). A
// predicted step that small is not run.
// n >= 0: fitted on the first n cells only (*chi2_x is then their chi^2; the residuals and the
// Jacobian stay whole), for the continuation of ContinuationRefit; J_final (optional) is then
// the last Jacobian when it was taken at the final value, else empty (the next stage reuses it).
constexpr double kJacobianMove = 30.0;  // noise units (norm): GaussNewtonRefit's difference steps

// GaussNewtonRefit's run ahead: the model at from + step on a thread of its own, counted into the
// evaluator's counter once it is done (also when it is not used).
struct Ahead {
  explicit Ahead(const Evaluator& ev) : mine(ev), into(ev.count) { mine.count = &count; }
  Ahead(const Ahead&) = delete;
  Ahead& operator=(const Ahead&) = delete;
  ~Ahead() {
    if (result.valid()) result.wait();
    *into += count;
  }
  void Start(const Candidate& cd, double x, double h) {
    from = x;
    step = h;
    result = std::async(std::launch::async, [this, &cd] { return mine.At(cd, from + step); });
  }
  Evaluator mine;
  int* into;
  int count = 0;
  double from = NAN, step = 0.0;
  std::future<ResidualSet> result;
};

// out_of_reach: a chi^2 that the fit is of no use above (a rival that cannot come near the fit
// that explains the record, Refit); from the second iteration on, when Gauss-Newton's own
// prediction of the minimum, chi^2 - (J.r)^2 / |J|^2, stays above it, the refit stops there
// (f.out_of_reach; the standard error is the last Jacobian's).
void GaussNewtonRefit(const Candidate& cd, CandidateFit& f, const Evaluator& ev, const Eigen::VectorXd& J0,
                      double* x, double* chi2_x, Eigen::VectorXd* r_x, Eigen::Index n = -1,
                      Eigen::VectorXd* J_final = nullptr, double out_of_reach = kInf) {
  const double h = cd.step > 0.0 ? cd.step : 1e-4 * (cd.hi - cd.lo);
  const Eigen::Index m = n < 0 ? r_x->size() : std::min(n, r_x->size());
  Eigen::VectorXd J = J0, r_prev;
  double J_at = *x;
  for (int it = 0; it < 10; ++it) {
    if (J.size() != r_x->size()) break;
    const double jjx = J.head(m).squaredNorm();
    if (!(jjx > 0.0)) break;
    double dx = J.head(m).dot(r_x->head(m)) / jjx;
    const double tol = std::max(0.05, std::sqrt(1e-6 * *chi2_x));
    if (std::abs(dx) * std::sqrt(jjx) < tol) break;
    if (it > 0 && *chi2_x - dx * dx * jjx > out_of_reach) {
      f.out_of_reach = true;
      f.stderr_ = 1.0 / std::sqrt(jjx);
      break;
    }
    bool improved = false;
    // The difference step the next Jacobian would take (see below).
    const double hj = std::clamp(kJacobianMove / std::sqrt(jjx), 1e-3 * h, h);
    Ahead ahead(ev);  // the model at the first trial + hj, run beside it
    for (int bt = 0; bt < 8; ++bt, dx *= 0.5) {
      const double xn = std::clamp(*x + dx, cd.lo, cd.hi);
      if (xn == *x) break;
      // A step shorter than hj will want the Jacobian at xn by a difference: run it now, on a
      // second thread (a model run of its own; wasted when the trial fails).
      if (bt == 0 && ev.speculate && !(cd.surrogate && ev.sur) && std::abs(dx) < hj) {
        const double dir = xn + hj <= cd.hi ? 1.0 : -1.0;
        if (dir > 0.0 || xn - hj >= cd.lo) ahead.Start(cd, xn, dir * hj);
      }
      const ResidualSet rn = ev.At(cd, xn);
      if (rn.ok && rn.r.size() == r_x->size() && rn.r.head(m).squaredNorm() < *chi2_x) {
        const double step_taken = xn - *x;
        r_prev = *r_x;
        *x = xn;
        *r_x = rn.r;
        *chi2_x = rn.r.head(m).squaredNorm();
        improved = true;
        dx = step_taken;
        break;
      }
    }
    if (!improved) break;
    if (std::abs(dx) * std::sqrt(jjx) < tol) {
      // Converged on this step: a Jacobian at the fit for its standard error (SetFit takes one).
      break;
    }
    // The next Jacobian: the secant of the step just taken when that step moved the model by
    // kJacobianMove noise units or more (no run: a secant iteration), else a forward difference
    // at the new point over a step that moves it by that much (at most h): a difference over h
    // (1e-4 of the range) is the slope half a step away, and where the fit is decided within a
    // small part of h that bias alone makes Gauss-Newton converge slowly (FAST 50 m, hidden
    // damping: errors 5.5, 1.4, 0.31, 0.088, 0.022 N s over h = 12 N s, a standard error of 0.08).
    if (std::abs(dx) >= hj) {
      J = -(*r_x - r_prev) / dx;
      J_at = NAN;
    } else if (ahead.result.valid() && ahead.from == *x) {
      const ResidualSet ra = ahead.result.get();
      if (!ra.ok || ra.r.size() != r_x->size()) break;
      J = -(ra.r - *r_x) / ahead.step;
      if (!(J.norm() > 0.0)) break;
      J_at = *x;
    } else {
      Eigen::VectorXd Jn = Signature(ev, cd, *x, *r_x, hj);
      if (Jn.size() == 0 || !(Jn.norm() > 0.0)) break;
      J = Jn;
      J_at = *x;
    }
  }
  if (J_at == *x && J.size() == r_x->size()) {
    f.stderr_ = 1.0 / J.head(m).norm();
    if (n < 0) f.jacobian = J;
  }
  if (J_final) {
    if (J_at == *x && J.size() == r_x->size())
      *J_final = std::move(J);
    else
      J_final->resize(0);
  }
}

// The points of a global search over [lo, hi]: `intervals` of a linear grid, or of a
// logarithmic one when the range spans two decades or more above zero, or, for a nonnegative
// coefficient that the case does not have (lo = base = 0: a damping, a length behind the
// anchors), over [1e-3 hi, hi] (its plausible values span decades, and a linear grid would put
// nothing below hi / intervals; the large values are also the slow runs); then the base value
// and the clamped linear estimate of the screening (when they are not on the grid already).
std::vector<double> GlobalPoints(const Candidate& cd, double linear_estimate, int intervals) {
  std::vector<double> v;
  const bool from_zero = cd.lo == 0.0 && cd.base == 0.0 && cd.hi > 0.0;
  const double a = from_zero ? 1e-3 * cd.hi : cd.lo;
  const bool log_spaced = from_zero || (cd.lo > 0.0 && cd.hi >= 100.0 * cd.lo);
  for (int k = 0; k <= intervals; ++k) {
    const double u = static_cast<double>(k) / intervals;
    v.push_back(k == intervals ? cd.hi : log_spaced ? a * std::pow(cd.hi / a, u) : a + (cd.hi - a) * u);
  }
  const double tol = 1e-12 * (cd.hi - cd.lo);
  for (const double x : {cd.base, std::clamp(linear_estimate, cd.lo, cd.hi)}) {
    if (std::none_of(v.begin(), v.end(), [&](double y) { return std::abs(x - y) <= tol; })) v.push_back(x);
  }
  return v;
}

// Global start of candidate i: the point of GlobalPoints with the smallest chi^2 (the base
// value's is known), its chi^2 and residuals, and the Jacobian there for Gauss-Newton.
void GlobalStart(Ranking& rk, size_t i, const Evaluator& ev, double* x, double* chi2_x, Eigen::VectorXd* r_x,
                 Eigen::VectorXd* J, std::vector<std::pair<double, Eigen::VectorXd>>* grid) {
  const Candidate& cd = rk.pool[i];
  const CandidateFit& f = rk.fits[i];
  const double jj = f.signature.squaredNorm();
  const double linear = jj > 0.0 ? cd.base + f.signature.dot(rk.r0) / jj : cd.base;
  const std::vector<double> points = GlobalPoints(cd, linear, rk.opt.global_grid);
  const std::string label = cd.name + "." + cd.parameter;
  // The points on threads of their own too: a candidate whose runs are long (the full model's,
  // the others' on the surrogate done) would otherwise leave the other cores idle.
  std::vector<ResidualSet> at(points.size());
  ParallelFor(points.size(), rk.opt.threads, ev, [&](size_t k, const Evaluator& e) {
    if (points[k] == cd.base) return;  // the current model: chi2_0, r0
    rk.Progress("step " + std::to_string(rk.step) + ": global grid " + std::to_string(k + 1) + "/" +
                std::to_string(points.size()) + " for " + label);
    at[k] = e.At(cd, points[k]);
  });
  for (size_t k = 0; k < points.size(); ++k) {
    const ResidualSet& rs = at[k];
    if (points[k] == cd.base || !rs.ok) continue;
    grid->emplace_back(points[k], rs.r);
    if (rs.r.squaredNorm() < *chi2_x) {
      *x = points[k];
      *chi2_x = rs.r.squaredNorm();
      *r_x = rs.r;
    }
  }
  *J = f.signature;
  if (*x != cd.base) {
    const double h = cd.step > 0.0 ? cd.step : 1e-4 * (cd.hi - cd.lo);
    *J = Signature(ev, cd, *x, *r_x, h);
    if (J->size() == 0) *J = f.signature;  // no step within the bounds: the base's slope
  }
}

// The start of ContinuationRefit: the point of the grid (or the base value) with the smallest chi^2
// over the first 1/8 of the cells, and its residuals. False when the record is too short.
bool ContinuationStart(const Ranking& rk, const Candidate& cd,
                       const std::vector<std::pair<double, Eigen::VectorXd>>& grid, double* xc,
                       Eigen::VectorXd* rc) {
  const Eigen::Index n = rk.r0.size();
  if (n < 64 || grid.empty()) return false;
  const Eigen::Index m = n / 8;
  double best = rk.r0.head(m).squaredNorm();
  const Eigen::VectorXd* r_best = &rk.r0;
  *xc = cd.base;
  for (const auto& [v, r] : grid) {
    if (r.size() != n) continue;
    const double c = r.head(m).squaredNorm();
    if (c < best) {
      best = c;
      *xc = v;
      r_best = &r;
    }
  }
  *rc = *r_best;
  return true;
}

// Continuation in record length, for a global candidate (dynamic records: the cells are
// sample-major, so the first n cells are the first n / N of the record). A parameter that shifts a
// frequency has one chi^2 basin per cycle of phase drift over the record, narrower than the
// grid's spacing on a long one (mass +5 % on a 6.2 Hz bounce over 7 s: basins ~1 % wide, grid
// steps 17 %), and the grid's best point on the whole record can sit in the wrong basin. On the
// first 1/8 of the cells the basins are 8x wider: the grid point best there (the grid's runs are
// reused: ContinuationStart, from xc with residuals rc), refined by Gauss-Newton on 1/8, 1/4, 1/2 and then
// all of the cells. Stops after the first stage when that moved nothing (a record at the noise level).
// Returns whether it ended below *chi2_x (the whole record's), and then updates x, chi2_x, r_x and f's
// stderr.
bool ContinuationRefit(const Ranking& rk, const Candidate& cd, CandidateFit& f, const Evaluator& ev,
                       double xc, Eigen::VectorXd rc, double* x, double* chi2_x, Eigen::VectorXd* r_x) {
  const Eigen::Index n = rk.r0.size();
  if (rc.size() != n) return false;
  Eigen::Index m = n / 8;
  const double h = cd.step > 0.0 ? cd.step : 1e-4 * (cd.hi - cd.lo);
  CandidateFit tmp = f;
  Eigen::VectorXd J;  // at xc: the previous stage's last Jacobian when it was taken there
  for (int stage = 0; m <= n; ++stage, m = (m == n ? n + 1 : std::min(n, 2 * m))) {
    if (J.size() != n) J = Signature(ev, cd, xc, rc, h);
    if (J.size() != n) return false;
    double chi2_m = rc.head(m).squaredNorm();
    const double before = chi2_m;
    const Eigen::VectorXd J0 = J;
    GaussNewtonRefit(cd, tmp, ev, J0, &xc, &chi2_m, &rc, m, &J);
    // Nothing in the first part of the record (noise): leave the usual refit's answer.
    if (stage == 0 && xc == cd.base && before - chi2_m < 1.0) return false;
  }
  const double chi2_c = rc.squaredNorm();
  if (!(chi2_c < *chi2_x)) return false;
  *x = xc;
  *chi2_x = chi2_c;
  *r_x = rc;
  f.stderr_ = tmp.stderr_;
  return true;
}

// The error at which a refit explains the record to the noise: above it a global refit tries the
// continuation (ContinueRefits), and at or below it the global searches of candidates that cannot
// be its alternative are not run (Refit).
constexpr double kExplainedError = 1.2;
// cos^2 between two signatures above which the data may not tell the two apart (Decide names such
// a rival within the threshold as an alternative; Refit keeps its global search).
constexpr double kAlternativeCos2 = 0.5;

double Cos2(const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
  const double na = a.norm(), nb = b.norm();
  if (!(na > 0.0 && nb > 0.0) || a.size() != b.size()) return 0.0;
  return std::pow(a.dot(b) / (na * nb), 2);
}
void SetFit(Ranking& rk, const Candidate& cd, CandidateFit& f, const Evaluator& ev, double x, double chi2_x,
            const Eigen::VectorXd& r_x);

// For the k-th leader by score, once the first leader explains the record (Ranking::explainer):
// the chi^2 above which it could neither rival that fit in Decide (within the significance
// threshold of it) nor lead, with a margin for Gauss-Newton's prediction (twice the explainer's
// chi^2 plus 100 thresholds; FAST 50 m: error ~1.03, the rivals it stops sit at 7-16).
// kInf otherwise.
constexpr double kAloneError = 2.0;  // Rank: the first leader is refitted alone above it

double OutOfReach(const Ranking& rk, size_t k) {
  if (k == 0 || rk.explainer < 0) return kInf;
  const CandidateFit& e = rk.fits[static_cast<size_t>(rk.explainer)];
  return 2.0 * (rk.chi2_0 - e.delta_chi2) + 100.0 * rk.significance_threshold;
}

// The k-th candidate by score (fit f) is a leader: refitted whatever it is.
bool IsLeader(const Ranking& rk, size_t cap, size_t k, const CandidateFit& f) {
  return k < cap && (k < static_cast<size_t>(rk.opt.min_refits) ||
                     f.score >= rk.opt.leader_fraction * rk.significance_threshold);
}

// Refit of the k-th candidate by score (a leader, or a global candidate), or its linear
// estimate (neither).
void Refit(Ranking& rk, const std::vector<size_t>& order, size_t cap, size_t k, const Evaluator& ev) {
  const size_t i = order[k];
  const Candidate& cd = rk.pool[i];
  CandidateFit& f = rk.fits[i];
  const DiagnosisOptions& opt = rk.opt;
  const bool leader = IsLeader(rk, cap, k, f);
  // Global searches in the first ranking only: a large structural effect dominates the misfit
  // there, and later rankings start from the joint fit of what has been added (rig4: 1818 runs,
  // 445 s, with them in every stepwise ranking; the same steps with them in the first only).
  const bool global = cd.global && !cd.discrete && opt.grid == 0 && opt.global_grid > 0 && rk.step == 1;
  if (!leader && !global) {
    KeepLinearEstimate(rk, cd, f);
    return;
  }
  // A global search is for a large effect the score misses. When a leader's full-model refit
  // explains the record to the noise already (Ranking::explainer), none is left: the search runs
  // only if Decide could name the candidate as that leader's alternative (cos^2), or if, to first
  // order, it would be significant on the residual that leader leaves (a second effect;
  // stepwise, the next ranking refits it from there as a leader). Neither: its linear estimate.
  // FAST 50 m benchmark, hidden damping found at error 0.71 by the first leader: 12 searches
  // skipped, 308 -> 138 runs.
  if (global && !leader && rk.explainer >= 0 && !cd.output_only) {
    const CandidateFit& e = rk.fits[static_cast<size_t>(rk.explainer)];
    const Eigen::VectorXd sp = rk.Project(f.signature);
    const double jj = sp.squaredNorm();
    const double rest =
        jj > 0.0 && e.residual_after.size() == sp.size() ? std::pow(sp.dot(e.residual_after), 2) / jj : kInf;
    if (Cos2(f.signature, e.signature) <= kAlternativeCos2 && rest < rk.significance_threshold) {
      KeepLinearEstimate(rk, cd, f);
      f.refit_skipped = true;
      return;
    }
  }
  // The cheap stage of a candidate the surrogate does not model (a continuous one that runs the
  // full model; a boolean's probe was its refit already): its linear estimate, pending. A global
  // one keeps its global refit (its score is what misleads).
  if (rk.cheap_stage && !f.surrogate && !cd.output_only && !cd.discrete && !global) {
    KeepLinearEstimate(rk, cd, f);
    rk.pending[i] = 1;
    return;
  }
  if (leader) {
    rk.Progress("step " + std::to_string(rk.step) + ": refitting leader " + std::to_string(k + 1) +
                " of at most " + std::to_string(std::min(cap, order.size())) + ": " + cd.name + "." +
                cd.parameter);
  } else {
    rk.Progress("step " + std::to_string(rk.step) + ": refitting " + cd.name + "." + cd.parameter +
                " globally (rank " + std::to_string(k + 1) + " by score)");
  }
  f.refitted = true;
  double x = cd.base, chi2_x = rk.chi2_0;
  Eigen::VectorXd r_x = rk.r0;
  Evaluator ev_fit = ev;  // the global refit's: the full model's
  if (cd.discrete) {
    if (rk.chi2_probe[i] < rk.chi2_0) {
      x = cd.hi;
      chi2_x = rk.chi2_probe[i];
      r_x = f.residual_after;
    }
  } else if (opt.grid > 0) {
    f.global = true;
    x = MinimiseOnGrid([&](double v) { return ev.Chi2(cd, v); }, cd.lo, cd.hi, opt.grid, &chi2_x);
    const ResidualSet rs = ev.At(cd, x);
    if (rs.ok) r_x = rs.r;
  } else if (global) {
    f.global = true;
    // On the full model, also for a candidate screened on the surrogate: far from the case's value
    // the surrogate's chi^2 is not the full model's even where their signatures agree at it (the
    // MoorDyn matrix's 10 m behind the anchor: the quasi-static grid put EA at -1 %, the full
    // model's at -25.5 %, error 1.006). Its signature is then taken again on the full model.
    if (f.surrogate) {
      ev_fit = ev.Full();
      f.surrogate = false;
      const double h = cd.step > 0.0 ? cd.step : 1e-4 * (cd.hi - cd.lo);
      Eigen::VectorXd s = Signature(ev_fit, cd, cd.base, rk.r0, h);
      if (s.size() == rk.r0.size()) f.signature = std::move(s);
    }
    Eigen::VectorXd J;
    std::vector<std::pair<double, Eigen::VectorXd>> grid;
    GlobalStart(rk, i, ev_fit, &x, &chi2_x, &r_x, &J, &grid);
    // A candidate that is not a leader by score and whose best point on the whole range drops
    // chi^2 by less than the leaders' screen is not refined further (saves the Gauss-Newton runs
    // on a record at the noise level); the standard error is the one at that point.
    if (leader || rk.chi2_0 - chi2_x >= opt.leader_fraction * rk.significance_threshold)
      GaussNewtonRefit(cd, f, ev_fit, J, &x, &chi2_x, &r_x, -1, nullptr, leader ? OutOfReach(rk, k) : kInf);
    else if (J.size() && J.norm() > 0.0)
      f.stderr_ = 1.0 / J.norm();
    // Only where the usual refit left the error above the noise (a null record costs nothing),
    // and only once every refit is done (Rank): none when another candidate reaches the noise.
    if (opt.continuation && rk.ErrorOf(chi2_x) > kExplainedError)
      ContinuationStart(rk, cd, grid, &rk.continuation_start[i].first, &rk.continuation_start[i].second);
  } else {
    GaussNewtonRefit(cd, f, ev, f.signature, &x, &chi2_x, &r_x, -1, nullptr, OutOfReach(rk, k));
  }
  SetFit(rk, cd, f, ev_fit, x, chi2_x, r_x);
  if (f.surrogate) rk.pending[i] = 1;
}

// The continuation of the global refits left above the noise (ContinuationRefit), when no refit
// reached it: a candidate that already explains the record down to error kExplainedError
// leaves nothing that a narrower basin of another could explain much better (the FAST 50 m
// benchmark, hidden damping found at error 0.71: 11 continuations, 748 runs unfinished -> 334). The
// mass +5 % matrix record, whose best usual refit stays at 1.38, keeps them.
void ContinueRefits(Ranking& rk, const Evaluator& ev_main) {
  double best = kInf;
  for (const CandidateFit& f : rk.fits)
    if (f.refitted && !f.surrogate) best = std::min(best, f.error_after);
  std::vector<size_t> todo;
  for (size_t i = 0; i < rk.continuation_start.size(); ++i)
    if (rk.continuation_start[i].second.size() == rk.r0.size()) todo.push_back(i);
  if (best > kExplainedError)
    ParallelFor(todo.size(), rk.opt.threads, ev_main, [&](size_t k, const Evaluator& ev) {
      const size_t i = todo[k];
      const Candidate& cd = rk.pool[i];
      CandidateFit& f = rk.fits[i];
      rk.Progress("step " + std::to_string(rk.step) + ": " + cd.name + "." + cd.parameter +
                  " by continuation over the record's length");
      double x = f.value, chi2_x = rk.chi2_0 - f.delta_chi2;
      Eigen::VectorXd r_x = f.residual_after;
      const auto& [xc, rc] = rk.continuation_start[i];
      const Evaluator e = f.surrogate ? ev : ev.Full();  // a global refit's runs are the full model's
      if (ContinuationRefit(rk, cd, f, e, xc, rc, &x, &chi2_x, &r_x)) SetFit(rk, cd, f, e, x, chi2_x, r_x);
    });
  for (auto& st : rk.continuation_start) Eigen::VectorXd().swap(st.second);
}

// A refit's result into f (and its standard error where the fit left none).
void SetFit(Ranking& rk, const Candidate& cd, CandidateFit& f, const Evaluator& ev, double x, double chi2_x,
            const Eigen::VectorXd& r_x) {
  f.value = x;
  const double tol = 1e-9 * (cd.hi - cd.lo);
  f.at_bound = !cd.discrete && x != cd.base && (x <= cd.lo + tol || x >= cd.hi - tol);
  f.delta_chi2 = rk.chi2_0 - chi2_x;
  f.error_after = rk.ErrorOf(chi2_x);
  f.bic = chi2_x + rk.ln_n;
  f.residual_after = r_x;
  if (!cd.discrete && !(f.stderr_ > 0.0)) {
    const double h = cd.step > 0.0 ? cd.step : 1e-4 * (cd.hi - cd.lo);
    const Eigen::VectorXd Jf = Signature(ev, cd, x, r_x, h);
    const double nj = Jf.size() ? Jf.norm() : 0.0;
    f.stderr_ = nj > 0.0 ? 1.0 / nj : NAN;
    if (nj > 0.0) f.jacobian = Jf;
  }
}

// A candidate fitted on the surrogate, refitted with the full model: from the surrogate's value
// when the full model agrees that it lowers chi^2 there (else from the base value), Gauss-Newton
// with the full model's Jacobian. Its signature stays the surrogate's (one run saved; it serves
// the confounding and the projection of later rankings, where every surrogate candidate's is).
void FullRefit(Ranking& rk, size_t i, const Evaluator& ev) {
  const Candidate& cd = rk.pool[i];
  CandidateFit& f = rk.fits[i];
  char from[96];
  std::snprintf(from, sizeof from, "%.6g", f.value);
  rk.Progress("step " + std::to_string(rk.step) + ": refitting " + cd.name + "." + cd.parameter +
              " with the full model from " +
              (f.surrogate ? "the quasi-static fit's " : "its linear estimate ") + from);
  const double xs = f.value;
  const bool full_signature = !f.surrogate;                 // the screening ran the full model
  Eigen::VectorXd().swap(rk.continuation_start[i].second);  // its start was the cheap stage's
  f.surrogate = false;
  f.refitted = true;
  f.at_bound = false;
  f.stderr_ = NAN;
  f.jacobian.resize(0);
  double x = cd.base, chi2_x = rk.chi2_0;
  Eigen::VectorXd r_x = rk.r0;
  if (xs != cd.base) {
    const ResidualSet rs = ev.At(cd, xs);
    if (rs.ok && rs.r.squaredNorm() < chi2_x) {
      x = xs;
      chi2_x = rs.r.squaredNorm();
      r_x = rs.r;
    }
  }
  if (!cd.discrete) {
    const double h = cd.step > 0.0 ? cd.step : 1e-4 * (cd.hi - cd.lo);
    const Eigen::VectorXd J = x == cd.base && full_signature ? f.signature : Signature(ev, cd, x, r_x, h);
    if (J.size() == r_x.size()) GaussNewtonRefit(cd, f, ev, J, &x, &chi2_x, &r_x);
  }
  SetFit(rk, cd, f, ev, x, chi2_x, r_x);
}

// The cheap stage's fits (Ranking::pending: on the surrogate, or linear estimates) that could lead
// or rival the leader, refitted with the full model in rounds of one per thread (at least 2),
// best first by their estimated delta chi^2: while that is at least half the significance
// threshold (less could not pass it) and within max(2 x threshold, 25 %) of the best full-model
// delta chi^2 so far (the two models' estimates of one effect differ by the cables' own dynamics,
// which the surrogate lacks); the first round whatever the latter when no full-model fit is there
// yet. At most opt.surrogate_refits. The others stay CandidateFit::surrogate or linear estimates,
// never significant.
void PromoteSurrogateFits(Ranking& rk, const Evaluator& ev_full, double threshold) {
  const DiagnosisOptions& opt = rk.opt;
  std::vector<size_t> sur;
  double best_full = -kInf;
  for (size_t i = 0; i < rk.fits.size(); ++i) {
    if (rk.pending[i])
      sur.push_back(i);
    else if (rk.fits[i].refitted)
      best_full = std::max(best_full, rk.fits[i].delta_chi2);
  }
  std::stable_sort(sur.begin(), sur.end(),
                   [&](size_t a, size_t b) { return rk.fits[a].delta_chi2 > rk.fits[b].delta_chi2; });
  const size_t per_round = std::max<size_t>(
      2, opt.threads > 0 ? static_cast<size_t>(opt.threads) : std::thread::hardware_concurrency());
  const size_t cap = std::min(sur.size(), static_cast<size_t>(std::max(0, opt.surrogate_refits)));
  const double screen = 0.5 * threshold;
  size_t k = 0;
  while (k < cap) {
    std::vector<size_t> batch;
    for (; k < cap && batch.size() < per_round; ++k) {
      const double dc = rk.fits[sur[k]].delta_chi2;
      const double margin = std::max(2.0 * threshold, 0.25 * std::abs(best_full));
      if (!(dc >= screen) || (best_full > -kInf && dc < best_full - margin)) {
        k = cap;  // sorted: no later one qualifies either
        break;
      }
      batch.push_back(sur[k]);
    }
    if (batch.empty()) break;
    ParallelFor(batch.size(), opt.threads, ev_full,
                [&](size_t b, const Evaluator& ev) { FullRefit(rk, batch[b], ev); });
    for (const size_t i : batch) {
      best_full = std::max(best_full, rk.fits[i].delta_chi2);
      rk.pending[i] = 0;
    }
  }
  // What stays pending: a quasi-static fit (CandidateFit::surrogate) or a linear estimate.
  for (size_t i = 0; i < rk.fits.size(); ++i)
    if (rk.pending[i] && !rk.fits[i].surrogate) rk.fits[i].refitted = false;
}

// The pseudo-candidate "discretisation": the part of the residual that the model's own change on
// refinement explains, fitted linearly (fraction x of that change, within [0, 3]: a second-order
// scheme's error is ~4/3 of the change on halving its elements, a first-order one's 2x; more is
// not refinement). No model runs.
CandidateFit NumericalRival(const Ranking& rk, const Eigen::VectorXd& sig, double threshold) {
  CandidateFit f;
  f.name = kDiscretisation;
  f.parameter = "fraction";
  f.refitted = true;
  f.signature = sig;
  const Eigen::VectorXd sp = rk.Project(sig);
  const double jj = sp.squaredNorm();
  f.value = jj > 0.0 ? std::clamp(sp.dot(rk.r0) / jj, 0.0, 3.0) : 0.0;
  f.stderr_ = jj > 0.0 ? 1.0 / std::sqrt(jj) : NAN;
  f.residual_after = rk.r0 - f.value * sp;
  const double chi2 = f.residual_after.squaredNorm();
  f.delta_chi2 = rk.chi2_0 - chi2;
  f.score = jj > 0.0 ? std::pow(sp.dot(rk.r0), 2) / jj : 0.0;
  f.error_after = rk.ErrorOf(chi2);
  f.bic = chi2 + rk.ln_n;
  if (f.delta_chi2 > threshold) f.inflation = Inflation(sp, f.residual_after, rk.opt.series);
  f.significant = f.delta_chi2 / f.inflation > threshold;
  return f;
}

// Confounding: pairwise cos^2 and R^2 on all the others.
void MarkConfounding(std::vector<CandidateFit>& fits, Eigen::Index rows) {
  for (size_t i = 0; i < fits.size(); ++i) {
    const double ni = fits[i].signature.norm();
    if (!(ni > 0.0)) continue;
    Eigen::MatrixXd others(rows, 0);
    std::vector<Eigen::VectorXd> cols;
    for (size_t j = 0; j < fits.size(); ++j) {
      if (i == j) continue;
      const double nj = fits[j].signature.norm();
      if (!(nj > 0.0)) continue;
      const double c2 = std::pow(fits[i].signature.dot(fits[j].signature) / (ni * nj), 2);
      if (fits[j].name != fits[i].name && c2 > fits[i].confounding) {
        fits[i].confounding = c2;
        fits[i].confounded_with =
            fits[j].name + (fits[j].is_parameter || fits[j].parameter.empty() ? "" : "." + fits[j].parameter);
      }
      cols.push_back(fits[j].signature / nj);
    }
    if (!cols.empty()) {
      others.resize(rows, static_cast<Eigen::Index>(cols.size()));
      for (size_t k = 0; k < cols.size(); ++k) others.col(static_cast<Eigen::Index>(k)) = cols[k];
      const Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(others);
      const Eigen::VectorXd u = fits[i].signature / ni;
      const Eigen::VectorXd coef = qr.solve(u);
      fits[i].absorbed = std::clamp(1.0 - (u - others * coef).squaredNorm(), 0.0, 1.0);
    }
  }
}

constexpr double kSurrogateFidelity = 0.9;  // cos^2 its probes' signatures must reach

// Whether the surrogate's signatures are the full model's on this record (DiagnosisOptions::
// surrogate): the full model's signature of its probes, the max(2, threads) continuous surrogate
// candidates with the largest score, against the surrogate's (cos^2 >= kSurrogateFidelity and
// norms within a factor 1.5). They are not everywhere: a long record whose model rings at a
// lightly damped mode has signatures dominated by the phase of that ringing, which a model
// without the cables' own dynamics (or a coarser one) does not share (FAST 50 m, 20 s, the
// benchmark: cos^2 below 0.02 for all but a static offset; one 30 m cable bouncing for 7 s:
// 0.99 and more). When they differ, the surrogate candidates are screened again on the full
// model and the ranking goes on without the surrogate (ev_main then is ev_full).
void CheckSurrogate(Ranking& rk, Evaluator& ev_main, const Evaluator& ev_full, Diagnosis& d) {
  const DiagnosisOptions& opt = rk.opt;
  std::vector<size_t> probes;
  for (size_t i = 0; i < rk.pool.size(); ++i)
    if (rk.fits[i].surrogate && !rk.pool[i].discrete && rk.fits[i].signature.norm() > 0.0)
      probes.push_back(i);
  std::stable_sort(probes.begin(), probes.end(),
                   [&](size_t a, size_t b) { return rk.fits[a].score > rk.fits[b].score; });
  const size_t n_probes = std::max<size_t>(
      2, opt.threads > 0 ? static_cast<size_t>(opt.threads) : std::thread::hardware_concurrency());
  if (probes.size() > n_probes) probes.resize(n_probes);
  std::vector<Eigen::VectorXd> full(probes.size());
  ParallelFor(probes.size(), opt.threads, ev_full, [&](size_t k, const Evaluator& ev) {
    const Candidate& cd = rk.pool[probes[k]];
    rk.Progress("step " + std::to_string(rk.step) + ": checking the quasi-static signature of " + cd.name +
                "." + cd.parameter + " against the full model's");
    const double h = cd.step > 0.0 ? cd.step : 1e-4 * (cd.hi - cd.lo);
    full[k] = Signature(ev, cd, cd.base, rk.r0, h);
  });
  double fidelity = probes.empty() ? NAN : 1.0;
  std::string names;
  for (size_t k = 0; k < probes.size(); ++k) {
    const Eigen::VectorXd& sq = rk.fits[probes[k]].signature;
    const Eigen::VectorXd& sf = full[k];
    double c2 = 0.0;
    if (sf.size() == sq.size() && sf.norm() > 0.0) {
      const double ratio = sf.norm() / sq.norm();
      c2 = std::pow(sf.dot(sq) / (sf.norm() * sq.norm()), 2);
      if (ratio > 1.5 || ratio < 1.0 / 1.5) c2 = std::min(c2, 0.0);
    }
    fidelity = std::min(fidelity, c2);
    names += (k ? ", " : "") + rk.pool[probes[k]].name + "." + rk.pool[probes[k]].parameter;
  }
  const bool used = fidelity >= kSurrogateFidelity;
  if (rk.step == 1) {
    d.surrogate_fidelity = fidelity;
    d.surrogate_probes = names;
    d.surrogate_used = used;
  }
  char msg[64];
  std::snprintf(msg, sizeof msg, "%.3g", fidelity);
  rk.Progress("step " + std::to_string(rk.step) + ": quasi-static signatures of " + names +
              " against the full " + "model's: cos^2 " + msg +
              (used ? ", screening on it" : ", every candidate on the full model"));
  if (used) return;
  ev_main = ev_full;
  rk.cheap_stage = false;
  std::vector<size_t> again;
  for (size_t i = 0; i < rk.pool.size(); ++i)
    if (rk.fits[i].surrogate && std::find(probes.begin(), probes.end(), i) == probes.end())
      again.push_back(i);
  ParallelFor(again.size(), opt.threads, ev_full,
              [&](size_t k, const Evaluator& ev) { Screen(rk, again[k], ev); });
  for (size_t k = 0; k < probes.size(); ++k) {  // their full signatures are there: as Screen
    CandidateFit& f = rk.fits[probes[k]];
    f.surrogate = false;
    if (full[k].size() != rk.r0.size()) {
      Screen(rk, probes[k], ev_full);
      continue;
    }
    f.signature = full[k];
    const Eigen::VectorXd sp = rk.Project(f.signature);
    const double jj = sp.squaredNorm();
    f.score = jj > 0.0 ? std::pow(sp.dot(rk.r0), 2) / jj : 0.0;
  }
}

// opt.numerical_signature, or opt.numerics' result once it is there (waits for it).
using NumericalSignature = std::function<const Eigen::VectorXd&()>;

// One ranking: screen every candidate, refit the leaders, mark significance and confounding,
// sort by delta chi^2. `fitted_sigs` are the signatures of what has been fitted already.
std::vector<CandidateFit> Rank(const Case& current, const std::vector<Candidate>& pool,
                               const Eigen::VectorXd& r0, const std::vector<Eigen::VectorXd>& fitted_sigs,
                               int step, size_t n_candidates, const ResidualFunction& residuals,
                               const DiagnosisOptions& opt, Diagnosis& d, std::atomic<int>* live,
                               const NumericalSignature& numerical_signature) {
  Ranking rk(pool, r0, opt);
  rk.runs = live;
  rk.chi2_0 = r0.squaredNorm();
  rk.n = d.n;
  rk.ln_n = std::log(std::max(1, d.n));
  rk.significance_threshold = d.significance_threshold;
  rk.step = step;
  if (opt.set_physics) opt.set_physics(current);
  Evaluator ev_full{&current, &residuals, &opt.output_residuals, &d.model_evaluations, live};
  ev_full.speculate = opt.threads != 1;
  FailureLog failures;
  ev_full.failures = &failures;
  Evaluator ev_main = ev_full;
  // The surrogate's own residuals at the current model: the zero of its corrections.
  std::atomic<int> sur_runs{0};
  Eigen::VectorXd sur0;
  if (opt.surrogate &&
      std::any_of(pool.begin(), pool.end(), [](const Candidate& cd) { return cd.surrogate; })) {
    rk.sur_runs = &sur_runs;
    rk.sur_before = d.surrogate_evaluations;
    ++sur_runs;
    const ResidualSet s0 = opt.surrogate(current);
    if (s0.ok && s0.r.size() == r0.size() && s0.r.allFinite()) {
      sur0 = s0.r;
      ev_main.sur = &opt.surrogate;
      ev_main.sur0 = &sur0;
      ev_main.r0 = &r0;
      ev_main.sur_count = &sur_runs;
      rk.cheap_stage = true;
    } else {
      rk.Progress("the quasi-static model cannot run the current model (" +
                  (s0.ok ? std::string("non-finite or missing residuals") : s0.message) +
                  "): every candidate on the full model");
    }
  }
  rk.Qb = OrthonormalBasis(fitted_sigs, r0.size());

  ParallelFor(pool.size(), opt.threads, ev_main, [&](size_t i, const Evaluator& ev) { Screen(rk, i, ev); });

  if (ev_main.sur) CheckSurrogate(rk, ev_main, ev_full, d);
  // Leaders by score.
  std::vector<size_t> order(pool.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(),
                   [&](size_t a, size_t b) { return rk.fits[a].score > rk.fits[b].score; });
  const size_t cap = opt.max_refits < 0 ? order.size() : static_cast<size_t>(opt.max_refits);
  // The first leader alone (its own runs in parallel), then the other leaders, whose refits stop
  // early once it explains the record (OutOfReach), then the global searches of the others, which
  // depend on whether a leader explained it (Refit): the same answer for any number of threads.
  // The first leader goes alone only where the stop can pay, a misfit far above the noise
  // (error > kAloneError): a core idles meanwhile, and near the noise (rig4's later stepwise
  // rankings: 139 s -> 170 s with it always alone) nothing stops.
  size_t leaders = 0;
  while (leaders < order.size() && IsLeader(rk, cap, leaders, rk.fits[order[leaders]])) ++leaders;
  const size_t alone = leaders > 0 && rk.ErrorOf(rk.chi2_0) > kAloneError ? 1 : 0;
  if (alone) {
    Refit(rk, order, cap, 0, ev_main);
    const CandidateFit& f = rk.fits[order[0]];
    if (f.refitted && !f.surrogate && f.error_after <= kExplainedError)
      rk.explainer = static_cast<int>(order[0]);
  }
  ParallelFor(leaders - alone, opt.threads, ev_main,
              [&](size_t k, const Evaluator& ev) { Refit(rk, order, cap, k + alone, ev); });
  for (size_t k = 0; k < leaders; ++k) {
    const CandidateFit& f = rk.fits[order[k]];
    if (!f.refitted || f.surrogate || !(f.error_after <= kExplainedError)) continue;
    if (rk.explainer < 0 || f.delta_chi2 > rk.fits[static_cast<size_t>(rk.explainer)].delta_chi2)
      rk.explainer = static_cast<int>(order[k]);
  }
  ParallelFor(order.size() - leaders, opt.threads, ev_main,
              [&](size_t k, const Evaluator& ev) { Refit(rk, order, cap, leaders + k, ev); });
  if (step == 1) {
    d.explained_by = rk.explainer >= 0 ? FitLabel(rk.fits[static_cast<size_t>(rk.explainer)]) : std::string();
    d.refit_skipped = static_cast<int>(
        std::count_if(rk.fits.begin(), rk.fits.end(), [](const CandidateFit& f) { return f.refit_skipped; }));
  }
  // Each ranking is one more family of tests: the k-th step needs Bonferroni over k times the
  // candidates, so the whole stepwise procedure keeps its 5 % chance of a false addition.
  const double threshold = SignificanceThreshold(static_cast<int>(n_candidates) * step);
  // The cheap stage's best on the full model first: the continuation runs only when no full-model
  // fit reached the noise; what it changes of the cheap stage's fits may promote more.
  if (ev_main.sur) PromoteSurrogateFits(rk, ev_full, threshold);
  ContinueRefits(rk, ev_main);
  if (ev_main.sur) PromoteSurrogateFits(rk, ev_full, threshold);
  d.surrogate_evaluations += sur_runs.load();
  // Only what passes against white noise can pass against the residual's own scatter (>= 1).
  ParallelFor(rk.fits.size(), opt.threads, ev_main, [&](size_t i, const Evaluator&) {
    CandidateFit& f = rk.fits[i];
    if (f.refitted && !f.surrogate && f.delta_chi2 > threshold && f.residual_after.size() == r0.size())
      f.inflation = Inflation(rk.Project(f.signature), f.residual_after, opt.series);
  });
  for (CandidateFit& f : rk.fits)
    f.significant = f.refitted && !f.surrogate && f.delta_chi2 / f.inflation > threshold;
  const Eigen::VectorXd& numerical = numerical_signature();
  if (numerical.size() == r0.size()) rk.fits.push_back(NumericalRival(rk, numerical, threshold));

  for (CandidateFit& f : rk.fits) {
    const auto it = failures.by_label.find(FitLabel(f));
    if (it == failures.by_label.end()) continue;
    f.failed_runs = it->second.first;
    f.failure = it->second.second;
    d.failed_runs += f.failed_runs;
  }
  MarkConfounding(rk.fits, r0.size());
  // Significant ones first (a candidate that explains more but leaves a correlated rest must not
  // hide one that passes), each group by delta chi^2.
  std::stable_sort(rk.fits.begin(), rk.fits.end(), [](const CandidateFit& x, const CandidateFit& y) {
    if (x.significant != y.significant) return x.significant;
    return x.delta_chi2 > y.delta_chi2;
  });
  return std::move(rk.fits);
}

// The verdict of a ranking: the leader, "none" or "ambiguous" (with the alternatives).
void Decide(const std::vector<CandidateFit>& fits, double significance_threshold, std::string* v,
            std::vector<std::string>* alts) {
  alts->clear();
  if (fits.empty() || !fits[0].significant) {
    *v = "none";
    return;
  }
  *v = fits[0].name;
  for (size_t k = 1; k < fits.size(); ++k) {
    if (fits[k].name == fits[0].name || !fits[k].significant) continue;
    // The leader must beat a rival for the same signature by as much as an effect must beat
    // the noise to count: otherwise the data cannot tell the two apart.
    if ((fits[0].delta_chi2 - fits[k].delta_chi2) / fits[0].inflation >= significance_threshold) break;
    if (Cos2(fits[0].signature, fits[k].signature) > kAlternativeCos2) {
      if (alts->empty()) alts->push_back(fits[0].name);
      if (std::find(alts->begin(), alts->end(), fits[k].name) == alts->end()) alts->push_back(fits[k].name);
    }
  }
  if (!alts->empty()) *v = "ambiguous";
}

// Decide, then: no effect is named for what refinement of the model alone explains (the
// discretisation pseudo-candidate leads, or rivals the leader).
void DecideWithNumerics(const std::vector<CandidateFit>& fits, double significance_threshold, std::string* v,
                        std::vector<std::string>* alts, bool* numerics_limited) {
  Decide(fits, significance_threshold, v, alts);
  if (!fits.empty() && fits[0].significant && fits[0].at_bound) {
    *v = "none";
    alts->clear();
    return;
  }
  const bool leads = !fits.empty() && fits[0].significant && fits[0].name == kDiscretisation;
  const bool rivals = std::find(alts->begin(), alts->end(), kDiscretisation) != alts->end();
  if (leads || rivals) {
    *v = "none";
    *numerics_limited = true;
    if (leads) alts->clear();
  }
}

// Out of sample: the steps refitted jointly on the cells not held out, then judged on the held-out
// ones against the baseline there.
void CheckHoldout(const Case& c, const std::vector<Candidate>& added, const std::vector<double>& values,
                  const ResidualFunction& residuals, const DiagnosisOptions& opt, Diagnosis& d,
                  std::atomic<int>* live) {
  const std::vector<char>& h = opt.holdout;
  if (static_cast<Eigen::Index>(h.size()) != d.residual.size()) return;
  auto part = [&](const Eigen::VectorXd& r, bool held) {
    double s = 0.0;
    int n = 0;
    for (Eigen::Index q = 0; q < r.size(); ++q) {
      if ((h[static_cast<size_t>(q)] != 0) != held) continue;
      s += r(q) * r(q);
      ++n;
    }
    return std::make_pair(s, n);
  };
  const auto [s_before, n_held] = part(d.residual, true);
  if (n_held == 0 || n_held == d.residual.size()) return;
  if (opt.progress)
    opt.progress(std::to_string(live->load()) + " model runs done; out-of-sample check of " +
                 std::to_string(added.size()) + " step(s)");
  std::vector<double> v = values, se;
  Eigen::VectorXd r_all;
  const int before = d.model_evaluations;
  // From the steps' fit to all the cells (its residuals known), two Gauss-Newton iterations: the
  // fit to 70 % of them lies within a few standard errors of it (one iteration lands there for a
  // quadratic chi^2, the second checks it). The held-out cells stay in the residuals it returns.
  // A single step starts from the Jacobian its refit took at the same value (one run saved).
  Eigen::MatrixXd J0;
  if (added.size() == 1)
    for (const CandidateFit& f : d.ranking)
      if (f.name == added[0].name && f.parameter == added[0].parameter && f.value == values[0] &&
          f.jacobian.size() == d.residual_after.size())
        J0 = f.jacobian;
  const bool ok = JointRefit(c, added, residuals, &v, &se, &r_all, &d.model_evaluations, 2, &d.residual_after,
                             &h, J0.size() ? &J0 : nullptr);
  *live += d.model_evaluations - before;
  d.holdout_cells = n_held;
  d.holdout_error_before = std::sqrt(s_before / n_held);
  d.holdout_error_after = ok ? std::sqrt(part(r_all, true).first / n_held) : NAN;
  if (!(d.holdout_error_after < d.holdout_error_before)) {
    d.holdout_rejected = true;
    d.verdict = "none";
    d.alternatives.clear();
  }
}

// After a swap: `current` is c with the steps at their joint values, and each step's error is
// that of the first k steps at those values (chi2: all of them).
void StepErrors(const Case& c, const ResidualFunction& residuals, const std::vector<Candidate>& added,
                const std::vector<double>& values, double chi2, Case& current, Diagnosis& d,
                std::atomic<int>* live) {
  current = c;
  for (size_t k = 0; k < added.size(); ++k) {
    added[k].apply(current, values[k]);
    if (k + 1 == added.size()) {
      d.steps[k].error = std::sqrt(chi2 / std::max(1, d.n));
      break;
    }
    ++d.model_evaluations;
    ++*live;
    const ResidualSet rs = residuals(current);
    d.steps[k].error = rs.ok ? std::sqrt(rs.r.squaredNorm() / std::max(1, d.n)) : NAN;
  }
}

// Puts pool[p] in step i's place (the old step goes to pool[p]) with the joint fit (v, se, r) of
// the steps with it there; the step remembers what it was first added as.
void ReplaceStep(size_t i, size_t p, const std::vector<double>& v, const std::vector<double>& se,
                 const Eigen::VectorXd& r, std::vector<Candidate>& added, std::vector<double>& values,
                 std::vector<Candidate>& pool, Diagnosis& d) {
  DiagnosisStep& st = d.steps[i];
  if (st.replaced.empty()) st.replaced = st.name + "." + st.parameter;
  st.name = pool[p].name;
  st.parameter = pool[p].parameter;
  st.is_parameter = pool[p].is_parameter;
  std::swap(added[i], pool[p]);
  values = v;
  for (size_t k = 0; k < added.size(); ++k) {
    d.steps[k].value = values[k];
    d.steps[k].stderr_ = se[k];
  }
  d.residual_after = r;
}

// Swaps (diagnosis.hpp): each step against its two closest rivals, by first-ranking signatures,
// in the joint refit of all the steps; a rival that fits better takes the step's place.
void SwapRivals(const Case& c, const ResidualFunction& residuals, const DiagnosisOptions& opt,
                std::vector<Candidate>& added, std::vector<double>& values, std::vector<Candidate>& pool,
                Case& current, Diagnosis& d, std::atomic<int>* live) {
  const auto signature_of = [&](const Candidate& cd) -> const Eigen::VectorXd* {
    for (const CandidateFit& f : d.ranking)
      if (f.name == cd.name && f.parameter == cd.parameter && f.signature.size() > 0) return &f.signature;
    return nullptr;
  };
  bool swapped = false;
  double chi2 = d.residual_after.squaredNorm();
  // A swap changes what the other steps compete against: passes until none swaps (at most 3).
  for (int pass = 0, swaps = 1; pass < 3 && swaps > 0; ++pass) {
    swaps = 0;
    for (size_t i = 0; i < added.size(); ++i) {
      const Eigen::VectorXd* si = signature_of(added[i]);
      if (!si || !(si->norm() > 0.0)) continue;
      std::vector<std::pair<double, size_t>> rivals;
      for (size_t p = 0; p < pool.size(); ++p) {
        const Eigen::VectorXd* sp = signature_of(pool[p]);
        if (!sp || !(sp->norm() > 0.0) || pool[p].discrete) continue;
        const double c2 = Cos2(*si, *sp);
        if (c2 > kAlternativeCos2) rivals.emplace_back(c2, p);
      }
      std::sort(rivals.begin(), rivals.end(), [](const auto& a, const auto& b) { return a.first > b.first; });
      if (rivals.size() > 2) rivals.resize(2);
      for (const auto& [c2, p] : rivals) {
        std::vector<Candidate> trial = added;
        std::vector<double> v = values, se;
        trial[i] = pool[p];
        v[i] = pool[p].base;
        if (opt.progress)
          opt.progress(std::to_string(live->load()) + " model runs done; swap: " + added[i].name + "." +
                       added[i].parameter + " or " + pool[p].name + "." + pool[p].parameter);
        Eigen::VectorXd r;
        const int before = d.model_evaluations;
        const bool ok = JointRefit(c, trial, residuals, &v, &se, &r, &d.model_evaluations);
        *live += d.model_evaluations - before;
        if (!ok || !(r.squaredNorm() < chi2)) continue;
        chi2 = r.squaredNorm();
        ReplaceStep(i, p, v, se, r, added, values, pool, d);
        swapped = true;
        ++swaps;
        break;  // the rivals were the old step's: the next step
      }
    }
  }
  if (!swapped) return;
  // The verdict is the first step's: the joint analysis preferred its rival.
  if (!d.steps.empty() && !d.steps[0].replaced.empty()) d.verdict = d.steps[0].name;
  StepErrors(c, residuals, added, values, chi2, current, d, live);
}

// After the swaps a step may no longer pay for itself (it stood in for what a rival now
// explains): a step whose removal, the others at their joint values, raises chi^2 by less than
// the significance threshold is dropped (last first).
void DropInsignificant(const Case& c, const ResidualFunction& residuals, std::vector<Candidate>& added,
                       std::vector<double>& values, Case& current, Diagnosis& d, std::atomic<int>* live) {
  double chi2 = d.residual_after.squaredNorm();
  for (size_t i = added.size(); i-- > 0 && added.size() > 1;) {
    Case k = c;
    for (size_t j = 0; j < added.size(); ++j)
      if (j != i) added[j].apply(k, values[j]);
    ++d.model_evaluations;
    ++*live;
    const ResidualSet rs = residuals(k);
    if (!rs.ok || !(rs.r.squaredNorm() - chi2 < d.significance_threshold)) continue;
    added.erase(added.begin() + static_cast<long>(i));
    values.erase(values.begin() + static_cast<long>(i));
    d.steps.erase(d.steps.begin() + static_cast<long>(i));
    d.residual_after = rs.r;
    chi2 = rs.r.squaredNorm();
    current = k;
    if (!d.steps.empty()) d.steps.back().error = std::sqrt(chi2 / std::max(1, d.n));
  }
}

// Ambiguous steps (diagnosis.hpp): each rival the ranking could not tell from a step is refitted
// jointly with the other steps in the step's place (the rivals of one step in parallel); the
// best of the step and its rivals takes the place, and the others within (inflation times) the
// significance threshold of it are the step's alternatives, at their joint fits.
void ResolveAmbiguous(const Case& c, const ResidualFunction& residuals, const DiagnosisOptions& opt,
                      std::vector<Candidate>& added, std::vector<double>& values,
                      std::vector<Candidate>& pool, Case& current, Diagnosis& d, std::atomic<int>* live) {
  double chi2 = d.residual_after.squaredNorm();
  bool changed = false;
  for (size_t i = 0; i < added.size(); ++i) {
    DiagnosisStep& st = d.steps[i];
    if (st.alternatives.empty()) continue;
    // The rivals as candidates of the pool (a swap may have put the step's first choice there),
    // each started from its fit in the ranking that found the tie (the base value: the swap's).
    std::vector<size_t> rivals;
    std::vector<double> start;
    auto add_rival = [&](const std::string& name, const std::string& parameter, double x0, bool has_x0) {
      if (name == added[i].name && parameter == added[i].parameter) return;
      for (size_t p = 0; p < pool.size(); ++p)
        if (pool[p].name == name && pool[p].parameter == parameter &&
            std::find(rivals.begin(), rivals.end(), p) == rivals.end()) {
          rivals.push_back(p);
          start.push_back(has_x0 && std::isfinite(x0) ? std::clamp(x0, pool[p].lo, pool[p].hi)
                                                      : pool[p].base);
        }
    };
    for (const StepAlternative& a : st.alternatives) add_rival(a.name, a.parameter, a.value, true);
    if (!st.replaced.empty()) {
      const size_t dot = st.replaced.find('.');
      add_rival(st.replaced.substr(0, dot), dot == std::string::npos ? "" : st.replaced.substr(dot + 1), 0.0,
                false);
    }
    st.alternatives.clear();
    if (rivals.empty()) continue;
    double inflation = 1.0;
    for (const CandidateFit& f : d.ranking)
      if (f.name == added[i].name && f.parameter == added[i].parameter)
        inflation = std::max(1.0, f.inflation);
    struct Trial {
      bool ok = false;
      std::vector<double> v, se;
      Eigen::VectorXd r;
    };
    std::vector<Trial> trials(rivals.size());
    if (opt.progress)
      opt.progress(std::to_string(live->load()) + " model runs done; " + std::to_string(rivals.size()) +
                   " rival(s) of " + added[i].name + "." + added[i].parameter +
                   " refitted with the other steps");
    Evaluator ev;
    ev.f = &residuals;
    ev.count = &d.model_evaluations;
    ev.live = live;
    ParallelFor(rivals.size(), opt.threads, ev, [&](size_t k, const Evaluator& e) {
      std::vector<Candidate> trial = added;
      trial[i] = pool[rivals[k]];
      Trial& t = trials[k];
      t.v = values;
      t.v[i] = start[k];
      const int before = *e.count;
      t.ok = JointRefit(c, trial, residuals, &t.v, &t.se, &t.r, e.count);
      *live += *e.count - before;
    });
    // The best of the step (chi2) and its rivals takes the place.
    size_t best = rivals.size();
    double best_chi2 = chi2;
    for (size_t k = 0; k < rivals.size(); ++k)
      if (trials[k].ok && trials[k].r.squaredNorm() < best_chi2) {
        best = k;
        best_chi2 = trials[k].r.squaredNorm();
      }
    const double chi2_own = chi2;
    const StepAlternative own{added[i].name, added[i].parameter, values[i], st.stderr_,
                              std::sqrt(chi2 / std::max(1, d.n))};
    const double within = d.significance_threshold * inflation;  // as Decide's
    if (best < rivals.size()) {
      // the old step is now pool[rivals[best]], rival `best`'s slot
      ReplaceStep(i, rivals[best], trials[best].v, trials[best].se, trials[best].r, added, values, pool, d);
      chi2 = best_chi2;
      changed = true;
      if (chi2_own - chi2 < within) st.alternatives.push_back(own);
    }
    for (size_t k = 0; k < rivals.size(); ++k) {
      if (k == best || !trials[k].ok) continue;
      const double ck = trials[k].r.squaredNorm();
      if (ck - chi2 < within)
        st.alternatives.push_back({pool[rivals[k]].name, pool[rivals[k]].parameter, trials[k].v[i],
                                   trials[k].se[i], std::sqrt(ck / std::max(1, d.n))});
    }
  }
  if (changed) StepErrors(c, residuals, added, values, chi2, current, d, live);
}

// DiagnosisStep::removal_delta_chi2 of each step (the runs in parallel).
void RemovalCosts(const Case& c, const ResidualFunction& residuals, const DiagnosisOptions& opt,
                  const std::vector<Candidate>& added, const std::vector<double>& values, Diagnosis& d,
                  std::atomic<int>* live) {
  const double chi2 = d.residual_after.squaredNorm();
  if (added.size() == 1) {
    d.steps[0].removal_delta_chi2 = d.chi2 - chi2;
    return;
  }
  Evaluator ev;
  ev.f = &residuals;
  ev.count = &d.model_evaluations;
  ev.live = live;
  ParallelFor(added.size(), opt.threads, ev, [&](size_t i, const Evaluator& e) {
    Case k = c;
    for (size_t j = 0; j < added.size(); ++j)
      if (j != i) added[j].apply(k, values[j]);
    ++*e.count;
    ++*live;
    const ResidualSet rs = residuals(k);
    d.steps[i].removal_delta_chi2 = rs.ok && rs.r.allFinite() ? rs.r.squaredNorm() - chi2 : NAN;
  });
}

// Adds the significant leader (stepwise: and the next ones, re-ranked after each addition,
// everything added refitted jointly) to d.fitted, d.steps and d.residual_after.
void AddSteps(const Case& c, const std::vector<Candidate>& cands, const ResidualFunction& residuals,
              const DiagnosisOptions& opt, Diagnosis& d, std::atomic<int>* live,
              const NumericalSignature& numerical_signature) {
  Case current = c;
  std::vector<CandidateFit> fits = d.ranking;
  std::vector<Candidate> pool = cands;
  std::vector<Eigen::VectorXd> fitted_sigs;
  std::vector<Candidate> added;
  std::vector<double> values;
  std::vector<std::string> alts = d.alternatives;
  while (!fits.empty() && fits[0].significant) {
    if (d.steps.size() > 0) {
      // A later step is taken only when the ranking would name it on its own (or as the leader
      // of an ambiguous verdict: see "Ambiguous steps" in diagnosis.hpp).
      std::string v;
      bool limited = false;
      DecideWithNumerics(fits, d.significance_threshold, &v, &alts, &limited);
      if (limited) d.numerics_limited = true;
      if (fits[0].at_bound) d.bound_limited = FitLabel(fits[0]);
      if (v == "none") break;
    }
    const CandidateFit best = fits[0];
    // The rivals of an ambiguous verdict, each by its best fit in this ranking (resolved by
    // ResolveAmbiguous once every step is in).
    std::vector<StepAlternative> rivals;
    for (const std::string& name : alts) {
      if (name == best.name) continue;
      for (const CandidateFit& f : fits)
        if (f.name == name && f.significant) {
          rivals.push_back({f.name, f.parameter, f.value, f.stderr_, f.error_after});
          break;
        }
    }
    const auto it = std::find_if(pool.begin(), pool.end(), [&](const Candidate& s) {
      return s.name == best.name && s.parameter == best.parameter;
    });
    CDPM_DEMAND(it != pool.end(), "ranked candidate not in the pool");
    it->apply(current, best.value);
    d.residual_after = best.residual_after;
    d.steps.push_back({best.name,
                       best.parameter,
                       best.is_parameter,
                       best.value,
                       best.stderr_,
                       best.error_after,
                       {},
                       rivals});
    fitted_sigs.push_back(best.signature);
    added.push_back(*it);
    values.push_back(best.value);
    pool.erase(it);
    if (added.size() >= 2) {
      // Refit everything added so far together: each was fitted with the later ones absent,
      // and what it absorbed of their signatures would otherwise be left to other candidates.
      if (opt.progress)
        opt.progress(std::to_string(live->load()) + " model runs done; step " +
                     std::to_string(d.steps.size()) + ": joint refit of " + std::to_string(added.size()));
      std::vector<double> se;
      Eigen::VectorXd r;
      const int before = d.model_evaluations;
      const bool joint = JointRefit(c, added, residuals, &values, &se, &r, &d.model_evaluations);
      *live += d.model_evaluations - before;
      if (joint) {
        current = c;
        for (size_t i = 0; i < added.size(); ++i) added[i].apply(current, values[i]);
        d.residual_after = r;
        for (size_t i = 0; i < added.size(); ++i) {
          d.steps[i].value = values[i];
          d.steps[i].stderr_ = se[i];
        }
        d.steps.back().error = std::sqrt(r.squaredNorm() / std::max(1, d.n));
      }
    }
    if (!opt.stepwise || pool.empty() || static_cast<int>(d.steps.size()) >= opt.max_steps) break;
    // The other candidates' bases stay where they were (nothing else was changed).
    fits = Rank(current, pool, d.residual_after, fitted_sigs, static_cast<int>(d.steps.size()) + 1,
                cands.size(), residuals, opt, d, live, numerical_signature);
  }
  if (opt.stepwise && added.size() >= 2) {
    SwapRivals(c, residuals, opt, added, values, pool, current, d, live);
    DropInsignificant(c, residuals, added, values, current, d, live);
  }
  if (opt.stepwise && !added.empty()) {
    ResolveAmbiguous(c, residuals, opt, added, values, pool, current, d, live);
    RemovalCosts(c, residuals, opt, added, values, d, live);
    // The verdict: the step that explains the most, or "ambiguous" with what the data cannot
    // tell from it.
    size_t lead = 0;
    for (size_t i = 1; i < d.steps.size(); ++i)
      if (d.steps[i].removal_delta_chi2 > d.steps[lead].removal_delta_chi2) lead = i;
    const DiagnosisStep& st = d.steps[lead];
    d.verdict = st.alternatives.empty() ? st.name : "ambiguous";
    d.alternatives.clear();
    if (!st.alternatives.empty()) {
      d.alternatives.push_back(st.name);
      for (const StepAlternative& a : st.alternatives)
        if (std::find(d.alternatives.begin(), d.alternatives.end(), a.name) == d.alternatives.end())
          d.alternatives.push_back(a.name);
    }
  }
  d.fitted = current;
  if (!opt.holdout.empty() && !added.empty()) CheckHoldout(c, added, values, residuals, opt, d, live);
}

}  // namespace

Diagnosis Diagnose(const Case& c, const std::vector<Candidate>& candidates, const ResidualFunction& residuals,
                   const DiagnosisOptions& opt) {
  Diagnosis d;
  const std::vector<Candidate> cands = SelectCandidates(candidates, opt.candidates);
  d.significance_threshold = SignificanceThreshold(static_cast<int>(cands.size()));
  // opt.numerics runs beside the baseline and the first ranking (which do not need it).
  Eigen::VectorXd numerical = opt.numerical_signature;
  std::future<Eigen::VectorXd> pending;
  if (opt.numerics) pending = std::async(std::launch::async, opt.numerics);
  const NumericalSignature numerical_signature = [&]() -> const Eigen::VectorXd& {
    if (pending.valid()) numerical = pending.get();
    return numerical;
  };
  ++d.model_evaluations;
  std::atomic<int> live{1};
  const ResidualSet base = residuals(c);
  if (!base.ok)
    throw Error(c.path, 0, "", "a model run of the case as given", base.message,
                ErrorCategory::kSolverFailure);
  CheckFiniteResiduals(base.r);
  d.residual = base.r;
  d.chi2 = base.r.squaredNorm();
  d.n = static_cast<int>(base.r.size());
  d.error = std::sqrt(d.chi2 / std::max(1, d.n));

  d.ranking = Rank(c, cands, base.r, {}, 1, cands.size(), residuals, opt, d, &live, numerical_signature);
  DecideWithNumerics(d.ranking, d.significance_threshold, &d.verdict, &d.alternatives, &d.numerics_limited);
  if (!d.ranking.empty() && d.ranking[0].significant && d.ranking[0].at_bound)
    d.bound_limited = FitLabel(d.ranking[0]);
  d.fitted = c;
  d.residual_after = base.r;
  // Stepwise, an ambiguous first ranking adds its leader too: the effects still missing are what
  // can tell its rivals apart.
  if (d.verdict != "none" && (d.verdict != "ambiguous" || opt.stepwise))
    AddSteps(c, cands, residuals, opt, d, &live, numerical_signature);
  numerical_signature();  // opt.numerics has finished (also with no ranking to wait for it)
  return d;
}

}  // namespace cdpm

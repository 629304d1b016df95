#include "cdpm/compare/report.hpp"

#include <algorithm>
#include <cmath>
#include <cstdarg>
#include <cstdio>

#include "cdpm/core/error.hpp"
#include "cdpm/io/json.hpp"

namespace cdpm {
namespace {

// printf onto the end of a string.
__attribute__((format(printf, 2, 3))) void Appendf(std::string& o, const char* fmt, ...) {
  char buf[1024];
  va_list ap;
  va_start(ap, fmt);
  const int n = std::vsnprintf(buf, sizeof buf, fmt, ap);
  va_end(ap);
  if (n < 0) return;
  if (static_cast<size_t>(n) < sizeof buf) {
    o.append(buf, static_cast<size_t>(n));
    return;
  }
  std::string big(static_cast<size_t>(n) + 1, '\0');
  va_start(ap, fmt);
  std::vsnprintf(big.data(), big.size(), fmt, ap);
  va_end(ap);
  o.append(big.data(), static_cast<size_t>(n));
}

std::string Label(const CandidateFit& f) { return f.parameter.empty() ? f.name : f.name + "." + f.parameter; }

// Whether the verdict names a parameter error: its step's kind (stepwise, the verdict is the step
// that explains the most), else the leader's.
bool VerdictIsParameter(const Diagnosis& d) {
  for (const DiagnosisStep& s : d.steps)
    if (s.name == d.verdict) return s.is_parameter;
  return !d.ranking.empty() && d.ranking[0].is_parameter;
}

// A report is made of finite numbers only: an infinite or undefined error has no verdict.
void CheckFinite(const Diagnosis& d) {
  auto check = [](double v, const std::string& what) {
    if (!std::isfinite(v))
      throw Error("", 0, "", "a finite " + what,
                  std::to_string(v) + " (measured values far off the model's scale?)",
                  ErrorCategory::kBadInput);
  };
  check(d.error, "baseline error");
  check(std::sqrt(d.residual_after.squaredNorm() / std::max(1, d.n)), "error after the steps");
  for (const DiagnosisStep& s : d.steps) check(s.error, "error after " + s.name + "." + s.parameter);
}

// The parts of report.json that static and dynamic comparisons share (formats.md section 5).
void WriteDiagnosis(JsonWriter& w, const Diagnosis& d) {
  w.Key("significance_delta_chi2").Value(d.significance_threshold);
  w.Key("model_evaluations").Value(d.model_evaluations);
  w.Key("quasi_static_evaluations").Value(d.surrogate_evaluations);
  w.Key("quasi_static_fidelity").Value(d.surrogate_fidelity);
  w.Key("quasi_static_probes").Value(d.surrogate_probes);
  w.Key("quasi_static_used").Value(d.surrogate_used);
  w.Key("explained_by").Value(d.explained_by).Key("refit_skipped").Value(d.refit_skipped);
  w.Key("failed_runs").Value(d.failed_runs);
  w.Key("ranking").BeginArray();
  for (const CandidateFit& f : d.ranking) {
    w.BeginObject().Key("effect").Value(f.name).Key("parameter").Value(f.parameter);
    w.Key("kind").Value(f.name == "discretisation" ? "numerics" : f.is_parameter ? "parameter" : "effect");
    w.Key("value").Value(f.value).Key("stderr").Value(f.stderr_).Key("error_after").Value(f.error_after);
    w.Key("explained_fraction").Value(d.chi2 > 0.0 ? std::max(0.0, f.delta_chi2) / d.chi2 : 0.0);
    w.Key("inflation").Value(f.inflation);
    w.Key("significant")
        .Value(f.significant)
        .Key("delta_chi2")
        .Value(f.delta_chi2)
        .Key("score")
        .Value(f.score);
    w.Key("refitted").Value(f.refitted).Key("probe").Value(f.probe).Key("global").Value(f.global);
    w.Key("quasi_static").Value(f.surrogate).Key("refit_skipped").Value(f.refit_skipped);
    w.Key("failed_runs").Value(f.failed_runs).Key("failure").Value(f.failure);
    w.Key("out_of_reach").Value(f.out_of_reach);
    w.Key("bic")
        .Value(f.bic)
        .Key("confounding")
        .Value(f.confounding)
        .Key("confounded_with")
        .Value(f.confounded_with);
    w.Key("absorbed").Value(f.absorbed).Key("at_bound").Value(f.at_bound);
    w.EndObject();
  }
  w.EndArray();
  w.Key("verdict").Value(d.verdict);
  w.Key("numerics_limited").Value(d.numerics_limited).Key("bound_limited").Value(d.bound_limited);
  w.Key("holdout_error_before")
      .Value(d.holdout_error_before)
      .Key("holdout_error_after")
      .Value(d.holdout_error_after);
  w.Key("holdout_cells").Value(d.holdout_cells).Key("holdout_rejected").Value(d.holdout_rejected);
  std::string kind = "none";
  if (d.verdict == "ambiguous")
    kind = "ambiguous";
  else if (d.verdict != "none" && (!d.steps.empty() || !d.ranking.empty()))
    kind = VerdictIsParameter(d) ? "parameter" : "effect";
  w.Key("verdict_kind").Value(kind);
  w.Key("alternatives").BeginArray();
  for (const std::string& s : d.alternatives) w.Value(s);
  w.EndArray();
  w.Key("steps").BeginArray();
  for (const auto& s : d.steps) {
    w.BeginObject()
        .Key("effect")
        .Value(s.name)
        .Key("parameter")
        .Value(s.parameter)
        .Key("value")
        .Value(s.value);
    w.Key("stderr").Value(s.stderr_).Key("kind").Value(s.is_parameter ? "parameter" : "effect");
    if (!s.replaced.empty()) w.Key("replaced").Value(s.replaced);
    w.Key("alternatives").BeginArray();
    for (const StepAlternative& a : s.alternatives) {
      w.BeginObject().Key("effect").Value(a.name).Key("parameter").Value(a.parameter);
      w.Key("value").Value(a.value).Key("stderr").Value(a.stderr_).Key("error").Value(a.error).EndObject();
    }
    w.EndArray();
    w.Key("removal_delta_chi2").Value(s.removal_delta_chi2);
    w.Key("error").Value(s.error).EndObject();
  }
  w.EndArray();
  w.Key("error_after").Value(std::sqrt(d.residual_after.squaredNorm() / std::max(1, d.n)));
}

// The ranking table's fit column: how the candidate's value and delta chi^2 were obtained.
const char* FitColumn(const CandidateFit& f) {
  if (f.failed_runs > 0 && !f.refitted && !(f.signature.norm() > 0.0)) return "fail";
  if (f.surrogate) return "qs";
  if (f.refit_skipped) return "skip";
  if (f.out_of_reach) return "stop";
  if (f.refitted) return f.probe ? "probe" : "refit";
  return "lin";
}

void PrintDiagnosis(std::string& o, const Diagnosis& d) {
  Appendf(o, "\n%-28s %12s %10s %8s %10s %4s %-5s %s\n", "candidate", "value", "stderr", "error", "dchi2",
          "sig", "fit", "confounding (cos^2, with; absorbed by all)");
  for (const CandidateFit& f : d.ranking) {
    Appendf(o, "%-28s %12.5g %10.3g %8.3f %10.2f %4s %-5s %.2f %s; %.2f\n",
            (Label(f) + (f.is_parameter ? " (param)" : "")).c_str(), f.value, f.stderr_, f.error_after,
            f.delta_chi2, f.significant ? "yes" : "no", FitColumn(f), f.confounding,
            f.confounded_with.c_str(), f.absorbed);
    if (f.at_bound) Appendf(o, "%-28s   ^ at a bound of its range\n", "");
  }
  if (d.refit_skipped > 0) {
    double e = NAN;
    for (const CandidateFit& f : d.ranking)
      if (Label(f) == d.explained_by) e = f.error_after;
    Appendf(o,
            "(skip: %d global searches not run: %s explains the record to error %.3f; their "
            "signatures are not within cos^2 0.5 of its, and none is significant on the residual it "
            "leaves)\n",
            d.refit_skipped, d.explained_by.c_str(), e);
  }
  const auto stopped =
      std::count_if(d.ranking.begin(), d.ranking.end(), [](const CandidateFit& f) { return f.out_of_reach; });
  if (stopped > 0)
    Appendf(o,
            "(stop: %d leaders' refits stopped after their first step: they cannot come near the first "
            "leader's fit, which explains the record; their delta chi^2 is a lower bound)\n",
            static_cast<int>(stopped));
  if (d.failed_runs > 0) {
    Appendf(o, "model runs that failed: %d (", d.failed_runs);
    int shown = 0;
    for (const CandidateFit& f : d.ranking) {
      if (f.failed_runs == 0) continue;
      if (shown++ == 4) {
        Appendf(o, "; ...");
        break;
      }
      // The message's start (report.json has all of it): a solver's can run to a paragraph.
      const std::string msg = f.failure.size() > 120 ? f.failure.substr(0, 117) + "..." : f.failure;
      Appendf(o, "%s%s %d, last %s", shown > 1 ? "; " : "", Label(f).c_str(), f.failed_runs, msg.c_str());
    }
    Appendf(o,
            "; all of each in report.json); a candidate whose screening run failed is not ranked (fit "
            "`fail`)\n");
  }
  Appendf(o, "\nverdict: %s", d.verdict.c_str());
  if (d.verdict != "none" && d.verdict != "ambiguous" && !d.ranking.empty())
    Appendf(o, " (%s)", VerdictIsParameter(d) ? "a parameter error" : "a missing effect");
  for (const std::string& s : d.alternatives) Appendf(o, " %s", s.c_str());
  Appendf(o, "  (significant: delta chi^2 / inflation > %.2f, Bonferroni over %zu candidates)\n",
          d.significance_threshold, d.ranking.size());
  if (!d.ranking.empty() && d.ranking[0].inflation > 1.0)
    Appendf(
        o,
        "  the leader's residual is not white: it scatters %.3g times the noise's chi^2 along its signature "
        "(%.0f effective cells of %d)\n",
        d.ranking[0].inflation, d.n / d.ranking[0].inflation, d.n);
  if (!d.bound_limited.empty())
    Appendf(
        o, "  %s was fitted at a bound of its range: the misfit is outside that candidate's model or range\n",
        d.bound_limited.c_str());
  if (d.holdout_cells > 0)
    Appendf(
        o, "  out of sample: refitted without the last %d cells, the steps take their error %.3f -> %.3f%s\n",
        d.holdout_cells, d.holdout_error_before, d.holdout_error_after,
        d.holdout_rejected ? ": not confirmed, no verdict" : "");
  if (d.numerics_limited)
    Appendf(o, "  no effect named for what refining the model itself explains (the 'discretisation' row)%s\n",
            d.steps.empty() ? "" : ": the steps stop there");
  for (const auto& s : d.steps) {
    Appendf(o, "step: + %s.%s = %.6g +- %.3g -> error %.3f%s\n", s.name.c_str(), s.parameter.c_str(), s.value,
            s.stderr_, s.error, s.replaced.empty() ? "" : (" (in place of " + s.replaced + ")").c_str());
    for (const StepAlternative& a : s.alternatives)
      Appendf(o, "        or %s.%s = %.6g +- %.3g -> error %.3f (the data cannot tell them apart)\n",
              a.name.c_str(), a.parameter.c_str(), a.value, a.stderr_, a.error);
  }
}

void WriteModes(JsonWriter& w, const ModalAnalysis& m) {
  w.Key("modes").BeginObject().Key("ok").Value(m.ok).Key("message").Value(m.message).Key("t").Value(m.t);
  if (m.ok) w.Key("pose").Value(m.pose).Key("states").Value(m.states);
  w.Key("list").BeginArray();
  for (const Mode& md : m.modes) {
    w.BeginObject().Key("frequency").Value(md.frequency).Key("natural_frequency").Value(md.natural_frequency);
    w.Key("damping_ratio").Value(md.damping_ratio).Key("body_fraction").Value(md.body_fraction);
    w.Key("body_shape").Value(md.body_shape).EndObject();
  }
  w.EndArray().EndObject();
}

void PrintModes(std::string& o, const ModalAnalysis& m, int max_rows) {
  if (!m.ok) {
    Appendf(o, "modes: not available (%s)\n", m.message.c_str());
    return;
  }
  Appendf(o, "modes at t = %g s (%d states), lowest %d: f [Hz], zeta, body share, body shape\n", m.t,
          m.states, std::min<int>(max_rows, static_cast<int>(m.modes.size())));
  for (size_t k = 0; k < m.modes.size() && static_cast<int>(k) < max_rows; ++k) {
    const Mode& md = m.modes[k];
    Appendf(o, "  %3zu %10.4f %9.2e %6.3f  [", k + 1, md.frequency, md.damping_ratio, md.body_fraction);
    for (Eigen::Index i = 0; i < md.body_shape.size(); ++i)
      Appendf(o, "%s%+.2f", i ? " " : "", md.body_shape(i));
    Appendf(o, "]\n");
  }
}

}  // namespace

CompareReport MakeStaticReport(const Case& c, const StaticTable& table, const StaticDiagnosis& d,
                               const CompareInputs& in) {
  CheckFinite(d);
  const std::string& case_path = in.case_path;
  const std::string& measured = in.measured;
  const std::map<std::string, double>& noise = in.given_noise;
  const Eigen::MatrixXd after = PredictStatic(d.fitted, table);

  JsonWriter w;
  w.BeginObject();
  w.Key("format").Value("cdpm-report/1").Key("case").Value(case_path).Key("measured").Value(measured);
  w.Key("kind").Value("static");
  w.Key("baseline").BeginObject().Key("error").Value(d.error).Key("channels").BeginObject();
  for (size_t k = 0; k < d.channels.size(); ++k) {
    const auto e = static_cast<Eigen::Index>(k);
    w.Key(d.channels[k])
        .BeginObject()
        .Key("rms")
        .Value(d.channel_rms(e))
        .Key("nrms")
        .Value(d.channel_nrms(e));
    w.Key("sigma")
        .Value(d.sigma(e))
        .Key("sigma_source")
        .Value(noise.count(d.channels[k]) ? "command line" : "second differences");
    w.EndObject();
  }
  w.EndObject().EndObject();
  WriteDiagnosis(w, d);
  const StaticWhere where = WhereStaticFails(c, table, d.model, d.sigma);
  w.Key("where").BeginObject().Key("correlation").BeginObject();
  for (size_t v = 0; v < where.variables.size(); ++v)
    w.Key(where.variables[v]).Value(where.correlation(static_cast<Eigen::Index>(v)));
  w.EndObject()
      .Key("strongest")
      .Value(where.strongest)
      .Key("strongest_correlation")
      .Value(where.strongest_correlation);
  w.EndObject();
  w.Key("excluded_rows").BeginArray();
  for (const ExcludedRow& e : d.excluded)
    w.BeginObject()
        .Key("row")
        .Value(e.row)
        .Key("line")
        .Value(e.line)
        .Key("reason")
        .Value(e.reason)
        .EndObject();
  w.EndArray();
  std::vector<const ExcludedRow*> excluded_at(table.poses.size(), nullptr);
  for (const ExcludedRow& e : d.excluded) excluded_at[static_cast<size_t>(e.row - 1)] = &e;
  w.Key("rows").BeginArray();
  for (size_t i = 0; i < table.poses.size(); ++i) {
    const auto r = static_cast<Eigen::Index>(i);
    w.BeginObject().Key("pose").Value(Eigen::VectorXd(table.poses[i].head(c.dof())));
    if (excluded_at[i]) w.Key("excluded").Value(excluded_at[i]->reason);
    w.Key("residual_mean").Value(where.mean(r)).Key("residual_nrms").Value(where.nrms(r));
    for (size_t v = c.dof() == 6 ? 6 : 3; v < where.variables.size(); ++v)
      w.Key(where.variables[v]).Value(where.values(r, static_cast<Eigen::Index>(v)));
    const Eigen::MatrixXd* parts[3] = {&table.values, &d.model, &after};
    const char* names[3] = {"measured", "model", "model_after"};
    for (int p = 0; p < 3; ++p) {
      w.Key(names[p]).BeginObject();
      for (size_t k = 0; k < d.channels.size(); ++k)
        w.Key(d.channels[k]).Value((*parts[p])(r, static_cast<Eigen::Index>(k)));
      w.EndObject();
    }
    w.EndObject();
  }
  w.EndArray();
  w.EndObject();

  CompareReport rep;
  rep.json = w.str() + "\n";
  std::string& o = rep.text;
  Appendf(o, "case: %s\nmeasured: %s (%zu rows, static)\n\n", case_path.c_str(), measured.c_str(),
          table.poses.size());
  Appendf(o, "baseline error %.3f (1.0 = the noise level)\n", d.error);
  for (size_t k = 0; k < d.channels.size(); ++k) {
    const auto e = static_cast<Eigen::Index>(k);
    Appendf(o, "  %-5s rms %.4g, sigma %.4g (%s), normalised %.3f\n", d.channels[k].c_str(), d.channel_rms(e),
            d.sigma(e), noise.count(d.channels[k]) ? "given" : "from second differences", d.channel_nrms(e));
  }
  for (const ExcludedRow& e : d.excluded)
    Appendf(o, "left out: row %d (line %d), the statics fail there: %s\n", e.row, e.line, e.reason.c_str());
  Appendf(o, "where it fails (measured / model per row):");
  for (Eigen::Index i = 0; i < table.values.rows(); ++i)
    Appendf(o, " %.3f", table.values(i, 0) / d.model(i, 0));
  Appendf(o, "\n  correlation of the rows' mean whitened residual with:");
  for (size_t v = 0; v < where.variables.size(); ++v) {
    const double r = where.correlation(static_cast<Eigen::Index>(v));
    if (!std::isnan(r)) Appendf(o, " %s %+.2f", where.variables[v].c_str(), r);
  }
  if (!where.strongest.empty())
    Appendf(o, "\n  strongest: %s (%+.2f)", where.strongest.c_str(), where.strongest_correlation);
  Appendf(o, "\n");
  PrintDiagnosis(o, d);
  return rep;
}

CompareReport MakeDynamicReport(const Case& /*c*/, const DynamicTable& table, const DynamicDiagnosis& d,
                                const CompareInputs& in) {
  CheckFinite(d);
  const std::string& case_path = in.case_path;
  const std::string& measured = in.measured;
  const std::map<std::string, double>& noise = in.given_noise;
  JsonWriter w;
  w.BeginObject();
  w.Key("format").Value("cdpm-report/1").Key("case").Value(case_path).Key("measured").Value(measured);
  w.Key("kind").Value("dynamic");
  w.Key("seconds").Value(d.seconds);
  w.Key("baseline")
      .BeginObject()
      .Key("error")
      .Value(d.error)
      .Key("cells")
      .Value(d.n)
      .Key("channels")
      .BeginObject();
  for (const ChannelDiagnostics& ch : d.channel) {
    w.Key(ch.channel)
        .BeginObject()
        .Key("rms")
        .Value(ch.rms)
        .Key("nrms")
        .Value(ch.nrms)
        .Key("sigma")
        .Value(ch.sigma);
    w.Key("sigma_source").Value(noise.count(ch.channel) ? "command line" : "third differences");
    w.Key("forced_nrms").Value(ch.forced_nrms).Key("free_nrms").Value(ch.free_nrms);
    w.Key("lag1").Value(ch.lag1).Key("ljung_box").Value(ch.ljung_box).Key("white").Value(ch.white);
    w.Key("xcorr")
        .Value(ch.xcorr)
        .Key("xcorr_input")
        .Value(ch.xcorr_input)
        .Key("xcorr_lag")
        .Value(ch.xcorr_lag);
    w.EndObject();
  }
  w.EndObject();
  w.Key("windows").BeginArray();
  for (const WindowError& win : d.windows) {
    w.BeginObject().Key("name").Value(win.name).Key("t0").Value(win.t0).Key("t1").Value(win.t1);
    w.Key("cells").Value(win.cells).Key("error").Value(win.error).EndObject();
  }
  w.EndArray();
  w.Key("bands").BeginArray();
  for (const BandError& b : d.bands) {
    w.BeginObject()
        .Key("f_lo")
        .Value(b.f_lo)
        .Key("f_hi")
        .Value(b.f_hi)
        .Key("error")
        .Value(b.error)
        .Key("fraction")
        .Value(b.fraction)
        .EndObject();
  }
  w.EndArray();
  w.Key("peaks").BeginArray();
  for (const SpectralPeak& p : d.peaks) {
    w.BeginObject().Key("frequency").Value(p.frequency).Key("fraction").Value(p.fraction);
    w.Key("nearest_mode").Value(p.nearest_mode).Key("ratio").Value(p.ratio).EndObject();
  }
  w.EndArray();
  w.EndObject();
  const NumericsEstimate& ne = d.numerics;
  w.Key("numerics").BeginObject().Key("ok").Value(ne.ok).Key("message").Value(ne.message);
  w.Key("nodes").Value(ne.nodes).Key("refined_nodes").Value(ne.refined_nodes);
  w.Key("rtol").Value(ne.rtol).Key("refined_rtol").Value(ne.refined_rtol);
  w.Key("rms").Value(ne.rms).Key("worst").Value(ne.worst).Key("worst_channel").Value(ne.worst_channel);
  w.Key("suggested_nodes").Value(ne.suggested_nodes).Key("seconds").Value(ne.seconds);
  w.Key("auto_from").Value(ne.auto_from).Key("auto_stop").Value(ne.auto_stop);
  w.Key("channels").BeginObject();
  for (const ChannelNumerics& ch : ne.channels)
    w.Key(ch.channel).BeginObject().Key("rms").Value(ch.rms).Key("max").Value(ch.max).EndObject();
  w.EndObject().EndObject();
  const Dominance& dm = d.dominance;
  w.Key("dominance").BeginObject().Key("far_above_noise").Value(dm.far_above_noise);
  w.Key("best_error_after").Value(dm.best_error_after).Key("channels").BeginObject();
  for (const auto& [name, share] : dm.channels) w.Key(name).Value(share);
  w.EndObject().Key("forced_fraction").Value(dm.forced_fraction).Key("free_fraction").Value(dm.free_fraction);
  w.Key("band").BeginObject().Key("f_lo").Value(dm.band.f_lo).Key("f_hi").Value(dm.band.f_hi);
  w.Key("fraction").Value(dm.band.fraction).EndObject().EndObject();
  w.Key("outliers").BeginArray();
  for (const OutlierCell& oc : d.outliers) {
    w.BeginObject().Key("line").Value(oc.line).Key("column").Value(oc.channel);
    w.Key("value").Value(oc.value).Key("score").Value(oc.score).EndObject();
  }
  w.EndArray();
  WriteModes(w, d.modes);
  WriteDiagnosis(w, d);
  w.Key("timeline")
      .BeginObject()
      .Key("t")
      .Value(table.t)
      .Key("evidence_of")
      .Value(d.evidence_of)
      .Key("evidence")
      .Value(d.evidence);
  const Eigen::MatrixXd* parts[3] = {&table.values, &d.model, &d.model_after};
  const char* names[3] = {"measured", "model", "model_after"};
  for (int p = 0; p < 3; ++p) {
    w.Key(names[p]).BeginObject();
    for (size_t k = 0; k < d.channels.size(); ++k)
      w.Key(d.channels[k]).Value(Eigen::VectorXd(parts[p]->col(static_cast<Eigen::Index>(k))));
    w.EndObject();
  }
  w.EndObject();
  w.EndObject();

  CompareReport rep;
  rep.json = w.str() + "\n";
  std::string& o = rep.text;
  Appendf(o, "case: %s\nmeasured: %s (%ld samples x %zu channels, %d cells, dynamic)\n\n", case_path.c_str(),
          measured.c_str(), static_cast<long>(table.t.size()), table.channels.size(), d.n);
  if (!d.outliers.empty()) {
    Appendf(o,
            "%zu outlier cell%s left out (more than 10 noise units from the cubic through their neighbours):",
            d.outliers.size(), d.outliers.size() == 1 ? "" : "s");
    for (size_t q = 0; q < d.outliers.size() && q < 10; ++q)
      Appendf(o, " line %d %s = %.6g (%.0f);", d.outliers[q].line, d.outliers[q].channel.c_str(),
              d.outliers[q].value, d.outliers[q].score);
    Appendf(o, "%s\n", d.outliers.size() > 10 ? " ... (all in report.json)" : "");
  }
  Appendf(o, "baseline error %.3f (1.0 = the noise level)\n", d.error);
  if (ne.auto_from > 0)
    Appendf(o, "numerics: --auto-nodes refined the case from %d to %d nodes per cable (stopped at %s)\n",
            ne.auto_from, ne.nodes, ne.auto_stop.c_str());
  else if (!ne.auto_stop.empty())
    Appendf(o, "numerics: --auto-nodes kept %d nodes per cable (%s)\n", ne.nodes, ne.auto_stop.c_str());
  if (ne.ok) {
    Appendf(
        o,
        "numerics: refining the model (%d -> %d nodes per cable, rtol %.2g -> %.2g) moves it by %.3f noise "
        "units RMS (worst %s: %.3f RMS, %.3f at most)",
        ne.nodes, ne.refined_nodes, ne.rtol, ne.refined_rtol, ne.rms, ne.worst_channel.c_str(), ne.worst,
        [&] {
          double m = 0.0;
          for (const ChannelNumerics& ch : ne.channels) m = std::max(m, ch.max);
          return m;
        }());
    if (ne.suggested_nodes > ne.nodes)
      Appendf(o, "; its own error is ~0.2 noise units at about %d nodes", ne.suggested_nodes);
    Appendf(o, "\n");
  } else if (!ne.message.empty()) {
    Appendf(o, "numerics: not estimated (%s)\n", ne.message.c_str());
  }
  Appendf(o,
          "where it fails, per channel: rms, sigma, normalised (forced / free), residual whiteness, input "
          "correlation\n");
  for (const ChannelDiagnostics& ch : d.channel) {
    Appendf(o,
            "  %-6s rms %-10.4g sigma %-10.4g (%s) %7.3f (%6.3f / %6.3f)  lag1 %+.2f Q %6.1f %-9s  %+.2f "
            "with %s at %+.3f s\n",
            ch.channel.c_str(), ch.rms, ch.sigma, noise.count(ch.channel) ? "given" : "estimated", ch.nrms,
            ch.forced_nrms, ch.free_nrms, ch.lag1, ch.ljung_box, ch.white ? "white" : "not white", ch.xcorr,
            ch.xcorr_input.c_str(), ch.xcorr_lag);
  }
  Appendf(o, "  per time window:");
  for (const WindowError& win : d.windows)
    Appendf(o, " %s %.2f-%.2f s: %.3f;", win.name.c_str(), win.t0, win.t1, win.error);
  Appendf(o, "\n  per frequency band [Hz]: ");
  for (const BandError& b : d.bands)
    Appendf(o, " %.3g-%.3g: %.3f (%.0f%%);", b.f_lo, b.f_hi, b.error, 100.0 * b.fraction);
  Appendf(o, "\n  residual spectrum peaks:");
  for (const SpectralPeak& p : d.peaks)
    Appendf(o, " %.3f Hz (%.0f%% of the power; nearest body mode %.3f Hz, ratio %.3f);", p.frequency,
            100.0 * p.fraction, p.nearest_mode, p.ratio);
  Appendf(o, "\n");
  PrintModes(o, d.modes, 8);
  PrintDiagnosis(o, d);
  if (dm.far_above_noise) {
    Appendf(
        o,
        "far above the noise for every candidate (the best fit leaves error %.3g): a significance against "
        "the noise means little here. The misfit is in",
        dm.best_error_after);
    for (size_t k = 0; k < dm.channels.size() && k < 3; ++k)
      Appendf(o, "%s %s %.0f %%", k ? "," : "", dm.channels[k].first.c_str(), 100.0 * dm.channels[k].second);
    Appendf(o, "; forced %.0f %%, free %.0f %%", 100.0 * dm.forced_fraction, 100.0 * dm.free_fraction);
    if (dm.band.fraction > 0.0)
      Appendf(o, "; %.3g-%.3g Hz %.0f %%", dm.band.f_lo, dm.band.f_hi, 100.0 * dm.band.fraction);
    std::vector<const CandidateFit*> by_share;
    for (const CandidateFit& f : d.ranking)
      if (f.name != "discretisation") by_share.push_back(&f);
    std::stable_sort(by_share.begin(), by_share.end(), [](const CandidateFit* a, const CandidateFit* b) {
      return a->delta_chi2 > b->delta_chi2;
    });
    Appendf(o, ".\n  by the share of the misfit they explain:");
    for (size_t k = 0; k < by_share.size() && k < 5; ++k)
      Appendf(o, "%s %s %.1f %%", k ? "," : "", Label(*by_share[k]).c_str(),
              d.chi2 > 0.0 ? 100.0 * std::max(0.0, by_share[k]->delta_chi2) / d.chi2 : 0.0);
    Appendf(o, "\n");
  }
  if (d.numerics_limited && ne.suggested_nodes > ne.nodes)
    Appendf(o, "  refine to about %d nodes per cable (discretization.nodes) and compare again\n",
            ne.suggested_nodes);
  if (std::isfinite(d.surrogate_fidelity))
    Appendf(o,
            "quasi-static screening: %s (the signatures of %s agree with the full model's to cos^2 %.3g; "
            "needed: 0.9)\n",
            d.surrogate_used ? "used" : "not used, every candidate on the full model",
            d.surrogate_probes.c_str(), d.surrogate_fidelity);
  Appendf(o, "diagnosis: %d model runs", d.model_evaluations);
  if (d.surrogate_evaluations > 0) Appendf(o, " (+%d of the quasi-static model)", d.surrogate_evaluations);
  Appendf(o, ", %.1f s\n", d.seconds);
  return rep;
}

CompareReport MakeModesReport(const std::string& case_path, const ModalAnalysis& m, int max_rows) {
  JsonWriter w;
  w.BeginObject().Key("format").Value("cdpm-modes/1").Key("case").Value(case_path);
  WriteModes(w, m);
  w.EndObject();
  CompareReport rep;
  rep.json = w.str() + "\n";
  PrintModes(rep.text, m, max_rows);
  return rep;
}

}  // namespace cdpm

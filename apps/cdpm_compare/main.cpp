// cdpm_compare: model versus measurement. Static tables (one row per pose) and time series (a
// `t` column: the case's drive is run and its sensors read at the measurement times), both
// diagnosed by the same screening, refit, ranking and verdict (cdpm/compare/diagnosis.hpp).
//
//   cdpm_compare CASE.yaml --measured FILE.csv [--noise col=sigma,...] [--candidates all|LIST]
//                [--stepwise] [--write-case OUT.yaml] [--no-modes] [--threads N] --out DIR
//   cdpm_compare CASE.yaml --modes [--t T] [--out DIR]      (modal analysis alone)
//
// Writes DIR/report.json (formats.md section 5, plus where the model fails and the measured and
// model values) and prints the baseline error, where it fails, the ranking, the verdict and the
// error per step; progress on stderr (when it is a terminal) while candidates are fitted.
// Exit status: 0 done (whatever the verdict), 1 the model cannot be run on the case as given
// (solver failure), 2 bad input.
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>
#include <string>

#include "cdpm/io/cli.hpp"
#include "cdpm/compare/dynamic_compare.hpp"
#include "cdpm/compare/static_compare.hpp"
#include "cdpm/core/error.hpp"
#include "cdpm/core/limits.hpp"
#include "cdpm/dynamics/modal.hpp"
#include "cdpm/io/case_reader.hpp"
#include "cdpm/io/case_writer.hpp"
#include "cdpm/io/csv.hpp"
#include "cdpm/io/json.hpp"

namespace {

using namespace cdpm;

constexpr const char* kUsage =
    "usage: cdpm_compare CASE.yaml --measured FILE.csv [--noise col=sigma,...] [--candidates all|LIST]\n"
    "                    [--stepwise] [--write-case OUT.yaml] [--no-modes] [--threads N] --out DIR\n"
    "       cdpm_compare CASE.yaml --modes [--t T] [--out DIR]\n";

using cdpm::SplitList;

std::string Label(const CandidateFit& f) { return f.parameter.empty() ? f.name : f.name + "." + f.parameter; }

// The parts of report.json that static and dynamic comparisons share (formats.md section 5).
void WriteDiagnosis(JsonWriter& w, const Diagnosis& d) {
  w.Key("significance_delta_chi2").Value(d.significance_threshold);
  w.Key("model_evaluations").Value(d.model_evaluations);
  w.Key("ranking").BeginArray();
  for (const CandidateFit& f : d.ranking) {
    w.BeginObject().Key("effect").Value(f.name).Key("parameter").Value(f.parameter);
    w.Key("kind").Value(f.is_parameter ? "parameter" : "effect");
    w.Key("value").Value(f.value).Key("stderr").Value(f.stderr_).Key("error_after").Value(f.error_after);
    w.Key("significant").Value(f.significant).Key("delta_chi2").Value(f.delta_chi2).Key("score").Value(f.score);
    w.Key("refitted").Value(f.refitted).Key("probe").Value(f.probe);
    w.Key("bic").Value(f.bic).Key("confounding").Value(f.confounding).Key("confounded_with").Value(f.confounded_with);
    w.Key("absorbed").Value(f.absorbed);
    w.EndObject();
  }
  w.EndArray();
  w.Key("verdict").Value(d.verdict);
  std::string kind = "none";
  if (d.verdict == "ambiguous") kind = "ambiguous";
  else if (d.verdict != "none" && !d.ranking.empty()) kind = d.ranking[0].is_parameter ? "parameter" : "effect";
  w.Key("verdict_kind").Value(kind);
  w.Key("alternatives").BeginArray();
  for (const std::string& s : d.alternatives) w.Value(s);
  w.EndArray();
  w.Key("steps").BeginArray();
  for (const auto& s : d.steps) {
    w.BeginObject().Key("effect").Value(s.name).Key("parameter").Value(s.parameter).Key("value").Value(s.value);
    w.Key("stderr").Value(s.stderr_).Key("kind").Value(s.is_parameter ? "parameter" : "effect");
    w.Key("error").Value(s.error).EndObject();
  }
  w.EndArray();
  w.Key("error_after").Value(std::sqrt(d.residual_after.squaredNorm() / std::max(1, d.n)));
}

void PrintDiagnosis(const Diagnosis& d) {
  std::printf("\n%-28s %12s %10s %8s %10s %4s %-5s %s\n", "candidate", "value", "stderr", "error", "dchi2", "sig", "fit",
              "confounding (cos^2, with; absorbed by all)");
  for (const CandidateFit& f : d.ranking) {
    std::printf("%-28s %12.5g %10.3g %8.3f %10.2f %4s %-5s %.2f %s; %.2f\n", (Label(f) + (f.is_parameter ? " (param)" : "")).c_str(),
                f.value, f.stderr_, f.error_after, f.delta_chi2, f.significant ? "yes" : "no",
                f.refitted ? (f.probe ? "probe" : "refit") : "lin", f.confounding, f.confounded_with.c_str(), f.absorbed);
  }
  std::printf("\nverdict: %s", d.verdict.c_str());
  if (d.verdict != "none" && d.verdict != "ambiguous" && !d.ranking.empty())
    std::printf(" (%s)", d.ranking[0].is_parameter ? "a parameter error" : "a missing effect");
  for (const std::string& s : d.alternatives) std::printf(" %s", s.c_str());
  std::printf("  (significant: delta chi^2 > %.2f, Bonferroni over %zu candidates)\n", d.significance_threshold, d.ranking.size());
  for (const auto& s : d.steps)
    std::printf("step: + %s.%s = %.6g +- %.3g -> error %.3f\n", s.name.c_str(), s.parameter.c_str(), s.value, s.stderr_, s.error);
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

void PrintModes(const ModalAnalysis& m, int max_rows) {
  if (!m.ok) {
    std::printf("modes: not available (%s)\n", m.message.c_str());
    return;
  }
  std::printf("modes at t = %g s (%d states), lowest %d: f [Hz], zeta, body share, body shape\n", m.t, m.states,
              std::min<int>(max_rows, static_cast<int>(m.modes.size())));
  for (size_t k = 0; k < m.modes.size() && static_cast<int>(k) < max_rows; ++k) {
    const Mode& md = m.modes[k];
    std::printf("  %3zu %10.4f %9.2e %6.3f  [", k + 1, md.frequency, md.damping_ratio, md.body_fraction);
    for (Eigen::Index i = 0; i < md.body_shape.size(); ++i) std::printf("%s%+.2f", i ? " " : "", md.body_shape(i));
    std::printf("]\n");
  }
}

void WriteReport(const std::string& out_dir, const JsonWriter& w) {
  std::filesystem::create_directories(out_dir);
  const std::filesystem::path report = std::filesystem::path(out_dir) / "report.json";
  {
    std::ofstream f(report.string() + ".tmp");
    f << w.str() << "\n";
    if (!f) throw Error(report.string(), 0, "", "a writable file", "a write error");
  }
  std::filesystem::rename(report.string() + ".tmp", report);
}

void CheckNoiseColumns(const std::map<std::string, double>& noise, const std::vector<std::string>& channels,
                       const std::string& measured) {
  for (const auto& [col, sigma] : noise) {
    if (std::find(channels.begin(), channels.end(), col) == channels.end())
      throw Error("", 0, "--noise", "a measured column of " + measured, "'" + col + "'");
  }
}

void WriteFittedCase(const std::string& case_path, const Diagnosis& d, const std::string& out) {
  std::vector<CaseChange> changes;
  for (const auto& s : d.steps) changes.push_back({s.name, s.parameter, s.value});
  WriteCaseWithChanges(case_path, changes, out);
}

int RunStatic(const Case& c, const std::string& case_path, const std::string& measured, const std::map<std::string, double>& noise,
              const StaticDiagnosisOptions& opt, const std::string& out_dir, const std::string& write_case) {
  const StaticTable table = ReadStaticTable(measured, c);
  CheckNoiseColumns(noise, table.channels, measured);
  const Eigen::VectorXd sigma = ChannelNoise(table, noise);
  const StaticDiagnosis d = DiagnoseStatic(c, table, sigma, opt);
  if (opt.progress) std::fprintf(stderr, "\r%-60s\r", "");
  const Eigen::MatrixXd after = PredictStatic(d.fitted, table);

  JsonWriter w;
  w.BeginObject();
  w.Key("format").Value("cdpm-report/1").Key("case").Value(case_path).Key("measured").Value(measured);
  w.Key("kind").Value("static");
  w.Key("baseline").BeginObject().Key("error").Value(d.error).Key("channels").BeginObject();
  for (size_t k = 0; k < d.channels.size(); ++k) {
    const auto e = static_cast<Eigen::Index>(k);
    w.Key(d.channels[k]).BeginObject().Key("rms").Value(d.channel_rms(e)).Key("nrms").Value(d.channel_nrms(e));
    w.Key("sigma").Value(d.sigma(e)).Key("sigma_source").Value(noise.count(d.channels[k]) ? "command line" : "second differences");
    w.EndObject();
  }
  w.EndObject().EndObject();
  WriteDiagnosis(w, d);
  const StaticWhere where = WhereStaticFails(c, table, d.model, sigma);
  w.Key("where").BeginObject().Key("correlation").BeginObject();
  for (size_t v = 0; v < where.variables.size(); ++v) w.Key(where.variables[v]).Value(where.correlation(static_cast<Eigen::Index>(v)));
  w.EndObject().Key("strongest").Value(where.strongest).Key("strongest_correlation").Value(where.strongest_correlation);
  w.EndObject();
  w.Key("rows").BeginArray();
  for (size_t i = 0; i < table.poses.size(); ++i) {
    const auto r = static_cast<Eigen::Index>(i);
    w.BeginObject().Key("pose").Value(Eigen::VectorXd(table.poses[i].head(c.dof())));
    w.Key("residual_mean").Value(where.mean(r)).Key("residual_nrms").Value(where.nrms(r));
    for (size_t v = c.dof() == 6 ? 6 : 3; v < where.variables.size(); ++v)
      w.Key(where.variables[v]).Value(where.values(r, static_cast<Eigen::Index>(v)));
    const Eigen::MatrixXd* parts[3] = {&table.values, &d.model, &after};
    const char* names[3] = {"measured", "model", "model_after"};
    for (int p = 0; p < 3; ++p) {
      w.Key(names[p]).BeginObject();
      for (size_t k = 0; k < d.channels.size(); ++k) w.Key(d.channels[k]).Value((*parts[p])(r, static_cast<Eigen::Index>(k)));
      w.EndObject();
    }
    w.EndObject();
  }
  w.EndArray();
  w.EndObject();
  WriteReport(out_dir, w);
  if (!write_case.empty()) WriteFittedCase(case_path, d, write_case);

  std::printf("case: %s\nmeasured: %s (%zu rows, static)\n\n", case_path.c_str(), measured.c_str(), table.poses.size());
  std::printf("baseline error %.3f (1.0 = the noise level)\n", d.error);
  for (size_t k = 0; k < d.channels.size(); ++k) {
    const auto e = static_cast<Eigen::Index>(k);
    std::printf("  %-5s rms %.4g, sigma %.4g (%s), normalised %.3f\n", d.channels[k].c_str(), d.channel_rms(e),
                d.sigma(e), noise.count(d.channels[k]) ? "given" : "from second differences", d.channel_nrms(e));
  }
  std::printf("where it fails (measured / model per row):");
  for (Eigen::Index i = 0; i < table.values.rows(); ++i) std::printf(" %.3f", table.values(i, 0) / d.model(i, 0));
  std::printf("\n  correlation of the rows' mean whitened residual with:");
  for (size_t v = 0; v < where.variables.size(); ++v) {
    const double r = where.correlation(static_cast<Eigen::Index>(v));
    if (!std::isnan(r)) std::printf(" %s %+.2f", where.variables[v].c_str(), r);
  }
  if (!where.strongest.empty()) std::printf("\n  strongest: %s (%+.2f)", where.strongest.c_str(), where.strongest_correlation);
  std::printf("\n");
  PrintDiagnosis(d);
  std::printf("report: %s\n", (std::filesystem::path(out_dir) / "report.json").string().c_str());
  return 0;
}

int RunDynamic(const Case& c, const std::string& case_path, const std::string& measured, const std::map<std::string, double>& noise,
               const DynamicDiagnosisOptions& opt, const std::string& out_dir, const std::string& write_case) {
  const DynamicTable table = ReadDynamicTable(measured, c);
  CheckNoiseColumns(noise, table.channels, measured);
  const Eigen::VectorXd sigma = DynamicNoise(table, noise);
  const DynamicDiagnosis d = DiagnoseDynamic(c, table, sigma, opt);
  if (opt.progress) std::fprintf(stderr, "\r%-60s\r", "");

  JsonWriter w;
  w.BeginObject();
  w.Key("format").Value("cdpm-report/1").Key("case").Value(case_path).Key("measured").Value(measured);
  w.Key("kind").Value("dynamic");
  w.Key("seconds").Value(d.seconds);
  w.Key("baseline").BeginObject().Key("error").Value(d.error).Key("cells").Value(d.n).Key("channels").BeginObject();
  for (const ChannelDiagnostics& ch : d.channel) {
    w.Key(ch.channel).BeginObject().Key("rms").Value(ch.rms).Key("nrms").Value(ch.nrms).Key("sigma").Value(ch.sigma);
    w.Key("sigma_source").Value(noise.count(ch.channel) ? "command line" : "third differences");
    w.Key("forced_nrms").Value(ch.forced_nrms).Key("free_nrms").Value(ch.free_nrms);
    w.Key("lag1").Value(ch.lag1).Key("ljung_box").Value(ch.ljung_box).Key("white").Value(ch.white);
    w.Key("xcorr").Value(ch.xcorr).Key("xcorr_input").Value(ch.xcorr_input).Key("xcorr_lag").Value(ch.xcorr_lag);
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
    w.BeginObject().Key("f_lo").Value(b.f_lo).Key("f_hi").Value(b.f_hi).Key("error").Value(b.error).Key("fraction").Value(b.fraction).EndObject();
  }
  w.EndArray();
  w.Key("peaks").BeginArray();
  for (const SpectralPeak& p : d.peaks) {
    w.BeginObject().Key("frequency").Value(p.frequency).Key("fraction").Value(p.fraction);
    w.Key("nearest_mode").Value(p.nearest_mode).Key("ratio").Value(p.ratio).EndObject();
  }
  w.EndArray();
  w.EndObject();
  WriteModes(w, d.modes);
  WriteDiagnosis(w, d);
  w.Key("timeline").BeginObject().Key("t").Value(table.t).Key("evidence_of").Value(d.evidence_of).Key("evidence").Value(d.evidence);
  const Eigen::MatrixXd* parts[3] = {&table.values, &d.model, &d.model_after};
  const char* names[3] = {"measured", "model", "model_after"};
  for (int p = 0; p < 3; ++p) {
    w.Key(names[p]).BeginObject();
    for (size_t k = 0; k < d.channels.size(); ++k) w.Key(d.channels[k]).Value(Eigen::VectorXd(parts[p]->col(static_cast<Eigen::Index>(k))));
    w.EndObject();
  }
  w.EndObject();
  w.EndObject();
  WriteReport(out_dir, w);
  if (!write_case.empty()) WriteFittedCase(case_path, d, write_case);

  std::printf("case: %s\nmeasured: %s (%ld samples x %zu channels, %d cells, dynamic)\n\n", case_path.c_str(), measured.c_str(),
              static_cast<long>(table.t.size()), table.channels.size(), d.n);
  std::printf("baseline error %.3f (1.0 = the noise level)\n", d.error);
  std::printf("where it fails, per channel: rms, sigma, normalised (forced / free), residual whiteness, input correlation\n");
  for (const ChannelDiagnostics& ch : d.channel) {
    std::printf("  %-6s rms %-10.4g sigma %-10.4g (%s) %7.3f (%6.3f / %6.3f)  lag1 %+.2f Q %6.1f %-9s  %+.2f with %s at %+.3f s\n",
                ch.channel.c_str(), ch.rms, ch.sigma, noise.count(ch.channel) ? "given" : "estimated", ch.nrms, ch.forced_nrms,
                ch.free_nrms, ch.lag1, ch.ljung_box, ch.white ? "white" : "not white", ch.xcorr, ch.xcorr_input.c_str(), ch.xcorr_lag);
  }
  std::printf("  per time window:");
  for (const WindowError& win : d.windows) std::printf(" %s %.2f-%.2f s: %.3f;", win.name.c_str(), win.t0, win.t1, win.error);
  std::printf("\n  per frequency band [Hz]: ");
  for (const BandError& b : d.bands) std::printf(" %.3g-%.3g: %.3f (%.0f%%);", b.f_lo, b.f_hi, b.error, 100.0 * b.fraction);
  std::printf("\n  residual spectrum peaks:");
  for (const SpectralPeak& p : d.peaks)
    std::printf(" %.3f Hz (%.0f%% of the power; nearest body mode %.3f Hz, ratio %.3f);", p.frequency, 100.0 * p.fraction,
                p.nearest_mode, p.ratio);
  std::printf("\n");
  PrintModes(d.modes, 8);
  PrintDiagnosis(d);
  std::printf("diagnosis: %d model runs, %.1f s\n", d.model_evaluations, d.seconds);
  std::printf("report: %s\n", (std::filesystem::path(out_dir) / "report.json").string().c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  std::string case_path, measured, out_dir, write_case;
  std::map<std::string, double> noise;
  std::vector<std::string> candidates;
  bool stepwise = false, modes_only = false, modes = true;
  double modes_t = 0.0;
  int threads = 0;
  try {
    for (int i = 1; i < argc; ++i) {
      const std::string a = argv[i];
      auto next = [&]() -> std::string {
        if (i + 1 >= argc) throw Error("", 0, a, "a value after it", "nothing");
        return argv[++i];
      };
      if (a == "--measured") measured = next();
      else if (a == "--out") out_dir = next();
      else if (a == "--write-case") write_case = next();
      else if (a == "--stepwise") stepwise = true;
      else if (a == "--modes") modes_only = true;
      else if (a == "--no-modes") modes = false;
      else if (a == "--threads") {
        threads = static_cast<int>(IntegerOption(a, next(), 0, limits::kMaxThreads, " (threads, 0: all cores)"));
      }
      else if (a == "--t") {
        const std::string v = next();
        const std::optional<double> tv = cdpm::ParseFiniteNumber(v);
        if (!tv || !(*tv >= 0.0)) throw Error("", 0, "--t", "a time >= 0 (s)", "'" + v + "'");
        modes_t = *tv;
      } else if (a == "--candidates") {
        const std::string v = next();
        if (v != "all") candidates = SplitList(v, ',');
        if (candidates.empty() && v != "all") throw Error("", 0, a, "all or a comma-separated list of candidates", "''");
        for (const std::string& name : candidates) {
          if (name.empty()) throw Error("", 0, a, "a comma-separated list of candidate names", "'" + v + "'");
        }
      } else if (a == "--noise") {
        for (const std::string& item : SplitList(next(), ',')) {
          const auto eq = item.find('=');
          const std::optional<double> sigma =
              eq == std::string::npos ? std::nullopt : cdpm::ParseFiniteNumber(item.substr(eq + 1));
          if (!sigma || !(*sigma > 0.0) || eq == 0) throw Error("", 0, "--noise", "col=sigma with sigma > 0", "'" + item + "'");
          noise[item.substr(0, eq)] = *sigma;
        }
      } else if (a == "-h" || a == "--help") {
        std::cout << kUsage;
        return 0;
      } else if (!a.empty() && a[0] == '-') {
        throw Error("", 0, a, "a known option", "an unknown option");
      } else if (case_path.empty()) {
        case_path = a;
      } else {
        throw Error("", 0, "", "one case file", "a second one, '" + a + "'");
      }
    }
    if (case_path.empty() || (!modes_only && (measured.empty() || out_dir.empty()))) {
      std::cerr << kUsage;
      return 2;
    }
    const Case c = LoadCase(case_path);
    if (modes_only) {
      const ModalAnalysis m = CalcModes(c, modes_t);
      if (!out_dir.empty()) {
        JsonWriter w;
        w.BeginObject().Key("format").Value("cdpm-modes/1").Key("case").Value(case_path);
        WriteModes(w, m);
        w.EndObject();
        std::filesystem::create_directories(out_dir);
        const std::string path = (std::filesystem::path(out_dir) / "modes.json").string();
        {
          std::ofstream f(path + ".tmp");
          f << w.str() << "\n";
        }
        std::filesystem::rename(path + ".tmp", path);
      }
      PrintModes(m, 1000);
      return m.ok ? 0 : 1;
    }
    const bool dynamic = ReadCsv(measured).ColumnIndex("t") >= 0;
    auto progress = [](const std::string& s) { std::fprintf(stderr, "\r%-60.60s", s.c_str()); };
    const bool tty = isatty(STDERR_FILENO);
    try {
      if (dynamic) {
        DynamicDiagnosisOptions opt;
        opt.candidates = candidates;
        opt.stepwise = stepwise;
        opt.modes = modes;
        opt.threads = threads;
        if (tty) opt.progress = progress;
        return RunDynamic(c, case_path, measured, noise, opt, out_dir, write_case);
      }
      StaticDiagnosisOptions opt;
      opt.candidates = candidates;
      opt.stepwise = stepwise;
      if (tty) opt.progress = progress;
      return RunStatic(c, case_path, measured, noise, opt, out_dir, write_case);
    } catch (const Error& e) {
      // The case as given cannot be run (initial equilibrium, integrator failure): not bad input
      // of the comparison itself unless it names a file of the user.
      if (std::string(e.what()).find("a model run of the case as given") != std::string::npos) {
        std::fprintf(stderr, "cdpm_compare: %s\n", e.what());
        return 1;
      }
      throw;
    }
  } catch (const Error& e) {
    std::fprintf(stderr, "cdpm_compare: %s\n", e.what());
    return 2;
  }
}

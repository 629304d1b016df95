// cdpm_compare: model versus measurement. Static tables (one row per pose) and time series (a
// `t` column: the case's drive is run and its sensors read at the measurement times), both
// diagnosed by the same screening, refit, ranking and verdict (cdpm/compare/diagnosis.hpp);
// the report is built by cdpm/compare/report.hpp.
//
//   cdpm_compare CASE.yaml --measured FILE.csv [--noise col=sigma,...] [--candidates all|LIST]
//                [--stepwise] [--max-steps N] [--write-case OUT.yaml] [--no-modes] [--threads N]
//                [--keep-outliers] [--no-numerics] [--global-grid N] [--full-screening]
//                [--auto-nodes MAX] [--auto-nodes-seconds S] --out DIR
//   cdpm_compare CASE.yaml --modes [--t T] [--out DIR]      (modal analysis alone)
//
// Writes DIR/report.json (formats.md section 5, plus where the model fails and the measured and
// model values) and prints the baseline error, where it fails, the ranking, the verdict and the
// error per step; progress on stderr while candidates are fitted (a terminal: one line redrawn
// in place; a pipe or a log file: a line every --progress-every seconds, default 5, with the
// model runs done and the candidates left, and a last line when the fits are done).
// A time series is first screened for isolated bad cells (ExcludeOutliers): each is named on
// stderr and in report.json's "outliers" and left out of the comparison; --keep-outliers keeps them.
// Exit status (docs/guarantees.md): 0 done (whatever the verdict), 1 the model cannot be run on
// the case as given (solver failure), 2 bad input (output paths included: checked before the
// work), 3 an output could not be written. An earlier DIR/report.json is removed at the start;
// --write-case is written before the report, so report.json exists only for a complete run.
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <iostream>
#include <map>
#include <mutex>
#include <string>
#include <vector>

#include "cdpm/compare/dynamic_compare.hpp"
#include "cdpm/compare/report.hpp"
#include "cdpm/compare/static_compare.hpp"
#include "cdpm/core/error.hpp"
#include "cdpm/core/limits.hpp"
#include "cdpm/dynamics/modal.hpp"
#include "cdpm/io/atomic_file.hpp"
#include "cdpm/io/case_reader.hpp"
#include "cdpm/io/case_writer.hpp"
#include "cdpm/io/cli.hpp"
#include "cdpm/io/csv.hpp"

namespace {

using namespace cdpm;

constexpr const char* kUsage =
    "usage: cdpm_compare CASE.yaml --measured FILE.csv [--noise col=sigma,...] [--candidates all|LIST]\n"
    "                    [--stepwise] [--max-steps N] [--write-case OUT.yaml] [--no-modes] [--threads N]\n"
    "                    [--progress-every SECONDS] [--keep-outliers] [--no-numerics]\n"
    "                    [--global-grid N] [--full-screening] [--auto-nodes MAX] [--auto-nodes-seconds S]\n"
    "                    --out DIR\n"
    "       cdpm_compare CASE.yaml --modes [--t T] [--out DIR]\n";

using cdpm::SplitList;

void CheckNoiseColumns(const std::map<std::string, double>& noise, const std::vector<std::string>& channels,
                       const std::string& measured) {
  for (const auto& [col, sigma] : noise) {
    if (std::find(channels.begin(), channels.end(), col) == channels.end())
      throw Error("", 0, "--noise", "a measured column of " + measured, "'" + col + "'");
  }
}

// Progress on stderr. A terminal gets one line redrawn in place; anything else (a pipe, a log
// file) gets a line "cdpm_compare: <progress>" at the first update and then at most every
// `every` seconds (0: every update), and a last line with the number of model runs.
class ProgressReporter {
 public:
  ProgressReporter(bool tty, double every) : tty_(tty), every_(every) {}
  std::function<void(const std::string&)> Callback() {
    return [this](const std::string& s) { Report(s); };
  }
  void Done(int runs) const {
    if (tty_) {
      std::fprintf(stderr, "\r%-60s\r", "");
    } else {
      std::fprintf(stderr, "cdpm_compare: fits done, %d model runs\n", runs);
      std::fflush(stderr);
    }
  }

 private:
  // Called from the diagnosis' threads (the candidates' and the numerics estimate's).
  void Report(const std::string& s) {
    const std::lock_guard<std::mutex> lock(mutex_);
    if (tty_) {
      std::fprintf(stderr, "\r%-60.60s", s.c_str());
      return;
    }
    const auto now = std::chrono::steady_clock::now();
    if (any_ && std::chrono::duration<double>(now - last_).count() < every_) return;
    any_ = true;
    last_ = now;
    std::fprintf(stderr, "cdpm_compare: %s\n", s.c_str());
    std::fflush(stderr);
  }
  bool tty_ = false;
  double every_ = 5.0;
  bool any_ = false;
  std::chrono::steady_clock::time_point last_;
  std::mutex mutex_;
};

// The outputs of a run, checked before any work and written at the end: the fitted case
// first, report.json last (its presence means the run completed).
struct Outputs {
  std::string dir, file, write_case;

  void Check(const std::string& name) {
    PrepareOutputDirectory(dir, "a writable output directory (--out)");
    file = (std::filesystem::path(dir) / name).string();
    CheckOutputFile(file, "a writable report file");
    RemoveStaleOutputs(dir, {name});  // never leave the previous run's report next to this one
    if (!write_case.empty()) CheckOutputFile(write_case, "a writable case file (--write-case)");
  }
  void Write(const std::string& case_path, const Diagnosis& d, const CompareReport& rep) const {
    // Killed before the report is written: the fitted case goes too.
    const RemoveOnSignal unfinished_case(write_case), unfinished_report(file);
    if (!write_case.empty()) {
      std::vector<CaseChange> changes;
      for (const auto& s : d.steps) changes.push_back({s.name, s.parameter, s.value});
      WriteCaseWithChanges(case_path, changes, write_case);
    }
    WriteFileAtomically(file, rep.json);
  }
};

int RunStatic(const Case& c, const CompareInputs& in, const StaticDiagnosisOptions& opt, const Outputs& out,
              const ProgressReporter& progress) {
  const StaticTable table = ReadStaticTable(in.measured, c);
  CheckNoiseColumns(in.given_noise, table.channels, in.measured);
  const Eigen::VectorXd sigma = ChannelNoise(table, in.given_noise);
  const StaticDiagnosis d = DiagnoseStatic(c, table, sigma, opt);
  progress.Done(d.model_evaluations);
  for (const ExcludedRow& e : d.excluded)
    std::fprintf(stderr, "cdpm_compare: %s:%d: row %d left out, the statics of the case fail there: %s\n",
                 in.measured.c_str(), e.line, e.row, e.reason.c_str());
  const CompareReport rep = MakeStaticReport(c, table, d, in);
  out.Write(in.case_path, d, rep);
  std::fputs(rep.text.c_str(), stdout);
  std::printf("report: %s\n", out.file.c_str());
  return 0;
}

int RunDynamic(const Case& c, const CompareInputs& in, const DynamicDiagnosisOptions& opt, const Outputs& out,
               const ProgressReporter& progress) {
  DynamicTable table = ReadDynamicTable(in.measured, c);
  CheckNoiseColumns(in.given_noise, table.channels, in.measured);
  Eigen::VectorXd sigma = DynamicNoise(table, in.given_noise);
  std::vector<OutlierCell> outliers;
  if (!in.keep_outliers) {
    outliers = ExcludeOutliers(table, sigma);
    if (!outliers.empty()) sigma = DynamicNoise(table, in.given_noise);
    for (const OutlierCell& oc : outliers)
      std::fprintf(
          stderr,
          "cdpm_compare: %s:%d: %s = %g left out as an outlier (%.0f noise units off its neighbours)\n",
          in.measured.c_str(), oc.line, oc.channel.c_str(), oc.value, oc.score);
  }
  DynamicDiagnosis d = DiagnoseDynamic(c, table, sigma, opt);
  d.outliers = outliers;
  progress.Done(d.model_evaluations);
  const CompareReport rep = MakeDynamicReport(c, table, d, in);
  out.Write(in.case_path, d, rep);
  std::fputs(rep.text.c_str(), stdout);
  std::printf("report: %s\n", out.file.c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  std::string case_path, measured, out_dir, write_case;
  InstallSignalCleanup();
  std::map<std::string, double> noise;
  std::vector<std::string> candidates;
  bool stepwise = false, modes_only = false, modes = true, keep_outliers = false, numerics = true,
       full_screening = false;
  double modes_t = 0.0, progress_every = 5.0;
  int threads = 0, max_steps = 5, global_grid = DynamicDiagnosisOptions{}.global_grid, auto_nodes = 0;
  double auto_nodes_seconds = DynamicDiagnosisOptions{}.auto_nodes_seconds;
  try {
    for (int i = 1; i < argc; ++i) {
      const std::string a = argv[i];
      auto next = [&]() -> std::string {
        if (i + 1 >= argc) throw Error("", 0, a, "a value after it", "nothing");
        return argv[++i];
      };
      if (a == "--measured")
        measured = next();
      else if (a == "--out")
        out_dir = next();
      else if (a == "--write-case")
        write_case = next();
      else if (a == "--stepwise")
        stepwise = true;
      else if (a == "--modes")
        modes_only = true;
      else if (a == "--no-modes")
        modes = false;
      else if (a == "--keep-outliers")
        keep_outliers = true;
      else if (a == "--no-numerics")
        numerics = false;
      else if (a == "--full-screening")
        full_screening = true;
      else if (a == "--max-steps") {
        max_steps = static_cast<int>(IntegerOption(a, next(), 1, limits::kMaxDiagnosisSteps,
                                                   " (effects added stepwise, time series)"));
      } else if (a == "--threads") {
        threads =
            static_cast<int>(IntegerOption(a, next(), 0, limits::kMaxThreads, " (threads, 0: all cores)"));
      } else if (a == "--global-grid") {
        global_grid = static_cast<int>(
            IntegerOption(a, next(), 0, 1000, " (intervals of the structural candidates' grid, 0: off)"));
      } else if (a == "--auto-nodes") {
        auto_nodes = static_cast<int>(IntegerOption(a, next(), 3, (limits::kMaxNodesPerCable + 1) / 2,
                                                    " (nodes per cable the case may be refined to)"));
      } else if (a == "--auto-nodes-seconds") {
        const std::string v = next();
        const std::optional<double> pv = cdpm::ParseFiniteNumber(v);
        if (!pv || !(*pv > 0.0)) throw Error("", 0, a, "a time > 0 (s) for one model run", "'" + v + "'");
        auto_nodes_seconds = *pv;
      } else if (a == "--progress-every") {
        const std::string v = next();
        const std::optional<double> pv = cdpm::ParseFiniteNumber(v);
        if (!pv || !(*pv >= 0.0))
          throw Error("", 0, a, "a time >= 0 (s) between progress lines (0: every update)", "'" + v + "'");
        progress_every = *pv;
      } else if (a == "--t") {
        const std::string v = next();
        const std::optional<double> tv = cdpm::ParseFiniteNumber(v);
        if (!tv || !(*tv >= 0.0)) throw Error("", 0, "--t", "a time >= 0 (s)", "'" + v + "'");
        modes_t = *tv;
      } else if (a == "--candidates") {
        const std::string v = next();
        if (v != "all") candidates = SplitList(v, ',');
        if (candidates.empty() && v != "all")
          throw Error("", 0, a, "all or a comma-separated list of candidates", "''");
        for (const std::string& name : candidates) {
          if (name.empty()) throw Error("", 0, a, "a comma-separated list of candidate names", "'" + v + "'");
        }
      } else if (a == "--noise") {
        for (const std::string& item : SplitList(next(), ',')) {
          const auto eq = item.find('=');
          const std::optional<double> sigma =
              eq == std::string::npos ? std::nullopt : cdpm::ParseFiniteNumber(item.substr(eq + 1));
          if (!sigma || !(*sigma > 0.0) || eq == 0)
            throw Error("", 0, "--noise", "col=sigma with sigma > 0", "'" + item + "'");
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
    if (auto_nodes > 0 && !numerics)
      throw Error("", 0, "--auto-nodes", "the numerics estimate it refines from", "--no-numerics as well");
    Outputs out{out_dir, "", write_case};
    if (modes_only) {
      if (!out_dir.empty()) out.Check("modes.json");
      const Case c = LoadCase(case_path);
      const ModalAnalysis m = CalcModes(c, modes_t);
      const CompareReport rep = MakeModesReport(case_path, m);
      if (!out_dir.empty()) WriteFileAtomically(out.file, rep.json);
      std::fputs(rep.text.c_str(), stdout);
      return m.ok ? 0 : 1;
    }
    out.Check("report.json");
    const Case c = LoadCase(case_path);
    const CompareInputs in{case_path, measured, noise, keep_outliers};
    const bool dynamic = ReadCsv(measured).ColumnIndex("t") >= 0;
    ProgressReporter progress(isatty(STDERR_FILENO) != 0, progress_every);
    if (dynamic) {
      DynamicDiagnosisOptions opt;
      opt.candidates = candidates;
      opt.stepwise = stepwise;
      opt.max_steps = max_steps;
      opt.modes = modes;
      opt.numerics = numerics;
      opt.quasi_static_screening = !full_screening;
      opt.threads = threads;
      opt.global_grid = global_grid;
      opt.auto_nodes = auto_nodes;
      opt.auto_nodes_seconds = auto_nodes_seconds;
      opt.progress = progress.Callback();
      return RunDynamic(c, in, opt, out, progress);
    }
    StaticDiagnosisOptions opt;
    opt.candidates = candidates;
    opt.stepwise = stepwise;
    opt.progress = progress.Callback();
    return RunStatic(c, in, opt, out, progress);
  } catch (const Error& e) {
    std::fprintf(stderr, "cdpm_compare: %s\n", e.what());
    return e.exit_code();
  } catch (const std::filesystem::filesystem_error& e) {
    std::fprintf(stderr, "cdpm_compare: %s\n", e.what());
    return ExitCode(ErrorCategory::kIo);
  }
}

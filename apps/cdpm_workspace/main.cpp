// cdpm_workspace: Monte-Carlo workspace of a case under tension and stiffness criteria, for one
// or more static cable models side by side and over a design sweep. A thin shell over
// cdpm::RunStudy (cdpm/workspace/study.hpp) and the writers of cdpm/workspace/report.hpp.
//
//   cdpm_workspace CASE.yaml [--samples N] [--seed S] [--sampling random|sobol|halton|grid]
//                  [--cable-model M[,M...]] [--sweep PARAM=V1,V2,...|PARAM=FROM:TO:STEPS]...
//                  [--threads T] [--no-stiffness] [--no-poses] [--quiet] --out DIR
//   cdpm_workspace --build-info
//
// Exit status: 0 done; 1 done but some pose's solver failed (the result is not valid; the
// outputs are written, summary.json counts the failures); 2 bad input (an unwritable --out
// included, checked before the run); 3 an output could not be written (a full disk: none of
// this run's outputs is left). Earlier outputs in DIR (poses_*.csv, designs.csv, summary.json)
// are removed at the start; summary.json is written last (docs/guarantees.md). Under mpirun every rank
// evaluates its share and rank 0 writes (MPI is initialised only under a launcher).
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <limits>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "cdpm/core/error.hpp"
#include "cdpm/core/limits.hpp"
#include "cdpm/io/atomic_file.hpp"
#include "cdpm/io/case_reader.hpp"
#include "cdpm/io/cli.hpp"
#include "cdpm/workspace/report.hpp"
#include "cdpm/workspace/study.hpp"

#ifdef CDPM_WORKSPACE_MPI
#include "mpi_communicator.hpp"
#endif

namespace {

using cdpm::SplitList;

constexpr const char* kUsage =
    "usage: cdpm_workspace CASE.yaml [--samples N] [--seed S] [--sampling random|sobol|halton|grid]\n"
    "                      [--cable-model M[,M...]] [--sweep PARAM=V1,V2,...|PARAM=FROM:TO:STEPS]...\n"
    "                      [--threads T] [--no-stiffness] [--no-poses] [--quiet] --out DIR\n"
    "  M: straight (Yao Eq. 13: cable weight in the load), straight_payload, parabolic (Yao Eqs. 1-14),\n"
    "     catenary (sag-consistent elastic catenaries); PARAM: diameter, height, cable_diameter, mass\n";

double ParseNumber(const std::string& option, const std::string& text) {
  const std::optional<double> v = cdpm::ParseFiniteNumber(text);
  if (!v) throw cdpm::Error("", 0, option, "a number", "'" + text + "'");
  return *v;
}

// PARAM=V1,V2,... or PARAM=FROM:TO:STEPS
cdpm::SweepAxis ParseSweep(const std::string& text) {
  const std::size_t eq = text.find('=');
  const char* kExpected = "PARAM=V1,V2,... or PARAM=FROM:TO:STEPS";
  if (eq == std::string::npos || eq == 0) throw cdpm::Error("", 0, "--sweep", kExpected, "'" + text + "'");
  cdpm::SweepAxis axis;
  axis.parameter = text.substr(0, eq);
  const std::string values = text.substr(eq + 1);
  const std::vector<std::string> range = SplitList(values, ':');
  if (range.size() == 3) {
    const double from = ParseNumber("--sweep", range[0]), to = ParseNumber("--sweep", range[1]);
    const long long steps = cdpm::IntegerOption("--sweep", range[2], 2, cdpm::limits::kMaxDesigns,
                                                " (STEPS of PARAM=FROM:TO:STEPS, both ends included)");
    for (long long k = 0; k < steps; ++k) {
      axis.values.push_back(
          k == steps - 1 ? to : from + (to - from) * static_cast<double>(k) / static_cast<double>(steps - 1));
    }
  } else if (range.size() == 1) {
    for (const std::string& v : SplitList(values, ',')) axis.values.push_back(ParseNumber("--sweep", v));
  } else {
    throw cdpm::Error("", 0, "--sweep", kExpected, "'" + text + "'");
  }
  return axis;
}

// A progress bar on stderr, redrawn at most ten times a second.
class Progress {
 public:
  explicit Progress(bool on) : on_(on), start_(std::chrono::steady_clock::now()) {}
  void operator()(double fraction) {
    if (!on_) return;
    const auto now = std::chrono::steady_clock::now();
    if (fraction < 1.0 && now - last_ < std::chrono::milliseconds(100)) return;
    last_ = now;
    const int width = 40, filled = static_cast<int>(fraction * width + 0.5);
    const double elapsed = std::chrono::duration<double>(now - start_).count();
    std::fprintf(
        stderr, "\r[%s%s] %5.1f%%  %.1f s", std::string(static_cast<std::size_t>(filled), '#').c_str(),
        std::string(static_cast<std::size_t>(width - filled), ' ').c_str(), 100.0 * fraction, elapsed);
    if (fraction >= 1.0) std::fprintf(stderr, "\n");
    std::fflush(stderr);
  }

 private:
  bool on_;
  std::chrono::steady_clock::time_point start_, last_{};
};

}  // namespace

int main(int argc, char** argv) {
  using namespace cdpm;
  Communicator serial;
  Communicator* comm_ptr = &serial;
#ifdef CDPM_WORKSPACE_MPI
  // MPI only when a launcher started us: a singleton MPI_Init costs ~0.4 s (OpenMPI starts its
  // runtime) for nothing on a single process.
  std::optional<cdpm_workspace::MpiSession> mpi;
  std::optional<cdpm_workspace::MpiCommunicator> mpi_comm;
  if (std::getenv("OMPI_COMM_WORLD_SIZE") || std::getenv("PMI_SIZE") || std::getenv("PMIX_RANK")) {
    mpi.emplace(&argc, &argv);
    mpi_comm.emplace();
    comm_ptr = &*mpi_comm;
  }
#endif
  Communicator& comm = *comm_ptr;
  const bool root = comm.rank() == 0;
  std::string case_path, out_dir;
  std::optional<long long> samples, seed;
  std::optional<SamplingMethod> sampling;
  std::optional<std::vector<std::string>> models;
  std::vector<SweepAxis> sweep;
  int threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  bool stiffness = true, poses = true, quiet = false;
  Case c;
  InstallSignalCleanup();
  try {
    for (int i = 1; i < argc; ++i) {
      const std::string a = argv[i];
      auto next = [&]() -> std::string {
        if (i + 1 >= argc) throw Error("", 0, a, "a value after it", "nothing");
        return argv[++i];
      };
      if (a == "--samples") {
        samples = IntegerOption(a, next(), 1, limits::kMaxWorkspaceSamples, " (pose samples per design)");
      } else if (a == "--seed") {
        seed = IntegerOption(a, next(), 0, std::numeric_limits<long long>::max());
      } else if (a == "--sampling") {
        const std::string m = next();
        sampling = SamplingMethodFromString(m);
        if (!sampling) throw Error("", 0, a, "random, sobol, halton or grid", "'" + m + "'");
      } else if (a == "--cable-model") {
        const std::string v = next();
        models = SplitList(v, ',');
        const bool empty_item = std::find(models->begin(), models->end(), "") != models->end();
        if (models->empty() || empty_item) {
          throw Error("", 0, a, std::string("a comma-separated list of ") + kWorkspaceModelNames,
                      "'" + v + "'");
        }
      } else if (a == "--sweep") {
        sweep.push_back(ParseSweep(next()));
      } else if (a == "--threads") {
        threads = static_cast<int>(IntegerOption(a, next(), 1, limits::kMaxThreads, " (threads)"));
      } else if (a == "--out") {
        out_dir = next();
      } else if (a == "--no-stiffness") {
        stiffness = false;
      } else if (a == "--no-poses") {
        poses = false;
      } else if (a == "--quiet") {
        quiet = true;
      } else if (a == "--build-info") {
#ifdef CDPM_WORKSPACE_MPI
        std::cout << "mpi: yes\nmpiexec: " << CDPM_WORKSPACE_MPIEXEC << "\n";
#else
        std::cout << "mpi: no\n";
#endif
        return 0;
      } else if (a == "-h" || a == "--help") {
        if (root) std::cout << kUsage;
        return 0;
      } else if (!a.empty() && a[0] == '-') {
        throw Error("", 0, a, "an option of cdpm_workspace (see --help)", "the unknown option '" + a + "'");
      } else if (case_path.empty()) {
        case_path = a;
      } else {
        throw Error("", 0, "", "one case file", "a second one '" + a + "'");
      }
    }
    if (case_path.empty()) throw Error("", 0, "CASE.yaml", "a case file", "none");
    if (out_dir.empty()) throw Error("", 0, "--out", "an output directory", "none");
    // Before any work (on every rank: all of them then agree on failure).
    PrepareOutputDirectory(out_dir, "a writable output directory (--out)");
    c = LoadCase(case_path);
    if (!c.workspace.listed)
      throw Error(case_path, 0, "workspace", "a workspace section (formats.md)", "none");
    if (models) {
      c.workspace.models = *models;
      if (!models->empty() &&
          (models->front() == "straight_payload" || CableModelFromString(models->front()))) {
        c.workspace.cable_model = models->front() == "straight_payload"
                                      ? CableModel::kStraight
                                      : *CableModelFromString(models->front());
      }
    }
    if (!sweep.empty()) {
      // The grid of designs is the product of the axes: checked here, before any of it is made,
      // so that the message names the option (Validate checks the same for the case file).
      double designs = 1.0;
      std::string sizes;
      for (const SweepAxis& axis : sweep) {
        designs *= static_cast<double>(axis.values.size());
        sizes += (sizes.empty() ? "" : " x ") + std::to_string(axis.values.size());
      }
      if (designs > static_cast<double>(limits::kMaxDesigns)) {
        throw Error(
            "", 0, "--sweep",
            "at most " + std::to_string(limits::kMaxDesigns) + " designs (the product of the axes' values)",
            sizes);
      }
      c.workspace.sweep = sweep;
    }
    if (samples) c.workspace.samples = static_cast<long>(*samples);
    if (seed) c.workspace.seed = static_cast<unsigned long>(*seed);
    if (sampling) c.workspace.sampling = ToString(*sampling);
    Validate(c);  // the command-line overrides, checked as the reader checks the file
  } catch (const std::exception& e) {
    if (root) std::cerr << "cdpm_workspace: " << e.what() << "\n" << kUsage;
    return 2;
  }

  StudyOptions opt;
  opt.samples = c.workspace.samples;
  opt.seed = c.workspace.seed;
  opt.sampling = *SamplingMethodFromString(c.workspace.sampling);
  opt.threads = threads;
  opt.stiffness = stiffness;
  opt.poses = poses;
  StudyResult result;
  const std::filesystem::path dir(out_dir);
  std::vector<RemoveOnSignal> unfinished;  // this run's outputs until summary.json is written
  try {
    const StudyPlan plan = MakeStudyPlan(c);
    if (root) {
      RemoveStaleOutputs(out_dir, {"designs.csv", "summary.json"}, {"poses_"}, ".csv");
      for (const WorkspaceModel m : plan.models) unfinished.emplace_back(PoseCsvWriter::PathFor(out_dir, m));
      for (const char* f : {"designs.csv", "summary.json"}) unfinished.emplace_back((dir / f).string());
    }
    std::unique_ptr<PoseCsvWriter> writer;
    if (poses && root) writer = std::make_unique<PoseCsvWriter>(out_dir);
    Progress progress(root && !quiet && isatty(fileno(stderr)));
    const auto t0 = std::chrono::steady_clock::now();
    result = RunStudy(c, plan, opt, comm, writer.get(), [&](double f) { progress(f); });
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (root) {
      WriteDesignsCsv((std::filesystem::path(out_dir) / "designs.csv").string(), result);
      WriteSummaryJson((std::filesystem::path(out_dir) / "summary.json").string(), c, result, opt);  // last
      unfinished.clear();
      if (!quiet) {
        std::cout << FormatSummary(c, result, opt);
        std::printf("  %.3g poses in %.3g s on %d rank(s) x %d thread(s); outputs in %s\n",
                    static_cast<double>(result.samples) * static_cast<double>(result.designs.size()), seconds,
                    comm.size(), threads, out_dir.c_str());
      }
    }
  } catch (const Error& e) {
    // A design that makes an invalid case is bad input (2); an output that cannot be written
    // is an I/O failure (3), and then none of this run's outputs stays.
    if (root) std::cerr << "cdpm_workspace: " << e.what() << "\n";
    if (root && e.category() == ErrorCategory::kIo) {
      try {
        RemoveStaleOutputs(out_dir, {"designs.csv", "summary.json"}, {"poses_"}, ".csv");
      } catch (const Error&) {
      }
      std::cerr << "cdpm_workspace: no result written\n";
    }
#ifdef CDPM_WORKSPACE_MPI
    if (comm.size() > 1) cdpm_workspace::MpiSession::Abort(e.exit_code());
#endif
    return e.exit_code();
  }
  if (root && result.solver_failures() > 0) {
    for (const DesignOutcome& d : result.designs) {
      if (d.stats.solver_failures() == 0) continue;
      std::cerr << "cdpm_workspace: " << d.stats.solver_failures() << " pose(s) of the "
                << ToString(d.design.model) << " design failed to solve (first: sample "
                << d.stats.first_failure << "): the workspace result is not valid\n";
    }
    return 1;
  }
  return 0;
}

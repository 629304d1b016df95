// cdpm_dyn: dynamic run of a case (Du et al.'s coupled cable-plus-body model).
//
//   cdpm_dyn CASE.yaml [--out DIR] [--t-end T] [--integrator NAME] [--nodes N]
//            [--scheme du2012|lumped|quasi_static] [--rtol R] [--profiles-every K]
//
// Writes DIR/trajectory.csv (formats.md column names, then the static pose along the path and
// the vibration about it), DIR/summary.json, optionally DIR/profiles.csv, and prints a summary.
// A failed run writes DIR/failed.json with the time and cause instead of any result file and
// exits 1. Bad input (an unwritable --out included, checked before the run) exits 2; an output
// that cannot be written (a full disk) exits 3 and leaves no result file. Earlier outputs in DIR
// are removed at the start; summary.json is written last, so its presence means the run
// completed. A SIGINT/SIGTERM removes the temporary files and this run's outputs
// (docs/guarantees.md).
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <limits>
#include <string>
#include <vector>

#include "cdpm/core/error.hpp"
#include "cdpm/core/limits.hpp"
#include "cdpm/dynamics/sensor.hpp"
#include "cdpm/dynamics/simulation.hpp"
#include "cdpm/io/atomic_file.hpp"
#include "cdpm/io/case_reader.hpp"
#include "cdpm/io/cli.hpp"
#include "cdpm/io/csv.hpp"
#include "cdpm/io/json.hpp"

namespace {

// The integrators come from the library's list of methods.
std::string Usage() {
  std::string u =
      "usage: cdpm_dyn CASE.yaml [--out DIR] [--t-end T] [--integrator auto|" + cdpm::IntegratorNames("|") +
      "]\n"
      "                [--nodes N] [--scheme du2012|lumped|quasi_static] [--rtol R] [--profiles-every K]\n"
      "integrators:\n"
      "  auto          the default: the method cdpm picks for the case\n";
  for (const cdpm::IntegratorInfo& k : cdpm::Integrators()) {
    std::string name = k.name;
    name.resize(std::max<std::size_t>(name.size(), 12), ' ');
    u += "  " + name + "  " + k.description + "\n";
  }
  return u;
}

// The files cdpm_dyn writes into its output directory (and removes at the start of a run).
const std::vector<std::string> kOutputs = {"trajectory.csv", "summary.json", "profiles.csv", "failed.json"};

void WriteAtomically(const std::filesystem::path& p, const std::string& text) {
  cdpm::WriteFileAtomically(p.string(), text);
}

}  // namespace

int main(int argc, char** argv) {
  using namespace cdpm;
  std::string case_path, out_dir = "out";
  std::optional<double> t_end, rtol;
  std::optional<std::string> integrator;
  int nodes = 0, profiles_every = 0;
  std::string nodes_text;
  std::optional<Scheme> scheme;
  InstallSignalCleanup();
  std::vector<RemoveOnSignal> unfinished;  // this run's outputs until summary.json is written
  try {
    for (int i = 1; i < argc; ++i) {
      const std::string a = argv[i];
      auto next = [&]() -> std::string {
        if (i + 1 >= argc) throw Error("", 0, a, "a value after it", "nothing");
        return argv[++i];
      };
      if (a == "--out")
        out_dir = next();
      else if (a == "--t-end")
        t_end = NumberOption(a, next(), "an end time > 0 (s)", [](double t) { return t > 0.0; });
      else if (a == "--rtol") {
        rtol = NumberOption(a, next(),
                            "a relative tolerance in " + RangeText(limits::kMinRtol, limits::kMaxRtol),
                            [](double r) { return r >= limits::kMinRtol && r <= limits::kMaxRtol; });
      } else if (a == "--integrator")
        integrator = next();
      else if (a == "--nodes") {
        nodes = static_cast<int>(IntegerOption(a, next(), limits::kMinNodes, limits::kMaxNodesPerCable,
                                               " (nodes per cable, both ends included)"));
        nodes_text = argv[i];
      } else if (a == "--profiles-every") {
        profiles_every = static_cast<int>(
            IntegerOption(a, next(), 1, std::numeric_limits<int>::max(), " (every k-th output sample)"));
      } else if (a == "--scheme") {
        const std::string v = next();
        scheme = SchemeFromString(v);
        if (!scheme) throw Error("", 0, a, "du2012, lumped or quasi_static", "'" + v + "'");
      } else if (a == "-h" || a == "--help") {
        std::cout << Usage();
        return 0;
      } else if (!a.empty() && a[0] == '-') {
        throw Error("", 0, a, "a known option", "an unknown option");
      } else if (case_path.empty()) {
        case_path = a;
      } else {
        throw Error("", 0, "", "one case file", "a second one, '" + a + "'");
      }
    }
    if (case_path.empty()) {
      std::cerr << Usage();
      return 2;
    }
    // Before any work: the output directory must take files (a file of that name, a read-only
    // directory are bad input), and no earlier result may stay next to this run's.
    PrepareOutputDirectory(out_dir, "a writable output directory (--out)");
    RemoveStaleOutputs(out_dir, kOutputs);
    const Case c = LoadCase(case_path);
    if (nodes > 0 && static_cast<long long>(nodes) * c.num_cables() > limits::kMaxTotalNodes) {
      throw Error("", 0, "--nodes",
                  "at most " + std::to_string(limits::kMaxTotalNodes) + " nodes over all cables (" +
                      std::to_string(limits::kMaxTotalNodes / c.num_cables()) + " per cable for the " +
                      std::to_string(c.num_cables()) + " cables of " + case_path + ")",
                  "'" + nodes_text + "'");
    }
    SimulationSettings s = SimulationSettingsFromCase(c);
    if (t_end) s.t_end = *t_end;
    if (rtol) s.rtol = *rtol;
    if (integrator) {
      if (*integrator != "auto" && !IntegratorKindFromString(*integrator)) {
        throw Error("", 0, "--integrator", "auto, " + IntegratorNames(), "'" + *integrator + "'");
      }
      s.integrator = *integrator;
    }
    s.model.nodes = nodes;
    s.model.scheme = scheme;
    s.profile_every = profiles_every;
    if (!(s.t_end > 0.0)) {
      throw Error(case_path, 0, "simulation.t_end", "an end time > 0 (s) in the case or from --t-end",
                  "no simulation section and no --t-end");
    }
    const bool tty = isatty(STDERR_FILENO);
    if (tty) {
      s.progress = [&](double t) {
        const int w = 40, done = static_cast<int>(w * t / s.t_end);
        std::fprintf(stderr, "\r[%s%s] t = %7.3f / %.3f s", std::string(done, '#').c_str(),
                     std::string(w - done, ' ').c_str(), t, s.t_end);
      };
    }
    // Long work outside the integration (equilibrium retries, the static reference): one line
    // each on stderr, so a slow start is not mistaken for a hang.
    s.status = [tty](const std::string& what) {
      std::fprintf(stderr, "%scdpm_dyn: %s\n", tty ? "\r" : "", what.c_str());
    };
    const std::filesystem::path dir(out_dir);
    for (const char* f : {"trajectory.csv", "profiles.csv", "summary.json"})
      unfinished.emplace_back((dir / f).string());
    const Trajectory tr = Simulate(c, s);
    if (tty) std::fprintf(stderr, "\n");

    const IntegratorStats& st = tr.outcome.stats;
    if (!tr.outcome.ok()) {
      JsonWriter w;
      w.BeginObject().Key("case").Value(case_path).Key("status").Value("failed");
      w.Key("reason").Value(ToString(tr.outcome.reason));
      w.Key("t_reached").Value(tr.outcome.t_reached).Key("message").Value(tr.outcome.message);
      w.Key("integrator").Value(tr.integrator).EndObject();
      WriteAtomically(dir / "failed.json", w.str() + "\n");
      std::fprintf(stderr, "cdpm_dyn: %s: the run FAILED at t = %.6g s: %s (no trajectory written; see %s)\n",
                   case_path.c_str(), tr.outcome.t_reached, tr.outcome.message.c_str(),
                   (dir / "failed.json").string().c_str());
      return 1;
    }
    {
      // The measurement columns are what the sensors read (sensor_latency, sensor_bias); the
      // static reference and vibration columns stay the true state.
      const std::vector<std::string> cols = TrajectoryColumns(c);
      Eigen::MatrixXd table = TrajectoryTable(c, tr);
      if (HasSensorEffects(c)) {
        const Eigen::VectorXd t = table.col(0);
        const int measured = c.dof() + 2 * c.num_cables();  // x.. then T1..Tn, P1..Pn
        const std::vector<std::string> names(cols.begin() + 1, cols.begin() + 1 + measured);
        table.middleCols(1, measured) = SensorReadings(c, tr, t, names);
      }
      WriteCsvAtomically((dir / "trajectory.csv").string(), cols, table);
    }
    if (!tr.profiles.empty()) {
      Eigen::Index rows = 0;
      for (const auto& pr : tr.profiles)
        for (const auto& m : pr) rows += m.cols();
      Eigen::MatrixXd P(rows, 6);
      Eigen::Index r = 0;
      for (size_t k = 0; k < tr.profiles.size(); ++k)
        for (size_t j = 0; j < tr.profiles[k].size(); ++j)
          for (Eigen::Index i = 0; i < tr.profiles[k][j].cols(); ++i, ++r)
            P.row(r) << tr.profile_t[k], static_cast<double>(j + 1), static_cast<double>(i),
                tr.profiles[k][j].col(i).transpose();
      WriteCsvAtomically((dir / "profiles.csv").string(), {"t", "cable", "node", "x", "y", "z"}, P);
    }
    const double max_trans = tr.vib_trans.size() ? tr.vib_trans.maxCoeff() : NAN;
    const double max_rot = tr.vib_rot.size() ? tr.vib_rot.maxCoeff() : NAN;
    int slack_samples = 0;
    for (int v : tr.slack) slack_samples += v > 0;
    JsonWriter w;
    w.BeginObject().Key("case").Value(case_path).Key("status").Value("ok");
    w.Key("integrator").Value(tr.integrator).Key("nodes").Value(tr.nodes);
    w.Key("t_end").Value(tr.t.back()).Key("samples").Value(static_cast<int>(tr.t.size()));
    w.Key("max_vibration_translation").Value(max_trans).Key("max_vibration_rotation").Value(max_rot);
    w.Key("tension_min").Value(std::min(tr.T_anchor.minCoeff(), tr.T_attach.minCoeff()));
    w.Key("tension_max").Value(std::max(tr.T_anchor.maxCoeff(), tr.T_attach.maxCoeff()));
    w.Key("slack_samples").Value(slack_samples);
    w.Key("static_reference_failures").Value(tr.static_reference_failures);
    if (const auto& ip = tr.initial_projection) {
      // How far initial_state (pose, pose_offset, velocity) was moved onto the cables.
      w.Key("initial_state_projection").BeginObject();
      w.Key("taut_cables_held").Value(ip->constraints);
      w.Key("translation").Value(ip->translation).Key("rotation").Value(ip->rotation);
      w.Key("velocity_change").Value(ip->velocity_change);
      w.Key("angular_velocity_change").Value(ip->angular_velocity_change);
      w.EndObject();
    }
    w.Key("wall_seconds").Value(tr.wall_seconds).Key("real_time_factor").Value(tr.t.back() / tr.wall_seconds);
    w.Key("steps")
        .Value(static_cast<double>(st.steps))
        .Key("rhs_evals")
        .Value(static_cast<double>(st.rhs_evals));
    w.Key("error_test_fails").Value(static_cast<double>(st.error_test_fails));
    w.Key("nonlinear_conv_fails").Value(static_cast<double>(st.nonlinear_conv_fails));
    w.Key("jac_evals").Value(static_cast<double>(st.jac_evals));
    w.Key("linear_setups").Value(static_cast<double>(st.linear_setups));
    w.Key("newton_iters").Value(static_cast<double>(st.newton_iters));
    w.Key("cpu_seconds").Value(tr.cpu_seconds);
    w.EndObject();
    WriteAtomically(dir / "summary.json", w.str() + "\n");  // last: the run is complete
    unfinished.clear();

    std::printf("case: %s (%s, %d nodes/cable, %s)\n", case_path.c_str(), c.name.c_str(), tr.nodes,
                tr.integrator.c_str());
    std::printf("t = 0 .. %.3f s, %zu samples -> %s\n", tr.t.back(), tr.t.size(),
                (dir / "trajectory.csv").string().c_str());
    std::printf("max vibration about the static pose: %.4g m translation", max_trans);
    if (c.dof() == 6) std::printf(", %.4g rad rotation", max_rot);
    std::printf("\ncable tensions: %.1f .. %.1f N; samples with a slack element: %d\n",
                std::min(tr.T_anchor.minCoeff(), tr.T_attach.minCoeff()),
                std::max(tr.T_anchor.maxCoeff(), tr.T_attach.maxCoeff()), slack_samples);
    std::printf(
        "solver: %ld steps, %ld RHS evaluations, %ld error-test failures, %ld convergence failures; "
        "%.3f s wall, %.*fx real time\n",
        st.steps, st.rhs_evals, st.error_test_fails, st.nonlinear_conv_fails, tr.wall_seconds,
        tr.t.back() / tr.wall_seconds < 10.0 ? 2 : 0, tr.t.back() / tr.wall_seconds);
    if (st.jac_evals > 0) {
      std::printf("implicit: %ld Jacobians, %ld linear-solver setups, %ld Newton iterations\n", st.jac_evals,
                  st.linear_setups, st.newton_iters);
    }
    return 0;
  } catch (const Error& e) {
    std::fprintf(stderr, "\ncdpm_dyn: %s\n", e.what());
    if (e.category() == ErrorCategory::kIo) {
      // A result that could not be written completely: none of this run's results stays.
      std::error_code ec;
      for (const char* f : {"trajectory.csv", "profiles.csv", "summary.json"})
        std::filesystem::remove(std::filesystem::path(out_dir) / f, ec);
      std::fprintf(stderr, "cdpm_dyn: no result written\n");
    }
    return e.exit_code();
  } catch (const std::filesystem::filesystem_error& e) {
    std::fprintf(stderr, "\ncdpm_dyn: %s\n", e.what());
    return ExitCode(ErrorCategory::kIo);
  }
}

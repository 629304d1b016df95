// cdpm_compare end to end on a time series: report.json with the formats.md section 5 keys,
// --write-case with the found effect, the lower error when the written case is compared again,
// cdpm_dyn on the written case reproducing the measurement, and bad input named.
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <catch2/catch.hpp>

#include "cdpm/compare/dynamic_compare.hpp"
#include "cdpm/dynamics/sensor.hpp"
#include "cdpm/io/case_reader.hpp"
#include "cdpm/io/case_writer.hpp"
#include "cdpm/io/csv.hpp"

using namespace cdpm;

namespace {

std::string Data(const std::string& name) { return std::string(CDPM_DATA_DIR) + "/" + name; }
std::string Exe(const std::string& name) { return std::string(CDPM_BINARY_DIR) + "/apps/" + name; }

struct Run {
  int status = -1;
  std::string out;
};
Run Exec(const std::string& cmd) {
  Run r;
  FILE* p = popen((cmd + " 2>&1").c_str(), "r");
  REQUIRE(p != nullptr);
  char buf[4096];
  while (fgets(buf, sizeof buf, p)) r.out += buf;
  const int st = pclose(p);
  r.status = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return r;
}

std::string Slurp(const std::string& path) {
  std::ifstream f(path);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

// The number after "key": at its first occurrence.
double JsonNumber(const std::string& json, const std::string& key) {
  const auto at = json.find("\"" + key + "\":");
  if (at == std::string::npos) return NAN;
  return std::stod(json.substr(at + key.size() + 3));
}

}  // namespace

TEST_CASE(
    "release-only: cdpm_compare: time series with hidden damping, --write-case, compare again, cdpm_dyn "
    "reproduces it",
    "[compare]") {
  const auto dir =
      std::filesystem::temp_directory_path() / ("cdpm_compare_cli_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  const Case base = LoadCase(Data("compare/point4.yaml"));
  Case truth = base;
  truth.effects.cable.cable_damping = {true, 0.07};
  const Trajectory tr = Simulate(truth, SimulationSettingsFromCase(truth));
  REQUIRE(tr.outcome.ok());
  const std::vector<std::string> cols = {"x", "y", "z", "T1", "T2", "T3", "T4"};
  const Eigen::VectorXd sigma = (Eigen::VectorXd(7) << 2e-4, 2e-4, 2e-4, 0.05, 0.05, 0.05, 0.05).finished();
  const Eigen::VectorXd t =
      Eigen::Map<const Eigen::VectorXd>(tr.t.data(), static_cast<Eigen::Index>(tr.t.size()));
  Eigen::MatrixXd m(t.size(), 8);
  m.col(0) = t;
  m.rightCols(7) = SensorReadings(truth, tr, t, cols);
  std::mt19937 rng(7);
  std::normal_distribution<double> n(0.0, 1.0);
  for (Eigen::Index i = 0; i < m.rows(); ++i)
    for (Eigen::Index k = 0; k < 7; ++k) m(i, k + 1) += sigma(k) * n(rng);
  m(10, 3) = NAN;  // a missing cell
  std::vector<std::string> header = {"t"};
  header.insert(header.end(), cols.begin(), cols.end());
  const std::string measured = (dir / "measured.csv").string();
  WriteCsvAtomically(measured, header, m);
  const std::string noise = " --noise x=2e-4,y=2e-4,z=2e-4,T1=0.05,T2=0.05,T3=0.05,T4=0.05";

  const std::string fitted = (dir / "fitted.yaml").string();
  Run r = Exec(Exe("cdpm_compare") + " " + Data("compare/point4.yaml") + " --measured " + measured + noise +
               " --stepwise --write-case " + fitted + " --out " + (dir / "before").string());
  INFO(r.out);
  REQUIRE(r.status == 0);
  const std::string report = Slurp((dir / "before" / "report.json").string());
  for (const char* key :
       {"\"cdpm-report/1\"", "\"baseline\"", "\"channels\"", "\"rms\"", "\"nrms\"", "\"ranking\"",
        "\"stderr\"", "\"error_after\"", "\"significant\"", "\"alternatives\"", "\"steps\"", "\"windows\"",
        "\"bands\"", "\"modes\"", "\"timeline\"", "\"removal_delta_chi2\""}) {
    INFO(key);
    CHECK(report.find(key) != std::string::npos);
  }
  CHECK(report.find("\"verdict\":\"cable_damping\"") != std::string::npos);
  const double error_before = JsonNumber(report, "error");
  CHECK(error_before > 1.03);  // delta chi^2 ~ 340 over 3500 cells
  REQUIRE(std::filesystem::exists(fitted));
  const Case written = LoadCase(fitted);
  REQUIRE(written.effects.cable.cable_damping.listed);
  CHECK(std::abs(written.effects.cable.cable_damping.coefficient - 0.07) < 0.015);

  r = Exec(Exe("cdpm_compare") + " " + fitted + " --measured " + measured + noise + " --no-modes --out " +
           (dir / "after").string());
  REQUIRE(r.status == 0);
  const std::string again = Slurp((dir / "after" / "report.json").string());
  const double error_again = JsonNumber(again, "error");
  INFO("error " << error_before << " -> " << error_again);
  CHECK(error_again < error_before);
  CHECK(error_again < 1.1);
  CHECK(again.find("\"verdict\":\"none\"") != std::string::npos);

  // cdpm_dyn on the written case: its trajectory is the measurement within the noise.
  r = Exec(Exe("cdpm_dyn") + " " + fitted + " --out " + (dir / "dyn").string());
  REQUIRE(r.status == 0);
  const CsvTable dyn = ReadCsv((dir / "dyn" / "trajectory.csv").string());
  REQUIRE(dyn.values.rows() == m.rows());
  double s2 = 0.0;
  int cells = 0;
  for (size_t k = 0; k < cols.size(); ++k) {
    const int c = dyn.ColumnIndex(cols[k]);
    REQUIRE(c >= 0);
    for (Eigen::Index i = 0; i < m.rows(); ++i) {
      if (std::isnan(m(i, static_cast<Eigen::Index>(k) + 1))) continue;
      s2 += std::pow(
          (dyn.values(i, c) - m(i, static_cast<Eigen::Index>(k) + 1)) / sigma(static_cast<Eigen::Index>(k)),
          2);
      ++cells;
    }
  }
  CHECK(std::sqrt(s2 / cells) < 1.1);

  // One corrupted cell (1e160 in T1 at line 202): named and left out, the verdict unchanged;
  // kept in with --keep-outliers, an error and no report.
  Eigen::MatrixXd bad = m;
  bad(200, 4) = 1e160;
  const std::string corrupted = (dir / "corrupted.csv").string();
  WriteCsvAtomically(corrupted, header, bad);
  r = Exec(Exe("cdpm_compare") + " " + Data("compare/point4.yaml") + " --measured " + corrupted + noise +
           " --no-modes --out " + (dir / "corrupted").string());
  INFO(r.out);
  REQUIRE(r.status == 0);
  CHECK(r.out.find(corrupted + ":202: T1 = 1e+160 left out as an outlier") != std::string::npos);
  const std::string rc = Slurp((dir / "corrupted" / "report.json").string());
  CHECK(rc.find("\"outliers\":[{\"line\":202,\"column\":\"T1\"") != std::string::npos);
  CHECK(rc.find("\"verdict\":\"cable_damping\"") != std::string::npos);
  r = Exec(Exe("cdpm_compare") + " " + Data("compare/point4.yaml") + " --measured " + corrupted + noise +
           " --no-modes --keep-outliers --out " + (dir / "kept").string());
  CHECK(r.status == 2);
  CHECK(r.out.find("finite sum of squares") != std::string::npos);
  CHECK_FALSE(std::filesystem::exists(dir / "kept" / "report.json"));
  std::filesystem::remove_all(dir);
}

TEST_CASE("cdpm_compare: bad time series and options are named", "[compare]") {
  const auto dir =
      std::filesystem::temp_directory_path() / ("cdpm_compare_bad_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const std::string bad = (dir / "bad.csv").string();
  {
    std::ofstream f(bad);
    f << "t,x,Q7\n0,0,0\n0.1,0,0\n0.2,0,0\n0.3,0,0\n";
  }
  Run r = Exec(Exe("cdpm_compare") + " " + Data("compare/point4.yaml") + " --measured " + bad + " --out " +
               (dir / "o").string());
  CHECK(r.status == 2);
  CHECK(r.out.find("bad.csv") != std::string::npos);
  CHECK(r.out.find("Q7") != std::string::npos);
  CHECK_FALSE(std::filesystem::exists(dir / "o" / "report.json"));
  {
    std::ofstream f(bad);
    f << "t,x\n0,0\n0.2,0\n0.1,0\n0.3,0\n";
  }
  r = Exec(Exe("cdpm_compare") + " " + Data("compare/point4.yaml") + " --measured " + bad + " --out " +
           (dir / "o").string());
  CHECK(r.status == 2);
  CHECK(r.out.find("bad.csv:4") != std::string::npos);
  r = Exec(Exe("cdpm_compare") + " " + Data("compare/point4.yaml") + " --measured " + bad +
           " --candidates '' --out " + (dir / "o").string());
  CHECK(r.status == 2);
  CHECK(r.out.find("key '--candidates'") != std::string::npos);
  r = Exec(Exe("cdpm_compare") + " " + Data("compare/point4.yaml") + " --measured " + bad +
           " --threads 4294967297 --out " + (dir / "o").string());
  CHECK(r.status == 2);
  CHECK(r.out.find("found '4294967297'") != std::string::npos);
  r = Exec(Exe("cdpm_compare") + " " + Data("compare/point4.yaml") + " --measured " + bad +
           " --global-grid -1 --out " + (dir / "o").string());
  CHECK(r.status == 2);
  CHECK(r.out.find("key '--global-grid'") != std::string::npos);
  r = Exec(Exe("cdpm_compare") + " " + Data("compare/point4.yaml") + " --modes");
  CHECK(r.status == 0);
  CHECK(r.out.find("modes at t = 0 s") != std::string::npos);
  std::filesystem::remove_all(dir);
}

TEST_CASE("cdpm_compare: a table whose times are 1e-9 s apart is diagnosed, not left running", "[compare]") {
  // point4_measured.csv with its times scaled by 1e-7 (0.01 s -> 1e-9 s): the input
  // cross-correlation asked for 0.5 s / 1e-9 s = 5e8 lags and ran on for more than 600 s; the
  // lags are now bounded by the record (500 samples), so it is a second's work.
  const auto dir =
      std::filesystem::temp_directory_path() / ("cdpm_compare_fine_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  CsvTable m = ReadCsv(Data("compare/point4_measured.csv"));
  m.values.col(0) *= 1e-7;
  const std::string fine = (dir / "fine.csv").string();
  WriteCsvAtomically(fine, m.columns, m.values);
  const Run r =
      Exec("timeout 120 " + Exe("cdpm_compare") + " " + Data("compare/point4.yaml") + " --measured " + fine +
           " --no-modes --candidates sensor_bias --out " + (dir / "o").string());
  INFO(r.out);
  CHECK(r.status == 0);
  CHECK(std::filesystem::exists(dir / "o" / "report.json"));
  std::filesystem::remove_all(dir);
}

TEST_CASE("write-case: every dynamic candidate kind is written so that the reader gives it back",
          "[compare]") {
  const auto dir =
      std::filesystem::temp_directory_path() / ("cdpm_compare_write_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const std::string out = (dir / "w.yaml").string();
  WriteCaseWithChanges(Data("compare/point4.yaml"),
                       {{"cable_damping", "coefficient", 0.5},
                        {"aero_drag", "air_density", 1.2},
                        {"external_wrench", "force_z", -0.3},
                        {"transport_terms", "enabled", 1.0},
                        {"length_offset", "L3", 0.001},
                        {"sensor_bias", "T2", 0.02},
                        {"sensor_latency", "seconds", 0.004},
                        {"initial_offset", "y", 0.002},
                        {"mass", "relative_change", 0.1}},
                       out);
  const Case c = LoadCase(out);
  CHECK(c.effects.cable.cable_damping.coefficient == 0.5);
  CHECK(c.effects.cable.aero_drag.air_density == 1.2);
  CHECK(c.effects.cable.aero_drag.cable_cd == 1.2);
  CHECK(c.effects.external_wrench.force.z() == -0.3);
  CHECK(c.effects.transport_terms.enabled);
  REQUIRE(c.effects.length_offset.size() == 1);
  CHECK(c.effects.length_offset[0].first == 2);
  REQUIRE(c.effects.sensor_bias.size() == 1);
  CHECK(c.effects.sensor_bias[0].first == "T2");
  CHECK(c.effects.sensor_latency.seconds == 0.004);
  CHECK(c.initial_state.pose_offset(1) == 0.002);
  CHECK(std::abs(c.end_effector.mass - 11.0) < 1e-12);
  CHECK(c.drive.kind == Drive::Kind::kLengths);  // the relative length table still found
  std::filesystem::remove_all(dir);
}

TEST_CASE("cdpm_compare: progress lines on stderr when it is a file", "[compare]") {
  // stderr to a file (a log, not a terminal): a line per update with --progress-every 0, each
  // with the model runs done and the candidates left, and a last line with the total; by default
  // (every 5 s) at least the first update and the last line. Nothing here is timed.
  const auto dir =
      std::filesystem::temp_directory_path() / ("cdpm_compare_progress_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const std::string base = Exe("cdpm_compare") + " " + Data("compare/point4.yaml") + " --measured " +
                           Data("compare/point4_measured.csv") +
                           " --no-modes --candidates sensor_bias,cable_damping --threads 1 --out " +
                           (dir / "o").string();
  const std::string log = (dir / "stderr.log").string();
  auto lines_of = [](const std::string& text) {
    std::vector<std::string> v;
    std::istringstream in(text);
    for (std::string line; std::getline(in, line);) v.push_back(line);
    return v;
  };
  SECTION("every update") {
    REQUIRE(std::system((base + " --progress-every 0 > /dev/null 2> " + log).c_str()) == 0);
    const std::vector<std::string> lines = lines_of(Slurp(log));
    INFO(Slurp(log));
    int screening = 0;
    for (const std::string& l : lines) {
      CHECK(l.rfind("cdpm_compare: ", 0) == 0);
      CHECK(l.find('\r') == std::string::npos);  // lines, not a redrawn bar
      if (l.find("model runs done; step 1: screening") != std::string::npos) ++screening;
    }
    // sensor_bias per measured column (7) and cable_damping: one line per candidate screened.
    CHECK(screening == 8);
    CHECK(Slurp(log).find("screening 1/8, 7 candidates (about a run each) left") != std::string::npos);
    REQUIRE(!lines.empty());
    const std::string runs = std::to_string(
        static_cast<int>(JsonNumber(Slurp((dir / "o" / "report.json").string()), "model_evaluations")));
    CHECK(lines.back() == "cdpm_compare: fits done, " + runs + " model runs");
  }
  SECTION("every 5 s by default") {
    REQUIRE(std::system((base + " > /dev/null 2> " + log).c_str()) == 0);
    const std::vector<std::string> lines = lines_of(Slurp(log));
    INFO(Slurp(log));
    REQUIRE(lines.size() >= 2);
    // The first update: the numerical-error run, which starts beside the first candidate's (on a
    // thread of its own), or that candidate's screening, whichever reports first.
    const std::string& first = lines.front();
    CHECK((first.rfind("cdpm_compare: numerics: the baseline again with twice the nodes and rtol / 10", 0) ==
               0 ||
           first.find("model runs done; step 1: screening 1/8") != std::string::npos));
    CHECK(lines.back().rfind("cdpm_compare: fits done, ", 0) == 0);
  }
  SECTION("a negative interval is bad input") {
    const Run r = Exec(base + " --progress-every -1");
    INFO(r.out);
    CHECK(r.status == 2);
    CHECK(r.out.find("--progress-every") != std::string::npos);
  }
  std::filesystem::remove_all(dir);
}

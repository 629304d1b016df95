// cdpm_compare: model versus measurement. This version handles static measurement tables (one
// row per pose, formats.md section 4); dynamic time series are not supported yet and are
// refused with a clear message.
//
//   cdpm_compare CASE.yaml --measured FILE.csv [--noise col=sigma,...] [--candidates all|LIST]
//                [--stepwise] [--write-case OUT.yaml] --out DIR
//
// Writes DIR/report.json (formats.md section 5, plus per-row measured and model values) and
// prints the baseline error, where it fails, the ranking, the verdict and the error per step.
// Exit status: 0 done (whatever the verdict), 2 bad input, 3 unsupported input.
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>
#include <string>

#include "cdpm/compare/static_compare.hpp"
#include "cdpm/core/error.hpp"
#include "cdpm/io/case_reader.hpp"
#include "cdpm/io/case_writer.hpp"
#include "cdpm/io/csv.hpp"
#include "cdpm/io/json.hpp"

namespace {

constexpr const char* kUsage =
    "usage: cdpm_compare CASE.yaml --measured FILE.csv [--noise col=sigma,...] [--candidates all|LIST]\n"
    "                    [--stepwise] [--write-case OUT.yaml] --out DIR\n";

std::vector<std::string> Split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, sep)) out.push_back(item);
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace cdpm;
  std::string case_path, measured, out_dir, write_case;
  std::map<std::string, double> noise;
  std::vector<std::string> candidates;
  bool stepwise = false;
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
      else if (a == "--candidates") {
        const std::string v = next();
        if (v != "all") candidates = Split(v, ',');
      } else if (a == "--noise") {
        for (const std::string& item : Split(next(), ',')) {
          const auto eq = item.find('=');
          double sigma = 0.0;
          size_t used = 0;
          try {
            sigma = std::stod(item.substr(eq + 1), &used);
          } catch (...) {
            used = 0;
          }
          if (eq == std::string::npos || used != item.size() - eq - 1 || !(sigma > 0.0))
            throw Error("", 0, "--noise", "col=sigma with sigma > 0", "'" + item + "'");
          noise[item.substr(0, eq)] = sigma;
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
    if (case_path.empty() || measured.empty() || out_dir.empty()) {
      std::cerr << kUsage;
      return 2;
    }
    const Case c = LoadCase(case_path);
    {
      const CsvTable head = ReadCsv(measured);
      if (head.ColumnIndex("t") >= 0) {
        std::fprintf(stderr, "cdpm_compare: %s: a dynamic measurement (column t): not supported yet; "
                             "this version compares static tables only\n", measured.c_str());
        return 3;
      }
    }
    const StaticTable table = ReadStaticTable(measured, c);
    for (const auto& [col, sigma] : noise) {
      if (std::find(table.channels.begin(), table.channels.end(), col) == table.channels.end())
        throw Error("", 0, "--noise", "a measured column of " + measured, "'" + col + "'");
    }
    const Eigen::VectorXd sigma = ChannelNoise(table, noise);
    StaticDiagnosisOptions opt;
    opt.candidates = candidates;
    opt.stepwise = stepwise;
    if (isatty(STDERR_FILENO)) opt.progress = [](const std::string& s) { std::fprintf(stderr, "\r%-40s", s.c_str()); };
    const StaticDiagnosis d = DiagnoseStatic(c, table, sigma, opt);
    if (opt.progress) std::fprintf(stderr, "\r%-40s\r", "");
    const Eigen::MatrixXd after = PredictStatic(d.fitted, table);

    std::filesystem::create_directories(out_dir);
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
    w.Key("significance_delta_chi2").Value(d.significance_threshold);
    w.Key("ranking").BeginArray();
    for (const CandidateFit& f : d.ranking) {
      w.BeginObject().Key("effect").Value(f.name).Key("parameter").Value(f.parameter);
      w.Key("kind").Value(f.is_parameter ? "parameter" : "effect");
      w.Key("value").Value(f.value).Key("stderr").Value(f.stderr_).Key("error_after").Value(f.error_after);
      w.Key("significant").Value(f.significant).Key("delta_chi2").Value(f.delta_chi2).Key("score").Value(f.score);
      w.Key("bic").Value(f.bic).Key("confounding").Value(f.confounding).Key("confounded_with").Value(f.confounded_with);
      w.EndObject();
    }
    w.EndArray();
    w.Key("verdict").Value(d.verdict).Key("alternatives").BeginArray();
    for (const std::string& s : d.alternatives) w.Value(s);
    w.EndArray();
    w.Key("steps").BeginArray();
    for (const auto& s : d.steps) {
      w.BeginObject().Key("effect").Value(s.name).Key("parameter").Value(s.parameter).Key("value").Value(s.value);
      w.Key("error").Value(s.error).EndObject();
    }
    w.EndArray();
    w.Key("rows").BeginArray();
    for (size_t i = 0; i < table.poses.size(); ++i) {
      const auto r = static_cast<Eigen::Index>(i);
      w.BeginObject().Key("pose").Value(Eigen::VectorXd(table.poses[i].head(c.dof())));
      for (const char* part : {"measured", "model", "model_after"}) {
        const Eigen::MatrixXd& m = part[0] == 'm' && part[1] == 'e' ? table.values : (part[5] == '\0' ? d.model : after);
        w.Key(part).BeginObject();
        for (size_t k = 0; k < d.channels.size(); ++k) w.Key(d.channels[k]).Value(m(r, static_cast<Eigen::Index>(k)));
        w.EndObject();
      }
      w.EndObject();
    }
    w.EndArray();
    w.EndObject();
    const std::filesystem::path report = std::filesystem::path(out_dir) / "report.json";
    {
      std::ofstream f(report.string() + ".tmp");
      f << w.str() << "\n";
    }
    std::filesystem::rename(report.string() + ".tmp", report);
    if (!write_case.empty()) {
      std::vector<CaseChange> changes;
      for (const auto& s : d.steps) changes.push_back({s.name, s.parameter, s.value});
      WriteCaseWithChanges(case_path, changes, write_case);
    }

    std::printf("case: %s\nmeasured: %s (%zu rows, static)\n\n", case_path.c_str(), measured.c_str(), table.poses.size());
    std::printf("baseline error %.3f (1.0 = the noise level)\n", d.error);
    for (size_t k = 0; k < d.channels.size(); ++k) {
      const auto e = static_cast<Eigen::Index>(k);
      std::printf("  %-5s rms %.4g, sigma %.4g (%s), normalised %.3f\n", d.channels[k].c_str(), d.channel_rms(e),
                  d.sigma(e), noise.count(d.channels[k]) ? "given" : "from second differences", d.channel_nrms(e));
    }
    std::printf("where it fails (measured / model per row):");
    for (Eigen::Index i = 0; i < table.values.rows(); ++i) std::printf(" %.3f", table.values(i, 0) / d.model(i, 0));
    std::printf("\n\n%-20s %-16s %12s %10s %8s %10s %4s %s\n", "candidate", "parameter", "value", "stderr", "error", "dchi2",
                "sig", "confounding");
    for (const CandidateFit& f : d.ranking) {
      std::printf("%-20s %-16s %12.5g %10.3g %8.3f %10.2f %4s %.2f (%s)\n", f.name.c_str(), f.parameter.c_str(), f.value,
                  f.stderr_, f.error_after, f.delta_chi2, f.significant ? "yes" : "no", f.confounding,
                  f.confounded_with.c_str());
    }
    std::printf("\nverdict: %s", d.verdict.c_str());
    for (const std::string& s : d.alternatives) std::printf(" %s", s.c_str());
    std::printf("  (significant: delta chi^2 > %.2f)\n", d.significance_threshold);
    for (const auto& s : d.steps) std::printf("step: + %s.%s = %.5g -> error %.3f\n", s.name.c_str(), s.parameter.c_str(), s.value, s.error);
    std::printf("report: %s\n", report.string().c_str());
    return 0;
  } catch (const Error& e) {
    std::fprintf(stderr, "cdpm_compare: %s\n", e.what());
    return 2;
  }
}

// cdpm_static: static equilibrium of a case at a pose: per cable chord, unstretched length,
// sag and end tensions; the stiffness matrix and its eigenvalues. A thin shell over
// cdpm::SolveInverseStatics and cdpm::CalcStiffness.
//
//   cdpm_static CASE.yaml [--pose x,y,z,alpha,beta,gamma] [--cable-model straight|parabolic|catenary]
//               [--geometric FACTOR] [--no-elastic] [--json]
//
// Exit status: 0 feasible, 1 infeasible or solver failure, 2 bad input.
#include <cmath>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "cdpm/core/error.hpp"
#include "cdpm/io/case_reader.hpp"
#include "cdpm/io/cli.hpp"
#include "cdpm/io/json.hpp"
#include "cdpm/model/effect_registry.hpp"
#include "cdpm/statics/inverse_statics.hpp"
#include "cdpm/statics/stiffness.hpp"

namespace {

constexpr const char* kUsage =
    "usage: cdpm_static CASE.yaml [--pose x,y,z,alpha,beta,gamma] "
    "[--cable-model straight|parabolic|catenary] [--geometric FACTOR] [--no-elastic] [--json]\n";

std::vector<double> ParseList(const std::string& option, const std::string& text) {
  std::vector<double> v;
  for (const std::string& item : cdpm::SplitList(text, ',')) {
    const std::optional<double> x = cdpm::ParseFiniteNumber(item);
    if (!x) throw cdpm::Error("", 0, option, "a comma-separated list of numbers", "'" + text + "'");
    v.push_back(*x);
  }
  return v;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace cdpm;
  std::string case_path;
  std::optional<std::vector<double>> pose_arg;
  std::optional<CableModel> model;
  std::optional<double> geometric;
  bool elastic = true, json = false;
  try {
    for (int i = 1; i < argc; ++i) {
      const std::string a = argv[i];
      auto next = [&]() -> std::string {
        if (i + 1 >= argc) throw Error("", 0, a, "a value after it", "nothing");
        return argv[++i];
      };
      if (a == "--pose") {
        pose_arg = ParseList(a, next());
      } else if (a == "--cable-model") {
        const std::string m = next();
        model = CableModelFromString(m);
        if (!model) throw Error("", 0, a, "straight, parabolic or catenary", "'" + m + "'");
      } else if (a == "--geometric") {
        geometric = NumberOption(a, next(), "one number in [0, 1] (the fraction of the geometric stiffness)",
                                 [](double g) { return g >= 0.0 && g <= 1.0; });
      } else if (a == "--no-elastic") {
        elastic = false;
      } else if (a == "--json") {
        json = true;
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
    if (case_path.empty()) {
      std::cerr << kUsage;
      return 2;
    }
    const Case c = LoadCase(case_path);
    // Effects that act at rest but that the statics does not model (the registry says which): say so
    // rather than ignore them.
    for (const std::string& note : StaticsIgnoredEffects(c)) {
      std::cerr << "cdpm_static: note: " << case_path << ": " << note << "\n";
    }
    const StaticSettings s = StaticSettingsFromCase(c, model);
    Vector6d q = c.end_effector.pose;
    if (pose_arg) {
      const size_t want = c.dof() == 6 ? 6 : 3;
      if (pose_arg->size() != want) {
        throw Error("", 0, "--pose", std::to_string(want) + " numbers for a " + ToString(c.end_effector.type),
                    std::to_string(pose_arg->size()));
      }
      q.setZero();
      for (size_t k = 0; k < want; ++k) q(static_cast<Eigen::Index>(k)) = (*pose_arg)[k];
    }
    const Pose pose = c.dof() == 6 ? Pose::FromVector(q) : Pose::FromPosition(q.head<3>());
    const StaticsResult r = SolveInverseStatics(c, s, pose);
    bool feasible = r.ok();
    std::string status = ToString(r.status), message = r.message;
    Stiffness K;
    if (feasible) {
      K = CalcStiffness(c, pose, r.cables, {elastic, geometric.value_or(s.geometric_factor)});
      // Never "feasible" beside a non-finite number (JSON would print null): a solver failure.
      if (!K.K.allFinite() || !K.eigenvalues.allFinite() || !K.K_elastic.allFinite() ||
          !K.K_geometric.allFinite()) {
        feasible = false;
        status = ToString(StaticsStatus::kNoConvergence);
        message = "the stiffness is not finite (overflow: EA beyond what double precision represents)";
      }
    }

    if (json) {
      JsonWriter w;
      w.BeginObject();
      w.Key("case").Value(case_path);
      w.Key("cable_model").Value(ToString(s.cable_model));
      w.Key("pose").Value(Eigen::VectorXd(q.head(c.dof())));
      w.Key("feasible").Value(feasible);
      w.Key("status").Value(status);
      if (!feasible) {
        w.Key("message").Value(message);
        w.Key("slack").BeginArray();
        for (int j : r.slack) w.Value(c.cables[j].name);
        w.EndArray();
        w.Key("over_strained").BeginArray();
        for (int j : r.over_strained) w.Value(c.cables[j].name);
        w.EndArray();
      }
      w.Key("cables").BeginArray();
      for (int j = 0; j < c.num_cables(); ++j) {
        w.BeginObject();
        w.Key("name").Value(c.cables[j].name);
        if (feasible) {
          const CableSolution& cs = r.cables[j];
          w.Key("chord").Value(cs.chord);
          w.Key("unstretched_length").Value(r.lengths(j));
          w.Key("sag").Value(cs.sag);
          w.Key("tension_anchor").Value(cs.tension_A);
          w.Key("tension_attachment").Value(cs.tension_B);
        }
        w.Key("tension_straight").Value(r.tensions_straight(j));
        w.EndObject();
      }
      w.EndArray();
      if (feasible) {
        w.Key("stiffness").Value(K.K);
        w.Key("stiffness_eigenvalues").Value(K.eigenvalues);
        w.Key("stiffness_elastic").Value(K.K_elastic);
        w.Key("stiffness_geometric").Value(K.K_geometric);
      }
      w.EndObject();
      std::cout << w.str() << "\n";
    } else {
      std::printf("case: %s\ncable model: %s   pose:", case_path.c_str(), ToString(s.cable_model));
      for (int k = 0; k < c.dof(); ++k) std::printf(" %.6g", q(k));
      std::printf("\n\n");
      if (feasible) {
        std::printf("%-8s %12s %14s %10s %14s %14s\n", "cable", "chord [m]", "unstretched [m]", "sag [m]",
                    "T anchor [N]", "T attach [N]");
        for (int j = 0; j < c.num_cables(); ++j) {
          const CableSolution& cs = r.cables[j];
          std::printf("%-8s %12.6f %14.6f %10.6f %14.3f %14.3f\n", c.cables[j].name.c_str(), cs.chord,
                      r.lengths(j), cs.sag, cs.tension_A, cs.tension_B);
        }
        std::printf("\nstiffness at the centroid, world axes (elastic %s, geometric x %.3g):\n",
                    elastic ? "on" : "off", geometric.value_or(s.geometric_factor));
        std::ostringstream os;
        os.precision(6);
        os << K.K;
        std::printf("%s\neigenvalues: ", os.str().c_str());
        for (Eigen::Index k = 0; k < K.eigenvalues.size(); ++k) std::printf("%.6g ", K.eigenvalues(k));
        std::printf("\n");
      }
      std::printf("feasible: %s\n", feasible ? "yes" : "no");
    }
    if (!feasible) {
      std::fprintf(stderr, "cdpm_static: %s: %s\n", case_path.c_str(), message.c_str());
      return 1;
    }
    return 0;
  } catch (const Error& e) {
    std::fprintf(stderr, "cdpm_static: %s\n", e.what());
    return e.exit_code();  // by category (docs/guarantees.md): bad input 2
  }
}

#include "cdpm/workspace/report.hpp"

#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <sstream>

#include "cdpm/core/error.hpp"
#include "cdpm/io/json.hpp"

namespace cdpm {

namespace {

// 10 significant digits; NaN as an empty cell, infinities as inf / -inf.
void AppendNumber(std::string& s, double v) {
  if (std::isnan(v)) return;
  if (std::isinf(v)) {
    s += v > 0 ? "inf" : "-inf";
    return;
  }
  char buf[32];
  const auto res = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::general, 10);
  s.append(buf, res.ptr);
}

void AppendInt(std::string& s, long long v) {
  char buf[24];
  const auto res = std::to_chars(buf, buf + sizeof buf, v);
  s.append(buf, res.ptr);
}

const char* const kCriterionNames[4] = {"min_tension", "tension_ratio", "max_tension", "stiffness"};

double Fraction(std::int64_t k, std::int64_t n) {
  return n ? static_cast<double>(k) / static_cast<double>(n) : 0.0;
}

// +inf criteria_radius means no sample failed: the whole region's radius.
double CriteriaRadius(const Case& c, const DesignStats& s) {
  return std::isinf(s.criteria_radius) ? MaxHorizontalRadius(c.workspace.region) : s.criteria_radius;
}

}  // namespace

// ---------------------------------------------------------------- per-pose CSV

std::string PoseCsvWriter::PathFor(const std::string& dir, WorkspaceModel m) {
  return (std::filesystem::path(dir) / (std::string("poses_") + ToString(m) + ".csv")).string();
}

PoseCsvWriter::~PoseCsvWriter() = default;  // an unfinished file's .tmp is removed

void PoseCsvWriter::BeginDesign(const Case& c, const Design& d, int /*design_index*/) {
  path_ = PathFor(dir_, d.model);
  file_ = std::make_unique<AtomicFileWriter>(path_);
  n_ = c.num_cables();
  rigid_ = c.dof() == 6;
  std::string h =
      rigid_ ? "index,x,y,z,alpha,beta,gamma,radius,status,feasible" : "index,x,y,z,radius,status,feasible";
  for (int j = 1; j <= n_; ++j) h += ",T" + std::to_string(j);
  h += ",tension_min,tension_max,tension_peak,eta,stiffness,iterations";
  for (const char* name : kCriterionNames) h += std::string(",pass_") + name;
  h += ",pass\n";
  file_->Write(h);
}

void PoseCsvWriter::Write(const PoseResult* results, long count) {
  std::string s;
  s.reserve(static_cast<std::size_t>(count) * 200);
  for (long i = 0; i < count; ++i) {
    const PoseResult& r = results[i];
    AppendInt(s, r.index);
    for (int k = 0; k < (rigid_ ? 6 : 3); ++k) {
      s += ',';
      AppendNumber(s, r.q[k]);
    }
    s += ',';
    AppendNumber(s, r.radius);
    s += ',';
    AppendInt(s, static_cast<int>(r.status));
    s += ',';
    AppendInt(s, r.feasible);
    for (int j = 0; j < n_; ++j) {
      s += ',';
      AppendNumber(s, r.tensions[j]);
    }
    for (const double v : {r.tension_min, r.tension_max, r.tension_peak, r.eta, r.stiffness}) {
      s += ',';
      AppendNumber(s, v);
    }
    s += ',';
    AppendInt(s, r.iterations);
    for (int k = 0; k < 4; ++k) {
      s += ',';
      AppendInt(s, (r.passed >> k) & 1);
    }
    s += ',';
    AppendInt(s, r.pass);
    s += '\n';
  }
  file_->Write(s);
}

void PoseCsvWriter::EndDesign() {
  const std::unique_ptr<AtomicFileWriter> f = std::move(file_);
  f->Commit();
}

// ---------------------------------------------------------------- per-design CSV

void WriteDesignsCsv(const std::string& path, const StudyResult& r) {
  std::string s = "design,model,nominal";
  for (const std::string& p : r.plan.parameters) s += "," + p;
  s += ",samples,feasible_fraction,criteria_fraction,max_eta,max_tension,min_tension,min_stiffness,criteria_"
       "radius";
  for (int k = 0; k < kNumPoseStatus; ++k) s += std::string(",") + ToString(static_cast<PoseStatus>(k));
  for (const char* name : kCriterionNames) s += std::string(",pass_") + name + "_fraction";
  s += '\n';
  for (std::size_t k = 0; k < r.designs.size(); ++k) {
    const DesignOutcome& d = r.designs[k];
    const DesignStats& st = d.stats;
    AppendInt(s, static_cast<long long>(k));
    s += std::string(",") + ToString(d.design.model) + "," + (d.design.nominal ? "1" : "0");
    for (const double v : d.design.values) {
      s += ',';
      AppendNumber(s, v);
    }
    s += ',';
    AppendInt(s, st.samples);
    for (const double v :
         {st.feasible_fraction(), st.criteria_fraction(), st.max_eta_index >= 0 ? st.max_eta : NAN,
          std::isfinite(st.max_tension) ? st.max_tension : NAN,
          std::isfinite(st.min_tension) ? st.min_tension : NAN,
          st.min_stiffness_index >= 0 ? st.min_stiffness : NAN, st.criteria_radius}) {
      s += ',';
      AppendNumber(s, v);
    }
    for (int c = 0; c < kNumPoseStatus; ++c) {
      s += ',';
      AppendInt(s, st.status_count[c]);
    }
    for (int c = 0; c < 4; ++c) {
      s += ',';
      AppendNumber(s, Fraction(st.passed[c], st.samples));
    }
    s += '\n';
  }
  WriteFileAtomically(path, s);
}

// ---------------------------------------------------------------- summary.json

namespace {

void StatsJson(JsonWriter& j, const Case& c, const StudyPlan& plan, const DesignOutcome& d,
               const StudyOptions& opt) {
  const DesignStats& s = d.stats;
  j.Key("model").Value(ToString(d.design.model));
  j.Key("nominal").Value(d.design.nominal);
  j.Key("parameters").BeginObject();
  for (std::size_t k = 0; k < plan.parameters.size(); ++k)
    j.Key(plan.parameters[k]).Value(d.design.values[k]);
  j.EndObject();
  j.Key("samples").Value(static_cast<double>(s.samples));
  j.Key("feasible_fraction").Value(s.feasible_fraction());
  j.Key("criteria_fraction").Value(s.criteria_fraction());
  j.Key("max_eta").Value(s.max_eta_index >= 0 ? s.max_eta : NAN);
  // The pose of max_eta, from the same sampler (the workspace region does not change with the design).
  if (s.max_eta_index >= 0) {
    const PoseSampler sampler(c.workspace, c.end_effector.pose, opt.samples, opt.seed, opt.sampling);
    const Vector6d q = sampler.Sample(static_cast<long>(s.max_eta_index));
    const Eigen::VectorXd pose = c.dof() == 6 ? Eigen::VectorXd(q) : Eigen::VectorXd(q.head<3>());
    j.Key("max_eta_pose").Value(pose);
  }
  j.Key("max_tension").Value(std::isfinite(s.max_tension) ? s.max_tension : NAN);
  j.Key("min_tension").Value(std::isfinite(s.min_tension) ? s.min_tension : NAN);
  j.Key("min_stiffness").Value(s.min_stiffness_index >= 0 ? s.min_stiffness : NAN);
  j.Key("criteria_radius").Value(CriteriaRadius(c, s));
  j.Key("status_counts").BeginObject();
  for (int k = 0; k < kNumPoseStatus; ++k)
    j.Key(ToString(static_cast<PoseStatus>(k))).Value(static_cast<double>(s.status_count[k]));
  j.EndObject();
  j.Key("pass_fractions").BeginObject();
  for (int k = 0; k < 4; ++k) j.Key(kCriterionNames[k]).Value(Fraction(s.passed[k], s.samples));
  j.EndObject();
  j.Key("solver_failures").Value(static_cast<double>(s.solver_failures()));
  if (s.first_failure >= 0) j.Key("first_failure_index").Value(static_cast<double>(s.first_failure));
}

}  // namespace

void WriteSummaryJson(const std::string& path, const Case& c, const StudyResult& r, const StudyOptions& opt) {
  JsonWriter j;
  j.BeginObject();
  j.Key("format").Value("cdpm-workspace-summary/1");
  j.Key("case").Value(c.path);
  j.Key("name").Value(c.name);
  j.Key("sampling").Value(ToString(opt.sampling));
  j.Key("seed").Value(static_cast<double>(opt.seed));
  j.Key("region_radius").Value(MaxHorizontalRadius(c.workspace.region));
  const WorkspaceCriteria& cr = c.workspace.criteria;
  j.Key("criteria").BeginObject();
  j.Key("min_tension").Value(cr.min_tension.value_or(0.0));
  if (cr.max_tension_ratio) j.Key("max_tension_ratio").Value(*cr.max_tension_ratio);
  if (cr.max_tension) j.Key("max_tension").Value(*cr.max_tension);
  if (cr.safety_factor) j.Key("safety_factor").Value(*cr.safety_factor);
  if (cr.min_stiffness) j.Key("min_stiffness").Value(*cr.min_stiffness);
  if (cr.stiffness_direction) j.Key("stiffness_direction").Value(Eigen::VectorXd(*cr.stiffness_direction));
  j.EndObject();
  j.Key("status_codes").BeginArray();
  for (int k = 0; k < kNumPoseStatus; ++k) j.Value(ToString(static_cast<PoseStatus>(k)));
  j.EndArray();
  j.Key("cable_models").BeginArray();
  for (const WorkspaceModel m : r.plan.models) j.Value(ToString(m));
  j.EndArray();
  j.Key("sweep_parameters").BeginArray();
  for (const std::string& p : r.plan.parameters) j.Value(p);
  j.EndArray();
  if (!r.designs.empty()) StatsJson(j, c, r.plan, r.designs.front(), opt);
  j.Key("models").BeginObject();
  for (const DesignOutcome& d : r.designs) {
    if (!d.design.nominal) continue;
    j.Key(ToString(d.design.model)).BeginObject();
    StatsJson(j, c, r.plan, d, opt);
    j.EndObject();
  }
  j.EndObject();
  j.Key("designs").BeginArray();
  for (const DesignOutcome& d : r.designs) {
    j.BeginObject();
    StatsJson(j, c, r.plan, d, opt);
    j.EndObject();
  }
  j.EndArray();
  j.EndObject();
  WriteFileAtomically(path, j.str() + "\n");
}

std::string FormatSummary(const Case& c, const StudyResult& r, const StudyOptions& opt) {
  std::ostringstream o;
  char line[512];
  o << "cdpm_workspace: " << (c.name.empty() ? c.path : c.name) << "\n";
  o << "  " << r.samples << " samples per design (" << ToString(opt.sampling) << ", seed " << opt.seed
    << "), " << r.designs.size() << " design(s)\n";
  std::snprintf(line, sizeof line, "  %-16s", "model");
  o << line;
  for (const std::string& p : r.plan.parameters) {
    std::snprintf(line, sizeof line, " %12s", p.c_str());
    o << line;
  }
  o << "  feasible  criteria   max eta  max T [N]   min k [N/m]  radius [m]  failures\n";
  for (const DesignOutcome& d : r.designs) {
    const DesignStats& s = d.stats;
    std::snprintf(line, sizeof line, "  %-16s",
                  (std::string(ToString(d.design.model)) + (d.design.nominal ? "*" : "")).c_str());
    o << line;
    for (const double v : d.design.values) {
      std::snprintf(line, sizeof line, " %12.6g", v);
      o << line;
    }
    std::snprintf(line, sizeof line, "  %7.3f%%  %7.3f%%  %8.4f  %9.4g  %12.5g  %10.3f  %8lld\n",
                  100.0 * s.feasible_fraction(), 100.0 * s.criteria_fraction(),
                  s.max_eta_index >= 0 ? s.max_eta : NAN, std::isfinite(s.max_tension) ? s.max_tension : NAN,
                  s.min_stiffness_index >= 0 ? s.min_stiffness : NAN, CriteriaRadius(c, s),
                  static_cast<long long>(s.solver_failures()));
    o << line;
  }
  if (!r.plan.parameters.empty()) o << "  (* the case as written)\n";
  return o.str();
}

}  // namespace cdpm

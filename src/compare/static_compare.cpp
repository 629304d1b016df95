#include "cdpm/compare/static_compare.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "cdpm/core/error.hpp"
#include "cdpm/core/limits.hpp"
#include "cdpm/io/csv.hpp"
#include "cdpm/statics/inverse_statics.hpp"
#include "cdpm/statics/stiffness.hpp"

namespace cdpm {
namespace {

const char* kPoseCols[6] = {"x", "y", "z", "alpha", "beta", "gamma"};
const char* kStiffCols[6] = {"Kxx", "Kyy", "Kzz", "Kxy", "Kxz", "Kyz"};
const int kStiffIdx[6][2] = {{0, 0}, {1, 1}, {2, 2}, {0, 1}, {0, 2}, {1, 2}};
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kPi = 3.14159265358979323846;

}  // namespace

StaticTable ReadStaticTable(const std::string& path, const Case& c) {
  return StaticTableFromCsv(ReadCsv(path), c);
}

StaticTable StaticTableFromCsv(const CsvTable& csv, const Case& c) {
  const std::string& path = csv.path;
  StaticTable t;
  t.path = path;
  const int npose = c.dof() == 6 ? 6 : 3;
  std::vector<int> pose_idx(npose, -1);
  for (int k = 0; k < npose; ++k) {
    pose_idx[k] = csv.ColumnIndex(kPoseCols[k]);
    if (pose_idx[k] < 0)
      throw Error(path, 1, kPoseCols[k], "a pose column for every row of a static table", "none");
  }
  std::vector<int> chan_idx;
  for (size_t k = 0; k < csv.columns.size(); ++k) {
    const std::string& name = csv.columns[k];
    bool is_pose = false;
    for (int p = 0; p < 6; ++p) is_pose = is_pose || name == kPoseCols[p];
    if (is_pose) {
      if (npose == 3 && (name == "alpha" || name == "beta" || name == "gamma"))
        throw Error(path, 1, name, "no orientation columns for a point mass", "'" + name + "'");
      continue;
    }
    bool known = false;
    for (const char* s : kStiffCols) known = known || name == s;
    if (name.size() >= 2 && (name[0] == 'T' || name[0] == 'P' || name[0] == 'L')) {
      try {
        const int j = std::stoi(name.substr(1));
        known = known || (j >= 1 && j <= c.num_cables() && std::to_string(j) == name.substr(1));
      } catch (...) {
      }
    }
    if (!known) {
      throw Error(path, 1, name,
                  "T1..Tn, P1..Pn, L1..Ln or Kxx, Kyy, Kzz, Kxy, Kxz, Kyz (n = " +
                      std::to_string(c.num_cables()) + ")",
                  "'" + name + "'");
    }
    t.channels.push_back(name);
    chan_idx.push_back(static_cast<int>(k));
  }
  if (t.channels.empty()) throw Error(path, 1, "", "at least one measured column", "pose columns only");
  if (csv.values.rows() > limits::kMaxStaticTableRows) {
    // Every model evaluation of the diagnosis solves the statics of every row.
    throw Error(path, static_cast<int>(limits::kMaxStaticTableRows) + 2, "",
                "a static table of at most " + std::to_string(limits::kMaxStaticTableRows) +
                    " rows (poses; each costs an inverse statics per model evaluation)",
                std::to_string(csv.values.rows()) + " rows");
  }
  t.values.resize(csv.values.rows(), static_cast<Eigen::Index>(t.channels.size()));
  for (Eigen::Index i = 0; i < csv.values.rows(); ++i) {
    Vector6d q = Vector6d::Zero();
    for (int k = 0; k < npose; ++k) {
      q(k) = csv.values(i, pose_idx[k]);
      if (std::isnan(q(k)))
        throw Error(path, static_cast<int>(i) + 2, kPoseCols[k], "a value", "an empty cell");
    }
    t.poses.push_back(q);
    for (size_t k = 0; k < chan_idx.size(); ++k)
      t.values(i, static_cast<Eigen::Index>(k)) = csv.values(i, chan_idx[k]);
  }
  return t;
}

Eigen::MatrixXd PredictStatic(const Case& c, const StaticTable& t) { return PredictStaticRows(c, t).values; }

StaticPrediction PredictStaticRows(const Case& c, const StaticTable& t) {
  const StaticSettings s = StaticSettingsFromCase(c);
  StaticPrediction p;
  p.failure.assign(t.poses.size(), std::string());
  p.values = Eigen::MatrixXd::Constant(static_cast<Eigen::Index>(t.poses.size()),
                                       static_cast<Eigen::Index>(t.channels.size()), NAN);
  Eigen::MatrixXd& out = p.values;
  for (size_t i = 0; i < t.poses.size(); ++i) {
    const Pose pose = c.dof() == 6 ? Pose::FromVector(t.poses[i]) : Pose::FromPosition(t.poses[i].head<3>());
    const StaticsResult r = SolveInverseStatics(c, s, pose);
    if (!r.ok()) {
      p.failure[i] = std::string(ToString(r.status)) + (r.message.empty() ? "" : ": " + r.message);
      continue;
    }
    const Stiffness K = CalcStiffness(c, pose, r.cables, {true, s.geometric_factor});
    for (size_t k = 0; k < t.channels.size(); ++k) {
      const std::string& ch = t.channels[k];
      double v = NAN;
      for (int m = 0; m < 6; ++m) {
        if (ch == kStiffCols[m]) v = K.K(kStiffIdx[m][0], kStiffIdx[m][1]);
      }
      if (std::isnan(v)) {
        const int j = std::stoi(ch.substr(1)) - 1;
        v = ch[0] == 'T' ? r.cables[j].tension_A : ch[0] == 'P' ? r.cables[j].tension_B : r.lengths(j);
      }
      out(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(k)) = v;
    }
  }
  return p;
}

StaticWhere WhereStaticFails(const Case& c, const StaticTable& t, const Eigen::MatrixXd& model,
                             const Eigen::VectorXd& sigma) {
  const StaticSettings s = StaticSettingsFromCase(c);
  const int npose = c.dof() == 6 ? 6 : 3;
  StaticWhere w;
  for (int k = 0; k < npose; ++k) w.variables.emplace_back(kPoseCols[k]);
  for (const char* v : {"T_max", "T_min", "inclination_max"}) w.variables.emplace_back(v);
  const auto rows = static_cast<Eigen::Index>(t.poses.size());
  const auto nvar = static_cast<Eigen::Index>(w.variables.size());
  w.values = Eigen::MatrixXd::Constant(rows, nvar, NAN);
  w.mean = Eigen::VectorXd::Constant(rows, NAN);
  w.nrms = Eigen::VectorXd::Constant(rows, NAN);
  const Eigen::Vector3d up =
      c.gravity.norm() > 0.0 ? Eigen::Vector3d(-c.gravity.normalized()) : Eigen::Vector3d::UnitZ();
  for (Eigen::Index i = 0; i < rows; ++i) {
    const Vector6d& q = t.poses[static_cast<size_t>(i)];
    for (int k = 0; k < npose; ++k) w.values(i, k) = q(k);
    double sum = 0.0, sum2 = 0.0;
    int n = 0;
    for (Eigen::Index k = 0; k < t.values.cols(); ++k) {
      if (std::isnan(t.values(i, k)) || std::isnan(model(i, k))) continue;
      const double r = (t.values(i, k) - model(i, k)) / sigma(k);
      sum += r;
      sum2 += r * r;
      ++n;
    }
    if (n > 0) {
      w.mean(i) = sum / n;
      w.nrms(i) = std::sqrt(sum2 / n);
    }
    const Pose pose = c.dof() == 6 ? Pose::FromVector(q) : Pose::FromPosition(q.head<3>());
    const StaticsResult r = SolveInverseStatics(c, s, pose);
    if (!r.ok()) continue;
    double tmax = -kInf, tmin = kInf, incl = 0.0;
    for (int j = 0; j < c.num_cables(); ++j) {
      tmax = std::max(tmax, r.cables[j].tension_B);
      tmin = std::min(tmin, r.cables[j].tension_B);
      const Eigen::Vector3d b = pose.p_W + pose.R_WB * c.cables[j].attachment_B;
      const Eigen::Vector3d u = (c.cables[j].anchor_W - b).normalized();
      incl = std::max(incl, std::acos(std::clamp(std::abs(u.dot(up)), 0.0, 1.0)) * 180.0 / kPi);
    }
    w.values(i, npose) = tmax;
    w.values(i, npose + 1) = tmin;
    w.values(i, npose + 2) = incl;
  }
  w.correlation = Eigen::VectorXd::Constant(nvar, NAN);
  for (Eigen::Index v = 0; v < nvar; ++v) {
    double sx = 0, sy = 0, sxx = 0, syy = 0, sxy = 0;
    int n = 0;
    for (Eigen::Index i = 0; i < rows; ++i) {
      const double x = w.values(i, v), y = w.mean(i);
      if (std::isnan(x) || std::isnan(y)) continue;
      sx += x, sy += y, sxx += x * x, syy += y * y, sxy += x * y;
      ++n;
    }
    if (n < 3) continue;
    const double vx = sxx - sx * sx / n, vy = syy - sy * sy / n, cxy = sxy - sx * sy / n;
    if (!(vx > 1e-12 * std::max(1.0, sxx)) || !(vy > 0.0)) continue;  // does not vary
    w.correlation(v) = cxy / std::sqrt(vx * vy);
    if (std::abs(w.correlation(v)) > std::abs(w.strongest_correlation)) {
      w.strongest_correlation = w.correlation(v);
      w.strongest = w.variables[static_cast<size_t>(v)];
    }
  }
  return w;
}

Eigen::VectorXd ChannelNoise(const StaticTable& t, const std::map<std::string, double>& given) {
  Eigen::VectorXd sigma(static_cast<Eigen::Index>(t.channels.size()));
  for (size_t k = 0; k < t.channels.size(); ++k) {
    const auto it = given.find(t.channels[k]);
    if (it != given.end()) {
      sigma(static_cast<Eigen::Index>(k)) = it->second;
      continue;
    }
    std::vector<double> v;
    for (Eigen::Index i = 0; i < t.values.rows(); ++i) {
      if (!std::isnan(t.values(i, static_cast<Eigen::Index>(k))))
        v.push_back(t.values(i, static_cast<Eigen::Index>(k)));
    }
    double s2 = 0.0;
    int n = 0;
    for (size_t i = 2; i < v.size(); ++i, ++n) s2 += std::pow(v[i] - 2.0 * v[i - 1] + v[i - 2], 2);
    // A whole-column problem: named at the header line, where the column is, with the rows.
    if (n == 0)
      throw Error(t.path, 1, t.channels[k],
                  "three or more values to estimate its noise (or a given noise level)",
                  std::to_string(v.size()) + " in lines 2-" + std::to_string(t.values.rows() + 1));
    sigma(static_cast<Eigen::Index>(k)) = std::sqrt(s2 / n / 6.0);
    if (!(sigma(static_cast<Eigen::Index>(k)) > 0.0) || !std::isfinite(sigma(static_cast<Eigen::Index>(k))))
      throw Error(t.path, 0, t.channels[k], "a noisy channel to estimate its noise (or a given noise level)",
                  "second differences of zero: noise-free data or values below the number range");
  }
  return sigma;
}

std::vector<Candidate> StaticCandidates(const Case& c) {
  FitContext ctx;
  // A length scale of the rig for the extra length and the pose offset ranges.
  for (const Cable& cb : c.cables) {
    ctx.span = std::max(ctx.span, (cb.anchor_W - c.end_effector.pose.head<3>()).norm());
    ctx.arm = std::max(ctx.arm, cb.attachment_B.norm());  // the body's size (the com range)
  }
  return RegistryCandidates(c, ctx);
}

namespace {

// The rows where the case as given has no static solution, by number and reason.
// @throws cdpm::Error (kSolverFailure) when they are more than kMaxExcludedRowFraction.
std::vector<ExcludedRow> FailedRows(const Case& c, const StaticTable& t, const StaticPrediction& base) {
  std::vector<ExcludedRow> rows;
  for (size_t i = 0; i < base.failure.size(); ++i) {
    if (!base.failure[i].empty())
      rows.push_back({static_cast<int>(i) + 1, static_cast<int>(i) + 2, base.failure[i]});
  }
  const size_t n = t.poses.size();
  if (!rows.empty() && static_cast<double>(rows.size()) > kMaxExcludedRowFraction * static_cast<double>(n)) {
    std::string first;
    for (size_t k = 0; k < std::min<size_t>(3, rows.size()); ++k) {
      first += (k ? "; " : "") + std::string("row ") + std::to_string(rows[k].row) + " (line " +
               std::to_string(rows[k].line) + "): " + rows[k].reason;
    }
    throw Error(t.path, 0, "",
                "static solutions of the case at most " +
                    std::to_string(static_cast<int>(100 * kMaxExcludedRowFraction)) +
                    " % of the rows failing",
                "failures at " + std::to_string(rows.size()) + " of " + std::to_string(n) + " rows, " +
                    first + (rows.size() > 3 ? "; ..." : "") + " (case " + c.path + ")",
                ErrorCategory::kSolverFailure);
  }
  return rows;
}

// The table without the excluded rows.
StaticTable KeptRows(const StaticTable& t, const std::vector<ExcludedRow>& excluded) {
  if (excluded.empty()) return t;
  StaticTable k;
  k.path = t.path;
  k.channels = t.channels;
  std::vector<bool> drop(t.poses.size(), false);
  for (const ExcludedRow& e : excluded) drop[static_cast<size_t>(e.row - 1)] = true;
  std::vector<Eigen::Index> keep;
  for (size_t i = 0; i < t.poses.size(); ++i) {
    if (drop[i]) continue;
    keep.push_back(static_cast<Eigen::Index>(i));
    k.poses.push_back(t.poses[i]);
  }
  k.values.resize(static_cast<Eigen::Index>(keep.size()), t.values.cols());
  for (size_t q = 0; q < keep.size(); ++q) k.values.row(static_cast<Eigen::Index>(q)) = t.values.row(keep[q]);
  return k;
}

}  // namespace

StaticDiagnosis DiagnoseStatic(const Case& c, const StaticTable& t_all, const Eigen::VectorXd& sigma,
                               const StaticDiagnosisOptions& opt) {
  const StaticPrediction base = PredictStaticRows(c, t_all);
  const std::vector<ExcludedRow> excluded = FailedRows(c, t_all, base);
  const StaticTable t = KeptRows(t_all, excluded);
  // A kept row that fails under a candidate's value makes that model run a failure (it was
  // a residual of 1e6 per cell: one such row then outweighed the whole table).
  const ResidualFunction residuals = [&](const Case& k) {
    const StaticPrediction p = PredictStaticRows(k, t);
    ResidualSet rs;
    Eigen::VectorXd r(t.values.size());
    Eigen::Index q = 0;
    for (Eigen::Index i = 0; i < t.values.rows(); ++i) {
      if (!p.failure[static_cast<size_t>(i)].empty()) {
        rs.ok = false;
        rs.message = "row " + std::to_string(i + 1) + ": " + p.failure[static_cast<size_t>(i)];
        return rs;
      }
      for (Eigen::Index k2 = 0; k2 < t.values.cols(); ++k2) {
        if (std::isnan(t.values(i, k2))) continue;
        r(q++) = (t.values(i, k2) - p.values(i, k2)) / sigma(k2);
      }
    }
    rs.r = r.head(q);
    return rs;
  };
  DiagnosisOptions o;
  o.candidates = opt.candidates;
  o.stepwise = opt.stepwise;
  o.progress = opt.progress;
  o.grid = 9;         // a static table costs milliseconds: search the whole range
  o.max_refits = -1;  // and refit every candidate
  o.max_steps = 100;
  StaticDiagnosis d;
  static_cast<Diagnosis&>(d) = Diagnose(c, StaticCandidates(c), residuals, o);
  d.channels = t_all.channels;
  d.sigma = sigma;
  d.model = base.values;
  d.excluded = excluded;
  d.channel_rms.resize(sigma.size());
  d.channel_nrms.resize(sigma.size());
  for (Eigen::Index k = 0; k < sigma.size(); ++k) {
    double s = 0.0;
    int n = 0;
    for (Eigen::Index i = 0; i < t_all.values.rows(); ++i) {
      if (std::isnan(t_all.values(i, k)) || std::isnan(d.model(i, k))) continue;
      s += std::pow(t_all.values(i, k) - d.model(i, k), 2);
      ++n;
    }
    d.channel_rms(k) = n ? std::sqrt(s / n) : NAN;
    d.channel_nrms(k) = d.channel_rms(k) / sigma(k);
  }
  return d;
}

}  // namespace cdpm

#pragma once
/// @file
/// Model versus a static measurement table (formats.md section 4: one row per pose; columns
/// T1..Tn, P1..Pn, L1..Ln, Kxx, Kyy, Kzz, Kxy, Kxz, Kyz): residuals, the normalised error, and
/// which static effect or parameter correction explains what the model misses.
///
/// error = RMS over all measured cells of (measured - model) / sigma_channel, so 1.0 means "at
/// the noise level". sigma per channel comes from the caller, or is estimated from the data as
/// RMS(second differences along the table) / sqrt(6): for a table that samples a smooth curve in
/// order, second differences cancel the curve and leave 6 sigma^2 of variance.

#include <functional>
#include <map>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "cdpm/model/case.hpp"

namespace cdpm {

struct StaticTable {
  std::string path;
  std::vector<Vector6d> poses;        ///< one per row (point mass: angles zero)
  std::vector<std::string> channels;  ///< measured columns, in file order
  Eigen::MatrixXd values;             ///< rows x channels; NaN = missing
};

/// @throws cdpm::Error naming the file, line and column (unknown column, missing pose column).
StaticTable ReadStaticTable(const std::string& path, const Case& c);

/// The model's value of every channel at every row; NaN where the pose has no equilibrium.
Eigen::MatrixXd PredictStatic(const Case& c, const StaticTable& t);

/// sigma per channel: given ones, else the second-difference estimate.
Eigen::VectorXd ChannelNoise(const StaticTable& t, const std::map<std::string, double>& given);

/// A candidate explanation: an effect (zero = off) or a parameter correction (zero = as given).
struct StaticCandidate {
  std::string name;       ///< effect key (formats.md section 2) or parameter name
  std::string parameter;  ///< the effect's parameter, or "relative_change" / "offset"
  double lo = 0.0, hi = 0.0;
  bool is_parameter = false;
  std::function<void(Case&, double)> apply;
};
/// The static candidates for a case: cable_sag, geometric_stiffness, extra_length (effects);
/// EA, rho, mass (relative changes) and the pose offset along z (parameters).
std::vector<StaticCandidate> StaticCandidates(const Case& c);

struct CandidateFit {
  std::string name, parameter;
  bool is_parameter = false;
  double score = 0.0;        ///< Lagrange-multiplier statistic at zero (or at a probe value)
  double value = 0.0;        ///< bounded least-squares fit
  double stderr_ = 0.0;      ///< from the curvature of chi^2 at the fit
  double error_after = 0.0;  ///< normalised error with the candidate at its fitted value
  double delta_chi2 = 0.0;   ///< chi^2 drop against the baseline
  double bic = 0.0;
  bool significant = false;
  double confounding = 0.0;  ///< largest cos^2 between its signature and another candidate's
  std::string confounded_with;
};

struct StaticDiagnosis {
  double error = 0.0;                       ///< baseline normalised error
  std::vector<std::string> channels;
  Eigen::VectorXd channel_rms, channel_nrms, sigma;
  Eigen::MatrixXd model;                    ///< baseline prediction
  std::vector<CandidateFit> ranking;        ///< most explanatory first
  std::string verdict;                      ///< candidate name, "none" or "ambiguous"
  std::vector<std::string> alternatives;
  struct Step { std::string name, parameter; double value = 0.0, error = 0.0; };
  std::vector<Step> steps;                  ///< stepwise additions (stepwise mode)
  Case fitted;                              ///< the case with the chosen candidates applied
  double significance_threshold = 0.0;      ///< delta chi^2 needed (Bonferroni over candidates)
};

struct StaticDiagnosisOptions {
  std::vector<std::string> candidates;      ///< empty = all
  bool stepwise = false;
  std::function<void(const std::string&)> progress;
};

StaticDiagnosis DiagnoseStatic(const Case& c, const StaticTable& t, const Eigen::VectorXd& sigma,
                               const StaticDiagnosisOptions& opt = {});

}  // namespace cdpm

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

#include "cdpm/compare/diagnosis.hpp"
#include "cdpm/io/csv.hpp"
#include "cdpm/model/case.hpp"

namespace cdpm {

struct StaticTable {
  std::string path;
  std::vector<Vector6d> poses;        ///< one per row (point mass: angles zero)
  std::vector<std::string> channels;  ///< measured columns, in file order
  Eigen::MatrixXd values;             ///< rows x channels; NaN = missing
};

/// @throws cdpm::Error naming the file, line and column (unknown column, missing pose column).
/// At most limits::kMaxStaticTableRows rows.
StaticTable ReadStaticTable(const std::string& path, const Case& c);
/// The same from a table already read (the messages name csv.path).
StaticTable StaticTableFromCsv(const CsvTable& csv, const Case& c);

/// The model's value of every channel at every row; NaN where the pose has no equilibrium.
Eigen::MatrixXd PredictStatic(const Case& c, const StaticTable& t);

/// PredictStatic with the reason of every row that has no solution.
struct StaticPrediction {
  Eigen::MatrixXd values;            ///< rows x channels, NaN on failed rows
  std::vector<std::string> failure;  ///< per row: empty when solved, else the statics' status and message
};
StaticPrediction PredictStaticRows(const Case& c, const StaticTable& t);

/// sigma per channel: given ones, else the second-difference estimate.
Eigen::VectorXd ChannelNoise(const StaticTable& t, const std::map<std::string, double>& given);

/// The static candidates for a case: RegistryCandidates (compare/diagnosis.hpp) for a static
/// table, i.e. the effects of the registry fitted by static tables (cable_sag,
/// geometric_stiffness, extra_length) and the corrections EA, rho, mass (relative changes) and
/// pose_offset_z (the rig's true positions sit this far above the modelled ones).
std::vector<Candidate> StaticCandidates(const Case& c);

/// A table row left out of a static diagnosis: the statics of the case as given fail there.
struct ExcludedRow {
  int row = 0;         ///< 1-based row of the table
  int line = 0;        ///< line of the file (row + 1: line 1 is the header)
  std::string reason;  ///< the statics' status and message
};

/// Rows may fail for the case as given (no equilibrium, infeasible): they are left out and
/// listed; when more than this fraction of the rows fails, the diagnosis stops instead.
constexpr double kMaxExcludedRowFraction = 0.5;

struct StaticDiagnosis : Diagnosis {
  std::vector<std::string> channels;
  Eigen::VectorXd channel_rms, channel_nrms, sigma;
  Eigen::MatrixXd model;              ///< baseline prediction (NaN on excluded rows)
  std::vector<ExcludedRow> excluded;  ///< rows left out (the case's statics fail there)
};

struct StaticDiagnosisOptions {
  std::vector<std::string> candidates;  ///< empty = all
  bool stepwise = false;
  std::function<void(const std::string&)> progress;
};

/// Where a static model fails: per row the whitened residuals' signed mean and RMS over the
/// measured channels next to the row's explanatory variables, and the Pearson correlation of
/// the signed mean with each variable that varies over the table. Variables: the pose
/// coordinates, the model's largest and smallest attachment tension, and the largest cable
/// inclination (degrees between a cable's chord and the vertical).
struct StaticWhere {
  std::vector<std::string> variables;  ///< names (x, y, z, [alpha..gamma], T_max, T_min, inclination_max)
  Eigen::MatrixXd values;              ///< rows x variables (NaN where the row has no equilibrium)
  Eigen::VectorXd mean, nrms;          ///< rows: signed mean and RMS of (measured - model) / sigma
  Eigen::VectorXd correlation;         ///< per variable, NaN when it does not vary
  std::string strongest;               ///< the variable with the largest |correlation|
  double strongest_correlation = 0.0;
};
StaticWhere WhereStaticFails(const Case& c, const StaticTable& t, const Eigen::MatrixXd& model,
                             const Eigen::VectorXd& sigma);

/// The whole static diagnosis over the rows where the case's statics solve (`excluded` lists
/// the others). A candidate value under which a kept row fails is a failed model run for that
/// value (never a number standing in for the missing prediction).
/// @throws cdpm::Error (kSolverFailure) when the statics fail on more than
///   kMaxExcludedRowFraction of the rows, naming the first ones and why; (kBadInput) when the
///   whitened residuals are not finite (compare/diagnosis.hpp).
StaticDiagnosis DiagnoseStatic(const Case& c, const StaticTable& t, const Eigen::VectorXd& sigma,
                               const StaticDiagnosisOptions& opt = {});

}  // namespace cdpm

#pragma once
/// @file
/// cdpm_compare's report (formats.md section 5): a diagnosis turned into report.json and the
/// plain summary printed on stdout, in the shape of Ceres' Solver::Summary (a struct, ToJson,
/// and FullReport for people). The builders check the numbers first: a report is never made
/// from a non-finite error (such a comparison has no verdict).

#include <map>
#include <string>

#include "cdpm/compare/dynamic_compare.hpp"
#include "cdpm/compare/static_compare.hpp"
#include "cdpm/dynamics/modal.hpp"
#include "cdpm/model/case.hpp"

namespace cdpm {

/// Where a comparison came from: the paths as given and the noise levels given explicitly
/// (channel -> sigma; the others were estimated from the data).
struct CompareInputs {
  std::string case_path, measured;
  std::map<std::string, double> given_noise;
  bool keep_outliers = false;  ///< --keep-outliers: no ExcludeOutliers before a dynamic diagnosis
};

/// A finished comparison, ready to be written and printed.
struct CompareReport {
  std::string json;  ///< report.json (formats.md section 5, plus where the model fails), with a final newline
  std::string text;  ///< the human summary (baseline error, where it fails, ranking, verdict, steps)
};

/// The report of a static comparison. @throws cdpm::Error (kBadInput) when the baseline error,
/// the error after the steps or a step's error is not finite.
CompareReport MakeStaticReport(const Case& c, const StaticTable& table, const StaticDiagnosis& d,
                               const CompareInputs& in);

/// The report of a time-series comparison. @throws cdpm::Error (kBadInput) as MakeStaticReport.
CompareReport MakeDynamicReport(const Case& c, const DynamicTable& table, const DynamicDiagnosis& d,
                                const CompareInputs& in);

/// modes.json of `cdpm_compare --modes` (format cdpm-modes/1) and its text (at most max_rows modes).
CompareReport MakeModesReport(const std::string& case_path, const ModalAnalysis& m, int max_rows = 1000);

}  // namespace cdpm

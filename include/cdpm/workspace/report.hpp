#pragma once
/// @file
/// cdpm_workspace's outputs (docs/tools.md "cdpm_workspace"): the per-pose CSV of every nominal
/// design (poses_<model>.csv), the per-design CSV (designs.csv), summary.json and the plain
/// summary on stdout. Every file appears complete or not at all (cdpm/io/atomic_file.hpp);
/// write errors throw cdpm::Error with category kIo.

#include <memory>
#include <string>

#include "cdpm/io/atomic_file.hpp"
#include "cdpm/model/case.hpp"
#include "cdpm/workspace/study.hpp"

namespace cdpm {

/// Streams per-pose results to DIR/poses_<model>.csv. Columns: index, x, y, z, (alpha, beta,
/// gamma for a rigid body), radius, status (PoseStatus value), feasible, T1..Tn (attachment
/// tensions, N), tension_min, tension_max, tension_peak, eta, stiffness, iterations,
/// pass_min_tension, pass_tension_ratio, pass_max_tension, pass_stiffness, pass. Numbers with
/// 10 significant digits; an empty cell is an undefined value (NaN), inf an infinite eta.
class PoseCsvWriter : public PoseSink {
 public:
  explicit PoseCsvWriter(std::string dir) : dir_(std::move(dir)) {}
  ~PoseCsvWriter() override;
  PoseCsvWriter(const PoseCsvWriter&) = delete;
  PoseCsvWriter& operator=(const PoseCsvWriter&) = delete;

  /// @throws cdpm::Error when the file cannot be created or written.
  void BeginDesign(const Case& c, const Design& d, int design_index) override;
  void Write(const PoseResult* results, long count) override;
  void EndDesign() override;

  /// Path of the per-pose CSV of a model.
  static std::string PathFor(const std::string& dir, WorkspaceModel m);

 private:
  std::string dir_, path_;
  std::unique_ptr<AtomicFileWriter> file_;  // DIR/poses_<model>.csv.tmp until EndDesign
  int n_ = 0;
  bool rigid_ = false;
};

/// DIR/designs.csv: design, model, nominal, the sweep parameters, samples, feasible_fraction,
/// criteria_fraction, max_eta, max_tension, min_tension, min_stiffness, criteria_radius,
/// the status counts and the per-criterion pass fractions.
void WriteDesignsCsv(const std::string& path, const StudyResult& r);

/// summary.json: the first model's nominal design at the top level (samples,
/// feasible_fraction, criteria_fraction, max_eta, max_tension, ...), `models` (each model's
/// nominal design), `designs` (all), and the settings. `region_radius` is MaxHorizontalRadius.
void WriteSummaryJson(const std::string& path, const Case& c, const StudyResult& r, const StudyOptions& opt);

/// The plain summary printed on stdout.
std::string FormatSummary(const Case& c, const StudyResult& r, const StudyOptions& opt);

// WriteFileAtomically (the writer of every file above) is in cdpm/io/atomic_file.hpp.

}  // namespace cdpm

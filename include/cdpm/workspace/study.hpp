#pragma once
/// @file
/// Running a workspace study: every design of a StudyPlan over the same samples, on all
/// threads of this process and over the ranks of a Communicator (MPI in cdpm_workspace).
///
/// Determinism: sample i depends only on (seed, i) and is evaluated by a pure function of the
/// pose, the per-pose results are gathered in index order, and the per-design aggregates are
/// counts and extrema (exactly mergeable in any order; ties broken by the smaller index). So
/// the results are bit-identical for any number of threads, ranks and block sizes.

#include <cstdint>
#include <functional>
#include <limits>
#include <vector>

#include "cdpm/model/case.hpp"
#include "cdpm/workspace/design.hpp"
#include "cdpm/workspace/pose_evaluator.hpp"
#include "cdpm/workspace/sampler.hpp"

namespace cdpm {

/// Aggregates of one design over its samples. Fractions are of `samples`.
struct DesignStats {
  std::int64_t samples = 0;
  std::int64_t status_count[kNumPoseStatus] = {};  ///< per PoseStatus
  std::int64_t feasible = 0;                       ///< some distribution with every tension > min_tension
  std::int64_t criteria = 0;                       ///< every criterion met
  std::int64_t passed[4] = {};  ///< per criterion: min_tension, ratio, max_tension, stiffness
  double max_eta = -std::numeric_limits<double>::infinity();  ///< over poses with every tension > 0
  std::int64_t max_eta_index = -1;
  double max_tension = -std::numeric_limits<double>::infinity();   ///< N, peak, over solved poses
  double min_tension = std::numeric_limits<double>::infinity();    ///< N, attachment, over solved poses
  double min_stiffness = std::numeric_limits<double>::infinity();  ///< N/m, over ok poses
  std::int64_t min_stiffness_index = -1;
  /// m: the smallest horizontal radius of a sample failing the criteria (+inf: none fails), so
  /// every sample closer to the region's axis meets them.
  double criteria_radius = std::numeric_limits<double>::infinity();
  std::int64_t first_failure = -1;  ///< smallest index with PoseStatus::kSolverFailure

  void Add(const PoseResult& r);
  void Merge(const DesignStats& o);
  std::int64_t solver_failures() const { return status_count[static_cast<int>(PoseStatus::kSolverFailure)]; }
  double feasible_fraction() const {
    return samples ? static_cast<double>(feasible) / static_cast<double>(samples) : 0.0;
  }
  double criteria_fraction() const {
    return samples ? static_cast<double>(criteria) / static_cast<double>(samples) : 0.0;
  }
};

/// Processes and their ranks. The default is one process; cdpm_workspace wraps MPI.
class Communicator {
 public:
  virtual ~Communicator() = default;
  virtual int rank() const { return 0; }
  virtual int size() const { return 1; }
  /// Every rank's bytes, concatenated in rank order, on rank 0 (`out` is left empty elsewhere).
  virtual void Gather(const void* data, std::size_t bytes, std::vector<char>& out);
};

/// Receives the per-pose results of the nominal designs, in index order, on rank 0.
class PoseSink {
 public:
  virtual ~PoseSink() = default;
  virtual void BeginDesign(const Case& c, const Design& d, int design_index) = 0;
  virtual void Write(const PoseResult* results, long count) = 0;
  virtual void EndDesign() = 0;
};

struct StudyOptions {
  long samples = 10000;  ///< requested (grid sampling rounds up)
  std::uint64_t seed = 1;
  SamplingMethod sampling = SamplingMethod::kRandom;
  int threads = 1;
  long block = 1 << 16;   ///< samples per gather step (memory: block x sizeof(PoseResult))
  bool stiffness = true;  ///< compute the stiffness when no criterion needs it
  /// Gather the nominal designs' per-pose results on rank 0 (for its PoseSink). Every rank
  /// must pass the same value: it decides which collective steps run.
  bool poses = true;
};

struct DesignOutcome {
  Design design;
  DesignStats stats;
};

struct StudyResult {
  StudyPlan plan;
  long samples = 0;                    ///< per design
  std::vector<DesignOutcome> designs;  ///< complete on rank 0
  std::int64_t solver_failures() const;
};

/// Evaluates samples [begin, end) on `threads` threads into out[0 .. end - begin) (index, q
/// and radius filled in). Chunks of samples are handed out dynamically; each result depends
/// only on its index.
void EvaluateSamples(const PoseEvaluator& ev, const PoseSampler& sampler, const WorkspaceRegion& region,
                     long begin, long end, int threads, PoseResult* out);

/// Runs every design of `plan`. `sink` (rank 0, may be null) gets the nominal designs' poses
/// when opt.poses;
/// `progress` (rank 0, may be empty) the fraction done after every block.
/// @throws cdpm::Error for a design that makes an invalid case.
StudyResult RunStudy(const Case& c, const StudyPlan& plan, const StudyOptions& opt, Communicator& comm,
                     PoseSink* sink = nullptr, const std::function<void(double)>& progress = {});

}  // namespace cdpm

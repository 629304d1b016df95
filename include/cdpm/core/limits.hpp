#pragma once
/// @file
/// The limits on every size and setting a user controls (docs/limits.md gives each with its
/// reason). The readers and the apps check them before anything is allocated and name the key or
/// option, the limit and what was found; a limit is a promise that a run inside it does not run
/// out of memory or time for a reason the user could not see coming.

#include <cstddef>

namespace cdpm::limits {

// ---------------------------------------------------------------- the model

/// Nodes per cable, both ends included (discretization.nodes, cables[j].nodes, --nodes).
inline constexpr int kMinNodes = 3;
/// At most this many per cable: the states of one cable are 6 per node, and the implicit
/// integrators' sparse Jacobian with its KLU factors costs ~2 kB per node (docs/limits.md).
inline constexpr int kMaxNodesPerCable = 100000;
/// The sum over all cables: ~2 kB per node, so the integrator's memory stays below ~0.5 GB.
inline constexpr long long kMaxTotalNodes = 200000;
/// drive.pose_path: the time from the first waypoint to the last. The path is turned into a
/// length table with an inverse statics every 0.02 s: 1e6 of them (48 MB for 6 cables, about
/// ten minutes) at the limit.
inline constexpr double kMaxPosePathSeconds = 20000.0;
/// Cables in a case (cables:): dense n x n blocks of the statics and per-cable loops.
inline constexpr int kMaxCables = 1000;

// ---------------------------------------------------------------- integration

/// simulation.rtol and --rtol: below 1e-14 the integrators cannot meet it in double precision
/// (they fail or crawl); above 1e-2 the answer is not a solution (rtol 1 gives cable tensions of
/// 25-159 N on a mass at rest whose truth is 98.5-100.6 N).
inline constexpr double kMinRtol = 1e-14;
inline constexpr double kMaxRtol = 1e-2;
/// simulation.atol (m, m/s and N in the state): the same reasoning, in absolute terms.
inline constexpr double kMinAtol = 1e-16;
inline constexpr double kMaxAtol = 1e-3;

// ---------------------------------------------------------------- workspace studies

/// workspace.samples and --samples: ~200 bytes per pose in poses_*.csv (20 GB at the limit) and
/// a day of CPU time at ~1 ms per catenary pose.
inline constexpr long kMaxWorkspaceSamples = 100000000;
/// Designs of a sweep: the product of the axes' lengths (workspace.sweep, --sweep), one line of
/// designs.csv and one run of every sample each.
inline constexpr long kMaxDesigns = 10000;
/// samples x designs x cable models: the number of pose evaluations of one study.
inline constexpr double kMaxPoseEvaluations = 1e10;
/// Threads of one process (--threads).
inline constexpr int kMaxThreads = 4096;
/// Effects added by cdpm_compare --stepwise (--max-steps): each step is a ranking, a run of every
/// candidate and a joint refit of everything added (a few hundred runs).
inline constexpr int kMaxDiagnosisSteps = 20;

// ---------------------------------------------------------------- files

/// A case file: hand-written YAML is a few kB; yaml-cpp takes ~100 bytes of memory per byte of
/// a deeply listy file, so 4 MiB keeps the parse below ~0.5 GB.
inline constexpr std::size_t kMaxCaseFileBytes = std::size_t{4} << 20;
/// A CSV file (length tables, measurements): the text, a view per line and 8 bytes per cell
/// stay below ~0.7 GB at these limits.
inline constexpr std::size_t kMaxCsvFileBytes = std::size_t{256} << 20;
inline constexpr long kMaxCsvRows = 2000000;
inline constexpr long kMaxCsvColumns = 10000;
inline constexpr long kMaxCsvCells = 50000000;

// ---------------------------------------------------------------- comparisons

/// Model output samples of one dynamic comparison run: (last measured time) / (output step). A
/// table whose times are 1e-9 s apart otherwise asks for millions of integrator stops.
inline constexpr long kMaxCompareOutputSamples = 1000000;
/// Samples of a measured time series: the diagnosis' residual spectrum is a direct DFT,
/// K^2 / 2 complex products per channel (~15 s per channel at the limit).
inline constexpr long kMaxDynamicTableSamples = 100000;
/// Rows of a static measurement table: every model evaluation of the diagnosis solves the
/// statics of every row (measured: 2.8 s for 200 rows of data/compare/point4.yaml with its 7
/// candidates, so 2-3 minutes at the limit).
inline constexpr long kMaxStaticTableRows = 10000;
/// cdpm_compare: the largest share of a time-series channel's cells that may be outliers.
inline constexpr double kMaxOutlierFraction = 0.01;

}  // namespace cdpm::limits

#pragma once
/// @file
/// Model versus a measured time series (formats.md section 4: `t` first, then any of x, y, z,
/// alpha, beta, gamma, T1..Tn, P1..Pn; empty cells are missing samples): run the case (its
/// drive and initial state), read the model's sensors at the measurement times, and find where
/// the model fails and which effect or parameter error explains it (compare/diagnosis.hpp).
///
/// error = RMS over all measured cells of (measured - model) / sigma_channel (1.0 = noise).
/// sigma per channel comes from the caller or is estimated from the data as
/// 1.4826 median(|third differences|) / sqrt(20): third differences of white noise have
/// variance 20 sigma^2, while a smooth signal sampled at dt contributes (omega dt)^3 of its
/// amplitude (2e-3 for a 2 Hz vibration at 100 Hz), and the median keeps isolated jumps (a
/// drive that starts abruptly, a snapping cable) from inflating it.
///
/// The commanded lengths are frozen before anything is fitted (a pose-path drive is sampled into
/// a length table, lengths at t = 0 that the case leaves to inverse statics are written in), so
/// a parameter candidate changes the physics, not what the winches did.

#include <functional>
#include <map>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "cdpm/compare/diagnosis.hpp"
#include "cdpm/dynamics/modal.hpp"
#include "cdpm/dynamics/simulation.hpp"
#include "cdpm/io/csv.hpp"
#include "cdpm/model/case.hpp"

namespace cdpm {

struct DynamicTable {
  std::string path;
  Eigen::VectorXd t;                  ///< s, strictly increasing
  std::vector<std::string> channels;  ///< measured columns, in file order
  Eigen::MatrixXd values;             ///< samples x channels; NaN = missing
};

/// Reads a measured time series. Columns of cdpm_dyn's own trajectory output that are not
/// measurements (x_static.., vib_trans, vib_rot, L1..Ln, slack_elements) are ignored, so a
/// simulated run can be fed back. @throws cdpm::Error naming the file, line and column.
/// Bounded by limits::kMaxDynamicTableSamples rows and limits::kMaxCompareOutputSamples model
/// outputs (last time / median spacing).
DynamicTable ReadDynamicTable(const std::string& path, const Case& c);
/// The same from a table already read (the messages name csv.path).
DynamicTable DynamicTableFromCsv(const CsvTable& csv, const Case& c);

/// A measured cell left out of the comparison as an outlier.
struct OutlierCell {
  int line = 0;         ///< line of the measurement file (header = 1)
  std::string channel;  ///< its column
  double value = 0.0;   ///< as measured
  double score = 0.0;   ///< |value - prediction from its neighbours| / (that difference's noise)
};

/// Finds isolated bad samples and removes them from `t` (sets them to NaN = missing), largest
/// first. A cell's score is its distance from the cubic through its four nearest finite
/// neighbours in time (two each side where they exist, else one-sided; the times are used, so
/// gaps and jitter are fine) over that distance's spread for white noise of level sigma:
/// sqrt(70 / 36) sigma for the centred stencil on uniform times. sigma is the channel's robust
/// noise level (DynamicNoise: a median of third differences, which a few bad cells cannot move).
/// A cell scoring above `threshold` is removed; since it also raises its neighbours' scores, the
/// one of the five around it whose removal leaves the smallest score nearby is blamed. A smooth
/// signal passes: the centred cubic's own error is h^4 |d4x/dt4| / 6, 1.7 N for a 172 N tension
/// at 7.8 Hz sampled at 100 Hz, against the 42 N that 3 N of noise allows at the default 10.
/// More than limits::kMaxOutlierFraction of a channel's cells is not a few bad samples but a
/// channel unlike the model's kind of signal: @throws cdpm::Error naming the column.
std::vector<OutlierCell> ExcludeOutliers(DynamicTable& t, const Eigen::VectorXd& sigma,
                                         double threshold = 10.0);

/// The case with its commanded lengths frozen (see above). @throws cdpm::Error as Simulate.
Case FreezeCommandedLengths(const Case& c);

/// Simulation settings for a comparison: the case's integrator and tolerances, t_end the last
/// measured time, output step the case's or the measurement's (the smaller), no static reference.
SimulationSettings CompareSimulationSettings(const Case& c, const DynamicTable& t);

struct DynamicPrediction {
  bool ok = false;
  std::string message;
  Eigen::MatrixXd values;  ///< samples x channels, what the model's sensors read
  Trajectory trajectory;
};
/// Runs the case and reads its sensors (sensor_gain, sensor_bias, sensor_latency) at the measurement times.
/// Solver failures come back as !ok with the message, never as values.
DynamicPrediction PredictDynamic(const Case& c, const DynamicTable& t, const SimulationSettings& s);

/// sigma per channel: given ones, else the third-difference estimate above.
Eigen::VectorXd DynamicNoise(const DynamicTable& t, const std::map<std::string, double>& given);

/// The dynamic candidates: RegistryCandidates (compare/diagnosis.hpp) for a time series, i.e.
/// every effect of the registry fitted by time series (docs/effects.md: cable_damping,
/// aero_drag, external_wrench, body_damping per body axis, extra_length, pulley,
/// transport_terms, length_offset per cable, sensor_bias per measured column, sensor_gain per
/// tension column, sensor_latency) and the corrections EA, rho, mass,
/// pose_offset_z, inertia (rigid body), initial_offset x/y/z; ranges from the case and the
/// record (cdpm/model/effect_registry.cpp), finite-difference steps 1e-3 of each range.
std::vector<Candidate> DynamicCandidates(const Case& c, const DynamicTable& t);

/// Error over a time window (cells whose time falls in it).
struct WindowError {
  /// "forced" (the drive moves some cable: its length changes over 0.05 s by more than 1 % of
  /// the largest such change and more than the length table's noise and resolution) or "free"
  /// (a record at constant lengths is one free window)
  std::string name;
  double t0 = 0.0, t1 = 0.0, seconds = 0.0;
  int cells = 0;
  double error = NAN;
};
/// Share of the whitened residual in a frequency band (Parseval: the bands' error^2 sum to the
/// baseline error^2 up to the missing cells).
struct BandError {
  double f_lo = 0.0, f_hi = 0.0;  ///< Hz
  double error = 0.0;             ///< sqrt(band power / N)
  double fraction = 0.0;          ///< of the residual power
};
struct SpectralPeak {
  double frequency = 0.0;     ///< Hz
  double fraction = 0.0;      ///< of the residual power, in the peak's bin +-1
  double nearest_mode = NAN;  ///< Hz, the nearest body mode of the model
  double ratio = NAN;         ///< frequency / nearest_mode
};
struct ChannelDiagnostics {
  std::string channel;
  double rms = 0.0, nrms = 0.0, sigma = 0.0;
  bool sigma_given = false;
  double forced_nrms = NAN, free_nrms = NAN;
  double lag1 = 0.0;       ///< lag-1 autocorrelation of the residual (0 +- 1/sqrt(K) if white)
  double ljung_box = 0.0;  ///< Q over 10 lags; white: chi^2(10), 95 % point 18.3
  bool white = true;
  double xcorr = 0.0;       ///< largest |normalised cross-correlation| with an input
  std::string xcorr_input;  ///< dL1/dt.. or vx, vy, vz (model velocity)
  double xcorr_lag = 0.0;   ///< s, residual lagging the input when positive
};

/// How much the model itself moves when it is refined: the baseline against a run with about
/// twice the nodes per cable (2 n - 1: every element halved; the quasi_static scheme has no
/// nodes to refine) and rtol and atol / 10, in noise units over the measured cells. Its whitened
/// difference competes in the diagnosis as the pseudo-candidate "discretisation" (see
/// DiagnosisOptions::numerical_signature): a misfit that refinement alone explains names no effect.
struct ChannelNumerics {
  std::string channel;
  double rms = 0.0;  ///< RMS of (refined - baseline) / sigma over the channel's measured cells
  double max = 0.0;  ///< largest |refined - baseline| / sigma
};
struct NumericsEstimate {
  bool ok = false;  ///< false: not estimated (message says why)
  std::string message;
  int nodes = 0, refined_nodes = 0;  ///< largest nodes per cable, baseline and refined
  double rtol = 0.0, refined_rtol = 0.0;
  std::vector<ChannelNumerics> channels;
  double rms = 0.0;    ///< over every measured cell
  double worst = 0.0;  ///< the largest channel rms
  std::string worst_channel;
  /// Nodes per cable at which the baseline's own error would be about 0.2 noise units RMS in
  /// the worst channel (second-order convergence: the baseline's error is ~4/3 of the change);
  /// the baseline's nodes when it is there already; 0 for the quasi_static scheme.
  int suggested_nodes = 0;
  /// DynamicDiagnosisOptions::auto_nodes: the case's nodes per cable before the diagnosis refined
  /// it (0: not refined; `nodes` is then the case's own), and why refining stopped where it did.
  int auto_from = 0;
  std::string auto_stop;
  Eigen::VectorXd signature;  ///< (refined - baseline) / sigma over the measured cells, sample-major
  double seconds = 0.0;
};

struct DynamicDiagnosisOptions {
  std::vector<std::string> candidates;  ///< empty = all
  bool stepwise = false;
  int max_steps = 5;     ///< stepwise: most effects added (each step costs a ranking's model runs)
  bool numerics = true;  ///< estimate the model's own numerical error first (NumericsEstimate)
  bool modes = true;     ///< modal analysis at the initial pose
  int threads = 1;       ///< model runs in parallel (0: all cores)
  /// Structural candidates (EffectSpec::structural) refitted globally on a grid of this many
  /// intervals, whatever their score (DiagnosisOptions::global_grid); 0: local refits only.
  int global_grid = 6;
  /// Above 0: before ranking, refine the case to the estimate's suggested_nodes (its own error
  /// about 0.2 noise units in the worst channel) and estimate again, up to this many nodes per
  /// cable (and half the node limit, so that the estimate's own refinement still fits), at most
  /// three times, and only while one model run is predicted (cost ~ nodes^2) to take at most
  /// auto_nodes_seconds. The diagnosis then runs at the refined resolution.
  int auto_nodes = 0;
  double auto_nodes_seconds = 30.0;
  /// Screen the candidates whose effect the quasi_static scheme models (EffectSpec::quasi_static)
  /// on that scheme, ~15x cheaper per run, where a check on the record finds its signatures the
  /// case's own, and refit the best with the case's scheme (DiagnosisOptions::surrogate); false:
  /// every run on the case's scheme.
  bool quasi_static_screening = true;
  std::function<void(const std::string&)> progress;
};

/// What dominates the misfit, for records no candidate brings near the noise (a real rig, whose
/// noise estimate is far below any model's attainable accuracy): each channel's share of the
/// baseline chi^2, the forced and free phases' shares and the band with the largest share. When
/// far_above_noise, the report ranks the candidates by the share they explain
/// (explained_fraction) instead of by their significance against the noise.
struct Dominance {
  bool far_above_noise = false;  ///< the best fit (any candidate, or the steps) leaves error > 3
  double best_error_after = NAN;
  std::vector<std::pair<std::string, double>> channels;  ///< share of chi^2, largest first
  double forced_fraction = 0.0, free_fraction = 0.0;
  BandError band;  ///< the band with the largest share (empty when the spectrum was not taken)
};

struct DynamicDiagnosis : Diagnosis {
  std::vector<std::string> channels;
  Eigen::VectorXd sigma;
  std::vector<ChannelDiagnostics> channel;
  Eigen::MatrixXd model, model_after;  ///< samples x channels, the model's readings before/after
  std::vector<WindowError> windows;
  std::vector<BandError> bands;
  std::vector<SpectralPeak> peaks;
  ModalAnalysis modes;
  Eigen::VectorXd evidence;           ///< per sample: cumulative chi^2 drop of the leader
  std::string evidence_of;            ///< the leader's name.parameter
  double seconds = 0.0;               ///< wall time of the diagnosis
  std::vector<OutlierCell> outliers;  ///< cells left out before the diagnosis (ExcludeOutliers)
  NumericsEstimate numerics;
  Dominance dominance;
};

/// The whole diagnosis. @throws cdpm::Error when the case as given cannot be run.
DynamicDiagnosis DiagnoseDynamic(const Case& c, const DynamicTable& t, const Eigen::VectorXd& sigma,
                                 const DynamicDiagnosisOptions& opt = {});

}  // namespace cdpm

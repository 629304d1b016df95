#pragma once
/// @file
/// A dynamic run of a case: initial state (static equilibrium of the discretised system, with
/// the optional pose offset and velocity), the drive's lengths, integration, and the outputs a
/// user looks at: pose and cable tensions over time, the static pose along the path and the
/// vibration about it.

#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "cdpm/dynamics/cable_system.hpp"
#include "cdpm/dynamics/integrator.hpp"
#include "cdpm/model/case.hpp"

namespace cdpm {

/// Largest number of output samples of a run (t_end / output_dt + 1, t_end included): each one
/// takes about 0.5 kB in memory and as much in trajectory.csv for a six-cable rigid body.
/// Checked before anything is allocated (a cdpm::Error naming simulation.output_dt).
constexpr long kMaxOutputSamples = 1'000'000;
/// Largest number of static-reference solves of a run (plus the one at t_end): a longer run
/// samples the reference more coarsely than static_reference_dt.
constexpr long kMaxReferenceSolves = 10'000;
/// The static reference is abandoned (and interpolated from the solves before) after this
/// many failed solves; each solve may use a tenth of SimulationSettings::equilibrium's budget.
constexpr int kMaxReferenceFailures = 10;

struct SimulationSettings {
  double t_end = 0.0;               ///< s (> 0)
  double output_dt = 0.01;          ///< s
  std::string integrator = "auto";  ///< auto | arkode_erk | cvode_bdf | arkode_dirk | rk4
  double rtol = 1e-6, atol = 1e-9;
  int max_order = 0;      ///< cvode_bdf: highest BDF order (0: the default of "auto", see .cpp)
  double rk4_step = 0.0;  ///< s, fixed step of rk4 (0: output_dt / 20)
  /// Implicit integrators: the coloured finite-difference Jacobian instead of the analytic one
  /// (CableSystem::EvalJacobian), as a fallback and a check.
  bool fd_jacobian = false;
  /// Expert tuning: called with the integrator options just before the run (e.g. the CVODE
  /// setup frequencies or the KLU ordering of IntegratorOptions); may be empty.
  std::function<void(IntegratorOptions&)> tune_integrator;
  DynamicOptions model;
  /// Caps and settings of the equilibrium solves (the t = 0 state and the static reference).
  EquilibriumOptions equilibrium;
  bool static_reference = true;      ///< compute the static pose along the path
  double static_reference_dt = 0.1;  ///< s, sampling of the static reference (interpolated)
  int profile_every = 0;             ///< > 0: keep every k-th output's node positions
  /// Called after each output sample with the time (progress display); may be empty.
  std::function<void(double t)> progress;
  /// Called during long work outside the integration (equilibrium retries and continuation,
  /// the static reference every few seconds) with a one-line description; may be empty.
  std::function<void(const std::string& what)> status;
};

/// Settings from the case's `simulation` section (t_end, output_dt, integrator, rtol, atol).
SimulationSettings SimulationSettingsFromCase(const Case& c);

struct Trajectory {
  std::vector<double> t;
  Eigen::MatrixXd pose;         ///< K x dof: x y z (alpha beta gamma), Euler angles unwrapped in time
  Eigen::MatrixXd static_pose;  ///< K x dof, the static equilibrium with the lengths at t
  Eigen::VectorXd vib_trans;    ///< K, |p - p_static| (m)
  Eigen::VectorXd vib_rot;      ///< K, rotation angle between R and R_static (rad)
  Eigen::MatrixXd T_anchor;     ///< K x n, N
  Eigen::MatrixXd T_attach;     ///< K x n, N (Du's p_j)
  Eigen::MatrixXd lengths;      ///< K x n, unstretched free lengths L_j(t) (m)
  std::vector<int> slack;       ///< K, slack elements at each output
  std::vector<double> profile_t;
  std::vector<std::vector<Eigen::Matrix3Xd>> profiles;  ///< [sample][cable] node positions
  int static_reference_failures =
      -1;  ///< grid times where no static equilibrium was found (-1: not computed)
  std::string static_reference_message;  ///< the last such failure
  IntegrationOutcome outcome;            ///< ok() false: the run failed at outcome.t_reached
  std::string integrator;                ///< the integrator actually used
  double wall_seconds = 0.0;             ///< integration only
  double cpu_seconds = 0.0;              ///< integration only, process CPU time (robust on a busy machine)
  int nodes = 0;                         ///< nodes of cable 1
  /// The t = 0 state given by initial_state (pose, pose_offset, velocity) as projected onto the
  /// cables (CableSystem::ConsistentState): how far it was moved. Unset without those keys.
  std::optional<ConsistentStateResult> initial_projection;
};

/// Runs the case. @throws cdpm::Error for bad input (settings, drive, more than
/// kMaxOutputSamples samples, lengths not admissible at t = 0). Solver trouble is not thrown:
/// it is in `outcome`, and the samples stop at t_reached; a t = 0 equilibrium the solver cannot
/// find is such a failure (t_reached 0, no samples, the cause in outcome.message).
Trajectory Simulate(const Case& c, const SimulationSettings& s);

/// Sets io.explicit_part and io.implicit_part to the model's IMEX split (CableSystem::RhsPart),
/// each evaluated in its own workspace; `sys` and the workspaces must outlive the integration.
void BindImexSplit(const CableSystem& sys, IntegratorOptions& io, CableSystem::Workspace& fe_ws,
                   CableSystem::Workspace& fi_ws);

/// Column names of the trajectory table (formats.md section 4 names first).
std::vector<std::string> TrajectoryColumns(const Case& c);
/// The table itself, one row per sample.
Eigen::MatrixXd TrajectoryTable(const Case& c, const Trajectory& tr);

}  // namespace cdpm

#pragma once
/// @file
/// What the sensors read from a simulated trajectory: the output-side effects of formats.md
/// section 2. `Simulate` returns the true state; these functions turn it into readings of the
/// measurement columns of section 4 (x, y, z, alpha, beta, gamma, T1..Tn, P1..Pn):
///  - sensor_latency: a reading at time t is the true value at t - seconds (before the first
///    sample, the first sample's value: the run starts at rest);
///  - sensor_gain: a factor per column (1 when not listed), applied before the bias;
///  - sensor_bias: a constant offset added per column.
/// Between samples the trajectory is interpolated by cubic Hermite splines with
/// finite-difference slopes (third-order accurate; linear interpolation would make a latency
/// smaller than the output step look like a kink).

#include <string>
#include <vector>

#include <Eigen/Core>

#include "cdpm/dynamics/simulation.hpp"
#include "cdpm/model/case.hpp"

namespace cdpm {

/// The cable number j of a column named `prefix` followed by j (T3, P12, L1), or 0 when `name` is
/// not such a column of a case with `num_cables` cables (no leading zero, 1 <= j <= num_cables; a
/// digit string of any length is safe).
int CableColumnIndex(const std::string& name, char prefix, int num_cables);

/// The true values of a measurement column at the trajectory's samples.
/// @throws cdpm::Error for a column that is not a measurement column of this case.
Eigen::VectorXd TrajectoryColumn(const Case& c, const Trajectory& tr, const std::string& column);

/// Cubic Hermite interpolation of samples (t_k, v_k) at time t (clamped to [t_0, t_last]).
double InterpolateHermite(const std::vector<double>& t, const Eigen::VectorXd& v, double at);

/// The readings of `columns` at times `t` with the case's sensor_latency, sensor_gain and sensor_bias
/// (rows = times, cols = columns). @throws cdpm::Error for an unknown column.
Eigen::MatrixXd SensorReadings(const Case& c, const Trajectory& tr, const Eigen::VectorXd& t,
                               const std::vector<std::string>& columns);

/// True when the case lists a sensor effect that changes a reading (a bias or latency not 0, a gain not 1).
bool HasSensorEffects(const Case& c);

}  // namespace cdpm

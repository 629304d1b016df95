#include "cdpm/dynamics/sensor.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>

#include "cdpm/core/error.hpp"

namespace cdpm {

int CableColumnIndex(const std::string& name, char prefix, int num_cables) {
  if (name.size() < 2 || name[0] != prefix || name[1] == '0') return 0;
  long j = 0;
  for (size_t i = 1; i < name.size(); ++i) {
    if (!std::isdigit(static_cast<unsigned char>(name[i]))) return 0;
    j = 10 * j + (name[i] - '0');
    if (j > num_cables) return 0;  // also keeps j far from overflow
  }
  return static_cast<int>(j);
}

Eigen::VectorXd TrajectoryColumn(const Case& c, const Trajectory& tr, const std::string& column) {
  static const char* kPose[6] = {"x", "y", "z", "alpha", "beta", "gamma"};
  for (int k = 0; k < c.dof(); ++k) {
    if (column == kPose[k]) return tr.pose.col(k);
  }
  if (const int j = CableColumnIndex(column, 'T', c.num_cables())) return tr.T_anchor.col(j - 1);
  if (const int j = CableColumnIndex(column, 'P', c.num_cables())) return tr.T_attach.col(j - 1);
  throw Error(c.path, 0, column,
              std::string("a measurement column (x, y, z") + (c.dof() == 6 ? ", alpha, beta, gamma" : "") +
                  ", T1..T" + std::to_string(c.num_cables()) + ", P1..P" + std::to_string(c.num_cables()) +
                  ")",
              "'" + column + "'");
}

double InterpolateHermite(const std::vector<double>& t, const Eigen::VectorXd& v, double at) {
  const size_t n = t.size();
  if (n == 0) return NAN;
  if (n == 1 || at <= t.front()) return v(0);
  if (at >= t.back()) return v(static_cast<Eigen::Index>(n - 1));
  const size_t k = static_cast<size_t>(std::upper_bound(t.begin(), t.end(), at) - t.begin()) - 1;
  auto slope = [&](size_t i) {
    if (i == 0) return (v(1) - v(0)) / (t[1] - t[0]);
    if (i == n - 1)
      return (v(static_cast<Eigen::Index>(n - 1)) - v(static_cast<Eigen::Index>(n - 2))) /
             (t[n - 1] - t[n - 2]);
    return (v(static_cast<Eigen::Index>(i + 1)) - v(static_cast<Eigen::Index>(i - 1))) /
           (t[i + 1] - t[i - 1]);
  };
  const double h = t[k + 1] - t[k], s = (at - t[k]) / h;
  const double h00 = (1 + 2 * s) * (1 - s) * (1 - s), h10 = s * (1 - s) * (1 - s), h01 = s * s * (3 - 2 * s),
               h11 = s * s * (s - 1);
  return h00 * v(static_cast<Eigen::Index>(k)) + h10 * h * slope(k) +
         h01 * v(static_cast<Eigen::Index>(k + 1)) + h11 * h * slope(k + 1);
}

Eigen::MatrixXd SensorReadings(const Case& c, const Trajectory& tr, const Eigen::VectorXd& t,
                               const std::vector<std::string>& columns) {
  const double latency = c.effects.sensor_latency.listed ? c.effects.sensor_latency.seconds : 0.0;
  Eigen::MatrixXd out(t.size(), static_cast<Eigen::Index>(columns.size()));
  for (size_t k = 0; k < columns.size(); ++k) {
    const Eigen::VectorXd v = TrajectoryColumn(c, tr, columns[k]);
    double bias = 0.0, gain = 1.0;
    for (const auto& [col, b] : c.effects.sensor_bias) {
      if (col == columns[k]) bias += b;
    }
    for (const auto& [col, g] : c.effects.sensor_gain) {
      if (col == columns[k]) gain = g;
    }
    for (Eigen::Index i = 0; i < t.size(); ++i)
      out(i, static_cast<Eigen::Index>(k)) = gain * InterpolateHermite(tr.t, v, t(i) - latency) + bias;
  }
  return out;
}

bool HasSensorEffects(const Case& c) {
  bool any = c.effects.sensor_latency.listed && c.effects.sensor_latency.seconds != 0.0;
  for (const auto& [col, b] : c.effects.sensor_bias) any = any || b != 0.0;
  for (const auto& [col, g] : c.effects.sensor_gain) any = any || g != 1.0;
  return any;
}

}  // namespace cdpm

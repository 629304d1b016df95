#pragma once
/// @file
/// The unstretched free lengths L_j(t) of the cables over a run, from the case's `drive`:
/// a length table (C1 cubic Hermite interpolation: no kinks to excite the cables), a pose path
/// turned into lengths by inverse statics, or an analytic sine; plus the `length_offset`
/// effect (homing error: true length = commanded + offset).

#include <limits>
#include <vector>

#include <Eigen/Core>

#include "cdpm/model/case.hpp"

namespace cdpm {

class LengthSchedule {
 public:
  /// Samples of L_j(t) at knots t_k (strictly increasing), interpolated by cubic Hermite
  /// splines with finite-difference slopes (C1); constant before the first and after the
  /// last knot. A single knot means constant lengths.
  LengthSchedule(Eigen::VectorXd t, Eigen::MatrixXd L);

  /// Adds L_j += amplitude sin(2 pi f t + phase) on top of the knots.
  void AddSine(const SineDrive& s);
  /// Adds a constant offset to cable j (length_offset effect).
  void AddOffset(int j, double offset);

  int num_cables() const { return static_cast<int>(L_.cols()); }
  /// L(t), dL/dt, d2L/dt2 into preallocated vectors (size num_cables()); no allocation.
  void Eval(double t, Eigen::Ref<Eigen::VectorXd> L, Eigen::Ref<Eigen::VectorXd> Ld,
            Eigen::Ref<Eigen::VectorXd> Ldd) const;
  Eigen::VectorXd At(double t) const;
  double t_first() const { return t_(0); }
  int num_knots() const { return static_cast<int>(t_.size()); }
  double t_last() const { return t_(t_.size() - 1); }

 private:
  Eigen::VectorXd t_;
  Eigen::MatrixXd L_, slope_;
  std::vector<SineDrive> sines_;
  Eigen::VectorXd offset_;
};

/// Sampling step of a pose path (s).
constexpr double kPathSampling = 0.02;
/// Largest number of pose-path samples (inverse statics solves) of one schedule.
constexpr long kMaxPathSamples = 1'000'000;

/// The schedule a case asks for. `L0` are the lengths at t = 0 when the drive does not give
/// them (no drive, sine); a pose path is sampled every `path_dt` seconds through inverse
/// statics with its `statics` cable model, up to `t_end` (the end of the run: the samples past
/// it are not computed, except the two the interpolation there needs; the lengths are held
/// after the last sample). @throws cdpm::Error if inverse statics fails on the path (naming the
/// time and the message) or the path needs more than kMaxPathSamples samples up to t_end.
LengthSchedule MakeLengthSchedule(const Case& c, const Eigen::VectorXd& L0, double path_dt = kPathSampling,
                                  double t_end = std::numeric_limits<double>::infinity());

/// The unstretched lengths at the case pose by inverse statics with the given model (used
/// when `cables[j].length` is not given). @throws cdpm::Error when infeasible.
Eigen::VectorXd InitialLengths(const Case& c, CableModel model);

}  // namespace cdpm

#pragma once
/// @file
/// A fast test that every coefficient of a vector or matrix is finite: the right-hand side and
/// the integrators check every state and derivative, several times per step.

#include <cmath>

#include <Eigen/Core>

namespace cdpm {

/// Same answer as Eigen's allFinite(), as one vectorised reduction: x * 0 is 0 for a finite x
/// and NaN for an infinite or NaN one, and a sum of zeros cannot overflow. (Eigen's allFinite
/// compares coefficient by coefficient; measured gain: docs/benchmarks.md, "Code history".)
template <class Derived>
bool AllFinite(const Eigen::DenseBase<Derived>& v) {
  return std::isfinite((v.derived().array() * 0.0).sum());
}

}  // namespace cdpm

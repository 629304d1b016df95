#pragma once
// Test helper: the state of an equilibrium result, with its status and message as out-values
// (the form most tests here check it in).
#include <string>

#include <Eigen/Core>

#include "cdpm/dynamics/cable_system.hpp"

namespace cdpm::test {

inline Eigen::VectorXd SolvedState(const EquilibriumResult& r, bool* ok, std::string* message) {
  *ok = r.ok();
  *message = r.message;
  return r.y;
}

}  // namespace cdpm::test

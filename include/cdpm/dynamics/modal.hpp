#pragma once
/// @file
/// Modal analysis of the coupled cable-plus-end-effector system linearised at a static pose:
/// natural frequencies, damping ratios and mode shapes.
///
/// The discretised system (cdpm/dynamics/cable_system.hpp) is put in its static equilibrium
/// with the lengths at time t (nodes and body solved together), and its first-order right-hand
/// side is linearised there by central differences, A = df/dy (dense: the state is a few
/// hundred entries for the seed cases). Each complex pair lambda, conj(lambda) of A is a mode:
/// natural frequency |lambda| / (2 pi), damped frequency |Im lambda| / (2 pi), damping ratio
/// -Re lambda / |lambda| (cable damping and drag enter through A). The body shape is the
/// eigenvector's body part (translation in m, rotation vector in rad, world axes), rotated to
/// be real at its largest entry and scaled to unit largest entry; `body_fraction` is the body's
/// share of the mode's kinetic energy (body mass and inertia against the cable nodes' masses).

#include <string>
#include <vector>

#include <Eigen/Core>

#include "cdpm/dynamics/cable_system.hpp"
#include "cdpm/model/case.hpp"

namespace cdpm {

struct Mode {
  double frequency = 0.0;          ///< Hz, damped (|Im lambda| / 2 pi)
  double natural_frequency = 0.0;  ///< Hz, |lambda| / 2 pi
  double damping_ratio = 0.0;      ///< -Re lambda / |lambda|
  double body_fraction = 0.0;      ///< 0..1, the end-effector's share of the kinetic energy
  Eigen::VectorXd body_shape;      ///< dof entries: dx dy dz (m) [, rotation vector (rad)]
};

struct ModalAnalysis {
  bool ok = false;
  std::string message;   ///< why not, when !ok
  double t = 0.0;        ///< lengths at this time of the drive
  Eigen::VectorXd pose;  ///< the static pose (x y z [alpha beta gamma])
  int states = 0;
  std::vector<Mode> modes;  ///< increasing frequency
};

/// Modes of the case linearised at its static equilibrium with the drive's lengths at time t.
/// `max_modes` > 0 keeps the lowest that many. @throws cdpm::Error for bad input (as Simulate).
ModalAnalysis CalcModes(const Case& c, double t = 0.0, const DynamicOptions& opt = {}, int max_modes = 0);

/// The modes in which the end-effector takes part (body_fraction >= min_fraction).
std::vector<Mode> BodyModes(const ModalAnalysis& m, double min_fraction = 0.05);

}  // namespace cdpm

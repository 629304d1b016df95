#pragma once
// Shared pieces of the cable models (not public API).
#include "cdpm/cables/cable_span.hpp"

namespace cdpm::internal {

struct CatenaryPoint {
  double x = 0.0;      // horizontal distance from A along e_h, m
  double z = 0.0;      // vertical rise from A, m
  double x_cat = 0.0;  // inextensible part of x
};

/// Position at unstretched arc length s of an elastic catenary with (H, V_A) at A.
CatenaryPoint CatenaryPointAt(double H, double V_A, double w, double EA, double s);
/// The same with V_B = V_A + w s and the end tensions T_A, T_B already known.
CatenaryPoint CatenaryPointAt(double H, double V_A, double VB, double TA, double TB, double w, double EA,
                              double s);

/// Validates the span and fills chord, X, Z, e_h; status kInvalidInput on bad input.
CableSolution PrepareSpan(const CableSpan& sp);

/// Straight elastic massless cable with the extra-length series compliance (closed form).
CableSolution SolveStraightElastic(const CableSpan& sp, CableSolution prepared);

}  // namespace cdpm::internal

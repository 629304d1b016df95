#pragma once
/// @file
/// Static models of one cable span between a fixed anchor A and a moving attachment B:
/// straight (massless; rigid or elastic), parabolic sag (Yao et al. Eqs. 1-8) and the
/// elastic catenary (Irvine). All share one problem and one result type so callers can
/// switch the model (and the comparison issue can vary the weight continuously).

#include <cmath>

#include <Eigen/Core>

#include "cdpm/model/case.hpp"

namespace cdpm {

/// One cable span. The cable hangs in the vertical plane through A and B; "vertical" is
/// the direction opposite gravity (`up`).
struct CableSpan {
  Eigen::Vector3d p_A = Eigen::Vector3d::Zero();  ///< m, anchor (fixed end), world
  Eigen::Vector3d p_B = Eigen::Vector3d::Zero();  ///< m, attachment (moving end), world
  double L = 0.0;                                 ///< m, unstretched free length (as commanded)
  double EA = 0.0;                                ///< N, axial stiffness (> 0)
  double w = 0.0;  ///< N/m, weight per unstretched length carried by the model (>= 0)
  Eigen::Vector3d up = Eigen::Vector3d::UnitZ();  ///< unit vector opposite gravity
  /// m, series compliance behind the anchor (extra_length effect): the free span's
  /// unstretched length is L + extra_length * T_A / EA.
  double extra_length = 0.0;
};

enum class CableStatus {
  kOk,             ///< converged, taut or hanging
  kSlack,          ///< straight/massless model with chord <= length: zero force
  kNoConvergence,  ///< the iteration did not meet its tolerance in its iteration budget
  kInvalidInput,   ///< non-finite or non-physical input (L <= 0, EA <= 0, w < 0, A == B)
  kOutOfRange,     ///< the model is not valid here (e.g. parabolic sag of a near-vertical span)
};
const char* ToString(CableStatus s);

/// Result of a static cable solve. Forces are those the cable exerts on its ends.
struct CableSolution {
  CableStatus status = CableStatus::kInvalidInput;
  Eigen::Vector3d f_A =
      Eigen::Vector3d::Zero();  ///< N, force on the anchor (points along the cable, toward B)
  Eigen::Vector3d f_B = Eigen::Vector3d::Zero();  ///< N, force on the attachment (points toward A)
  double tension_A = 0.0;                         ///< N, |f_A|
  double tension_B = 0.0;                         ///< N, |f_B|
  double H = 0.0;                 ///< N, horizontal tension component (constant along the span)
  double V_A = 0.0;               ///< N, vertical component of the tension at A (up positive, pointing A->B)
  double V_B = 0.0;               ///< N, same at B; V_B - V_A = w L_free
  double X = 0.0;                 ///< m, horizontal span
  double Z = 0.0;                 ///< m, vertical rise from A to B (up positive)
  double chord = 0.0;             ///< m, |p_B - p_A|
  double L_free = 0.0;            ///< m, unstretched free length used (L plus the extra-length feed)
  double stretched_length = 0.0;  ///< m, arc length of the deformed cable
  double sag = 0.0;               ///< m, largest vertical distance of the cable below its chord
  Eigen::Vector3d e_h = Eigen::Vector3d::UnitX();  ///< horizontal unit vector from A toward B
  /// N/m, tangent stiffness of the moving end: K_B = -d f_B / d p_B (symmetric; positive
  /// definite for a taut cable), all other inputs fixed.
  Eigen::Matrix3d K_B = Eigen::Matrix3d::Zero();
  /// d f_B / d L: sensitivity of the end force to the commanded unstretched length (N/m).
  Eigen::Vector3d df_B_dL = Eigen::Vector3d::Zero();
  int iterations = 0;

  bool ok() const { return status == CableStatus::kOk || status == CableStatus::kSlack; }
};

/// Optional warm start for the catenary: (H, V_A) of a nearby solution.
struct CatenaryGuess {
  double H = 0.0;
  double V_A = 0.0;
  bool valid = false;
};

/// Elastic catenary (Irvine 1981): solves for (H, V_A) by a safeguarded Newton iteration
/// with an analytic Jacobian and backtracking; at most 100 iterations, relative tolerance
/// 1e-12 on the span. w = 0 gives the straight elastic cable exactly (slack when the chord
/// does not exceed the free length). Never returns an unconverged answer as kOk.
CableSolution SolveCatenary(const CableSpan& span, const CatenaryGuess& guess = {});

/// Straight massless cable. Elastic: T = EA (chord - L_free) / L_free (zero when slack).
/// Rigid (`rigid` = true): no tension from geometry (tension comes from the wrench
/// balance); the result carries the direction, chord and L = chord, force zero.
CableSolution SolveStraight(const CableSpan& span, bool rigid = false);

/// Straight elastic massless cable between the span's ends carrying tension `T` (N, > 0): the
/// inverse of SolveStraight for the length, exact up to the rigid limit. `span.L` is ignored;
/// the commanded length that gives T is StraightLengthAtTension (L_free minus the extra-length
/// feed). kInvalidInput for T <= 0 or non-finite, kOutOfRange when that length would be <= 0.
/// Use it when the tension is known (inverse statics of straight cables): recomputing T from a
/// length loses every digit once T / EA is near the rounding level (EA >~ 1e17 N for 30 N).
CableSolution SolveStraightAtTension(const CableSpan& span, double T);

/// m, commanded unstretched length of a straight elastic cable of chord `chord` (m) at tension
/// T (N): chord EA / (EA + T) - extra_length T / EA, as chord / (1 + T / EA) where chord EA
/// would overflow (EA near the top of the double range). Nothing cancels for any EA.
inline double StraightLengthAtTension(double chord, double T, double EA, double extra_length = 0.0) {
  const double cEA = chord * EA;
  const double L_f = std::isfinite(cEA) ? cEA / (EA + T) : chord / (1.0 + T / EA);
  return L_f - extra_length * T / EA;
}

/// Parabolic sag (Yao et al. Eqs. 1-8): the cable length from the binomial expansion Eq. 6,
/// the tension from Eqs. 4, 7 and 8, with elastic stretch L_free (1 + T_mean / EA).
/// Valid for moderately inclined, small-sag spans: kOutOfRange when |Z| >= X.
CableSolution SolveParabolic(const CableSpan& span);

/// Dispatches on the model (kStraight = elastic straight).
CableSolution SolveCable(CableModel model, const CableSpan& span, const CatenaryGuess& guess = {});

/// Points along the solved cable at n equal steps of unstretched arc length from A (k = 0)
/// to B (k = n - 1). For the catenary these are the exact elastic-catenary positions.
Eigen::Matrix3Xd SampleCableShape(CableModel model, const CableSpan& span, const CableSolution& sol, int n);

}  // namespace cdpm

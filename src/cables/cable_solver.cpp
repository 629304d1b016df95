#include <cmath>

#include "cable_internal.hpp"
#include "cdpm/cables/cable_span.hpp"

namespace cdpm {

const char* ToString(CableStatus s) {
  switch (s) {
    case CableStatus::kOk:
      return "ok";
    case CableStatus::kSlack:
      return "slack";
    case CableStatus::kNoConvergence:
      return "no convergence";
    case CableStatus::kInvalidInput:
      return "invalid input";
    case CableStatus::kOutOfRange:
      return "outside the model's range";
  }
  return "?";
}

CableSolution SolveStraight(const CableSpan& span, bool rigid) {
  CableSolution sol = internal::PrepareSpan(span);
  if (sol.status != CableStatus::kOk) return sol;
  if (!rigid) return internal::SolveStraightElastic(span, sol);
  sol.L_free = sol.chord;
  sol.stretched_length = sol.chord;
  return sol;
}

CableSolution SolveCable(CableModel model, const CableSpan& span, const CatenaryGuess& guess) {
  switch (model) {
    case CableModel::kStraight:
      return SolveStraight(span, false);
    case CableModel::kParabolic:
      return SolveParabolic(span);
    case CableModel::kCatenary:
      return SolveCatenary(span, guess);
  }
  return {};
}

Eigen::Matrix3Xd SampleCableShape(CableModel model, const CableSpan& span, const CableSolution& sol, int n) {
  Eigen::Matrix3Xd pts(3, std::max(n, 2));
  const int m = static_cast<int>(pts.cols());
  for (int k = 0; k < m; ++k) {
    const double frac = static_cast<double>(k) / (m - 1);
    Eigen::Vector3d p;
    if (model == CableModel::kCatenary && span.w > 0.0 && sol.H > 0.0) {
      const internal::CatenaryPoint c =
          internal::CatenaryPointAt(sol.H, sol.V_A, span.w, span.EA, frac * sol.L_free);
      p = span.p_A + c.x * sol.e_h + c.z * span.up;
    } else if (model == CableModel::kParabolic && span.w > 0.0 && sol.H > 0.0 && sol.X > 0.0) {
      // Parabola below the chord, sampled at equal horizontal steps (Eq. 3).
      const double x = frac * sol.X;
      const double q = span.w * sol.L_free / sol.X;
      const double z = sol.Z * x / sol.X - q * x * (sol.X - x) / (2.0 * sol.H);
      p = span.p_A + x * sol.e_h + z * span.up;
    } else {
      p = span.p_A + frac * (span.p_B - span.p_A);
    }
    pts.col(k) = p;
  }
  return pts;
}

}  // namespace cdpm

// Parabolic sag model of Yao et al. (2010), Eqs. 1-8: the cable is a parabola in its vertical
// plane under a load q = w L / X per horizontal length (Eq. 2), with horizontal tension
// H = q X^2 / (8 f) (Eq. 4) and end vertical components H Z / X -+ q X / 2 (Eq. 7).
//
// The cable length (Eq. 6) is used to the order Yao keeps in the sag, l = c + 8 f^2 X^2 / (3 c^3)
// with the exact chord c: at Z = 0 this is Eq. 6 exactly; Eq. 6's truncated series in Z / X
// would lose 0.1 m on the FAST prototype's cables, more than their elastic stretch, which
// makes the length -> tension problem meaningless on inclined spans. Elasticity: l equals the
// free length stretched by the mean end tension, L_f (1 + T_mean / EA).
//
// H solves a scalar equation g(H) = 0 (g decreases with H): bracketed in log H, refined by a
// safeguarded Newton/bisection iteration. Derivatives (stiffness, length sensitivity) come
// from implicit differentiation of g, evaluated with Eigen's forward-mode AutoDiffScalar.
#include <cmath>

#include <Eigen/Core>
#include <unsupported/Eigen/AutoDiff>

#include "cable_internal.hpp"
#include "cdpm/cables/cable_span.hpp"

namespace cdpm {
namespace {

using Ad = Eigen::AutoDiffScalar<Eigen::Vector4d>;  // derivatives w.r.t. (H, X, Z, L)

struct Terms {
  Ad g;   // l_geometric - l_elastic
  Ad VA;  // vertical component at A
  Ad VB;  // vertical component at B
  Ad Lf;  // free length
};

Ad Sq(const Ad& v) { return Ad(v * v); }

Terms Evaluate(const CableSpan& sp, double H, double X, double Z) {
  const Ad h(H, 4, 0), x(X, 4, 1), z(Z, 4, 2), L(sp.L, 4, 3);
  const double w = sp.w, EA = sp.EA;
  // Extra length: anchor tension taken at L (first order in l T / EA, see header note).
  const Ad slope_term = h * z / x - 0.5 * w * L;
  const Ad TA0 = sqrt(Sq(h) + Sq(slope_term));
  Terms t;
  t.Lf = L + sp.extra_length * TA0 / EA;
  const Ad f = w * t.Lf * x / (8.0 * h);  // Eqs. 2 and 4
  const Ad c = sqrt(Sq(x) + Sq(z));
  t.VA = h * z / x - 0.5 * w * t.Lf;  // Eq. 7 (sign convention of cable_span.hpp)
  t.VB = h * z / x + 0.5 * w * t.Lf;
  const Ad Tmean = 0.5 * (sqrt(Sq(h) + Sq(t.VA)) + sqrt(Sq(h) + Sq(t.VB)));  // Eq. 8 at both ends
  const Ad l_geo = c + 8.0 * Sq(f) * Sq(x) / (3.0 * c * Sq(c));              // Eq. 6 (see header)
  t.g = l_geo - t.Lf * (1.0 + Tmean / EA);
  return t;
}

double G(const CableSpan& sp, double H, double X, double Z) { return Evaluate(sp, H, X, Z).g.value(); }

}  // namespace

CableSolution SolveParabolic(const CableSpan& sp) {
  CableSolution sol = internal::PrepareSpan(sp);
  if (sol.status != CableStatus::kOk) return sol;
  if (sp.w == 0.0) return internal::SolveStraightElastic(sp, sol);
  const double X = sol.X, Z = sol.Z;
  if (X == 0.0 || std::abs(Z) >= X) {
    sol.status = CableStatus::kOutOfRange;  // Eq. 6 expands in Z / X: steep spans are outside it
    return sol;
  }
  // Bracket the root: g > 0 at small H (deep sag), g < 0 at large H (over-stretched).
  const double W = sp.w * sp.L;
  double lo = 1e-3 * W, hi = 10.0 * W + sp.EA;
  int it = 0;
  while (G(sp, lo, X, Z) <= 0.0 && it < 200) {
    lo *= 0.1;
    ++it;
  }
  while (G(sp, hi, X, Z) >= 0.0 && it < 400) {
    hi *= 10.0;
    ++it;
  }
  double glo = G(sp, lo, X, Z), ghi = G(sp, hi, X, Z);
  if (!(glo > 0.0 && ghi < 0.0)) {
    sol.status = CableStatus::kNoConvergence;
    return sol;
  }
  // Newton in log H, falling back to bisection of the bracket when a step leaves it.
  double H = std::sqrt(lo * hi);
  bool converged = false;
  for (int k = 0; k < 200; ++k, ++it) {
    const Terms t = Evaluate(sp, H, X, Z);
    const double g = t.g.value();
    if (std::abs(g) <= 1e-13 * sol.chord) {
      converged = true;
      break;
    }
    if (g > 0.0)
      lo = H;
    else
      hi = H;
    const double dg_dlogH = t.g.derivatives()(0) * H;
    double next = (dg_dlogH < 0.0) ? H * std::exp(-g / dg_dlogH) : 0.0;
    if (!(next > lo && next < hi)) next = std::sqrt(lo * hi);
    if (std::abs(next - H) <= 1e-15 * H) {
      H = next;
      converged = true;
      break;
    }
    H = next;
  }
  sol.iterations = it;
  if (!converged) {
    sol.status = CableStatus::kNoConvergence;
    return sol;
  }
  const Terms t = Evaluate(sp, H, X, Z);
  const Eigen::Vector4d gd = t.g.derivatives();
  const double H_X = -gd(1) / gd(0), H_Z = -gd(2) / gd(0), H_L = -gd(3) / gd(0);
  const Eigen::Vector4d vd = t.VB.derivatives();
  const double VB_X = vd(1) + vd(0) * H_X, VB_Z = vd(2) + vd(0) * H_Z, VB_L = vd(3) + vd(0) * H_L;

  sol.H = H;
  sol.V_A = t.VA.value();
  sol.V_B = t.VB.value();
  sol.L_free = t.Lf.value();
  sol.tension_A = std::hypot(H, sol.V_A);
  sol.tension_B = std::hypot(H, sol.V_B);
  sol.f_A = H * sol.e_h + sol.V_A * sp.up;
  sol.f_B = -(H * sol.e_h + sol.V_B * sp.up);
  const Eigen::Vector3d& eh = sol.e_h;
  const Eigen::Vector3d& up = sp.up;
  const Eigen::Vector3d ep = up.cross(eh);
  // Not exactly symmetric: the parabola is an approximation, not derived from a potential.
  sol.K_B = eh * (H_X * eh + H_Z * up).transpose() + up * (VB_X * eh + VB_Z * up).transpose() +
            (H / X) * ep * ep.transpose();
  sol.df_B_dL = -(H_L * eh + VB_L * up);
  sol.sag = sp.w * sol.L_free * X / (8.0 * H);  // Eq. 4
  sol.stretched_length = sol.L_free * (1.0 + 0.5 * (sol.tension_A + sol.tension_B) / sp.EA);
  sol.status = CableStatus::kOk;
  return sol;
}

}  // namespace cdpm

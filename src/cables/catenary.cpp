// Elastic catenary (Irvine, "Cable Structures", 1981, Eqs. 2.24-2.25), written in forms that
// stay accurate for every span a user meets: the differences asinh(b) - asinh(a) and
// sqrt(1 + b^2) - sqrt(1 + a^2) are rewritten so that nothing cancels as the weight w -> 0
// (taut cables, and w = 0 exactly gives the straight elastic cable) or as H -> 0 (deep sag,
// near-vertical spans).
//
// Unknowns: H (horizontal tension, > 0) and V_A (vertical tension component at A, positive
// upward, pointing from A toward B). With V(s) = V_A + w s and T(s) = sqrt(H^2 + V(s)^2):
//   x(s) = H s / EA + int_0^s H / T ds'     z(s) = (V_A s + w s^2 / 2) / EA + int_0^s V / T ds'
// The 2x2 system x(L) = X, z(L) = Z is solved by Newton's method with the analytic Jacobian,
// positivity safeguard on H and a backtracking line search. This is a two-unknown scalar
// iteration on the hot path of every workspace sample (target ~1 us), so it is written out
// here rather than handed to KINSOL, whose per-solve vector set-up would dominate.
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include "cable_internal.hpp"
#include "cdpm/cables/cable_span.hpp"

namespace cdpm {
namespace {

constexpr int kMaxIterations = 100;
constexpr double kRelTol = 1e-12;

// asinh(D) / D, accurate near D = 0.
double Asinhc(double D) {
  if (std::abs(D) < 1e-4) {
    const double D2 = D * D;
    return 1.0 - D2 / 6.0 + 3.0 * D2 * D2 / 40.0;
  }
  return std::asinh(D) / D;
}

struct Eval {
  double x = 0, z = 0;                        // end-point of the cable relative to A, in-plane
  double x_H = 0, x_V = 0, z_H = 0, z_V = 0;  // partials at fixed free length
  double x_L = 0, z_L = 0;                    // partials with respect to the free length
  double Lf = 0, VB = 0, TA = 0, TB = 0, x_cat = 0;
};

}  // namespace

namespace internal {

// Tensions as sqrt of the sum of squares rather than std::hypot: H and V stay far inside
// (1e-150, 1e150) for any cable, where the two agree to an ulp, and glibc's hypot is slow
// (measured: docs/benchmarks.md, "Code history").
inline double Norm2(double a, double b) { return std::sqrt(a * a + b * b); }

CatenaryPoint CatenaryPointAt(double H, double V_A, double w, double EA, double s) {
  const double VB = V_A + w * s;
  return CatenaryPointAt(H, V_A, VB, Norm2(H, V_A), Norm2(H, VB), w, EA, s);
}

CatenaryPoint CatenaryPointAt(double H, double V_A, double VB, double TA, double TB, double w, double EA,
                              double s) {
  double x_cat;
  if (V_A * VB >= 0.0) {
    const double sum = V_A + VB;
    const double r = (sum == 0.0) ? 1.0 : H * sum / (VB * TA + V_A * TB);
    const double D = (H > 0.0) ? w * s / H * r : 0.0;
    x_cat = s * r * Asinhc(D);
  } else {
    const double D = (VB * TA - V_A * TB) / (H * H);
    x_cat = H / w * std::asinh(D);
  }
  const double TAB = TA + TB;
  const double z_cat = (TAB > 0.0) ? s * (V_A + VB) / TAB : 0.0;
  CatenaryPoint p;
  p.x = H * s / EA + x_cat;
  p.z = s * (V_A + VB) / (2.0 * EA) + z_cat;
  p.x_cat = x_cat;
  return p;
}

}  // namespace internal

namespace {

Eval Evaluate(const CableSpan& sp, double H, double V_A) {
  Eval e;
  e.TA = internal::Norm2(H, V_A);
  e.Lf = sp.L + sp.extra_length * e.TA / sp.EA;
  const double Lf = e.Lf, w = sp.w, EA = sp.EA;
  const double VB = V_A + w * Lf;
  const double TA = e.TA, TB = internal::Norm2(H, VB);
  e.VB = VB;
  e.TB = TB;
  const internal::CatenaryPoint p = internal::CatenaryPointAt(H, V_A, VB, TA, TB, w, EA, Lf);
  e.x = p.x;
  e.z = p.z;
  e.x_cat = p.x_cat;
  // Q = (1/w) [V_B / T_B - V_A / T_A], written without the 1/w where that would cancel.
  double Q;
  if (V_A == 0.0 && VB == 0.0) {
    Q = Lf / H;
  } else if (V_A * VB >= 0.0) {
    Q = H * H * Lf * (V_A + VB) / ((VB * TA + V_A * TB) * TA * TB);
  } else {
    Q = (VB * TA - V_A * TB) / (w * TA * TB);
  }
  const double cross = -H * Lf * (V_A + VB) / (TA * TB * (TA + TB));  // x_V = z_H (symmetric)
  e.x_H = Lf / EA + e.x_cat / H - Q;
  e.x_V = cross;
  e.z_H = cross;
  e.z_V = Lf / EA + Q;
  e.x_L = H / EA + H / TB;
  e.z_L = VB / EA + VB / TB;
  if (sp.extra_length > 0.0) {
    // Free length grows with the anchor tension: chain rule through L_f(T_A).
    const double Lf_H = sp.extra_length * H / (EA * TA);
    const double Lf_V = sp.extra_length * V_A / (EA * TA);
    e.x_H += e.x_L * Lf_H;
    e.x_V += e.x_L * Lf_V;
    e.z_H += e.z_L * Lf_H;
    e.z_V += e.z_L * Lf_V;
  }
  return e;
}

bool AllFinite(const CableSpan& s) {
  return s.p_A.allFinite() && s.p_B.allFinite() && s.up.allFinite() && std::isfinite(s.L) &&
         std::isfinite(s.EA) && std::isfinite(s.w) && std::isfinite(s.extra_length);
}

// Exact vertical span (no horizontal extent): H = 0 and the cable is a straight vertical line
// whose tension varies linearly with the weight. A slack vertical cable would fold on itself,
// which no catenary describes: reported as out of range.
CableSolution SolveVertical(const CableSpan& sp, CableSolution sol) {
  const double sgn = (sol.Z >= 0.0) ? 1.0 : -1.0;
  double Lf = sp.L;
  double V_A = 0.0;
  for (int it = 0; it < 60; ++it) {
    // Z = sgn Lf + Lf (2 V_A + w Lf) / (2 EA)  =>  V_A
    V_A = sp.EA * (sol.Z - sgn * Lf) / Lf - 0.5 * sp.w * Lf;
    const double Lf_new = sp.L + sp.extra_length * std::abs(V_A) / sp.EA;
    sol.iterations = it + 1;
    if (std::abs(Lf_new - Lf) <= 1e-15 * Lf) {
      Lf = Lf_new;
      break;
    }
    Lf = Lf_new;
  }
  const double VB = V_A + sp.w * Lf;
  if (sgn * V_A < 0.0 || sgn * VB < 0.0) {
    sol.status = CableStatus::kOutOfRange;
    return sol;
  }
  sol.H = 0.0;
  sol.V_A = V_A;
  sol.V_B = VB;
  sol.L_free = Lf;
  sol.f_A = V_A * sp.up;
  sol.f_B = -VB * sp.up;
  sol.tension_A = std::abs(V_A);
  sol.tension_B = std::abs(VB);
  // Axial: dZ/dV_A; lateral: H / X -> 1 / int (1/T + 1/EA) ds.
  const double dLf_dV = sp.extra_length * sgn / sp.EA;
  const double dZ_dV = (sgn + (V_A + sp.w * Lf) / sp.EA) * dLf_dV + Lf / sp.EA;
  const double dVB_dV = 1.0 + sp.w * dLf_dV;
  const double k_axial = dVB_dV / dZ_dV;
  double int_inv_T;
  if (V_A == 0.0) {
    int_inv_T = std::numeric_limits<double>::infinity();
  } else if (sp.w == 0.0) {
    int_inv_T = Lf / std::abs(V_A);
  } else {
    int_inv_T = std::log(std::abs(VB) / std::abs(V_A)) / (sgn * sp.w);
  }
  const double k_lat = 1.0 / (int_inv_T + Lf / sp.EA);
  const Eigen::Matrix3d P = sp.up * sp.up.transpose();
  sol.K_B = k_axial * P + k_lat * (Eigen::Matrix3d::Identity() - P);
  // d f_B / d L at fixed geometry: Z fixed => dV_A = -(dZ/dL) / (dZ/dV_A).
  const double dZ_dL = sgn + (V_A + sp.w * Lf) / sp.EA;
  const double dV = -dZ_dL / dZ_dV;
  sol.df_B_dL = -(dV * dVB_dV + sp.w) * sp.up;
  sol.stretched_length = std::abs(sol.Z);
  sol.sag = 0.0;
  sol.status = CableStatus::kOk;
  return sol;
}

}  // namespace

CableSolution internal::PrepareSpan(const CableSpan& sp) {
  CableSolution sol;
  sol.status = CableStatus::kInvalidInput;
  if (!AllFinite(sp) || sp.L <= 0.0 || sp.EA <= 0.0 || sp.w < 0.0 || sp.extra_length < 0.0 ||
      std::abs(sp.up.norm() - 1.0) > 1e-9) {
    return sol;
  }
  const Eigen::Vector3d d = sp.p_B - sp.p_A;
  sol.chord = d.norm();
  if (!(sol.chord > 0.0)) return sol;
  sol.Z = d.dot(sp.up);
  const Eigen::Vector3d h = d - sol.Z * sp.up;
  sol.X = h.norm();
  if (sol.X > 1e-14 * sol.chord) {
    sol.e_h = h / sol.X;
  } else {
    sol.X = 0.0;
    // Any horizontal unit vector will do for a vertical span.
    const Eigen::Vector3d trial =
        std::abs(sp.up.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
    sol.e_h = (trial - trial.dot(sp.up) * sp.up).normalized();
  }
  sol.status = CableStatus::kOk;
  return sol;
}

namespace {

// The straight elastic cable carrying tension T with commanded length L (both already
// consistent): forces, tangent stiffness and length sensitivity. The expressions are those of
// the closed form before the rigid-limit fix (bit-identical results); none of them overflows
// or cancels for any EA up to the largest double.
CableSolution FillStraight(const CableSpan& sp, CableSolution sol, double T, double L) {
  const double c = sol.chord, l = sp.extra_length, EA = sp.EA;
  const Eigen::Vector3d u = (sp.p_B - sp.p_A) / c;  // from A toward B
  sol.iterations = 0;
  sol.sag = 0.0;
  // L_f = L + l T / EA; d/dc of T L_f = EA (c - L_f): k_axial = dT/dc = EA / (L + l + 2 l T / EA).
  const double denom = L + l + 2.0 * l * T / EA;
  const double k_axial = EA / denom;
  const double dT_dL = -(EA + T) / denom;
  sol.L_free = L + l * T / EA;
  sol.stretched_length = c;
  sol.tension_A = sol.tension_B = T;
  sol.H = T * sol.X / c;
  sol.V_A = sol.V_B = T * sol.Z / c;
  sol.f_A = T * u;
  sol.f_B = -T * u;
  const Eigen::Matrix3d P = u * u.transpose();
  sol.K_B = k_axial * P + (T / c) * (Eigen::Matrix3d::Identity() - P);
  sol.df_B_dL = -dT_dL * u;
  sol.status = CableStatus::kOk;
  return sol;
}

}  // namespace

CableSolution internal::SolveStraightElastic(const CableSpan& sp, CableSolution sol) {
  const double c = sol.chord, L = sp.L, l = sp.extra_length, EA = sp.EA;
  if (c <= L) {
    sol.iterations = 0;
    sol.sag = 0.0;
    sol.status = CableStatus::kSlack;
    sol.L_free = L;
    sol.stretched_length = c;
    return sol;
  }
  // T L_f = EA (c - L_f), L_f = L + l T / EA  =>  (l/EA) T^2 + (L + l) T - EA (c - L) = 0.
  // 2 EA (c - L) overflows for EA near the top of the double range: then through the strain.
  const double q = (L + l) + std::sqrt((L + l) * (L + l) + 4.0 * l * (c - L));
  double T = 2.0 * EA * (c - L) / q;
  if (!std::isfinite(T)) T = EA * (2.0 * (c - L) / q);
  return FillStraight(sp, sol, T, L);
}

CableSolution SolveStraightAtTension(const CableSpan& span, double T) {
  CableSolution sol = internal::PrepareSpan(span);
  if (sol.status != CableStatus::kOk) return sol;
  if (!(T > 0.0) || !std::isfinite(T)) {
    sol.status = CableStatus::kInvalidInput;
    return sol;
  }
  const double L = StraightLengthAtTension(sol.chord, T, span.EA, span.extra_length);
  if (!(L > 0.0)) {
    sol.status = CableStatus::kOutOfRange;  // the extra-length feed would need a negative length
    return sol;
  }
  return FillStraight(span, sol, T, L);
}

CableSolution SolveCatenary(const CableSpan& sp, const CatenaryGuess& guess) {
  CableSolution sol = internal::PrepareSpan(sp);
  if (sol.status != CableStatus::kOk) return sol;
  if (sp.w == 0.0) return internal::SolveStraightElastic(sp, sol);
  if (sol.X == 0.0) return SolveVertical(sp, sol);

  const double X = sol.X, Z = sol.Z, c = sol.chord, L = sp.L, w = sp.w;
  const double scale = std::max(c, L);
  auto residual_norm = [&](const Eval& e) { return internal::Norm2(e.x - X, e.z - Z); };

  // Starting points, tried in turn until one converges: a warm start, the elastic
  // straight-cable guess (taut cables, including near-vertical hoists), the Peyrot-Goulois
  // catenary guess (slack cables) and a moderately taut one (very stiff cables).
  std::array<std::pair<double, double>, 5> starts;
  int num_starts = 0;
  if (guess.valid) starts[num_starts++] = {guess.H, guess.V_A};
  if (c > L) {
    const double T0 = sp.EA * (c - L) / L;
    starts[num_starts++] = {T0 * X / c, T0 * Z / c - 0.5 * w * L};
  }
  // Hanging with the lower end almost unloaded (L close to the chord of a steep span).
  starts[num_starts++] = {1e-3 * w * L * X / c, Z < 0.0 ? -w * L : 0.0};
  {
    double lambda = 0.2;
    if (L > c) {
      const double q = (L * L - Z * Z) / (X * X) - 1.0;
      lambda = (q > 0.0) ? std::min(std::sqrt(3.0 * q), 1e6) : 0.2;
    }
    const double VB0 = 0.5 * w * (Z / std::tanh(lambda) + L);
    starts[num_starts++] = {std::abs(w * X / (2.0 * lambda)), VB0 - w * L};
  }
  starts[num_starts++] = {0.5 * w * L * X / c + 1e-3 * sp.EA * X / c, 0.0};

  const double tol = kRelTol * scale;
  double H = 0.0, V = 0.0;
  Eval e;
  bool converged = false;
  int it = 0;
  for (int k = 0; k < num_starts && !converged; ++k) {
    H = starts[k].first;
    V = starts[k].second;
    if (!(H > 0.0) || !std::isfinite(H) || !std::isfinite(V)) continue;
    e = Evaluate(sp, H, V);
    double r = residual_norm(e);
    if (!std::isfinite(r)) continue;
    converged = r <= tol;
    for (int local = 0; local < kMaxIterations && !converged; ++local, ++it) {
      // Newton step in (log H, V_A): H stays positive and may move over decades (deep sag,
      // near-vertical spans) without the step ever crossing zero.
      const double a11 = e.x_H * H, a21 = e.z_H * H;
      const double det = a11 * e.z_V - e.x_V * a21;
      if (!(std::abs(det) > 0.0) || !std::isfinite(det)) break;
      const double fx = e.x - X, fz = e.z - Z;
      const double du = -(e.z_V * fx - e.x_V * fz) / det;
      const double dV = -(-a21 * fx + a11 * fz) / det;
      double alpha = 1.0;
      if (std::abs(du) > 2.0) alpha = 2.0 / std::abs(du);  // at most a factor e^2 in H per step
      // Backtracking on the residual norm.
      Eval trial;
      double r_trial = std::numeric_limits<double>::infinity();
      for (int bt = 0; bt < 40; ++bt) {
        trial = Evaluate(sp, H * std::exp(alpha * du), V + alpha * dV);
        r_trial = residual_norm(trial);
        if (std::isfinite(r_trial) && r_trial <= (1.0 - 1e-4 * alpha) * r) break;
        alpha *= 0.5;
      }
      if (!std::isfinite(r_trial) || r_trial >= r) {
        // No decrease: converged to rounding level if already close, otherwise give up
        // on this start.
        converged = r <= 1e3 * tol;
        break;
      }
      H *= std::exp(alpha * du);
      V += alpha * dV;
      e = trial;
      r = r_trial;
      converged = r <= tol;
    }
  }
  if (converged) {
    // One more Newton step polishes the answer to rounding level: quadratic convergence makes
    // it nearly free, and statics built on top (differences of end forces) need the digits.
    const double a11 = e.x_H * H, a21 = e.z_H * H;
    const double det = a11 * e.z_V - e.x_V * a21;
    const double fx = e.x - X, fz = e.z - Z;
    if (std::abs(det) > 0.0 && std::isfinite(det)) {
      const double du = -(e.z_V * fx - e.x_V * fz) / det;
      const double dV = -(-a21 * fx + a11 * fz) / det;
      const Eval trial = Evaluate(sp, H * std::exp(du), V + dV);
      if (residual_norm(trial) <= residual_norm(e)) {
        H *= std::exp(du);
        V += dV;
        e = trial;
      }
    }
  }
  sol.iterations = it;
  if (!converged || !(H > 0.0)) {
    sol.status = CableStatus::kNoConvergence;
    return sol;
  }

  // Results.
  sol.H = H;
  sol.V_A = V;
  sol.V_B = e.VB;
  sol.L_free = e.Lf;
  sol.tension_A = e.TA;
  sol.tension_B = e.TB;
  sol.f_A = H * sol.e_h + V * sp.up;
  sol.f_B = -(H * sol.e_h + e.VB * sp.up);

  // Tangent stiffness of B: in-plane from the inverse Jacobian, out-of-plane H / X.
  const double det = e.x_H * e.z_V - e.x_V * e.z_H;
  const double H_X = e.z_V / det, H_Z = -e.x_V / det;
  const double V_X = -e.z_H / det, V_Z = e.x_H / det;
  double Lf_H = 0.0, Lf_V = 0.0;
  if (sp.extra_length > 0.0) {
    Lf_H = sp.extra_length * H / (sp.EA * e.TA);
    Lf_V = sp.extra_length * V / (sp.EA * e.TA);
  }
  const double VB_X = V_X + w * (Lf_H * H_X + Lf_V * V_X);
  const double VB_Z = V_Z + w * (Lf_H * H_Z + Lf_V * V_Z);
  const Eigen::Vector3d& eh = sol.e_h;
  const Eigen::Vector3d& up = sp.up;
  const Eigen::Vector3d ep = up.cross(eh);
  Eigen::Matrix3d K = eh * (H_X * eh + H_Z * up).transpose() + up * (VB_X * eh + VB_Z * up).transpose() +
                      (H / X) * ep * ep.transpose();
  sol.K_B = 0.5 * (K + K.transpose());  // symmetric up to rounding (the cable has a potential)

  // Length sensitivity at fixed end points: d(H, V_A) = -J^{-1} (x_L, z_L) dL.
  const double dH_dL = -(H_X * e.x_L + H_Z * e.z_L);
  const double dV_dL = -(V_X * e.x_L + V_Z * e.z_L);
  const double dVB_dL = dV_dL + w * (1.0 + Lf_H * dH_dL + Lf_V * dV_dL);
  sol.df_B_dL = -(dH_dL * eh + dVB_dL * up);

  // Sag: the largest vertical distance below the chord, where the slope equals Z / X.
  const double s_star = std::clamp((H * Z / X - V) / w, 0.0, e.Lf);
  const internal::CatenaryPoint ps = internal::CatenaryPointAt(H, V, w, sp.EA, s_star);
  sol.sag = std::max(0.0, Z / X * ps.x - ps.z);

  // Stretched length: L_f + (1/EA) int T ds, int T ds = (V_B T_B - V_A T_A) / (2 w) + H x_cat / 2.
  const double VA = V, VB = e.VB, TA = e.TA, TB = e.TB, Lf = e.Lf;
  double vt;
  if (VA == 0.0 && VB == 0.0) {
    vt = 0.5 * Lf * H;
  } else if (VA * VB >= 0.0) {
    vt = 0.5 * Lf * (VB + VA) * (H * H + VB * VB + VA * VA) / (VB * TB + VA * TA);
  } else {
    vt = (VB * TB - VA * TA) / (2.0 * w);
  }
  sol.stretched_length = Lf + (vt + 0.5 * H * e.x_cat) / sp.EA;
  sol.status = CableStatus::kOk;
  return sol;
}

}  // namespace cdpm

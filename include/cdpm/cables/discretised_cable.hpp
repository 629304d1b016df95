#pragma once
/// @file
/// The discretised dynamic cable of Du et al. (2012), Eqs. 10-24, as small allocation-free
/// kernels on fixed-size Eigen 3x3 blocks, templated on the scalar (double; a dual number for
/// automatic derivatives).
///
/// A cable has n segments and n + 1 nodes r_0 (anchor) .. r_n (attachment), l = L / n (Eq. 10).
/// Per interior node i = 1..n-1, Eq. 16:
///   m_i r_i'' + c_i r_{i-1}' - c_i r_{i+1}' + k_{i(i-1)} r_{i-1} + k_ii r_i + k_{i(i+1)} r_{i+1} = f_i
/// with m_i = rho l, c_i = -rho sdot_i (sdot_i = i Ldot / n), f_i = rho l g and
///   k_{i(i-1)} =  (tau_{i+1} - tau_{i-1}) / (4 l) - tau_i / l,   k_ii = 2 tau_i / l,
///   k_{i(i+1)} = -(tau_{i+1} - tau_{i-1}) / (4 l) - tau_i / l,
/// where tau_m = EA eps_m / (1 + eps_m) is Du's strain function written with the tension, so
/// that Kelvin-Voigt damping and the tension-only clamp enter through it:
///   tau_m = max(0, EA eps_m + c_KV deps_m/dt) / (1 + eps_m),  eps_m = (|r_s,m|^2 - 1) / 2 (Eq. 3),
/// r_s,m the central difference of Eq. 11 (one-sided at the ends). The blocks are stored as
/// block-tridiagonal matrices over the nodes (the boundary columns 0 and n are kept, which is
/// Eqs. 22-23 with f~ written out), never densified.
///
/// The tangent (d acceleration / d nodes) used by implicit integrators is the secant part
/// -k_ij / m_i plus rank-one terms from d tau / d r: the stencil of tau_{i+-1} reaches i +- 2,
/// so the tangent is block-pentadiagonal per cable (TangentBlock).
///
/// The tension-only linear element (Du Sec. 4, the end force p_j; every segment of the lumped
/// scheme) is TensionElement with its exact tangent.

#include <algorithm>
#include <cmath>
#include <type_traits>
#include <vector>

#include <Eigen/Core>

namespace cdpm {

template <class S>
using Vector3T = Eigen::Matrix<S, 3, 1>;
template <class S>
using Matrix3T = Eigen::Matrix<S, 3, 3>;

/// Block-tridiagonal matrix over a cable's nodes: block row i (1..n-1) has lower(i) at node
/// i-1, diag(i) at node i, upper(i) at node i+1. Rows 0 and n are unused (the end nodes are
/// boundary conditions, Eqs. 29-32). `Block` is a fixed-size Eigen 3x3 matrix, or a scalar S
/// for isotropic blocks s I (Du's m, c and k blocks are all of that form: storing the scalar is
/// storing the block, at a ninth of the memory traffic).
template <class Block>
class BlockTridiagonal {
 public:
  void Resize(int n) {
    n_ = n;
    lower_.assign(static_cast<std::size_t>(n + 1), Zero());
    diag_.assign(static_cast<std::size_t>(n + 1), Zero());
    upper_.assign(static_cast<std::size_t>(n + 1), Zero());
  }
  int segments() const { return n_; }
  Block& lower(int i) { return lower_[i]; }
  Block& diag(int i) { return diag_[i]; }
  Block& upper(int i) { return upper_[i]; }
  const Block& lower(int i) const { return lower_[i]; }
  const Block& diag(int i) const { return diag_[i]; }
  const Block& upper(int i) const { return upper_[i]; }
  /// (A x)_i for interior row i; x holds the nodes as columns 0..n (3 x (n+1)).
  template <class X>
  auto RowTimes(int i, const X& x) const {
    return (lower_[i] * x.col(i - 1) + diag_[i] * x.col(i) + upper_[i] * x.col(i + 1)).eval();
  }

 private:
  static Block Zero() {
    if constexpr (std::is_arithmetic_v<Block>) {
      return Block(0);
    } else {
      return Block::Zero();
    }
  }
  int n_ = 0;
  std::vector<Block> lower_, diag_, upper_;
};

/// Material and discretisation parameters of one cable.
struct DiscretisedCableParams {
  double EA = 0.0;     ///< N
  double rho = 0.0;    ///< kg/m
  double c_kv = 0.0;   ///< N s, Kelvin-Voigt coefficient (cable_damping)
  double extra = 0.0;  ///< m, series compliance of the first element (extra_length)
};

/// Du et al. Eq. 16 for one cable: the m, c, k, f blocks from the current nodes, and the
/// tangent for Jacobians. Resize once; Assemble and the accessors do not allocate.
template <class S>
class Du2012Cable {
 public:
  void Resize(int n) {
    n_ = n;
    k_.Resize(n);
    c_.Resize(n);
    const auto m = static_cast<std::size_t>(n + 1);
    rs_.assign(m, Vector3T<S>::Zero());
    rss_l2_.assign(m, Vector3T<S>::Zero());
    vs_.assign(m, Vector3T<S>::Zero());
    gr_.assign(m, Vector3T<S>::Zero());
    gv_.assign(m, Vector3T<S>::Zero());
    tau_.assign(m, S(0));
    eps_.assign(m, S(0));
    m_.assign(m, S(0));
    sd_.assign(m, S(0));
  }
  int segments() const { return n_; }

  /// Strains, tensions and the blocks of Eq. 16 at nodes R, V (3 x (n+1), columns 0..n),
  /// l = L / n, ld = Ldot / n. With `tangent`, also d tau_m / d r_s and d tau_m / d v_s.
  /// `compression` > 0 lets an element push with that fraction of EA (static solves only).
  /// Returns the largest strain.
  template <class MR, class MV>
  S Assemble(const MR& R, const MV& V, S l, S ld, const DiscretisedCableParams& p, bool tangent = false,
             double compression = 0.0) {
    using std::max;
    const int n = n_;
    l_ = l;
    S eps_max = S(-1);
    const S inv_l = S(1) / l, inv_2l = S(0.5) * inv_l, ld_l = ld * inv_l;
    for (int m = 0; m <= n; ++m) {
      if (m == 0) {
        rs_[0] = (R.col(1) - R.col(0)) * inv_l;
        vs_[0] = (V.col(1) - V.col(0)) * inv_l;
      } else if (m == n) {
        rs_[n] = (R.col(n) - R.col(n - 1)) * inv_l;
        vs_[n] = (V.col(n) - V.col(n - 1)) * inv_l;
      } else {
        rs_[m] = (R.col(m + 1) - R.col(m - 1)) * inv_2l;
        vs_[m] = (V.col(m + 1) - V.col(m - 1)) * inv_2l;
      }
      const Vector3T<S>& rs = rs_[m];
      const Vector3T<S>& vs = vs_[m];
      // Series compliance of the first element: its strain is taken over l + extra.
      const S sc = (m == 0 && p.extra > 0.0) ? l / (l + p.extra) : S(1);
      const S rs2 = rs.squaredNorm();
      const S eps = sc * S(0.5) * (rs2 - S(1));  // Eq. 3
      const S eps_dot = sc * (rs.dot(vs) - rs2 * ld_l);
      eps_max = max(eps_max, eps);
      eps_[m] = eps;
      const S T = p.EA * eps + p.c_kv * eps_dot;
      const S one_eps = S(1) + eps;
      if (T > S(0)) {
        tau_[m] = T / one_eps;  // EA eps / (1 + eps), Eq. 6
        if (tangent) {
          const Vector3T<S> deps_dot_drs = vs - S(2) * ld_l * rs;
          const S dtau_deps = p.EA / one_eps - tau_[m] / one_eps;
          const S dtau_depsd = p.c_kv / one_eps;
          gr_[m] = sc * (dtau_deps * rs + dtau_depsd * deps_dot_drs);
          gv_[m] = sc * dtau_depsd * rs;
        }
      } else {
        tau_[m] = compression > 0.0 ? S(compression * p.EA) * eps / one_eps : S(0);
        if (tangent) {
          gr_[m].setZero();
          gv_[m].setZero();
        }
      }
    }
    // Eq. 16 blocks (k_ij I, c_i I: isotropic, stored as their scalars).
    const S inv_4l = S(0.25) * inv_l;
    for (int i = 1; i < n; ++i) {
      const S dtau = tau_[i + 1] - tau_[i - 1], tau_l = tau_[i] * inv_l;
      m_[i] = p.rho * l;
      k_.lower(i) = dtau * inv_4l - tau_l;
      k_.diag(i) = S(2) * tau_l;
      k_.upper(i) = -dtau * inv_4l - tau_l;
      sd_[i] = S(i) * ld;  // sdot_i = i Ldot / n
      const S ci = -p.rho * sd_[i];
      c_.lower(i) = ci;
      c_.diag(i) = S(0);
      c_.upper(i) = -ci;
      if (tangent) rss_l2_[i] = R.col(i + 1) - S(2) * R.col(i) + R.col(i - 1);
    }
    return eps_max;
  }

  /// m_i r_i'' = f_i - (c v)_i - (k r)_i without f (gravity, drag and transport terms are the
  /// caller's): the elastic and convective force on interior node i (N).
  template <class MR, class MV>
  Vector3T<S> InternalForce(int i, const MR& R, const MV& V) const {
    return -(c_.RowTimes(i, V) + k_.RowTimes(i, R));
  }

  /// d(m_i a_i)/d r_j and d(m_i a_i)/d v_j of InternalForce for node column j in i-2..i+2
  /// (j clipped to 0..n): the secant blocks -k_ij, -c_ij plus the rank-one terms of
  /// d tau / d r and d tau / d v. Needs Assemble(..., tangent = true).
  void TangentBlock(int i, int j, Matrix3T<S>& dF_dr, Matrix3T<S>& dF_dv) const {
    const S l = l_;
    const Matrix3T<S> I = Matrix3T<S>::Identity();
    dF_dr.setZero();
    dF_dv.setZero();
    if (j == i - 1) {
      dF_dr -= k_.lower(i) * I;
      dF_dv -= c_.lower(i) * I;
    } else if (j == i) {
      dF_dr -= k_.diag(i) * I;
      dF_dv -= c_.diag(i) * I;
    } else if (j == i + 1) {
      dF_dr -= k_.upper(i) * I;
      dF_dv -= c_.upper(i) * I;
    }
    // Force = (tau_{i+1} - tau_{i-1}) / 2 rs_i + tau_i l rss_i (Eq. 15 times l): the terms
    // where tau varies. d tau_m / d r_j = w_mj gr_m^T with w the weight of r_j in rs_m.
    const Vector3T<S> rss = rss_l2_[i] / (l * l);
    auto add = [&](int m, const S& coeff, const Vector3T<S>& dir) {
      const S w = RsWeight(m, j);
      if (w == S(0)) return;
      dF_dr += (coeff * w) * dir * gr_[m].transpose();
      dF_dv += (coeff * w) * dir * gv_[m].transpose();
    };
    add(i + 1, S(0.5), rs_[i]);
    add(i - 1, S(-0.5), rs_[i]);
    add(i, l, rss);
  }

  /// Du's k and c (the blocks k_ij I and c_ij I, by their scalars).
  const BlockTridiagonal<S>& k() const { return k_; }
  const BlockTridiagonal<S>& c() const { return c_; }
  S m(int i) const { return m_[i]; }
  S sdot(int i) const { return sd_[i]; }
  const Vector3T<S>& rs(int m) const { return rs_[m]; }  ///< dr/ds at node m (Eq. 11)
  S tau(int m) const { return tau_[m]; }                 ///< N, EA eps / (1 + eps) incl. damping
  S eps(int m) const { return eps_[m]; }
  /// Tension T = tau (1 + eps) at node m (N).
  S tension(int m) const { return tau_[m] * (S(1) + eps_[m]); }

  /// Weight of node j in the difference rs_m (Eq. 11; one-sided at the ends).
  S RsWeight(int m, int j) const {
    const S l = l_;
    if (m == 0) return j == 1 ? S(1) / l : (j == 0 ? S(-1) / l : S(0));
    if (m == n_) return j == n_ ? S(1) / l : (j == n_ - 1 ? S(-1) / l : S(0));
    return j == m + 1 ? S(1) / (S(2) * l) : (j == m - 1 ? S(-1) / (S(2) * l) : S(0));
  }

 private:
  int n_ = 0;
  S l_ = S(1);
  BlockTridiagonal<S> k_, c_;
  std::vector<Vector3T<S>> rs_, vs_, gr_, gv_, rss_l2_;
  std::vector<S> tau_, eps_, m_, sd_;
};

/// Tension-only linear element from node a to node b (Du Sec. 4): unstretched length l0,
/// compliance length extra (strain over l0 + extra), Kelvin-Voigt damping on the strain rate.
template <class S>
struct TensionElement {
  S T = S(0);                            ///< N (0 when slack)
  S eps = S(0);                          ///< strain (negative when slack)
  S len = S(0);                          ///< m, chord
  Vector3T<S> u = Vector3T<S>::Zero();   ///< unit vector a -> b
  Vector3T<S> dv = Vector3T<S>::Zero();  ///< v_b - v_a
  bool taut = false;

  /// `compression` > 0: a slack element pushes with that fraction of EA (static solves only).
  void Eval(const Vector3T<S>& dr, const Vector3T<S>& dvel, S l0, S ld0, const DiscretisedCableParams& p,
            S extra, double compression = 0.0) {
    using std::sqrt;
    len = sqrt(dr.squaredNorm());
    u = dr * (S(1) / len);  // one division each for the chord and the strain (hot loop)
    dv = dvel;
    const S inv_l = S(1) / (l0 + extra);
    eps = (len - l0) * inv_l;
    const S eps_dot = (u.dot(dvel) - ld0) * inv_l;
    const S t = p.EA * eps + p.c_kv * eps_dot;
    taut = t > S(0);
    T = taut ? t : (compression > 0.0 ? S(compression * p.EA) * eps : S(0));
    l_eff_ = l0 + extra;
  }
  /// K = d(T u)/d(r_b - r_a) and C = d(T u)/d(v_b - v_a) (zero when slack).
  void Tangent(const DiscretisedCableParams& p, Matrix3T<S>& K, Matrix3T<S>& C) const {
    if (!taut) {
      K.setZero();
      C.setZero();
      return;
    }
    const Matrix3T<S> P = Matrix3T<S>::Identity() - u * u.transpose();
    const Vector3T<S> dT_ddr = (p.EA / l_eff_) * u + (p.c_kv / l_eff_) * (P * dv) / len;
    K = u * dT_ddr.transpose() + (T / len) * P;
    C = (p.c_kv / l_eff_) * u * u.transpose();
  }

 private:
  S l_eff_ = S(1);
};

}  // namespace cdpm

// The analytic Jacobian df/dy of the coupled cable-plus-body system (CableSystem::EvalJacobian).
//
// Per cable, the interior nodes' accelerations depend on the nodes i-2..i+2 (du2012: the secant
// blocks -k_ij / m_i, -c_ij / m_i of Du's Eq. 16 plus the rank-one terms of d tau / d r) or
// i-1..i+1 (lumped: the segments' tangents). Node n is the attachment, r_n = p + R(q) d_B,
// v_n = v + R(q) (omega_B x d_B): its columns are chained onto the body's states. The body's
// rows see the last element of every cable. The structure is the arrow of JacobianPattern();
// values go straight into its compressed-column storage, nothing is densified. With a pulley
// the exit node and the free length follow node 1; the Jacobian leaves that dependence out
// (it is of order r / l, and only the Newton matrix sees it).
#include <algorithm>
#include <cmath>

#include "cdpm/cables/drag.hpp"
#include "cdpm/dynamics/cable_system.hpp"

namespace cdpm {
namespace {

using Matrix34d = Eigen::Matrix<double, 3, 4>;

// d(R(q / |q|) x) / dq for q = (w, x, y, z): R x = x + 2 w (u x x) + 2 u x (u x x) on the unit
// sphere, chained with the normalisation (BodyPose normalises the state's quaternion).
Matrix34d DRotDq(const Eigen::Vector4d& q, const Eigen::Vector3d& x) {
  const double nq = q.norm();
  const Eigen::Vector4d qh = q / nq;
  const double w = qh(0);
  const Eigen::Vector3d u = qh.tail<3>();
  Matrix34d D;
  D.col(0) = 2.0 * u.cross(x);
  D.rightCols<3>() = -2.0 * w * Skew(x) + 2.0 * (u * x.transpose() + u.dot(x) * Eigen::Matrix3d::Identity() -
                                                 2.0 * x * u.transpose());
  return D * ((Eigen::Matrix4d::Identity() - qh * qh.transpose()) / nq);
}

// d(R(q / |q|)^T x) / dq: R^T is the rotation of the conjugate quaternion.
Matrix34d DRotTDq(const Eigen::Vector4d& q, const Eigen::Vector3d& x) {
  const Eigen::Vector4d conj(q(0), -q(1), -q(2), -q(3));
  Matrix34d D = DRotDq(conj, x);
  D.rightCols<3>() *= -1.0;
  return D;
}

// Adds a dense block into CSC values over a pattern that contains it (rows r0.. contiguous in
// every column c0..).
class CscWriter {
 public:
  CscWriter(const Eigen::SparseMatrix<double>& P, double* values)
      : outer_(P.outerIndexPtr()), inner_(P.innerIndexPtr()), values_(values) {}
  template <class M>
  void Add(int r0, int c0, const M& B) {
    for (Eigen::Index cc = 0; cc < B.cols(); ++cc) {
      const int c = c0 + static_cast<int>(cc);
      const int* begin = inner_ + outer_[c];
      const int* end = inner_ + outer_[c + 1];
      const int* p = std::lower_bound(begin, end, r0);
      double* v = values_ + (p - inner_);
      for (Eigen::Index rr = 0; rr < B.rows(); ++rr) v[rr] += B(rr, cc);
    }
  }
  void AddIdentity(int r0, int c0, int size, double s) {
    for (int k = 0; k < size; ++k) {
      const int c = c0 + k;
      const int* p = std::lower_bound(inner_ + outer_[c], inner_ + outer_[c + 1], r0 + k);
      values_[p - inner_] += s;
    }
  }

 private:
  const int* outer_;
  const int* inner_;
  double* values_;
};

}  // namespace

bool CableSystem::EvalJacobian(double t, const Eigen::Ref<const Eigen::VectorXd>& y, double* values,
                               Workspace& ws) const {
  if (quasi_static_) return QuasiStaticJacobian(t, y, values, ws);  // quasi_static.cpp
  // One pass of the right-hand side with the tangent data kept per cable.
  if (!EvalRhsImpl(t, y, ws.state_scratch_, true, RhsPart::kFull, ws)) return false;
  const auto& elements = ws.elements_;
  const auto& du = ws.du_;
  const Eigen::VectorXd& m_end = ws.m_end_;
  std::fill_n(values, jac_pattern_.nonZeros(), 0.0);
  CscWriter J(jac_pattern_, values);

  const int b = body_offset_, nb = rigid_ ? 13 : 6;
  const Pose pose = BodyPose(y);
  const Eigen::Matrix3d& R = pose.R_WB;
  const Eigen::Vector4d q = rigid_ ? Eigen::Vector4d(y.segment<4>(b + 6)) : Eigen::Vector4d(1, 0, 0, 0);
  const Eigen::Vector3d w_B = rigid_ ? Eigen::Vector3d(y.segment<3>(b + 10)) : Eigen::Vector3d::Zero();
  const Eigen::Matrix3d I3 = Eigen::Matrix3d::Identity();

  // Body rows: d(F)/d(body), d(M_B)/d(body) accumulated over the cables.
  Eigen::Matrix<double, 3, 13> dF_body = Eigen::Matrix<double, 3, 13>::Zero();
  Eigen::Matrix<double, 3, 13> dMB_body = Eigen::Matrix<double, 3, 13>::Zero();
  const BodyAccel& body = ws.body_;  // of the EvalRhsImpl pass above
  const Matrix6d& E = body.E;

  for (int j = 0; j < num_cables(); ++j) {
    const CableData& d = cables_[j];
    const int n = d.n;
    const double l = (ws.L_(j) + ws.pulley_dL_(j)) / n;  // pulley_dL_ is 0 without a pulley
    const DiscretisedCableParams p{d.EA, d.rho, d.c, d.extra};
    // Attachment node n as a function of the body state: G_r = dr_n / d body, G_v = dv_n / d body.
    Eigen::Matrix<double, 3, 13> Gr = Eigen::Matrix<double, 3, 13>::Zero(), Gv = Gr;
    Gr.block<3, 3>(0, 0) = I3;
    Gv.block<3, 3>(0, 3) = I3;
    if (rigid_) {
      Gr.block<3, 4>(0, 6) = DRotDq(q, d.attach_B);
      Gv.block<3, 4>(0, 6) = DRotDq(q, w_B.cross(d.attach_B));
      Gv.block<3, 3>(0, 10) = -R * Skew(d.attach_B);
    }
    FillNodes(j, y, pose, BodyTwist(y), ws);  // the node velocities of this cable (drag)
    const double m = d.rho * l;
    // Adds d(a_i)/d(node jn) given the 3x3 derivatives of a_i with respect to r_jn, v_jn.
    auto add_node = [&](int i, int jn, const Eigen::Matrix3d& A_r, const Eigen::Matrix3d& A_v) {
      const int row = d.offset + 6 * (i - 1) + 3;
      if (jn <= 0) return;  // the anchor is fixed (Eq. 32)
      if (jn < n) {
        const int col = d.offset + 6 * (jn - 1);
        J.Add(row, col, A_r);
        J.Add(row, col + 3, A_v);
      } else {
        const Eigen::Matrix<double, 3, 13> A = A_r * Gr + A_v * Gv;
        J.Add(row, b, A.leftCols(nb));
      }
    };
    // Adds the derivatives of a force on the body at this attachment with respect to node k's
    // r and v (k = n: the body's own states through G_r, G_v).
    const Eigen::Matrix3d Sd_RT = Skew(d.attach_B) * R.transpose();
    auto body_body = [&](const Eigen::Matrix<double, 3, 13>& df_body) {
      dF_body += df_body;
      if (rigid_) dMB_body += Sd_RT * df_body;
    };
    auto body_node = [&](int k, const Eigen::Matrix3d& A_r, const Eigen::Matrix3d& A_v) {
      if (k <= 0) return;  // the anchor is fixed
      if (k == n) {
        body_body(A_r * Gr + A_v * Gv);
        return;
      }
      const int col = d.offset + 6 * (k - 1);
      if (rigid_) {
        Eigen::Matrix<double, 6, 3> Gk, Gc;
        Gk << R.transpose() * A_r, Sd_RT * A_r;
        Gc << R.transpose() * A_v, Sd_RT * A_v;
        const Eigen::Matrix<double, 6, 3> Ak = E * Gk, Ac = E * Gc;
        J.Add(b + 3, col, Ak.topRows<3>());
        J.Add(b + 3, col + 3, Ac.topRows<3>());
        J.Add(b + 10, col, Ak.bottomRows<3>());
        J.Add(b + 10, col + 3, Ac.bottomRows<3>());
      } else {
        const Eigen::Matrix3d Et = E.topLeftCorner<3, 3>();
        J.Add(b + 3, col, Et * A_r);
        J.Add(b + 3, col + 3, Et * A_v);
      }
    };
    const Eigen::Matrix3d Z3 = Eigen::Matrix3d::Zero();
    Eigen::Vector3d f_string = Eigen::Vector3d::Zero();  // string_damping's reaction on the body
    for (int i = 1; i < n; ++i) {
      const int row = d.offset + 6 * (i - 1);
      J.AddIdentity(row, row + 3, 3, 1.0);  // r_i' = v_i
      // Drag on the node: derivative with respect to its velocity.
      Eigen::Matrix3d drag_v = Eigen::Matrix3d::Zero();
      if (d.air > 0.0 && d.cd > 0.0) {
        Eigen::Vector3d tdir = scheme_ == Scheme::kLumped
                                   ? Eigen::Vector3d((elements[j][i].u + elements[j][i + 1].u).normalized())
                                   : du[j].rs(i).normalized();
        // u = wind - v: d/dv = -d/du; per unit mass (the drag is per unit length).
        drag_v = -NormalDragJacobianFlow(d.air, d.cd, d.diameter, d.wind - ws.V_.col(i), tdir) / d.rho;
      }
      if (scheme_ == Scheme::kLumped) {
        // a_i = ((T u)_{i+1} - (T u)_i) / m: segment k's tangent is K_k (d / d(r_k - r_{k-1})).
        Eigen::Matrix3d Kp, Cp, Km, Cm;
        elements[j][i + 1].Tangent(p, Kp, Cp);
        elements[j][i].Tangent(p, Km, Cm);
        add_node(i, i - 1, Km / m, Cm / m);
        add_node(i, i, -(Kp + Km) / m, -(Cp + Cm) / m + drag_v);
        add_node(i, i + 1, Kp / m, Cp / m);
      } else {
        const Du2012Cable<double>& K = du[j];
        const double sd = K.sdot(i), sdd = i * ws.Ldd_(j) / n;
        for (int jn = std::max(0, i - 2); jn <= std::min(n, i + 2); ++jn) {
          Eigen::Matrix3d Fr, Fv;
          K.TangentBlock(i, jn, Fr, Fv);
          Eigen::Matrix3d A_r = Fr / K.m(i), A_v = Fv / K.m(i);
          if (transport_) {  // a -= r_ss sdot^2 + r_s sddot
            const double wss = (jn == i) ? -2.0 / (l * l) : (std::abs(jn - i) == 1 ? 1.0 / (l * l) : 0.0);
            A_r -= (wss * sd * sd + K.RsWeight(i, jn) * sdd) * I3;
          }
          if (jn == i) A_v += drag_v;
          add_node(i, jn, A_r, A_v);
        }
      }
      if (d.string_c > 0.0) {
        // f_i = -c l P w, w = v_i - (1 - s) v_0 - s v_n, P = I - t t^T, t along r_{i+1} - r_{i-1}
        // (v_0: the anchor, fixed; tc = t). Its reaction -s f_i acts on the body.
        const double s = static_cast<double>(i) / n, cl = d.string_c * l;
        const Eigen::Vector3d dr = ws.R_.col(i + 1) - ws.R_.col(i - 1);
        const double len = dr.norm();
        const Eigen::Vector3d tc = dr / len;
        const Eigen::Vector3d w = ws.V_.col(i) - (1.0 - s) * ws.V_.col(0) - s * ws.V_.col(n);
        const Eigen::Matrix3d P = I3 - tc * tc.transpose();
        const Eigen::Vector3d Pw = P * w;
        const Eigen::Matrix3d G = cl * (tc.dot(w) * P + tc * Pw.transpose()) / len;  // d f_i / d dr
        f_string += s * cl * Pw;
        add_node(i, i, Z3, -cl * P / m);
        add_node(i, n, Z3, s * cl * P / m);
        add_node(i, i + 1, G / m, Z3);
        add_node(i, i - 1, -G / m, Z3);
        body_node(i, Z3, s * cl * P);
        body_node(n, Z3, -s * s * cl * P);
        body_node(i + 1, -s * G, Z3);
        body_node(i - 1, s * G, Z3);
      }
      if (d.friction && i == 1) {
        // f_1 = -F(v) u, v = reel rate + u . (v_1 - v_0) - l' (element 1, its chord u).
        const TensionElement<double>& e1 = elements[j][1];
        double slope = 0.0;
        const double F =
            FrictionForce(d, ws.Ld_(j) + e1.u.dot(e1.dv) - (ws.Ld_(j) + ws.pulley_dLd_(j)) / n, &slope);
        const Eigen::Matrix3d P = I3 - e1.u * e1.u.transpose();
        const Eigen::Matrix3d A_r = -slope * e1.u * (P * e1.dv).transpose() / e1.len - F * P / e1.len;
        add_node(1, 1, A_r / m, -slope * e1.u * e1.u.transpose() / m);
      }
    }
    // The end force on the body, f = -T u of element n (nodes n-1, n), plus the weight of the
    // half segment riding on it (lumped; constant in y).
    Eigen::Matrix3d Kn, Cn;
    elements[j][n].Tangent(p, Kn, Cn);
    const Eigen::Vector3d f = -elements[j][n].T * elements[j][n].u + m_end(j) * g_ + f_string;
    // df/dr_{n-1} = K, df/dv_{n-1} = C; df/d body = -K G_r - C G_v. The body's accelerations
    // are E G (SolveBody) with G = [R^T F; M_B - ...] the body-frame generalised force.
    // M_B = sum d_j x (R^T f_j) + R^T m_ext.
    body_node(n - 1, Kn, Cn);
    body_body(-Kn * Gr - Cn * Gv);
    if (rigid_) dMB_body.block<3, 4>(0, 6) += Skew(d.attach_B) * DRotTDq(q, f);
  }

  // Body rows.
  J.AddIdentity(b, b + 3, 3, 1.0);  // p' = v
  if (air_density_ > 0.0) {
    const Eigen::Vector3d u = wind_ - y.segment<3>(b + 3);
    dF_body.block<3, 3>(0, 3) -= BodyDragJacobianFlow(air_density_, body_cda_, u);
  }
  if (body_damping_) {
    // F = -R C_t R^T v: d/dv and, through R(q), d/dq; M_B = -C_r omega_B.
    const Eigen::Vector3d v = y.segment<3>(b + 3);
    const Eigen::Matrix3d Ct = damp_t_.asDiagonal();
    dF_body.block<3, 3>(0, 3) -= R * Ct * R.transpose();
    if (rigid_) {
      dF_body.block<3, 4>(0, 6) -= DRotDq(q, Ct * (R.transpose() * v)) + R * Ct * DRotTDq(q, v);
      dMB_body.block<3, 3>(0, 10) -= Eigen::Matrix3d(damp_r_.asDiagonal());
    }
  }
  if (!rigid_) {
    J.Add(b + 3, b, E.topLeftCorner<3, 3>() * dF_body.leftCols(nb));
  } else {
    // q' = q (x) (0, w) / 2 - (|q|^2 - 1) q.
    const double drift = q.squaredNorm() - 1.0;
    Eigen::Matrix4d dq_dq;
    dq_dq.row(0) << 0.0, -w_B.transpose();
    dq_dq.block<3, 1>(1, 0) = w_B;
    dq_dq.block<3, 3>(1, 1) = -Skew(w_B);
    dq_dq = 0.5 * dq_dq - drift * Eigen::Matrix4d::Identity() - 2.0 * q * q.transpose();
    Eigen::Matrix<double, 4, 3> dq_dw;
    dq_dw.row(0) = -q.tail<3>().transpose();
    dq_dw.bottomRows<3>() = q(0) * I3 + Skew(q.tail<3>());
    J.Add(b + 6, b + 6, dq_dq);
    J.Add(b + 6, b + 10, 0.5 * dq_dw);
    // d G / d body: G = [R^T F - sum m w x (w x d); M_B - w x I_c w - sum m d x (w x (w x d))]
    // (SolveBody; the sums over the body's mass at its centre of mass and the end masses).
    Eigen::Matrix<double, 6, 13> dG = Eigen::Matrix<double, 6, 13>::Zero();
    dG.topRows<3>() = R.transpose() * dF_body;
    dG.block<3, 4>(0, 6) += DRotTDq(q, body.F_W);
    dMB_body.block<3, 4>(0, 6) += DRotTDq(q, m_ext_);
    // The weight at the centre of mass: M_B gains c x (R^T m g).
    if (com_offset_) dMB_body.block<3, 4>(0, 6) += com_skew_B_ * DRotTDq(q, mass_ * g_);
    dG.bottomRows<3>() = dMB_body;
    dG.block<3, 3>(3, 10) += -Skew(w_B) * inertia_ + Skew(inertia_ * w_B);
    // The centripetal terms of the point masses: the body's own mass at its centre of mass
    // (k = -1) and the end masses at the attachments.
    for (int j = -1; j < num_cables(); ++j) {
      const double m = j < 0 ? (com_offset_ ? mass_ : 0.0) : m_end(j);
      if (m == 0.0) continue;
      const Eigen::Vector3d& dj = j < 0 ? com_B_ : cables_[j].attach_B;
      // v = w x (w x d) = w (w . d) - d |w|^2.
      const Eigen::Matrix3d dv = w_B.dot(dj) * I3 + w_B * dj.transpose() - 2.0 * dj * w_B.transpose();
      dG.block<3, 3>(0, 10) -= m * dv;
      dG.block<3, 3>(3, 10) -= m * Skew(dj) * dv;
    }
    Eigen::Matrix<double, 6, 13> dA = E * dG;
    // a_W = R a_B: R's own dependence on q.
    dA.block<3, 4>(0, 6) += DRotDq(q, R.transpose() * body.acc.head<3>());
    J.Add(b + 3, b, dA.topRows<3>());
    J.Add(b + 10, b, dA.bottomRows<3>());
  }
  for (Eigen::Index k = 0; k < jac_pattern_.nonZeros(); ++k) {
    if (!std::isfinite(values[k])) {
      ws.failure_ = "non-finite Jacobian";
      return false;
    }
  }
  return true;
}

}  // namespace cdpm

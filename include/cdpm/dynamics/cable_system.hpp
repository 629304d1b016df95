#pragma once
/// @file
/// The coupled cable-plus-end-effector system of Du et al. (2012) as a first-order ODE
/// y' = f(t, y) for the integrators.
///
/// Cables: n + 1 nodes (both ends included), l = L_j(t) / n (Eq. 10). Node 0 is the anchor
/// (fixed, Eq. 32), node n the attachment, moving with the end-effector (Eqs. 29, 31). The
/// interior nodes 1..n-1 are states. Two schemes:
///  - du2012: Du et al. Eq. 15: central differences (Eqs. 11-12) of
///    rho r_tt = d/ds[EA eps/(1+eps) r_s] + rho g with eps = (|r_s|^2 - 1)/2 (Eq. 3) and the
///    convective term rho (v_{i+1} - v_{i-1}) sdot_i / l of Eq. 14b, sdot_i = i Ldot / n;
///    the end force p_j from the last segment as a tension-only linear element (Sec. 4).
///    With `transport_terms` the terms r_ss sdot^2 + r_s sddot of Eq. 8 are kept.
///  - lumped: conservative lumped masses rho l at the interior nodes joined by tension-only
///    elastic segments: node forces are differences of segment tensions; with fixed lengths
///    and no damping the energy (Energy()) is conserved exactly by the continuous flow. The
///    half segment at the attachment, rho l / 2, rides on the end-effector (its weight, and its
///    inertia in the body's coupled 6x6 mass matrix: MoorDyn's lumping); without it the scheme
///    converges at first order only (the body would miss rho L / (2 n) per cable).
/// Neither scheme lets a cable push: every tension is clamped at zero.
///
/// Effects: cable_damping (Kelvin-Voigt: T = EA eps + c deps/dt, MoorDyn's BA), aero_drag
/// (quadratic normal drag on the nodes, per-axis drag on the body, relative to the wind),
/// external_wrench, extra_length (series compliance of the first element: its strain is
/// computed over l + length), transport_terms (du2012), length_offset (in the schedule).
/// pulley (PulleyGeometry): node 0 is the exit point on the wheel, which follows the direction to
/// node 1, and the free length is L - r (beta - beta_ref) (the commanded length counts the
/// wrapped arc from the reference at the case's pose); with `axis` the wheel swivels.
///
/// End-effector: a rigid body with a unit quaternion (no gimbal lock) and body-frame angular
/// velocity (Newton-Euler, Eq. 28), or a point mass.
///
/// State layout: per cable, per interior node [r (3), v (3)] (world frame), cables in case
/// order; then the body: [p (3), v (3)] and for a rigid body [q (w, x, y, z), omega_B (3)].
/// The Jacobian is block-tridiagonal per cable plus the arrow coupling through the body.

#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/SparseCore>

#include "cdpm/cables/discretised_cable.hpp"
#include "cdpm/cables/pulley.hpp"
#include "cdpm/dynamics/length_schedule.hpp"
#include "cdpm/geometry/pose.hpp"
#include "cdpm/model/case.hpp"

namespace cdpm {

struct DynamicOptions {
  int nodes = 0;                     ///< > 0: override every cable's node count
  std::optional<Scheme> scheme;      ///< override discretization.scheme
};

class CableSystem {
 public:
  /// @throws cdpm::Error for cases the dynamics cannot run (naming the key).
  CableSystem(const Case& c, LengthSchedule schedule, const DynamicOptions& opt = {});

  int size() const { return size_; }
  int num_cables() const { return static_cast<int>(cables_.size()); }
  bool rigid() const { return rigid_; }
  Scheme scheme() const { return scheme_; }
  int nodes(int j) const { return cables_[j].n + 1; }
  int node_offset(int j) const { return cables_[j].offset; }   ///< index of node 1's r
  int body_offset() const { return body_offset_; }
  const LengthSchedule& schedule() const { return schedule_; }
  const Case& case_data() const { return case_; }

  /// y' = f(t, y); returns false for a non-finite or inadmissible state. Allocation-free
  /// (uses preallocated scratch: not thread-safe on one object).
  bool EvalRhs(double t, const Eigen::Ref<const Eigen::VectorXd>& y, Eigen::Ref<Eigen::VectorXd> ydot) const;

  /// Why the last EvalRhs returned false (empty if it did not).
  const std::string& last_failure() const { return failure_; }

  /// Structural nonzeros of df/dy (contains the diagonal).
  Eigen::SparseMatrix<double> JacobianPattern() const;

  /// The analytic df/dy at (t, y): the tangent of Du's Eq. 16 blocks (block-pentadiagonal per
  /// cable) or of the lumped segments (block-tridiagonal), plus the arrow coupling through the
  /// attachment nodes and the body. Writes the values in the compressed-column order of
  /// JacobianPattern() (nnz entries). Allocation-free. The drag on cable nodes is
  /// differentiated with respect to the node velocity only (its dependence on the cable
  /// direction is left out: a Newton-matrix approximation). Returns false for a non-finite or
  /// inadmissible state, like EvalRhs.
  bool EvalJacobian(double t, const Eigen::Ref<const Eigen::VectorXd>& y, double* values) const;

  Pose BodyPose(const Eigen::Ref<const Eigen::VectorXd>& y) const;
  /// [v; omega] in world axes.
  Vector6d BodyTwist(const Eigen::Ref<const Eigen::VectorXd>& y) const;
  /// Tension at the anchor (first element) and at the attachment (last element, Du's p_j).
  void EndTensions(double t, const Eigen::Ref<const Eigen::VectorXd>& y, Eigen::Ref<Eigen::VectorXd> T_anchor,
                   Eigen::Ref<Eigen::VectorXd> T_attach) const;
  /// Number of elements in tension-only slack (zero tension) at this state.
  int SlackElements(double t, const Eigen::Ref<const Eigen::VectorXd>& y) const;
  /// All node positions of cable j (3 x nodes), ends included.
  Eigen::Matrix3Xd NodePositions(int j, const Eigen::Ref<const Eigen::VectorXd>& y) const;
  /// Kinetic + elastic + gravitational energy (J) of the lumped model (exact invariant of the
  /// lumped scheme at fixed lengths without damping; an approximate one for du2012).
  double Energy(double t, const Eigen::Ref<const Eigen::VectorXd>& y) const;

  /// Static equilibrium of the discretised system with the lengths at time t: cable nodes and
  /// body pose, from `guess` (nodes start on their elastic catenaries). Nested solves with
  /// KINSOL: per cable a banded system for its nodes, outside the body's wrench balance.
  /// @return the state (zero velocities); `ok` false with `message` on failure.
  Eigen::VectorXd SolveEquilibrium(double t, const Pose& guess, bool* ok, std::string* message) const;
  /// The same from a nearby state `y` (warm start: its nodes and body pose).
  Eigen::VectorXd Equilibrate(double t, Eigen::VectorXd y, bool* ok, std::string* message) const;
  /// The body pose of the static equilibrium at time t from a nearby state (warm start).
  Pose StaticPose(double t, const Eigen::VectorXd& near, bool* ok) const;

  /// Moves the body by a world twist offset [dp; dtheta] and gives it a twist [v; omega]
  /// (world), shifting each cable's nodes by i/n of the attachment's displacement/velocity
  /// (initial_state.pose_offset / velocity).
  void ApplyInitialOffset(Eigen::VectorXd& y, const Vector6d& offset, const Vector6d& twist) const;

 private:
  struct CableData {
    int n = 0;              // segments
    int offset = 0;         // state index of node 1
    double EA = 0, rho = 0, c = 0, diameter = 0, cd = 0, air = 0, extra = 0;
    Eigen::Vector3d wind = Eigen::Vector3d::Zero();
    Eigen::Vector3d anchor = Eigen::Vector3d::Zero();
    Eigen::Vector3d attach_B = Eigen::Vector3d::Zero();
    Eigen::Matrix3d skew_B = Eigen::Matrix3d::Zero(), skew2_B = Eigen::Matrix3d::Zero();  // [d x], [d x]^2
    std::optional<PulleyGeometry> pulley;  // radius > 0 only
  };
  void FillNodes(int j, const Eigen::Ref<const Eigen::VectorXd>& y, const Pose& pose, const Vector6d& twist) const;
  // Node accelerations of cable j into ydot, force of the cable on the body into f_body.
  void CableRhs(int j, double L, double Ld, double Ldd, Eigen::Ref<Eigen::VectorXd> ydot,
                Eigen::Vector3d& f_body, double* T_anchor, double* T_attach, int* slack,
                bool tangent = false) const;
  bool EvalRhsImpl(double t, const Eigen::Ref<const Eigen::VectorXd>& y, Eigen::Ref<Eigen::VectorXd> ydot,
                   bool tangent) const;

  Case case_;
  LengthSchedule schedule_;
  std::vector<CableData> cables_;
  Scheme scheme_ = Scheme::kDu2012;
  bool rigid_ = true, transport_ = false;
  double mass_ = 0;
  Eigen::Matrix3d inertia_ = Eigen::Matrix3d::Identity(), inertia_inv_ = Eigen::Matrix3d::Identity();
  Eigen::Vector3d g_ = Eigen::Vector3d::Zero(), f_ext_ = Eigen::Vector3d::Zero(), m_ext_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d body_cda_ = Eigen::Vector3d::Zero(), wind_ = Eigen::Vector3d::Zero();
  double air_density_ = 0;
  int size_ = 0, body_offset_ = 0;
  // Scratch (preallocated at construction).
  mutable std::string failure_;
  mutable double compression_ = 0.0;  // compressive stiffness factor (equilibrium solves only)
  mutable Eigen::Matrix3Xd R_, V_;
  mutable Eigen::VectorXd T_, Td_, L_, Ld_, Ldd_;
  // Pulley: change of the free length from the wrap (m) and its rate (m/s), per cable, set by
  // FillNodes (the exit node follows node 1) and added by CableRhs.
  mutable Eigen::VectorXd pulley_dL_, pulley_dLd_;
  mutable Eigen::Matrix3Xd rp_;
  // Per cable: the Eq. 16 kernel (du2012) and the tension-only elements 1..n (element k joins
  // nodes k-1 and k; du2012 uses the first and the last), kept for the Jacobian.
  mutable std::vector<Du2012Cable<double>> du_;
  mutable std::vector<std::vector<TensionElement<double>>> elements_;
  // Lumped scheme: the attachment's half-segment mass per cable (kg), set by CableRhs, and the
  // body's accelerations from the coupled mass matrix it creates.
  bool end_mass_ = false;
  mutable Eigen::VectorXd m_end_;
  struct BodyAccel {
    Vector6d acc;        // [a_W (world linear acceleration); omega_B' (body frame)]
    Matrix6d E;          // d acc / d G: blockdiag(R, I) M6^-1, G the body-frame generalised force
    Eigen::Vector3d F_W;  // total world force on the body (cables incl. end weights, gravity, drag, external)
  };
  // Solves the body's Newton-Euler equations with the end masses; F_W and M_B (body frame,
  // about the origin) are the applied force and moment. E is filled only with want_E (the
  // Jacobian needs it, the RHS does not).
  BodyAccel SolveBody(const Pose& pose, const Eigen::Vector3d& w_B, const Eigen::Vector3d& F_W,
                      const Eigen::Vector3d& M_B, bool want_E) const;
  mutable BodyAccel body_;  // of the last EvalRhs (EvalJacobian uses it)
  Eigen::SparseMatrix<double> jac_pattern_;  // compressed JacobianPattern()
  mutable Eigen::VectorXd jac_scratch_;
};

}  // namespace cdpm

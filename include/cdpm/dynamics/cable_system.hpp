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
///  - quasi_static (src/dynamics/quasi_static.cpp): no cable nodes. Each cable is an elastic
///    catenary (SolveCatenary, full weight rho |g|, extra_length as its series compliance),
///    solved at every evaluation for the free length L_j(t) between the anchor (with a pulley:
///    the exit point toward the attachment, the free length changed by the wrap) and the
///    attachment at the current pose, warm-started from the workspace's last solution. The
///    force on the body is the catenary's end force; cable_damping adds c (d chord/dt - Ldot) / L
///    along the chord of a taut cable. Cable inertia: discretization.quasi_static_cable_mass
///    `lumped` puts rho L_j / 3 of each cable at its attachment as inertia only (the weight is
///    in the catenary): the kinetic energy of a straight cable pinned at the anchor, moving
///    with its attachment, v(s) = (s / L) v_B (Rayleigh's rule: exact to first order in
///    rho L / M for the hanging mass); `none` leaves the cables massless. Left out: cable
///    vibration and waves, the drag on the cables, transport_terms. A catenary that fails
///    (no convergence, a slack vertical span, non-finite) makes EvalRhs return false.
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
/// velocity (Newton-Euler, Eq. 28), or a point mass. The state is the body frame's (the tracked
/// frame's): origin O, its velocity, the frame's orientation. With a centre of mass off the origin
/// (end_effector.com = c_B, inertia I_c about it) Newton-Euler is written about O, in body axes:
///   m (a + alpha x c + w x (w x c)) = F,   I_O alpha + w x (I_c w) + m c x (a + w x (w x c)) = M_O,
/// I_O = I_c - m [c x]^2: the body is a point mass m at c plus I_c, exactly like the lumped end
/// masses, and SolveBody (the one place that knows the body's mass distribution) solves the
/// coupled 6x6 system for both. Gravity acts at c (AddBodyLoad); the external wrench, the body's
/// drag and body_damping at O.
///
/// State layout: per cable, per interior node [r (3), v (3)] (world frame), cables in case
/// order; then the body: [p (3), v (3)] and for a rigid body [q (w, x, y, z), omega_B (3)].
/// quasi_static: the body's states only (body_offset() 0, size() 6 or 13).
/// The Jacobian is block-tridiagonal per cable plus the arrow coupling through the body.

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/SparseCore>

#include "cdpm/cables/cable_span.hpp"
#include "cdpm/cables/discretised_cable.hpp"
#include "cdpm/cables/pulley.hpp"
#include "cdpm/dynamics/length_schedule.hpp"
#include "cdpm/geometry/pose.hpp"
#include "cdpm/model/case.hpp"

namespace cdpm {

struct DynamicOptions {
  int nodes = 0;                 ///< > 0: override every cable's node count
  std::optional<Scheme> scheme;  ///< override discretization.scheme
};

/// Settings of the static equilibrium of the discretised system (CableSystem::Equilibrate).
/// Every nested solve is bounded by these caps; none of them loops without limit.
struct EquilibriumOptions {
  /// Compressive stiffness of a slack element as a fraction of EA: keeps the Newton matrices
  /// regular when an element of a start guess is slack; no effect at an equilibrium with every
  /// element in tension. 0 gives the tension-only model of the dynamics.
  double compression = 1e-6;
  long max_outer_iterations = 100;  ///< Newton iterations of the body's wrench balance
  long max_inner_iterations = 200;  ///< Newton iterations of one cable's node solve (cold start)
  /// Cap on the cable node solves of one call (each one a banded Newton solve of one cable).
  long max_cable_solves = 20000;
  /// Weight continuation (SolveEquilibrium only): when the direct solve fails, the weight of
  /// the cables and of the body is raised from this fraction to 1 in geometric steps.
  double continuation_start = 1e-3;
  int continuation_steps = 8;
  /// Called now and then during long work (a continuation step, a failed attempt); may be empty.
  std::function<void(const std::string& what)> progress;
};

/// A state projected onto the cables' constraints (CableSystem::ConsistentState) and how far
/// the given one was moved.
struct ConsistentStateResult {
  bool ok = false;
  std::string message;                   ///< the cause, when not ok
  Eigen::VectorXd y;                     ///< the consistent state
  Pose pose;                             ///< its body pose
  Vector6d twist = Vector6d::Zero();     ///< its body twist [v; omega], world axes
  double translation = 0.0;              ///< m, |p - p_given|
  double rotation = 0.0;                 ///< rad, angle of R R_given^T (0 for a point mass)
  double velocity_change = 0.0;          ///< m/s, |v - v_given|
  double angular_velocity_change = 0.0;  ///< rad/s, |omega - omega_given|
  double length_scale = 0.0;             ///< m, L_w: the rotation weight of the projection's metric
  int constraints = 0;                   ///< cables held at their chord length (taut at the equilibrium)
  double constraint_residual = 0.0;      ///< m, max |chord - equilibrium chord| after (a)
};

enum class EquilibriumStatus {
  kOk,
  kNoConvergence,   ///< the wrench balance did not converge within its iterations
  kCableFailure,    ///< a cable's node solve failed (the message names the cable)
  kBudgetExceeded,  ///< max_cable_solves reached
  kInadmissible,    ///< the lengths or the start state are not admissible (non-positive length)
};
const char* ToString(EquilibriumStatus s);

struct EquilibriumStats {
  long outer_iterations = 0;   ///< Newton iterations of the wrench balance (all attempts)
  long cable_solves = 0;       ///< banded node solves of single cables
  long inner_iterations = 0;   ///< their Newton iterations
  int continuation_steps = 0;  ///< weight steps taken (0: the direct solve worked)
  /// Largest linear-solver matrix created (entries, i.e. doubles): banded per cable, so O(nodes).
  long matrix_entries = 0;
};

struct EquilibriumResult {
  EquilibriumStatus status = EquilibriumStatus::kNoConvergence;
  std::string message;           ///< the cause, when not ok
  Eigen::VectorXd y;             ///< the state (zero velocities); the last iterate when not ok
  double wrench_residual = 0.0;  ///< max |wrench| / (m g) at y (NaN if it could not be evaluated)
  EquilibriumStats stats;
  bool ok() const { return status == EquilibriumStatus::kOk; }
};

/// The additive split f = f_E + f_I of the right-hand side for IMEX methods (arkode_imex):
///  - kImplicit: the stiff part: x' = v for the cable nodes and the body (incl. the quaternion
///    kinematics), the cables' elastic forces (axial tension along the segments, its geometric
///    transverse part, Kelvin-Voigt damping, Eq. 16's convective term) and the pulley_friction
///    (a stiff dashpot on the anchor-side element, like the Kelvin-Voigt damping) on the nodes, and the
///    cables' wrench on the body through its 6x6 mass matrix;
///  - kExplicit: the rest: gravity, drag (cables and body), string_damping, the external wrench, Eq. 8's
///    transport terms and the body's gyroscopic and centripetal terms;
///  - kFull: their sum (what EvalRhs gives), bit for bit up to the order of the additions.
/// quasi_static has no cable states: all of f is its implicit part (the explicit one is zero).
enum class RhsPart { kFull, kImplicit, kExplicit };

/// The immutable model of the coupled system. Every evaluation takes a caller-owned
/// Workspace (MakeWorkspace()): the model holds no scratch space, so one CableSystem can be
/// evaluated from several threads at once, each with its own workspace.
class CableSystem {
 private:
  struct BodyAccel {
    Vector6d acc = Vector6d::Zero();  // [a_W (world linear acceleration); omega_B' (body frame)]
    Matrix6d E = Matrix6d::Zero();  // d acc / d G: blockdiag(R, I) M6^-1, G the body-frame generalised force
    Eigen::Vector3d F_W = Eigen::Vector3d::Zero();  // total world force on the body
  };

 public:
  /// Working storage of the evaluations (preallocated by MakeWorkspace(); no evaluation
  /// allocates). One per thread; it also carries the tangent data of the last evaluation
  /// from EvalRhs's pass inside EvalJacobian, and the cause of the last failure.
  class Workspace {
   public:
    /// Why the last evaluation returned false (empty if it did not).
    const std::string& failure() const { return failure_; }

   private:
    friend class CableSystem;
    std::string failure_;
    Eigen::Matrix3Xd R_, V_;        // node positions and velocities of the cable at hand
    Eigen::VectorXd L_, Ld_, Ldd_;  // schedule at t
    // Pulley: change of the free length from the wrap (m) and its rate (m/s), per cable, set by
    // FillNodes (the exit node follows node 1) and added by CableRhs.
    Eigen::VectorXd pulley_dL_, pulley_dLd_;
    // Per cable: the Eq. 16 kernel (du2012) and the tension-only elements 1..n (element k joins
    // nodes k-1 and k; du2012 uses the first and the last), kept for the Jacobian.
    std::vector<Du2012Cable<double>> du_;
    std::vector<std::vector<TensionElement<double>>> elements_;
    // Lumped scheme: the attachment's half-segment mass per cable (kg), set by CableRhs.
    Eigen::VectorXd m_end_;
    BodyAccel body_;  // of the last EvalRhs (EvalJacobian uses it)
    // quasi_static: per cable the warm start (the last converged catenary), the last solution
    // and its span, and the finite-difference scratch of the body Jacobian.
    std::vector<CatenaryGuess> qs_guess_;
    std::vector<CableSolution> qs_sol_;
    std::vector<CableSpan> qs_span_;
    Eigen::VectorXd qs_y_, qs_f0_, qs_f1_;
    Eigen::VectorXd qs_TA_, qs_TB_;  // tensions at the anchor and the attachment (damping included)
    // The (t, y) whose cables qs_sol_ holds for the output functions (EndTensions, SlackElements,
    // NodePositions, Energy at one sample solve once); EvalRhs invalidates it.
    bool qs_valid_ = false;
    double qs_t_ = 0.0;
    Eigen::VectorXd qs_yc_;
    Eigen::VectorXd state_scratch_;  // size(): EndTensions, SlackElements, EvalJacobian's RHS pass
  };

  /// @throws cdpm::Error for cases the dynamics cannot run (naming the key).
  CableSystem(const Case& c, LengthSchedule schedule, const DynamicOptions& opt = {});

  /// Working storage sized for this model (allocates; do it once per thread).
  Workspace MakeWorkspace() const;

  int size() const { return size_; }
  int num_cables() const { return static_cast<int>(cables_.size()); }
  bool rigid() const { return rigid_; }
  Scheme scheme() const { return scheme_; }
  int nodes(int j) const { return cables_[j].n + 1; }
  int node_offset(int j) const { return cables_[j].offset; }  ///< index of node 1's r
  int body_offset() const { return body_offset_; }
  const LengthSchedule& schedule() const { return schedule_; }
  const Case& case_data() const { return case_; }

  /// y' = f(t, y); returns false for a non-finite or inadmissible state (ws.failure() says
  /// why). Allocation-free; thread-safe with one workspace per thread.
  bool EvalRhs(double t, const Eigen::Ref<const Eigen::VectorXd>& y, Eigen::Ref<Eigen::VectorXd> ydot,
               Workspace& ws) const;

  /// One part of the split right-hand side (RhsPart); kFull is EvalRhs. Allocation-free.
  bool EvalRhsPart(double t, const Eigen::Ref<const Eigen::VectorXd>& y, Eigen::Ref<Eigen::VectorXd> ydot,
                   RhsPart part, Workspace& ws) const;

  /// Structural nonzeros of df/dy (contains the diagonal).
  Eigen::SparseMatrix<double> JacobianPattern() const;

  /// The analytic df/dy at (t, y): the tangent of Du's Eq. 16 blocks (block-pentadiagonal per
  /// cable) or of the lumped segments (block-tridiagonal), plus the arrow coupling through the
  /// attachment nodes and the body. Writes the values in the compressed-column order of
  /// JacobianPattern() (nnz entries). Allocation-free. The drag on cable nodes is
  /// differentiated with respect to the node velocity only (its dependence on the cable
  /// direction is left out: a Newton-matrix approximation). Returns false for a non-finite or
  /// inadmissible state, like EvalRhs.
  bool EvalJacobian(double t, const Eigen::Ref<const Eigen::VectorXd>& y, double* values,
                    Workspace& ws) const;

  Pose BodyPose(const Eigen::Ref<const Eigen::VectorXd>& y) const;
  /// [v; omega] in world axes (v: the body-frame origin's velocity).
  Vector6d BodyTwist(const Eigen::Ref<const Eigen::VectorXd>& y) const;
  /// The end-effector's own 6x6 mass matrix about the body-frame origin in body axes, for
  /// [v_B; omega_B] (kinetic energy T = x^T M x / 2): [m I, -m [c x]; m [c x], I_c - m [c x]^2]
  /// (the lumped cable masses of a scheme are not in it). Point mass: m I in the top left.
  Matrix6d BodyMassMatrix() const;
  /// Tension at the anchor (first element) and at the attachment (last element, Du's p_j).
  /// Allocation-free.
  void EndTensions(double t, const Eigen::Ref<const Eigen::VectorXd>& y, Eigen::Ref<Eigen::VectorXd> T_anchor,
                   Eigen::Ref<Eigen::VectorXd> T_attach, Workspace& ws) const;
  /// Number of elements in tension-only slack (zero tension) at this state. Allocation-free.
  int SlackElements(double t, const Eigen::Ref<const Eigen::VectorXd>& y, Workspace& ws) const;
  /// All node positions of cable j (3 x nodes), ends included. quasi_static: `nodes` points at
  /// equal steps of unstretched length on the catenary, with the lengths of the workspace's last
  /// evaluation (EndTensions, EvalRhs) at y.
  Eigen::Matrix3Xd NodePositions(int j, const Eigen::Ref<const Eigen::VectorXd>& y, Workspace& ws) const;
  /// Kinetic + elastic + gravitational energy (J) of the lumped model (exact invariant of the
  /// lumped scheme at fixed lengths without damping; an approximate one for du2012).
  double Energy(double t, const Eigen::Ref<const Eigen::VectorXd>& y, Workspace& ws) const;

  /// Static equilibrium of the discretised system with the lengths at time t: cable nodes and
  /// body pose. The start is robust: the body from straight-cable forward statics about
  /// `guess`, the nodes on their elastic catenaries; if that fails, the case's guess itself,
  /// then continuation in the weight (opt.continuation_*). Thread-safe (own storage).
  EquilibriumResult SolveEquilibrium(double t, const Pose& guess, const EquilibriumOptions& opt = {}) const;
  /// The same from a nearby state `y` (warm start: its nodes and body pose), without the
  /// forward-statics start or the continuation. Nested solves: per cable a banded Newton
  /// solve (KINSOL, band matrix, never dense) for its nodes, outside the body's wrench balance.
  EquilibriumResult Equilibrate(double t, const Eigen::VectorXd& y, const EquilibriumOptions& opt = {}) const;

  /// The state at time t nearest to a given body pose and twist that is consistent with the
  /// cables, from the static equilibrium `y_static` at t (docs/models.md, Initial state):
  ///  (a) the pose projected (Gauss-Newton, weighted least squares |dp|^2 + L_w^2 |dtheta|^2,
  ///      L_w the rms attachment radius) onto the poses where every cable taut at y_static keeps
  ///      its chord length there (with a pulley: chord plus wrapped arc); with fewer taut cables
  ///      than degrees of freedom the other directions keep the given pose;
  ///  (b) the twist projected (least squares, same metric) onto the null space of those cables'
  ///      chord-rate Jacobian;
  ///  (c) the cable nodes in static equilibrium with the body held at that pose (the banded node
  ///      solves of Equilibrate), the node velocities i / n of their attachment's velocity;
  ///  (d) the pose moved along the stretching directions (~0.1 mm) until no taut chord
  ///      accelerates at rest (J M^-1 F = 0): the tensions the swing needs there, so that the
  ///      stiff axial modes start at rest.
  /// quasi_static has no nodes: (a), (b) and (d) only. With `project` false the pose and twist
  /// are kept as given (initial_state.pose_offset: Du et al.'s initial pose error, cables
  /// stretched) and only (c) is done: the nodes on their static shapes for that pose.
  ConsistentStateResult ConsistentState(double t, const Eigen::VectorXd& y_static, const Pose& pose,
                                        const Vector6d& twist, const EquilibriumOptions& opt = {},
                                        bool project = true) const;
  /// Chord length of cable j at this pose (m): anchor to attachment; with a pulley the exit
  /// point's tangent to the attachment plus the wrapped arc's change r (beta - beta_ref).
  double ChordLength(int j, const Pose& pose) const;

  /// Moves the body by a world twist offset [dp; dtheta] and gives it a twist [v; omega]
  /// (world), shifting each cable's nodes by i/n of the attachment's displacement/velocity
  /// (initial_state.pose_offset / velocity).
  void ApplyInitialOffset(Eigen::VectorXd& y, const Vector6d& offset, const Vector6d& twist) const;

 private:
  struct CableData {
    int n = 0;       // segments
    int offset = 0;  // state index of node 1
    double EA = 0, rho = 0, c = 0, diameter = 0, cd = 0, air = 0, extra = 0;
    double string_c = 0;                             // string_damping coefficient, N s/m^2 (0: off)
    double fric_v = 0, fric_c = 0, fric_eps = 1e-3;  // pulley_friction: N s/m, N, m/s
    bool friction = false;                           // pulley_friction acts
    Eigen::Vector3d wind = Eigen::Vector3d::Zero();
    Eigen::Vector3d anchor = Eigen::Vector3d::Zero();
    Eigen::Vector3d attach_B = Eigen::Vector3d::Zero();
    Eigen::Matrix3d skew_B = Eigen::Matrix3d::Zero(), skew2_B = Eigen::Matrix3d::Zero();  // [d x], [d x]^2
    std::optional<PulleyGeometry> pulley;                                                 // radius > 0 only
  };
  // Terms the static solves change (explicit, never stored in the model): the compressive
  // regularisation of slack elements and a scale of the weight (continuation).
  struct StaticTerms {
    double compression = 0.0;
    double weight = 1.0;
  };
  void FillNodes(int j, const Eigen::Ref<const Eigen::VectorXd>& y, const Pose& pose, const Vector6d& twist,
                 Workspace& ws) const;
  // Node accelerations of cable j into ydot, force of the cable on the body into f_body.
  void CableRhs(int j, double L, double Ld, double Ldd, Eigen::Ref<Eigen::VectorXd> ydot,
                Eigen::Vector3d& f_body, double* T_anchor, double* T_attach, int* slack, bool tangent,
                const StaticTerms& terms, RhsPart part, Workspace& ws) const;
  bool EvalRhsImpl(double t, const Eigen::Ref<const Eigen::VectorXd>& y, Eigen::Ref<Eigen::VectorXd> ydot,
                   bool tangent, RhsPart part, Workspace& ws) const;
  // Solves the body's Newton-Euler equations with the end masses m_end (per cable); F_W and
  // M_B (body frame, about the origin) are the applied force and moment. E is filled only with
  // want_E (the Jacobian needs it, the RHS does not).
  BodyAccel SolveBody(const Pose& pose, const Eigen::Vector3d& w_B, const Eigen::Vector3d& F_W,
                      const Eigen::Vector3d& M_B, const Eigen::VectorXd& m_end, bool want_E) const;
  // string_damping: the force on interior node i of cable d (l the unstretched segment length).
  static Eigen::Vector3d StringDampingForce(const CableData& d, int i, double l, const Eigen::Matrix3Xd& R,
                                            const Eigen::Matrix3Xd& V);
  // pulley_friction: the friction force F(v) = viscous v + coulomb tanh(v / velocity_scale) at
  // the travel v over the wheel; dF/dv into *slope when given.
  static double FrictionForce(const CableData& d, double v, double* slope = nullptr);
  // The body's kinetic energy and the potential of its weight (at the centre of mass).
  double BodyEnergy(const Eigen::Ref<const Eigen::VectorXd>& y) const;
  // Adds the body's weight (at the centre of mass; its moment (R c) x m g about the origin) times
  // `weight` (the continuation's scale) and the external wrench (at the origin) to F and M (world).
  void AddBodyLoad(const Pose& pose, double weight, Eigen::Vector3d& F, Eigen::Vector3d& M) const;
  // Adds the body_damping force (world, at the body-frame origin) and moment (world) at this pose and twist.
  void AddBodyDamping(const Pose& pose, const Vector6d& twist, Eigen::Vector3d& F, Eigen::Vector3d& M) const;
  // The equilibrium from state y with the given weight scale (one nested solve).
  // body_fixed: the nodes only, the body held at y's pose (no wrench balance).
  EquilibriumResult EquilibrateScaled(double t, const Eigen::VectorXd& y, const EquilibriumOptions& opt,
                                      double weight, EquilibriumStats& stats, bool body_fixed = false) const;
  // y with the body at `pose`, zero velocities and the nodes on their elastic catenaries.
  Eigen::VectorXd StartState(double t, const Pose& pose, Workspace& ws) const;
  // The body pose on straight elastic cables near `guess` (minimum of their potential energy).
  Pose StraightCablePose(double t, const Pose& guess, Workspace& ws) const;

  // quasi_static (quasi_static.cpp). Solves every cable's catenary at the pose with the
  // lengths in ws.L_ (into ws.qs_sol_), adds the forces on the body into F (world) and their
  // moments about the body origin into M (world); m_end_ gets the lumped masses. False with
  // ws.failure() naming the cable when one fails.
  bool QuasiStaticCables(const Pose& pose, const Vector6d& twist, Eigen::Vector3d& F, Eigen::Vector3d& M,
                         Workspace& ws) const;
  // The cables at (t, y) for the output functions, reusing the last solve at the same (t, y).
  bool QuasiStaticSolveAt(double t, const Eigen::Ref<const Eigen::VectorXd>& y, Workspace& ws) const;
  bool QuasiStaticRhs(double t, const Eigen::Ref<const Eigen::VectorXd>& y, Eigen::Ref<Eigen::VectorXd> ydot,
                      Workspace& ws) const;
  bool QuasiStaticJacobian(double t, const Eigen::Ref<const Eigen::VectorXd>& y, double* values,
                           Workspace& ws) const;
  // The body's wrench balance on the catenaries (Newton on the pose, from `guess`).
  EquilibriumResult QuasiStaticEquilibrium(double t, const Pose& guess, const EquilibriumOptions& opt) const;
  void QuasiStaticEndTensions(double t, const Eigen::Ref<const Eigen::VectorXd>& y,
                              Eigen::Ref<Eigen::VectorXd> T_anchor, Eigen::Ref<Eigen::VectorXd> T_attach,
                              int* slack, Workspace& ws) const;
  double QuasiStaticEnergy(double t, const Eigen::Ref<const Eigen::VectorXd>& y, Workspace& ws) const;
  Eigen::Matrix3Xd QuasiStaticNodes(int j, const Eigen::Ref<const Eigen::VectorXd>& y, Workspace& ws) const;

  Case case_;
  LengthSchedule schedule_;
  std::vector<CableData> cables_;
  Scheme scheme_ = Scheme::kDu2012;
  bool rigid_ = true, transport_ = false;
  bool end_mass_ = false;  // lumped: the attachment's half segment rides on the body
  // (quasi_static with cable mass lumped: rho L / 3 per cable)
  bool quasi_static_ = false;
  double mass_ = 0;
  // inertia_: I_c about the centre of mass (body axes); inertia_O_ = I_c - m [c x]^2 about the
  // origin; inertia_inv_ = I_c^-1 (the decoupled case, c = 0 and no end masses).
  Eigen::Matrix3d inertia_ = Eigen::Matrix3d::Identity(), inertia_inv_ = Eigen::Matrix3d::Identity(),
                  inertia_O_ = Eigen::Matrix3d::Identity();
  Eigen::Vector3d com_B_ = Eigen::Vector3d::Zero();  // end_effector.com (rigid body), m
  Eigen::Matrix3d com_skew_B_ = Eigen::Matrix3d::Zero();
  bool com_offset_ = false;  // com_B_ != 0
  Eigen::Vector3d g_ = Eigen::Vector3d::Zero(), f_ext_ = Eigen::Vector3d::Zero(),
                  m_ext_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d body_cda_ = Eigen::Vector3d::Zero(), wind_ = Eigen::Vector3d::Zero();
  double air_density_ = 0;
  // body_damping: viscous coefficients along / about the body axes (zero: off).
  Eigen::Vector3d damp_t_ = Eigen::Vector3d::Zero(), damp_r_ = Eigen::Vector3d::Zero();
  bool body_damping_ = false;
  int size_ = 0, body_offset_ = 0, max_nodes_ = 0;
  Eigen::SparseMatrix<double> jac_pattern_;  // compressed JacobianPattern()
};

}  // namespace cdpm

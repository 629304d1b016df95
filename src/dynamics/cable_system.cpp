#include "cdpm/dynamics/cable_system.hpp"

#include <algorithm>
#include <cmath>

#include "cdpm/cables/cable_span.hpp"
#include "cdpm/cables/discretised_cable.hpp"
#include "cdpm/cables/drag.hpp"
#include "cdpm/cables/strain_limit.hpp"
#include "cdpm/core/error.hpp"
#include "cdpm/core/finite.hpp"
#include "cdpm/statics/static_model.hpp"

namespace cdpm {
namespace {

Eigen::Quaterniond QuatOf(const Eigen::Ref<const Eigen::VectorXd>& y, int k) {
  return Eigen::Quaterniond(y(k), y(k + 1), y(k + 2), y(k + 3));
}

}  // namespace

CableSystem::CableSystem(const Case& c, LengthSchedule schedule, const DynamicOptions& opt)
    : case_(c), schedule_(std::move(schedule)) {
  scheme_ = opt.scheme.value_or(c.discretization.scheme);
  rigid_ = c.end_effector.type == EndEffectorType::kRigidBody;
  quasi_static_ = scheme_ == Scheme::kQuasiStatic;
  end_mass_ = scheme_ == Scheme::kLumped ||
              (quasi_static_ && c.discretization.quasi_static_cable_mass == QuasiStaticCableMass::kLumped);
  transport_ = c.effects.transport_terms.listed && c.effects.transport_terms.enabled;
  mass_ = c.end_effector.mass;
  if (rigid_) {
    inertia_ = c.end_effector.inertia_B;
    inertia_inv_ = inertia_.inverse();
    com_B_ = c.end_effector.com_B;
    com_skew_B_ = Skew(com_B_);
    com_offset_ = !com_B_.isZero(0.0);
    inertia_O_ = inertia_ - mass_ * com_skew_B_ * com_skew_B_;
  }
  g_ = c.gravity;
  if (c.effects.external_wrench.listed) {
    f_ext_ = c.effects.external_wrench.force;
    m_ext_ = c.effects.external_wrench.torque;
  }
  const AeroDragEffect& drag = c.effects.cable.aero_drag;
  if (drag.listed) {
    body_cda_ = drag.body_cda;
    wind_ = drag.wind;
    air_density_ = drag.air_density;
  }
  if (c.effects.body_damping.listed) {
    damp_t_ = c.effects.body_damping.translational;
    if (rigid_) damp_r_ = c.effects.body_damping.rotational;
    body_damping_ = !damp_t_.isZero(0.0) || !damp_r_.isZero(0.0);
  }
  if (schedule_.num_cables() != c.num_cables()) {
    throw Error(c.path, 0, "drive", std::to_string(c.num_cables()) + " cable lengths",
                std::to_string(schedule_.num_cables()));
  }
  int offset = 0, max_nodes = 0;
  for (int j = 0; j < c.num_cables(); ++j) {
    const CableEffects e = ResolveCableEffects(c, j);
    CableData d;
    d.n = (opt.nodes > 0 ? opt.nodes : c.cables[j].nodes) - 1;
    if (d.n < 2) throw Error(c.path, 0, "nodes", "at least 3 nodes per cable", std::to_string(d.n + 1));
    const CableType& type = c.type_of(j);
    d.EA = type.EA;
    d.rho = type.rho;
    d.c = e.cable_damping.listed ? e.cable_damping.coefficient : 0.0;
    if (e.string_damping.listed) d.string_c = e.string_damping.coefficient;
    if (e.pulley_friction.listed) {
      d.fric_v = e.pulley_friction.viscous;
      d.fric_c = e.pulley_friction.coulomb;
      d.fric_eps = e.pulley_friction.velocity_scale;
      d.friction = d.fric_v > 0.0 || d.fric_c > 0.0;
    }
    if (quasi_static_ && (d.string_c > 0.0 || d.friction)) {
      // The quasi_static scheme has no cable nodes: neither loss has anything to act on (the
      // registry's EffectSpec::cable_nodes_only; a test keeps the two lists the same).
      throw Error(
          c.path, 0, d.string_c > 0.0 ? "effects.string_damping" : "effects.pulley_friction",
          "scheme du2012 or lumped (the quasi_static scheme has no cable nodes and does not model it)",
          "scheme quasi_static with cable " + c.cables[j].name + " damped");
    }
    d.diameter = type.diameter.value_or(0.0);
    if (e.aero_drag.listed) {
      d.air = e.aero_drag.air_density;
      d.cd = e.aero_drag.cable_cd;
      d.wind = e.aero_drag.wind;
    }
    d.extra = e.extra_length.listed ? e.extra_length.length : 0.0;
    d.anchor = c.cables[j].anchor_W;
    d.attach_B = rigid_ ? c.cables[j].attachment_B : Eigen::Vector3d::Zero();
    d.skew_B = Skew(d.attach_B);
    d.skew2_B = d.skew_B * d.skew_B;
    if (e.pulley.listed && e.pulley.radius > 0.0) {
      // Reference: the span from the anchor to the attachment at the case's pose.
      const Pose ref =
          rigid_ ? Pose::FromVector(c.end_effector.pose) : Pose::FromPosition(c.end_effector.pose.head<3>());
      const Eigen::Vector3d to = ref.p_W + ref.R_WB * d.attach_B - d.anchor;
      const Eigen::Vector3d up =
          g_.norm() > 0.0 ? Eigen::Vector3d(-g_.normalized()) : Eigen::Vector3d::UnitZ();
      const Eigen::Vector3d inflow = e.pulley.axis ? Eigen::Vector3d(e.pulley.axis->normalized()) : up;
      if (to.norm() <= e.pulley.radius || to.normalized().cross(inflow).norm() < 1e-9) {
        throw Error(c.path, 0, "effects.pulley",
                    "a span leaving the pulley at an angle to its inflow direction",
                    "cable " + c.cables[j].name + " along the inflow direction or within the radius");
      }
      d.pulley.emplace(e.pulley.radius, d.anchor, to.normalized(), inflow, e.pulley.axis.has_value());
    }
    d.offset = offset;
    if (!quasi_static_) offset += 6 * (d.n - 1);  // quasi_static: no node states
    max_nodes = std::max(max_nodes, d.n + 1);
    cables_.push_back(d);
  }
  body_offset_ = offset;
  size_ = offset + (rigid_ ? 13 : 6);
  max_nodes_ = max_nodes;
  jac_pattern_ = JacobianPattern();
  jac_pattern_.makeCompressed();
}

CableSystem::Workspace CableSystem::MakeWorkspace() const {
  Workspace ws;
  const int nc = num_cables();
  ws.failure_.reserve(256);
  ws.R_.setZero(3, max_nodes_);
  ws.V_.setZero(3, max_nodes_);
  ws.L_.setZero(nc);
  ws.Ld_.setZero(nc);
  ws.Ldd_.setZero(nc);
  ws.pulley_dL_.setZero(nc);
  ws.pulley_dLd_.setZero(nc);
  ws.m_end_.setZero(nc);
  for (const CableData& d : cables_) {
    ws.elements_.emplace_back(static_cast<std::size_t>(d.n + 1));
    ws.du_.emplace_back();
    if (scheme_ == Scheme::kDu2012) ws.du_.back().Resize(d.n);  // the lumped scheme never uses the kernel
  }
  ws.state_scratch_.setZero(size_);
  if (quasi_static_) {
    ws.qs_guess_.assign(static_cast<std::size_t>(nc), CatenaryGuess{});
    ws.qs_sol_.assign(static_cast<std::size_t>(nc), CableSolution{});
    ws.qs_span_.assign(static_cast<std::size_t>(nc), CableSpan{});
    ws.qs_y_.setZero(size_);
    ws.qs_f0_.setZero(std::max(size_, nc));  // also the tension scratch of SlackElements
    ws.qs_f1_.setZero(std::max(size_, nc));
    ws.qs_TA_.setZero(nc);
    ws.qs_TB_.setZero(nc);
    ws.qs_yc_.setZero(size_);
  }
  return ws;
}

Pose CableSystem::BodyPose(const Eigen::Ref<const Eigen::VectorXd>& y) const {
  Pose p;
  p.p_W = y.segment<3>(body_offset_);
  if (rigid_) p.R_WB = QuatOf(y, body_offset_ + 6).normalized().toRotationMatrix();
  return p;
}

Vector6d CableSystem::BodyTwist(const Eigen::Ref<const Eigen::VectorXd>& y) const {
  Vector6d tw = Vector6d::Zero();
  tw.head<3>() = y.segment<3>(body_offset_ + 3);
  if (rigid_) tw.tail<3>() = BodyPose(y).R_WB * y.segment<3>(body_offset_ + 10);
  return tw;
}

double CableSystem::BodyEnergy(const Eigen::Ref<const Eigen::VectorXd>& y) const {
  // T = x^T M x / 2 with x = [v_B; omega_B]; the weight at the centre of mass.
  const Pose pose = BodyPose(y);
  Vector6d x = Vector6d::Zero();
  x.head<3>() = pose.R_WB.transpose() * y.segment<3>(body_offset_ + 3);
  if (rigid_) x.tail<3>() = y.segment<3>(body_offset_ + 10);
  return 0.5 * x.dot(BodyMassMatrix() * x) - mass_ * g_.dot(pose.Transform(com_B_));
}

Matrix6d CableSystem::BodyMassMatrix() const {
  Matrix6d M = Matrix6d::Zero();
  M.topLeftCorner<3, 3>() = mass_ * Eigen::Matrix3d::Identity();
  if (rigid_) {
    M.topRightCorner<3, 3>() = -mass_ * com_skew_B_;
    M.bottomLeftCorner<3, 3>() = mass_ * com_skew_B_;
    M.bottomRightCorner<3, 3>() = inertia_O_;
  }
  return M;
}

void CableSystem::AddBodyLoad(const Pose& pose, double weight, Eigen::Vector3d& F, Eigen::Vector3d& M) const {
  const Eigen::Vector3d W = weight * mass_ * g_;
  F += W + f_ext_;
  M += m_ext_;
  if (com_offset_) M += (pose.R_WB * com_B_).cross(W);
}

void CableSystem::AddBodyDamping(const Pose& pose, const Vector6d& twist, Eigen::Vector3d& F,
                                 Eigen::Vector3d& M) const {
  const Eigen::Matrix3d& R = pose.R_WB;
  F -= R * damp_t_.cwiseProduct(R.transpose() * twist.head<3>());
  M -= R * damp_r_.cwiseProduct(R.transpose() * twist.tail<3>());
}

Eigen::Vector3d CableSystem::StringDampingForce(const CableData& d, int i, double l,
                                                const Eigen::Matrix3Xd& R, const Eigen::Matrix3Xd& V) {
  // The node's velocity relative to the chord's motion (the end velocities interpolated at the
  // node), its part normal to the local chord.
  const double s = static_cast<double>(i) / d.n;
  const Eigen::Vector3d w = V.col(i) - (1.0 - s) * V.col(0) - s * V.col(d.n);
  const Eigen::Vector3d t = (R.col(i + 1) - R.col(i - 1)).normalized();
  return -d.string_c * l * (w - t * t.dot(w));
}

double CableSystem::FrictionForce(const CableData& d, double v, double* slope) {
  const double th = std::tanh(v / d.fric_eps);
  if (slope) *slope = d.fric_v + d.fric_c * (1.0 - th * th) / d.fric_eps;
  return d.fric_v * v + d.fric_c * th;
}

void CableSystem::FillNodes(int j, const Eigen::Ref<const Eigen::VectorXd>& y, const Pose& pose,
                            const Vector6d& twist, Workspace& ws) const {
  const CableData& d = cables_[j];
  Eigen::Matrix3Xd& R = ws.R_;
  Eigen::Matrix3Xd& V = ws.V_;
  R.col(0) = d.anchor;
  V.col(0).setZero();
  for (int i = 1; i < d.n; ++i) {
    const int k = d.offset + 6 * (i - 1);
    R.col(i) = y.segment<3>(k);
    V.col(i) = y.segment<3>(k + 3);
  }
  const Eigen::Vector3d arm = pose.R_WB * d.attach_B;
  R.col(d.n) = pose.p_W + arm;
  V.col(d.n) = twist.head<3>() + twist.tail<3>().cross(arm);
  if (d.pulley) {
    // The exit point follows node 1; its velocity and the wrap rate by a central difference
    // along node 1's velocity (the geometry is smooth; step 1e-6 m).
    const PulleyGeometry& P = *d.pulley;
    const Eigen::Vector3d B = R.col(1), vB = V.col(1);
    const PulleyGeometry::Exit ex = P.ExitToward(B);
    if (!ex.outside && ws.failure_.empty()) {
      // No tangent from inside the wheel: the state is inadmissible, not a pulley geometry.
      ws.failure_ = "cable " + case_.cables[j].name + ": node 1 is inside its pulley wheel (radius " +
                    std::to_string(P.radius()) + " m): use fewer nodes or a smaller radius";
    }
    R.col(0) = ex.T;
    ws.pulley_dL_(j) = P.FreeLengthChange(ex);
    const double speed = vB.norm();
    if (speed > 0.0) {
      const double h = 1e-6 / speed;  // s
      const PulleyGeometry::Exit ep = P.ExitToward(B + h * vB), em = P.ExitToward(B - h * vB);
      V.col(0) = (ep.T - em.T) / (2.0 * h);
      ws.pulley_dLd_(j) = (P.FreeLengthChange(ep) - P.FreeLengthChange(em)) / (2.0 * h);
    } else {
      ws.pulley_dLd_(j) = 0.0;
    }
  }
}

void CableSystem::CableRhs(int j, double L, double Ld, double Ldd, Eigen::Ref<Eigen::VectorXd> ydot,
                           Eigen::Vector3d& f_body, double* T_anchor, double* T_attach, int* slack,
                           bool tangent, const StaticTerms& terms, RhsPart part, Workspace& ws) const {
  const CableData& d = cables_[j];
  const int n = d.n;
  const Eigen::Matrix3Xd& R = ws.R_;
  const Eigen::Matrix3Xd& V = ws.V_;
  const double compression = terms.compression;
  const Eigen::Vector3d g = terms.weight * g_;
  const double reel_rate = Ld;  // pulley_friction: the reel's own rate, before the wrap's
  if (d.pulley) {               // the wrapped arc (FillNodes): free length and its rate
    L += ws.pulley_dL_(j);
    Ld += ws.pulley_dLd_(j);
  }
  const double l = L / n, ld = Ld / n;
  const DiscretisedCableParams p{d.EA, d.rho, d.c, d.extra};
  // The split of an IMEX method (RhsPart): the elastic forces and x' = v are implicit, the
  // weight, the drag and the transport terms explicit; kFull is their sum.
  const bool elastic = part != RhsPart::kExplicit, forcing = part != RhsPart::kImplicit;
  const bool drag = forcing && d.air > 0.0 && d.cd > 0.0;
  // Lumped: the attachment's half segment rides on the body (its weight here, its inertia in
  // SolveBody).
  const double m_end = end_mass_ ? 0.5 * d.rho * l : 0.0;
  ws.m_end_(j) = m_end;
  f_body = forcing ? Eigen::Vector3d(m_end * g) : Eigen::Vector3d::Zero();
  // string_damping (explicit): the force on each interior node, its reaction on the body through
  // the interpolation that defines the chord's motion (the anchor's goes to the ground).
  const bool strings = forcing && d.string_c > 0.0;
  auto string_force = [&](int i) {
    const Eigen::Vector3d f = StringDampingForce(d, i, l, R, V);
    f_body -= (static_cast<double>(i) / n) * f;
    return f;
  };
  if (!elastic) {  // the explicit part alone: no element, no kernel
    for (int i = 1; i < n; ++i) {
      const int k = d.offset + 6 * (i - 1);
      const Eigen::Vector3d rs = (R.col(i + 1) - R.col(i - 1)) / (2.0 * l);
      Eigen::Vector3d a = g;
      if (drag) {  // the direction each scheme uses: Eq. 11's r_s, or the mean of the two segments
        const Eigen::Vector3d t = scheme_ == Scheme::kLumped
                                      ? Eigen::Vector3d((R.col(i) - R.col(i - 1)).normalized() +
                                                        (R.col(i + 1) - R.col(i)).normalized())
                                      : rs;
        a += NormalDrag(d.air, d.cd, d.diameter, d.wind - V.col(i), t.normalized()) / d.rho;
      }
      if (strings) a += string_force(i) / (d.rho * l);
      if (transport_ && scheme_ == Scheme::kDu2012) {  // Eq. 8: r_ss sdot^2 + r_s sddot
        const double sd = i * ld, sdd = i * Ldd / n;
        a -= (R.col(i + 1) - 2.0 * R.col(i) + R.col(i - 1)) / (l * l) * (sd * sd) + rs * sdd;
      }
      ydot.segment<3>(k).setZero();
      ydot.segment<3>(k + 3) = a;
    }
    return;
  }
  std::vector<TensionElement<double>>& el = ws.elements_[j];
  int n_slack = 0;
  double eps_max = 0.0;
  // Tension-only linear element k joining nodes k-1 and k (Du Sec. 4): the first one carries
  // the series compliance.
  auto element = [&](int k) {
    TensionElement<double>& e = el[k];
    e.Eval(R.col(k) - R.col(k - 1), V.col(k) - V.col(k - 1), l, ld, p, k == 1 ? d.extra : 0.0, compression);
    eps_max = std::max(eps_max, e.eps);
    if (!e.taut) ++n_slack;
  };
  element(1);
  element(n);
  if (T_anchor) *T_anchor = el[1].T;
  if (T_attach) *T_attach = el[n].T;
  f_body -= el[n].T * el[n].u;
  const Eigen::Vector3d g_part = forcing ? g : Eigen::Vector3d::Zero();
  // pulley_friction (implicit, a stiff dashpot): on node 1 along element 1, opposing the travel
  // over the wheel (the reel rate plus the element's elongation rate; the anchor takes the reaction).
  const Eigen::Vector3d f_fric =
      d.friction ? Eigen::Vector3d(-FrictionForce(d, reel_rate + el[1].u.dot(el[1].dv) - ld) * el[1].u)
                 : Eigen::Vector3d::Zero();

  if (scheme_ == Scheme::kLumped) {
    for (int k = 2; k < n; ++k) element(k);
    const double m = d.rho * l, inv_m = 1.0 / m;
    for (int i = 1; i < n; ++i) {
      Eigen::Vector3d F = el[i + 1].T * el[i + 1].u - el[i].T * el[i].u + m * g_part;
      if (drag) {
        const Eigen::Vector3d t = (el[i].u + el[i + 1].u).normalized();
        F += l * NormalDrag(d.air, d.cd, d.diameter, d.wind - V.col(i), t);
      }
      if (strings) F += string_force(i);
      if (i == 1) F += f_fric;
      const int k = d.offset + 6 * (i - 1);
      ydot.segment<3>(k) = V.col(i);
      ydot.segment<3>(k + 3) = F * inv_m;
    }
  } else {
    // Du et al. Eq. 16: m_i a_i = f_i - (c v)_i - (k r)_i with the blocks of the kernel
    // (tension-only, Kelvin-Voigt damping on the strain rate), plus drag and Eq. 8's terms.
    Du2012Cable<double>& K = ws.du_[j];
    eps_max =
        std::max(eps_max, K.Assemble(R.leftCols(n + 1), V.leftCols(n + 1), l, ld, p, tangent, compression));
    for (int i = 1; i < n; ++i) {
      const double m = K.m(i);
      Eigen::Vector3d F = K.InternalForce(i, R, V) + m * g_part;
      if (drag) F += l * NormalDrag(d.air, d.cd, d.diameter, d.wind - V.col(i), K.rs(i).normalized());
      if (strings) F += string_force(i);
      if (i == 1) F += f_fric;
      Eigen::Vector3d a = F / m;
      if (transport_ && forcing) {  // Eq. 8: r_ss sdot^2 + r_s sddot
        const double sd = K.sdot(i), sdd = i * Ldd / n;
        a -= (R.col(i + 1) - 2.0 * R.col(i) + R.col(i - 1)) / (l * l) * (sd * sd) + K.rs(i) * sdd;
      }
      const int k = d.offset + 6 * (i - 1);
      ydot.segment<3>(k) = V.col(i);
      ydot.segment<3>(k + 3) = a;
    }
  }
  if (slack) *slack += n_slack;
  // The strain criterion shared with the statics and the workspace (cables/strain_limit.hpp).
  if (StrainExceeds(eps_max, case_.type_of(j)) && ws.failure_.empty()) {
    ws.failure_ =
        "cable " + case_.cables[j].name + " reached a strain of " + std::to_string(eps_max) + " (limit " +
        std::to_string(StrainLimit(case_.type_of(j))) + "): the discretised cable has failed" +
        (scheme_ == Scheme::kDu2012 ? " (the du2012 scheme is not robust to slack cables: try scheme lumped)"
                                    : "");
  }
}

bool CableSystem::EvalRhs(double t, const Eigen::Ref<const Eigen::VectorXd>& y,
                          Eigen::Ref<Eigen::VectorXd> ydot, Workspace& ws) const {
  return EvalRhsImpl(t, y, ydot, false, RhsPart::kFull, ws);
}

bool CableSystem::EvalRhsPart(double t, const Eigen::Ref<const Eigen::VectorXd>& y,
                              Eigen::Ref<Eigen::VectorXd> ydot, RhsPart part, Workspace& ws) const {
  return EvalRhsImpl(t, y, ydot, false, part, ws);
}

bool CableSystem::EvalRhsImpl(double t, const Eigen::Ref<const Eigen::VectorXd>& y,
                              Eigen::Ref<Eigen::VectorXd> ydot, bool tangent, RhsPart part,
                              Workspace& ws) const {
  ws.failure_.clear();
  if (!AllFinite(y)) {
    ws.failure_ = "non-finite state";
    return false;
  }
  if (quasi_static_) {  // quasi_static.cpp; no stiff cable states: all of it is the implicit part
    if (part != RhsPart::kExplicit) return QuasiStaticRhs(t, y, ydot, ws);
    ydot.setZero();
    return true;
  }
  const Eigen::VectorXd& L = ws.L_;
  const Eigen::VectorXd& Ld = ws.Ld_;
  const Eigen::VectorXd& Ldd = ws.Ldd_;
  schedule_.Eval(t, ws.L_, ws.Ld_, ws.Ldd_);
  const Pose pose = BodyPose(y);
  const Vector6d twist = BodyTwist(y);
  const bool forcing = part != RhsPart::kImplicit, elastic = part != RhsPart::kExplicit;
  Eigen::Vector3d F = Eigen::Vector3d::Zero(), M = Eigen::Vector3d::Zero();
  if (forcing) AddBodyLoad(pose, 1.0, F, M);
  if (forcing && air_density_ > 0.0) {
    const Eigen::Vector3d u = wind_ - twist.head<3>();
    F += BodyDrag(air_density_, body_cda_, u);
  }
  if (forcing && body_damping_) AddBodyDamping(pose, twist, F, M);
  for (int j = 0; j < num_cables(); ++j) {
    if (!(L(j) > 0.0)) {
      if (ws.failure_.empty())
        ws.failure_ =
            "cable " + case_.cables[j].name + " length " + std::to_string(L(j)) + " m is not positive";
      return false;
    }
    FillNodes(j, y, pose, twist, ws);
    Eigen::Vector3d f;
    CableRhs(j, L(j), Ld(j), Ldd(j), ydot, f, nullptr, nullptr, nullptr, tangent, StaticTerms{}, part, ws);
    if (!ws.failure_.empty()) return false;
    F += f;
    M += (pose.R_WB * cables_[j].attach_B).cross(f);
  }
  const int b = body_offset_;
  if (elastic) {
    ydot.segment<3>(b) = twist.head<3>();
  } else {
    ydot.segment<3>(b).setZero();
  }
  // The body's accelerations are linear in the applied wrench at a given pose: the implicit
  // part takes the cables' wrench, the explicit one the rest and the gyroscopic terms.
  const Eigen::Vector3d w =
      rigid_ && forcing ? Eigen::Vector3d(y.segment<3>(b + 10)) : Eigen::Vector3d::Zero();
  ws.body_ =
      SolveBody(pose, w, F, rigid_ ? Eigen::Vector3d(pose.R_WB.transpose() * M) : Eigen::Vector3d::Zero(),
                ws.m_end_, tangent);
  const BodyAccel& body = ws.body_;
  ydot.segment<3>(b + 3) = body.acc.head<3>();
  if (rigid_ && !elastic) {
    ydot.segment<4>(b + 6).setZero();  // the kinematics are implicit, like x' = v
    ydot.segment<3>(b + 10) = body.acc.tail<3>();
  } else if (rigid_) {
    const Eigen::Quaterniond q = QuatOf(y, b + 6);
    const Eigen::Vector3d wb = y.segment<3>(b + 10);
    // qdot = q (x) (0, w) / 2, with a gentle pull back to |q| = 1 against drift.
    const Eigen::Quaterniond qw(0.0, wb.x(), wb.y(), wb.z());
    const Eigen::Quaterniond qd = q * qw;
    const double drift = q.squaredNorm() - 1.0;
    ydot(b + 6) = 0.5 * qd.w() - drift * q.w();
    ydot(b + 7) = 0.5 * qd.x() - drift * q.x();
    ydot(b + 8) = 0.5 * qd.y() - drift * q.y();
    ydot(b + 9) = 0.5 * qd.z() - drift * q.z();
    ydot.segment<3>(b + 10) = body.acc.tail<3>();  // Euler's equations (with the end masses)
  }
  return AllFinite(ydot);
}

CableSystem::BodyAccel CableSystem::SolveBody(const Pose& pose, const Eigen::Vector3d& w,
                                              const Eigen::Vector3d& F_W, const Eigen::Vector3d& M_B,
                                              const Eigen::VectorXd& m_end, bool want_E) const {
  BodyAccel out;
  out.F_W = F_W;
  out.acc.setZero();
  out.E.setZero();
  const Eigen::Matrix3d& R = pose.R_WB;
  const Eigen::Matrix3d I3 = Eigen::Matrix3d::Identity();
  double mt = mass_;
  for (int j = 0; j < num_cables(); ++j) mt += m_end(j);
  if (!rigid_) {  // the end masses sit at the point mass
    out.acc.head<3>() = F_W / mt;
    out.E.topLeftCorner<3, 3>() = I3 / mt;
    return out;
  }
  const Eigen::Vector3d Iw = inertia_ * w;
  if (!end_mass_ && !com_offset_) {  // Newton and Euler decouple
    out.acc.head<3>() = F_W / mass_;
    out.acc.tail<3>() = inertia_inv_ * (M_B - w.cross(Iw));
    out.E.topLeftCorner<3, 3>() = R / mass_;
    out.E.bottomRightCorner<3, 3>() = inertia_inv_;
    return out;
  }
  // Point masses m_k rigidly at d_k (body frame), about the body's origin, in body axes with
  // a_B = R^T a_W and alpha = omega_B': the body's own mass m at its centre of mass c (I_c about
  // it) and the end masses m_j at the attachments d_j (lumped scheme):
  //   [mt I, -S; S, J] [a_B; alpha] = [G1; G2],
  //   G1 = R^T F - sum m_k w x (w x d_k),  G2 = M_B - w x I_c w - sum m_k d_k x (w x (w x d_k)),
  // with S = sum m_k [d_k x] and J = I_c - sum m_k [d_k x]^2 (the inertia about the origin,
  // symmetric positive definite). By the Schur complement Z = (J + S S / mt)^-1 (the inertia
  // about the centre of mass of everything):
  //   alpha = Z (G2 - S G1 / mt),  a_B = (G1 + S alpha) / mt.
  Eigen::Matrix3d S = mass_ * com_skew_B_, J = inertia_O_;
  const Eigen::Vector3d wwc = w.cross(w.cross(com_B_));
  Eigen::Vector3d G1 = R.transpose() * F_W - mass_ * wwc, G2 = M_B - w.cross(Iw) - mass_ * com_B_.cross(wwc);
  for (int j = 0; j < num_cables(); ++j) {
    const double m = m_end(j);
    if (m == 0.0) continue;
    const Eigen::Vector3d& d = cables_[j].attach_B;
    S += m * cables_[j].skew_B;
    J -= m * cables_[j].skew2_B;
    const Eigen::Vector3d wwd = w.cross(w.cross(d));
    G1 -= m * wwd;
    G2 -= m * d.cross(wwd);
  }
  const Eigen::Matrix3d Z = (J + S * S / mt).inverse();  // 3x3: cofactors, no allocation
  const Eigen::Vector3d alpha = Z * (G2 - S * G1 / mt);
  out.acc.head<3>() = R * ((G1 + S * alpha) / mt);
  out.acc.tail<3>() = alpha;
  if (want_E) {  // M6^-1 = [A, B; C, D]: D = Z, C = -Z S / mt, B = S Z / mt, A = (I + S C) / mt
    const Eigen::Matrix3d C = -Z * S / mt;
    out.E.topLeftCorner<3, 3>() = R * ((I3 + S * C) / mt);
    out.E.topRightCorner<3, 3>() = R * (S * Z / mt);
    out.E.bottomLeftCorner<3, 3>() = C;
    out.E.bottomRightCorner<3, 3>() = Z;
  }
  return out;
}

Eigen::SparseMatrix<double> CableSystem::JacobianPattern() const {
  // Exact structure: r_i' = v_i (identity only); v_i' depends on the nodes i-2..i+2 (du2012:
  // the stencils of tau_{i+-1}) or i-1..i+1 (lumped), both r and v; the last two nodes see the
  // body through the attachment, the body sees the last element of every cable.
  std::vector<Eigen::Triplet<double>> trip;
  const int nb = rigid_ ? 13 : 6, b = body_offset_;
  const int reach = scheme_ == Scheme::kLumped ? 1 : 2;
  auto block = [&](int r0, int nr, int c0, int nc) {
    for (int r = 0; r < nr; ++r)
      for (int cc = 0; cc < nc; ++cc) trip.emplace_back(r0 + r, c0 + cc, 1.0);
  };
  auto identity = [&](int r0, int c0, int size) {
    for (int k = 0; k < size; ++k) trip.emplace_back(r0 + k, c0 + k, 1.0);
  };
  for (const CableData& d : cables_) {
    if (quasi_static_) break;  // the body block only
    for (int i = 1; i < d.n; ++i) {
      const int ri = d.offset + 6 * (i - 1);
      identity(ri, ri, 3);  // the Newton matrix I - gamma J needs the diagonal
      identity(ri, ri + 3, 3);
      for (int k = std::max(1, i - reach); k <= std::min(d.n - 1, i + reach); ++k)
        block(ri + 3, 3, d.offset + 6 * (k - 1), 6);
      // The attachment moves with the body; string_damping: every node sees the chord's motion,
      // and the body every node's reaction.
      if (i >= d.n - reach || d.string_c > 0.0) block(ri + 3, 3, b, nb);
      if (i == d.n - 1 || d.string_c > 0.0) block(b + 3, nb - 3, ri, 6);
    }
  }
  identity(b, b, 3);
  identity(b, b + 3, 3);
  block(b + 3, nb - 3, b, nb);
  Eigen::SparseMatrix<double> P(size_, size_);
  P.setFromTriplets(trip.begin(), trip.end(), [](double a, double) { return a; });
  return P;
}

void CableSystem::EndTensions(double t, const Eigen::Ref<const Eigen::VectorXd>& y,
                              Eigen::Ref<Eigen::VectorXd> T_anchor, Eigen::Ref<Eigen::VectorXd> T_attach,
                              Workspace& ws) const {
  if (quasi_static_) return QuasiStaticEndTensions(t, y, T_anchor, T_attach, nullptr, ws);
  schedule_.Eval(t, ws.L_, ws.Ld_, ws.Ldd_);
  const Pose pose = BodyPose(y);
  const Vector6d twist = BodyTwist(y);
  for (int j = 0; j < num_cables(); ++j) {
    FillNodes(j, y, pose, twist, ws);
    Eigen::Vector3d f;
    CableRhs(j, ws.L_(j), ws.Ld_(j), ws.Ldd_(j), ws.state_scratch_, f, &T_anchor(j), &T_attach(j), nullptr,
             false, StaticTerms{}, RhsPart::kFull, ws);
  }
}

int CableSystem::SlackElements(double t, const Eigen::Ref<const Eigen::VectorXd>& y, Workspace& ws) const {
  if (quasi_static_) {
    int slack = 0;
    QuasiStaticEndTensions(t, y, ws.qs_f0_.head(num_cables()), ws.qs_f1_.head(num_cables()), &slack, ws);
    return slack;
  }
  schedule_.Eval(t, ws.L_, ws.Ld_, ws.Ldd_);
  const Pose pose = BodyPose(y);
  const Vector6d twist = BodyTwist(y);
  int slack = 0;
  for (int j = 0; j < num_cables(); ++j) {
    FillNodes(j, y, pose, twist, ws);
    Eigen::Vector3d f;
    CableRhs(j, ws.L_(j), ws.Ld_(j), ws.Ldd_(j), ws.state_scratch_, f, nullptr, nullptr, &slack, false,
             StaticTerms{}, RhsPart::kFull, ws);
  }
  return slack;
}

Eigen::Matrix3Xd CableSystem::NodePositions(int j, const Eigen::Ref<const Eigen::VectorXd>& y,
                                            Workspace& ws) const {
  if (quasi_static_) return QuasiStaticNodes(j, y, ws);
  FillNodes(j, y, BodyPose(y), BodyTwist(y), ws);
  return ws.R_.leftCols(cables_[j].n + 1);
}

double CableSystem::Energy(double t, const Eigen::Ref<const Eigen::VectorXd>& y, Workspace& ws) const {
  if (quasi_static_) return QuasiStaticEnergy(t, y, ws);
  schedule_.Eval(t, ws.L_, ws.Ld_, ws.Ldd_);
  const Pose pose = BodyPose(y);
  const Vector6d twist = BodyTwist(y);
  double E = BodyEnergy(y);
  const Eigen::Matrix3Xd& R = ws.R_;
  const Eigen::Matrix3Xd& V = ws.V_;
  for (int j = 0; j < num_cables(); ++j) {
    const CableData& d = cables_[j];
    FillNodes(j, y, pose, twist, ws);
    const double l = (ws.L_(j) + (d.pulley ? ws.pulley_dL_(j) : 0.0)) / d.n, m = d.rho * l;
    for (int i = 1; i < d.n; ++i) E += 0.5 * m * V.col(i).squaredNorm() - m * g_.dot(R.col(i));
    if (end_mass_)
      E +=
          0.25 * m * V.col(d.n).squaredNorm() - 0.5 * m * g_.dot(R.col(d.n));  // the half segment on the body
    for (int k = 1; k <= d.n; ++k) {
      const double extra = (k == 1) ? d.extra : 0.0;
      const double s = (R.col(k) - R.col(k - 1)).norm() - l;
      if (s > 0.0) E += 0.5 * d.EA * s * s / (l + extra);
    }
  }
  return E;
}

void CableSystem::ApplyInitialOffset(Eigen::VectorXd& y, const Vector6d& offset,
                                     const Vector6d& twist) const {
  const Pose before = BodyPose(y);
  const Pose after = before.Perturbed(offset);
  for (int j = 0; j < num_cables() && !quasi_static_; ++j) {  // quasi_static: no nodes
    const CableData& d = cables_[j];
    const Eigen::Vector3d arm0 = before.R_WB * d.attach_B, arm1 = after.R_WB * d.attach_B;
    const Eigen::Vector3d disp = (after.p_W + arm1) - (before.p_W + arm0);
    const Eigen::Vector3d vel = twist.head<3>() + twist.tail<3>().cross(arm1);
    for (int i = 1; i < d.n; ++i) {
      const int k = d.offset + 6 * (i - 1);
      const double frac = static_cast<double>(i) / d.n;
      y.segment<3>(k) += frac * disp;
      y.segment<3>(k + 3) = frac * vel;
    }
  }
  const int b = body_offset_;
  y.segment<3>(b) = after.p_W;
  y.segment<3>(b + 3) = twist.head<3>();
  if (rigid_) {
    const Eigen::Quaterniond q(after.R_WB);
    y(b + 6) = q.w();
    y(b + 7) = q.x();
    y(b + 8) = q.y();
    y(b + 9) = q.z();
    y.segment<3>(b + 10) = after.R_WB.transpose() * twist.tail<3>();
  }
}

}  // namespace cdpm

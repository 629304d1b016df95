#include "cdpm/statics/static_model.hpp"

namespace cdpm {

StaticSettings StaticSettingsFromCase(const Case& c, std::optional<CableModel> cable_model) {
  StaticSettings s;
  const int n = c.num_cables();
  s.weight_factor.assign(n, 0.0);
  s.extra_length.assign(n, 0.0);
  bool any_sag = false;
  for (int j = 0; j < n; ++j) {
    const CableEffects e = ResolveCableEffects(c, j);
    s.extra_length[j] = e.extra_length.listed ? e.extra_length.length : 0.0;
    if (e.cable_sag.listed) {
      s.weight_factor[j] = e.cable_sag.weight_factor;
      any_sag = any_sag || e.cable_sag.weight_factor > 0.0;
    }
  }
  s.cable_model = any_sag ? CableModel::kCatenary : CableModel::kStraight;
  if (cable_model) {
    s.cable_model = *cable_model;
    for (int j = 0; j < n; ++j) {
      if (*cable_model == CableModel::kStraight) {
        s.weight_factor[j] = 0.0;
      } else if (!ResolveCableEffects(c, j).cable_sag.listed || !any_sag) {
        s.weight_factor[j] = 1.0;
      }
    }
  }
  if (c.effects.geometric_stiffness.listed) s.geometric_factor = c.effects.geometric_stiffness.factor;
  if (c.effects.external_wrench.listed) {
    s.external_force = c.effects.external_wrench.force;
    s.external_torque = c.effects.external_wrench.torque;
  }
  return s;
}

Eigen::Vector3d AttachmentWorld(const Case& c, const Pose& pose, int j) {
  if (c.end_effector.type == EndEffectorType::kPointMass) return pose.p_W;
  return pose.Transform(c.cables[j].attachment_B);
}

CableSpan MakeSpan(const Case& c, const StaticSettings& s, const Pose& pose, int j, double L) {
  const CableType& type = c.type_of(j);
  const double g = c.gravity.norm();
  CableSpan sp;
  sp.p_A = c.cables[j].anchor_W;
  sp.p_B = AttachmentWorld(c, pose, j);
  sp.L = L;
  sp.EA = type.EA;
  sp.w = type.rho * g * s.weight_factor[j];
  sp.up = (g > 0.0) ? Eigen::Vector3d(-c.gravity / g) : Eigen::Vector3d::UnitZ();
  sp.extra_length = s.extra_length[j];
  return sp;
}

Eigen::Vector3d WeightMoment(const Case& c, const Eigen::Matrix3d& R_WB) {
  if (c.end_effector.type == EndEffectorType::kPointMass) return Eigen::Vector3d::Zero();
  return (R_WB * c.end_effector.com_B).cross(c.end_effector.mass * c.gravity);
}

Vector6d LoadWrench(const Case& c, const StaticSettings& s, const Pose& pose) {
  Vector6d w;
  w << c.end_effector.mass * c.gravity + s.external_force, s.external_torque + WeightMoment(c, pose.R_WB);
  return w;
}

Eigen::MatrixXd StructureMatrix(const Case& c, const Pose& pose) {
  const int n = c.num_cables(), dof = c.dof();
  Eigen::MatrixXd A(dof, n);
  for (int j = 0; j < n; ++j) {
    const Eigen::Vector3d B = AttachmentWorld(c, pose, j);
    const Eigen::Vector3d u = (c.cables[j].anchor_W - B).normalized();
    A.col(j).head<3>() = u;
    if (dof == 6) A.col(j).tail<3>() = (B - pose.p_W).cross(u);
  }
  return A;
}

CableWrench CalcCableWrench(const Case& c, const StaticSettings& s, const Pose& pose,
                            const Eigen::VectorXd& lengths, const std::vector<CatenaryGuess>* guesses) {
  CableWrench out;
  const int n = c.num_cables();
  out.cables.resize(n);
  for (int j = 0; j < n; ++j) {
    const CableSpan sp = MakeSpan(c, s, pose, j, lengths(j));
    const CatenaryGuess guess = guesses ? (*guesses)[j] : CatenaryGuess{};
    CableSolution& sol = out.cables[j];
    sol = SolveCable(s.cable_model, sp, guess);
    if (!sol.ok()) {
      out.ok = false;
      if (out.failed_cable < 0) out.failed_cable = j;
      continue;
    }
    out.wrench.head<3>() += sol.f_B;
    out.wrench.tail<3>() += (sp.p_B - pose.p_W).cross(sol.f_B);
  }
  return out;
}

}  // namespace cdpm

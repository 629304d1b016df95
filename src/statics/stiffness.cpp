#include "cdpm/statics/stiffness.hpp"

#include <Eigen/Eigenvalues>

#include "cdpm/statics/static_model.hpp"

namespace cdpm {

Stiffness CalcStiffness(const Case& c, const Pose& pose, const std::vector<CableSolution>& cables,
                        const StiffnessTerms& terms) {
  const int dof = c.dof();
  Stiffness out;
  out.K_elastic = Eigen::MatrixXd::Zero(dof, dof);
  out.K_geometric = Eigen::MatrixXd::Zero(dof, dof);
  for (int j = 0; j < c.num_cables(); ++j) {
    const CableSolution& sol = cables[j];
    const Eigen::Vector3d B = AttachmentWorld(c, pose, j);
    const Eigen::Vector3d u = (c.cables[j].anchor_W - B) / sol.chord;
    const Eigen::Matrix3d lateral =
        (sol.tension_B / sol.chord) * (Eigen::Matrix3d::Identity() - u * u.transpose());
    const Eigen::Matrix3d Ke = sol.K_B - lateral;
    Eigen::MatrixXd Jj(3, dof);
    Jj.leftCols<3>().setIdentity();
    const Eigen::Vector3d r = B - pose.p_W;
    if (dof == 6) Jj.rightCols<3>() = -Skew(r);
    out.K_elastic += Jj.transpose() * Ke * Jj;
    out.K_geometric += Jj.transpose() * lateral * Jj;
    if (dof == 6) out.K_geometric.bottomRightCorner<3, 3>() -= Skew(sol.f_B) * Skew(r);
  }
  if (dof == 6) {
    // The weight at the centre of mass (end_effector.com): its moment (R com) x m g about the
    // origin turns with the body, the same moment-arm term as a cable's.
    const Eigen::Vector3d r_c = pose.R_WB * c.end_effector.com_B;
    out.K_geometric.bottomRightCorner<3, 3>() -= Skew(c.end_effector.mass * c.gravity) * Skew(r_c);
  }
  out.K = terms.geometric_factor * out.K_geometric;
  if (terms.elastic) out.K += out.K_elastic;
  const Eigen::MatrixXd sym = 0.5 * (out.K + out.K.transpose());
  out.eigenvalues = Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(sym, Eigen::EigenvaluesOnly).eigenvalues();
  return out;
}

}  // namespace cdpm

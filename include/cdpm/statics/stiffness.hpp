#pragma once
/// @file
/// Stiffness of the manipulator at a static pose: K = -d(wrench on the body)/d(pose), with
/// the pose perturbed by a world-frame twist [dp; dtheta] at the body-frame origin (3 x 3 for a point
/// mass, 6 x 6 for a rigid body).
///
/// K = K_elastic + factor * K_geometric, where for each cable with unit vector u (attachment
/// toward anchor), chord c, attachment-end tension tau, arm r = R d and Jacobian J = [I, -[r x]]:
///  - K_elastic   = sum J^T (K_B - (tau / c)(I - u u^T)) J; for straight cables this is
///                  J^T (k_axial u u^T) J with k_axial = EA / L_free, Yao Eq. 20;
///  - K_geometric = sum J^T (tau / c)(I - u u^T) J - [f x][r x] (rotational block), the
///                  tension-induced part (f = force on the body at the attachment), and the
///                  weight's moment-arm term -[m g x][r_c x], r_c = R com_B (end_effector.com;
///                  zero when the centre of mass is the origin);
///  - K_B is the 3 x 3 tangent stiffness of the cable model (cables/cable_span.hpp): with the
///    catenary the sag-aware stiffness, continuous in the weight factor.

#include <vector>

#include <Eigen/Core>

#include "cdpm/cables/cable_span.hpp"
#include "cdpm/geometry/pose.hpp"
#include "cdpm/model/case.hpp"

namespace cdpm {

struct StiffnessTerms {
  bool elastic = true;          ///< include K_elastic
  double geometric_factor = 1;  ///< weight of K_geometric (0 = off)
};

struct Stiffness {
  Eigen::MatrixXd K;  ///< N/m, N/rad, N m/rad: dof x dof
  Eigen::MatrixXd K_elastic;
  Eigen::MatrixXd K_geometric;  ///< unweighted
  Eigen::VectorXd eigenvalues;  ///< of the symmetric part of K, ascending
};

/// @param cables  solutions of every cable at `pose` (e.g. from inverse statics).
Stiffness CalcStiffness(const Case& c, const Pose& pose, const std::vector<CableSolution>& cables,
                        const StiffnessTerms& terms);

}  // namespace cdpm

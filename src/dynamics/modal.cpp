#include "cdpm/dynamics/modal.hpp"

#include <algorithm>
#include <cmath>
#include <complex>

#include <Eigen/Eigenvalues>

#include "cdpm/dynamics/length_schedule.hpp"

namespace cdpm {

ModalAnalysis CalcModes(const Case& c, double t, const DynamicOptions& opt, int max_modes) {
  ModalAnalysis m;
  m.t = t;
  const Eigen::VectorXd L0 = InitialLengths(c, CableModel::kCatenary);
  const CableSystem sys(c, MakeLengthSchedule(c, L0, kPathSampling, t), opt);
  const Pose guess = c.dof() == 6 ? Pose::FromVector(c.end_effector.pose)
                                  : Pose::FromPosition(c.end_effector.pose.head<3>());
  const EquilibriumResult eq = sys.SolveEquilibrium(t, guess);
  if (!eq.ok()) {
    m.message = eq.message;
    return m;
  }
  const Eigen::VectorXd& y = eq.y;
  CableSystem::Workspace ws = sys.MakeWorkspace();
  const int n = sys.size();
  m.states = n;
  m.pose = sys.BodyPose(y).ToVector().head(c.dof());
  // Linearise with the drive frozen at t: a static schedule has no length rates there only if
  // the drive is at rest; the rates enter f through the convective terms, which is what a
  // linearisation about the moving pose would see as well.
  Eigen::MatrixXd A(n, n);
  Eigen::VectorXd fp(n), fm(n), yp = y;
  for (int j = 0; j < n; ++j) {
    const double h = 1e-7 * std::max(1.0, std::abs(y(j)));
    yp(j) = y(j) + h;
    const bool a = sys.EvalRhs(t, yp, fp, ws);
    yp(j) = y(j) - h;
    const bool b = sys.EvalRhs(t, yp, fm, ws);
    yp(j) = y(j);
    if (!a || !b) {
      m.message = "the right-hand side failed near the equilibrium: " + ws.failure();
      return m;
    }
    A.col(j) = (fp - fm) / (2.0 * h);
  }
  const Eigen::EigenSolver<Eigen::MatrixXd> es(A, true);
  if (es.info() != Eigen::Success) {
    m.message = "the eigenvalue solver did not converge";
    return m;
  }
  // Kinetic-energy weights of the velocity entries: node masses, body mass and inertia.
  Eigen::VectorXd wv = Eigen::VectorXd::Zero(n);
  for (int j = 0; j < sys.num_cables() && sys.scheme() != Scheme::kQuasiStatic; ++j) {  // no node states
    const int nodes = sys.nodes(j);
    const double node_mass = c.type_of(j).rho * L0(j) / (nodes - 1);
    for (int i = 1; i < nodes - 1; ++i)
      wv.segment<3>(sys.node_offset(j) + 6 * (i - 1) + 3).setConstant(node_mass);
  }
  const int b = sys.body_offset();
  // The body's kinetic energy with its own 6x6 mass matrix (about the body-frame origin, body
  // axes: the one the dynamics solve, centre of mass offset included) on [R^T v; omega_B].
  const Matrix6d Mb = sys.BodyMassMatrix();
  const Eigen::Matrix3d R0 = sys.BodyPose(y).R_WB;
  const Eigen::VectorXcd lam = es.eigenvalues();
  for (int k = 0; k < n; ++k) {
    if (!(lam(k).imag() > 1e-6 * std::max(1.0, std::abs(lam(k)))))
      continue;  // one of each pair; no real modes
    const Eigen::VectorXcd v = es.eigenvectors().col(k);
    Mode md;
    md.frequency = lam(k).imag() / (2.0 * M_PI);
    md.natural_frequency = std::abs(lam(k)) / (2.0 * M_PI);
    md.damping_ratio = -lam(k).real() / std::abs(lam(k));
    double e_all = 0.0, e_body = 0.0;
    for (int i = 0; i < b; ++i) e_all += wv(i) * std::norm(v(i));
    Eigen::Matrix<std::complex<double>, 6, 1> xb = Eigen::Matrix<std::complex<double>, 6, 1>::Zero();
    xb.head<3>() = R0.transpose().cast<std::complex<double>>() * v.segment<3>(b + 3);
    if (c.dof() == 6) xb.tail<3>() = v.segment<3>(b + 10);
    e_body = std::max(0.0, (xb.adjoint() * Mb.cast<std::complex<double>>() * xb)(0, 0).real());
    e_all += e_body;
    md.body_fraction = e_all > 0.0 ? e_body / e_all : 0.0;
    // Body displacement: position entries; rotation from the velocity entries (omega_B, whose
    // eigen-amplitude is lambda times the rotation) turned to world axes.
    Eigen::VectorXcd shape(c.dof());
    shape.head<3>() = v.segment<3>(b);
    if (c.dof() == 6) {
      const Eigen::Matrix3d R = sys.BodyPose(y).R_WB;
      const Eigen::Vector3cd w = v.segment<3>(b + 10) / lam(k);
      shape.tail<3>() = R.cast<std::complex<double>>() * w;
    }
    Eigen::Index imax = 0;
    shape.cwiseAbs().maxCoeff(&imax);
    const std::complex<double> ref = shape(imax);
    md.body_shape =
        std::abs(ref) > 0.0 ? Eigen::VectorXd((shape / ref).real()) : Eigen::VectorXd::Zero(c.dof());
    m.modes.push_back(md);
  }
  std::sort(m.modes.begin(), m.modes.end(),
            [](const Mode& a, const Mode& b2) { return a.frequency < b2.frequency; });
  if (max_modes > 0 && static_cast<int>(m.modes.size()) > max_modes) m.modes.resize(max_modes);
  m.ok = true;
  return m;
}

std::vector<Mode> BodyModes(const ModalAnalysis& m, double min_fraction) {
  std::vector<Mode> out;
  for (const Mode& md : m.modes) {
    if (md.body_fraction >= min_fraction) out.push_back(md);
  }
  return out;
}

}  // namespace cdpm

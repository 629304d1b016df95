// The analytic Jacobian of the coupled system (CableSystem::EvalJacobian: Du's Eq. 16 blocks
// and their tangent, the lumped segments, the arrow coupling through the body) against the
// coloured finite-difference one, at perturbed, moving, damped states.
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include <catch2/catch.hpp>

#include "../../src/dynamics/sparse_fd_jacobian.hpp"
#include "cdpm/cables/discretised_cable.hpp"
#include "cdpm/dynamics/cable_system.hpp"
#include "cdpm/io/case_reader.hpp"
#include "cdpm/statics/inverse_statics.hpp"
#include "dynamics/equilibrium_support.hpp"

using namespace cdpm;

namespace {

std::string Data(const std::string& name) { return std::string(CDPM_DATA_DIR) + "/" + name; }

// Largest entry difference per row, relative to the row's largest FD entry.
double WorstRowError(const CableSystem& sys, double t, const Eigen::VectorXd& y) {
  CableSystem::Workspace ws = sys.MakeWorkspace();
  const Eigen::SparseMatrix<double> P = sys.JacobianPattern();
  internal::SparseFdJacobian fd(P);
  REQUIRE(fd.nnz() == P.nonZeros());  // the pattern has the diagonal: same CSC structure
  std::vector<double> v_fd(static_cast<size_t>(fd.nnz())), v_an(static_cast<size_t>(fd.nnz()));
  Eigen::VectorXd f0(sys.size());
  REQUIRE(sys.EvalRhs(t, y, f0, ws));
  REQUIRE(fd.Fill(
      y, f0,
      [&](const Eigen::Ref<const Eigen::VectorXd>& yy, Eigen::Ref<Eigen::VectorXd> ff) {
        return sys.EvalRhs(t, yy, ff, ws);
      },
      v_fd.data()));
  REQUIRE(sys.EvalJacobian(t, y, v_an.data(), ws));
  const Eigen::SparseMatrix<double> Jfd = fd.ToSparse(v_fd.data()), Jan = fd.ToSparse(v_an.data());
  const Eigen::MatrixXd D = Eigen::MatrixXd(Jan - Jfd), F = Eigen::MatrixXd(Jfd);  // small test sizes
  double worst = 0.0;
  for (Eigen::Index i = 0; i < D.rows(); ++i) {
    const double scale = F.row(i).cwiseAbs().maxCoeff();
    if (scale == 0.0) {
      CHECK(D.row(i).cwiseAbs().maxCoeff() == 0.0);
      continue;
    }
    const double e = D.row(i).cwiseAbs().maxCoeff() / scale;
    worst = std::max(worst, e);
  }
  return worst;
}

// A state away from equilibrium: nodes displaced by ~0.1 mm and moving at ~0.01 m/s (the cables stay taut: FD
// across the tension-only kink would not be a derivative), the body displaced, turning and its quaternion
// slightly off unit length.
Eigen::VectorXd Perturbed(const CableSystem& sys, Eigen::VectorXd y, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int j = 0; j < sys.num_cables(); ++j) {
    for (int i = 1; i < sys.nodes(j) - 1; ++i) {
      const int k = sys.node_offset(j) + 6 * (i - 1);
      for (int a = 0; a < 3; ++a) y(k + a) += 1e-4 * u(rng);
      for (int a = 0; a < 3; ++a) y(k + 3 + a) = 0.01 * u(rng);
    }
  }
  const int b = sys.body_offset();
  for (int a = 0; a < 3; ++a) y(b + a) += 1e-3 * u(rng);
  for (int a = 0; a < 3; ++a) y(b + 3 + a) = 0.05 * u(rng);
  if (sys.rigid()) {
    for (int a = 0; a < 4; ++a) y(b + 6 + a) *= 1.0 + 1e-4 * u(rng);
    for (int a = 0; a < 3; ++a) y(b + 10 + a) = 0.05 * u(rng);
  }
  return y;
}

}  // namespace

TEST_CASE("analytic Jacobian equals the finite-difference one (FAST 50 m, both schemes)", "[dynamics]") {
  Case c = LoadCase(Data("fast50m.yaml"));
  // Every term the Jacobian differentiates: Kelvin-Voigt damping, the series compliance, the
  // transport terms of Eq. 8 and an external torque (through R^T).
  c.effects.cable.cable_damping.listed = true;
  c.effects.cable.cable_damping.coefficient = 2.0e3;
  c.effects.cable.extra_length.listed = true;
  c.effects.cable.extra_length.length = 0.5;
  c.effects.transport_terms.listed = true;
  c.effects.transport_terms.enabled = true;
  c.effects.external_wrench.listed = true;
  c.effects.external_wrench.force = Eigen::Vector3d(20, -10, 5);
  c.effects.external_wrench.torque = Eigen::Vector3d(2, -1, 3);
  // Body damping per body axis, unequal so that the rotation R(q) enters the force.
  c.effects.body_damping.listed = true;
  c.effects.body_damping.translational = Eigen::Vector3d(300.0, 800.0, 2000.0);
  c.effects.body_damping.rotational = Eigen::Vector3d(100.0, 400.0, 900.0);
  // Transverse string damping (every node sees the body through the chord's motion, the body
  // every node) and pulley friction on the anchor-side element, its tanh smooth at this scale.
  c.effects.cable.string_damping = {true, 40.0};
  c.effects.cable.pulley_friction = {true, 800.0, 200.0, 0.02};
  for (const Scheme scheme : {Scheme::kDu2012, Scheme::kLumped}) {
    DYNAMIC_SECTION(ToString(scheme)) {
      DynamicOptions o;
      o.nodes = 9;
      o.scheme = scheme;
      const CableSystem sys(c, MakeLengthSchedule(c, InitialLengths(c, CableModel::kCatenary)), o);
      bool ok = false;
      std::string msg;
      // t = 3 s: the lengths are changing (Ldot, and Lddot for the transport terms).
      Vector6d q1, q2;  // the case's waypoints: q(3 s) = q1 + 0.3 (q2 - q1)
      q1 << 1.0, 1.0, 15.0, 0.0816, -0.0813, 3.108;
      q2 << 2.0, 2.0, 16.0, 0.176, -0.174, 3.120;
      const Eigen::VectorXd y0 = cdpm::test::SolvedState(
          sys.SolveEquilibrium(3.0, Pose::FromVector(q1 + 0.3 * (q2 - q1))), &ok, &msg);
      INFO(msg);
      REQUIRE(ok);
      for (unsigned seed : {1u, 2u}) {
        const double err = WorstRowError(sys, 3.0, Perturbed(sys, y0, seed));
        INFO("seed " << seed << ": worst row-relative difference " << err);
        CHECK(err < 1e-5);
      }
    }
  }
}

TEST_CASE("analytic Jacobian equals the finite-difference one (point mass on one cable)", "[dynamics]") {
  const std::string yaml =
      "format: cdpm-case/1\nname: one cable\ngravity: [0, 0, -9.8]\n"
      "end_effector:\n  type: point_mass\n  mass: 2.0\n  pose: [0.0, 0.0, -10.0]\n"
      "cable_types:\n  t:\n    EA: 1.0e5\n    rho: 0.05\n"
      "cables:\n  - name: c1\n    type: t\n    anchor: [0, 0, 0]\n    length: 10.0\n"
      "effects:\n  cable_damping: {coefficient: 50.0}\n"
      "  body_damping: {translational: [3.0, 5.0, 8.0]}\n"
      "  string_damping: {coefficient: 2.0}\n"
      "  pulley_friction: {viscous: 30.0, coulomb: 2.0, velocity_scale: 0.02}\n"
      "discretization:\n  nodes: 7\n";
  const Case c = ParseCase(yaml, "one_cable.yaml", ".");
  for (const Scheme scheme : {Scheme::kDu2012, Scheme::kLumped}) {
    DYNAMIC_SECTION(ToString(scheme)) {
      DynamicOptions o;
      o.scheme = scheme;
      const CableSystem sys(c, MakeLengthSchedule(c, InitialLengths(c, CableModel::kCatenary)), o);
      bool ok = false;
      std::string msg;
      const Eigen::VectorXd y0 = cdpm::test::SolvedState(
          sys.SolveEquilibrium(0.0, Pose::FromPosition({0.0, 0.0, -10.003})), &ok, &msg);
      INFO(msg);
      REQUIRE(ok);
      CHECK(WorstRowError(sys, 0.0, Perturbed(sys, y0, 3u)) < 1e-5);
    }
  }
}

TEST_CASE("Du Eq. 16 blocks reproduce Eq. 15 and the tangent of a single cable", "[dynamics]") {
  // A free-standing check of the kernel on a cable with both ends fixed: m a = -(c v) - (k r)
  // equals Eq. 15 written out, and TangentBlock equals central differences of it.
  const int n = 6;
  const double L = 6.3, Ld = 0.4;
  const DiscretisedCableParams p{1.0e5, 0.2, 300.0, 0.0};
  Eigen::Matrix3Xd R(3, n + 1), V(3, n + 1);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int i = 0; i <= n; ++i) {
    R.col(i) = Eigen::Vector3d(1.02 * i, 0.01 * u(rng), 0.01 * u(rng));
    V.col(i) = Eigen::Vector3d(0.1 * u(rng), 0.1 * u(rng), 0.1 * u(rng));
  }
  const double l = L / n, ld = Ld / n;
  Du2012Cable<double> K;
  K.Resize(n);
  K.Assemble(R, V, l, ld, p, true);
  auto force = [&](const Eigen::Matrix3Xd& RR, const Eigen::Matrix3Xd& VV, int i) {
    Du2012Cable<double> k2;
    k2.Resize(n);
    k2.Assemble(RR, VV, l, ld, p);
    return Eigen::Vector3d(k2.InternalForce(i, RR, VV));
  };
  for (int i = 1; i < n; ++i) {
    // Eq. 15 times l, directly.
    auto tau = [&](int m) { return K.tau(m); };
    const Eigen::Vector3d rs = (R.col(i + 1) - R.col(i - 1)) / (2 * l);
    const Eigen::Vector3d eq15 = l * ((tau(i + 1) - tau(i - 1)) / (2 * l) * rs +
                                      tau(i) * (R.col(i + 1) - 2 * R.col(i) + R.col(i - 1)) / (l * l) -
                                      p.rho * (V.col(i + 1) - V.col(i - 1)) / l * (i * ld));
    CHECK((K.InternalForce(i, R, V) - eq15).norm() < 1e-9 * eq15.norm());
    for (int j = std::max(0, i - 2); j <= std::min(n, i + 2); ++j) {
      Eigen::Matrix3d Fr, Fv, Nr, Nv;
      K.TangentBlock(i, j, Fr, Fv);
      for (int a = 0; a < 3; ++a) {
        const double h = 1e-6;
        Eigen::Matrix3Xd Rp = R, Rm = R, Vp = V, Vm = V;
        Rp(a, j) += h;
        Rm(a, j) -= h;
        Vp(a, j) += h;
        Vm(a, j) -= h;
        Nr.col(a) = (force(Rp, V, i) - force(Rm, V, i)) / (2 * h);
        Nv.col(a) = (force(R, Vp, i) - force(R, Vm, i)) / (2 * h);
      }
      const double scale = std::max(Nr.cwiseAbs().maxCoeff(), 1.0);
      INFO("row " << i << " column node " << j);
      CHECK((Fr - Nr).cwiseAbs().maxCoeff() < 1e-6 * std::max(scale, p.EA / l));
      CHECK((Fv - Nv).cwiseAbs().maxCoeff() < 1e-6 * std::max(Nv.cwiseAbs().maxCoeff(), p.rho));
    }
  }
}

TEST_CASE("analytic Jacobian equals the finite-difference one where the lumped end masses dominate the body",
          "[dynamics]") {
  // FAST 50 m's geometry with cables 50x heavier and a body 100x lighter: the six half segments
  // (~1 kg each at 9 nodes) outweigh the 1.2 kg body, and the body turns fast (|omega| ~ 4 rad/s),
  // so the coupled 6x6 mass matrix and the centripetal terms m w x (w x d) are a large part of
  // the body rows instead of 1e-5 of them. The state is the original case's equilibrium (any
  // taut state will do for a derivative check).
  const Case c = LoadCase(Data("fast50m.yaml"));
  Case heavy = c;
  for (CableType& type : heavy.cable_types) type.rho *= 50.0;
  heavy.end_effector.mass /= 100.0;
  heavy.end_effector.inertia_B /= 100.0;
  DynamicOptions o;
  o.nodes = 9;
  o.scheme = Scheme::kLumped;
  const CableSystem sys(c, MakeLengthSchedule(c, InitialLengths(c, CableModel::kCatenary)), o);
  const CableSystem sys_heavy(heavy, MakeLengthSchedule(heavy, InitialLengths(c, CableModel::kCatenary)), o);
  bool ok = false;
  std::string msg;
  const Eigen::VectorXd y0 =
      cdpm::test::SolvedState(sys.SolveEquilibrium(0.0, Pose::FromVector(c.end_effector.pose)), &ok, &msg);
  INFO(msg);
  REQUIRE(ok);
  Eigen::VectorXd y = Perturbed(sys, y0, 3u);
  y.segment<3>(sys.body_offset() + 10) = Eigen::Vector3d(2.0, -1.0, 3.0);
  const double err = WorstRowError(sys_heavy, 0.0, y);
  INFO("worst row-relative difference " << err);
  CHECK(err < 1e-5);
}

TEST_CASE("analytic Jacobian equals the finite-difference one with the centre of mass off the body origin",
          "[dynamics]") {
  // FAST 50 m with end_effector.com 0.4 m below the origin and off-axis: the weight's moment
  // (R c) x m g (through R(q)), the coupled 6x6 mass matrix about the origin and the body's own
  // centripetal terms m w x (w x c) at |omega| ~ 4 rad/s are a large part of the body rows.
  const Case c = LoadCase(Data("fast50m.yaml"));
  Case off = c;
  off.end_effector.com_B = Eigen::Vector3d(0.1, -0.15, -0.4);
  for (const Scheme scheme : {Scheme::kDu2012, Scheme::kLumped}) {
    DYNAMIC_SECTION(ToString(scheme)) {
      DynamicOptions o;
      o.nodes = 9;
      o.scheme = scheme;
      const Eigen::VectorXd L0 = InitialLengths(c, CableModel::kCatenary);
      const CableSystem sys(c, MakeLengthSchedule(c, L0), o);
      const CableSystem sys_off(off, MakeLengthSchedule(off, L0), o);
      bool ok = false;
      std::string msg;
      const Eigen::VectorXd y0 = cdpm::test::SolvedState(
          sys.SolveEquilibrium(0.0, Pose::FromVector(c.end_effector.pose)), &ok, &msg);
      INFO(msg);
      REQUIRE(ok);
      Eigen::VectorXd y = Perturbed(sys, y0, 5u);  // any taut state will do for a derivative check
      y.segment<3>(sys.body_offset() + 10) = Eigen::Vector3d(2.0, -1.0, 3.0);
      const double err = WorstRowError(sys_off, 0.0, y);
      INFO("worst row-relative difference " << err);
      CHECK(err < 1e-5);
    }
  }
}

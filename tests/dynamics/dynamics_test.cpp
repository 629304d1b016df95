// Dynamics of the coupled system checked against physics: equilibrium, closed-form string and
// hanging-mass frequencies, energy conservation, Kelvin-Voigt damping, external wrench.
#include <cmath>
#include <complex>
#include <string>
#include <vector>

#include <Eigen/Eigenvalues>
#include <catch2/catch.hpp>

#include "cdpm/dynamics/cable_system.hpp"
#include "cdpm/dynamics/integrator.hpp"
#include "cdpm/dynamics/modal.hpp"
#include "cdpm/dynamics/simulation.hpp"
#include "cdpm/io/case_reader.hpp"
#include "cdpm/statics/inverse_statics.hpp"
#include "cdpm/statics/stiffness.hpp"
#include "dynamics/equilibrium_support.hpp"
#include "typed_integrators.hpp"

using namespace cdpm;

namespace {

std::string Data(const std::string& name) { return std::string(CDPM_DATA_DIR) + "/" + name; }

// A single vertical or horizontal cable from an anchor to a point mass.
Case OneCable(double EA, double rho, double L, const Eigen::Vector3d& anchor, const Eigen::Vector3d& mass_at,
              double mass, const Eigen::Vector3d& gravity, int nodes, Scheme scheme) {
  const std::string yaml =
      "format: cdpm-case/1\nname: one cable\ngravity: [" + std::to_string(gravity.x()) + ", " +
      std::to_string(gravity.y()) + ", " + std::to_string(gravity.z()) +
      "]\nend_effector:\n  type: point_mass\n  mass: " + std::to_string(mass) + "\n  pose: [" +
      std::to_string(mass_at.x()) + ", " + std::to_string(mass_at.y()) + ", " + std::to_string(mass_at.z()) +
      "]\ncable_types:\n  t:\n    EA: " + std::to_string(EA) + "\n    rho: " + std::to_string(rho) +
      "\ncables:\n  - name: c1\n    type: t\n    anchor: [" + std::to_string(anchor.x()) + ", " +
      std::to_string(anchor.y()) + ", " + std::to_string(anchor.z()) + "]\n    length: " + std::to_string(L) +
      "\ndiscretization:\n  nodes: " + std::to_string(nodes) + "\n  scheme: " + ToString(scheme) + "\n";
  return ParseCase(yaml, "one_cable.yaml", ".");
}

struct Run {
  std::vector<double> t;
  std::vector<Eigen::VectorXd> y;
  IntegrationOutcome outcome;
};

// A fixed step for RK4 well inside its stability limit (|h lambda| <= 2.78 on the negative real
// axis, 2.83 on the imaginary one): h = 2 / rho(J), with the spectral radius of the Jacobian at
// (t, y) from the growth of J^k v (power iteration; complex pairs need no convergence of v).
double StableRk4Step(const CableSystem& sys, double t, const Eigen::VectorXd& y) {
  Eigen::SparseMatrix<double> J = sys.JacobianPattern();
  CableSystem::Workspace ws = sys.MakeWorkspace();
  REQUIRE(sys.EvalJacobian(t, y, J.valuePtr(), ws));
  Eigen::VectorXd v = Eigen::VectorXd::Ones(y.size()), w(y.size());
  for (Eigen::Index i = 0; i < v.size(); ++i) v(i) += 0.1 * std::sin(1.0 + 7.0 * static_cast<double>(i));
  v.normalize();
  double log_growth = 0.0;
  const int k_max = 400;
  for (int k = 0; k < k_max; ++k) {
    w = J * v;
    const double g = w.norm();
    REQUIRE(g > 0.0);
    log_growth += std::log(g);
    v = w / g;
  }
  return 2.0 / std::exp(log_growth / k_max);
}

// The typed suite's options for one kind: RK4 steps with StableRk4Step at y0, the implicit
// methods use the model's analytic Jacobian (Simulate's default).
Run Integrate(const CableSystem& sys, const Eigen::VectorXd& y0, double t_end, double dt, IntegratorKind kind,
              double rtol = 1e-8, double atol = 1e-10) {
  std::vector<double> times;
  for (double t = 0.0; t <= t_end + 1e-12; t += dt) times.push_back(t);
  Run r;
  IntegratorOptions opt;
  opt.kind = kind;
  opt.rtol = rtol;
  opt.atol = atol;
  if (!testing::Adaptive(kind)) opt.max_step = StableRk4Step(sys, 0.0, y0);
  CableSystem::Workspace ws = sys.MakeWorkspace(), jac_ws = sys.MakeWorkspace();
  if (testing::Implicit(kind)) {
    opt.jacobian = [&sys, &jac_ws](double t, const Eigen::Ref<const Eigen::VectorXd>& y, double* values) {
      return sys.EvalJacobian(t, y, values, jac_ws);
    };
  }
  // arkode_imex integrates the model's split (CableSystem's RhsPart), as Simulate does.
  CableSystem::Workspace fe_ws = sys.MakeWorkspace(), fi_ws = sys.MakeWorkspace();
  if (kind == IntegratorKind::kArkodeImex) BindImexSplit(sys, opt, fe_ws, fi_ws);
  const Eigen::SparseMatrix<double> P = sys.JacobianPattern();
  r.outcome = cdpm::Integrate([&](double t, const Eigen::Ref<const Eigen::VectorXd>& y,
                                  Eigen::Ref<Eigen::VectorXd> yd) { return sys.EvalRhs(t, y, yd, ws); },
                              0.0, y0, times,
                              [&](double t, const Eigen::VectorXd& y) {
                                r.t.push_back(t);
                                r.y.push_back(y);
                                return true;
                              },
                              opt, &P);
  return r;
}

// Mean period of a signal from its upward zero crossings (linear interpolation).
double Period(const std::vector<double>& t, const std::vector<double>& s) {
  std::vector<double> up;
  for (size_t k = 1; k < s.size(); ++k) {
    if (s[k - 1] < 0.0 && s[k] >= 0.0)
      up.push_back(t[k - 1] + (t[k] - t[k - 1]) * (-s[k - 1]) / (s[k] - s[k - 1]));
  }
  REQUIRE(up.size() >= 3);
  return (up.back() - up.front()) / static_cast<double>(up.size() - 1);
}

}  // namespace

TEST_CASE("release-only: an undriven system started in equilibrium stays there", "[dynamics]") {
  const IntegratorKind kind = GENERATE(from_range(testing::AllKinds()));
  INFO("integrator " << ToString(kind));
  Case c = LoadCase(Data("fast50m.yaml"));
  c.drive = Drive{};  // lengths fixed at their t = 0 values
  for (Scheme scheme : {Scheme::kDu2012, Scheme::kLumped}) {
    DynamicOptions o;
    o.scheme = scheme;
    const CableSystem sys(c, MakeLengthSchedule(c, InitialLengths(c, CableModel::kCatenary)), o);
    bool ok = false;
    std::string msg;
    const Eigen::VectorXd y0 =
        cdpm::test::SolvedState(sys.SolveEquilibrium(0.0, Pose::FromVector(c.end_effector.pose)), &ok, &msg);
    INFO(msg);
    REQUIRE(ok);
    // Implicit methods over 10 s; the explicit ones, held to the axial modes' stability limit,
    // over 2 s (ERK takes 5 s of CPU for 10 s): a residual acceleration of 1e-7 g would still
    // move the body by 2e-6 m in that time.
    const Run r = Integrate(sys, y0, testing::Implicit(kind) ? 10.0 : 2.0, 0.5, kind, 1e-6, 1e-9);
    INFO(r.outcome.message);
    REQUIRE(r.outcome.ok());
    double drift = 0.0;
    for (const auto& y : r.y) drift = std::max(drift, (sys.BodyPose(y).p_W - sys.BodyPose(y0).p_W).norm());
    INFO("scheme " << ToString(scheme) << " drift " << drift);
    CHECK(drift < 1e-6);
  }
}

TEST_CASE("the discrete equilibrium is found at fine discretisations too (FAST 50 m, 81 and 161 nodes)",
          "[dynamics]") {
  // Regression: at 81 lumped nodes the wrench balance stalled at 1.1e-10 of the weight (the
  // inner solves' noise summed along the chain) and the start was refused.
  const Case c = LoadCase(Data("fast50m.yaml"));
  for (Scheme scheme : {Scheme::kDu2012, Scheme::kLumped}) {
    for (int nodes : {81, 161}) {
      DynamicOptions o;
      o.scheme = scheme;
      o.nodes = nodes;
      const CableSystem sys(c, MakeLengthSchedule(c, InitialLengths(c, CableModel::kCatenary)), o);
      CableSystem::Workspace ws = sys.MakeWorkspace();
      bool ok = false;
      std::string msg;
      const Eigen::VectorXd y0 = cdpm::test::SolvedState(
          sys.SolveEquilibrium(0.0, Pose::FromVector(c.end_effector.pose)), &ok, &msg);
      INFO(ToString(scheme) << ", " << nodes << " nodes: " << msg);
      REQUIRE(ok);
      // At rest there: the body's acceleration is a tiny fraction of g.
      Eigen::VectorXd yd(sys.size());
      REQUIRE(sys.EvalRhs(0.0, y0, yd, ws));
      CHECK(yd.segment<3>(sys.body_offset() + 3).norm() < 1e-6 * 9.8);
    }
  }
}

namespace {

// Kinds whose runs of the longer cable tests take over ~5 s in Release (measured on the taut
// string: arkode_dirk 18 s, ~9 KLU solves per step over its 5 stages, against 2.5 s for
// cvode_bdf): they run in the cases tagged [slow].
bool SlowOnCables(IntegratorKind k) { return k == IntegratorKind::kArkodeDirk; }
std::vector<IntegratorKind> CableKinds(bool slow) {
  std::vector<IntegratorKind> v;
  for (const IntegratorKind k : testing::AllKinds()) {
    if (SlowOnCables(k) == slow) v.push_back(k);
  }
  return v;
}

void CheckTautStringModes(IntegratorKind kind) {
  INFO("integrator " << ToString(kind));
  // No gravity, a (practically) immovable end mass: a string of chord 1 m under tension T.
  const double EA = 1e4, rho = 1.0, chord = 1.0, L = 0.99;
  const double T = EA * (chord - L) / L;
  const double rho_stretched = rho * L / chord;
  for (Scheme scheme : {Scheme::kLumped, Scheme::kDu2012}) {
    const Case c = OneCable(EA, rho, L, {0, 0, 0}, {chord, 0, 0}, 1e12, {0, 0, 0}, 41, scheme);
    const CableSystem sys(c, MakeLengthSchedule(c, InitialLengths(c, CableModel::kStraight)));
    // Without gravity the straight, uniformly stretched string is the equilibrium of both
    // schemes (the end mass is so heavy that it does not move: no body equilibrium exists).
    Eigen::VectorXd yeq = Eigen::VectorXd::Zero(sys.size());
    const int nseg = sys.nodes(0) - 1;
    for (int i = 1; i < nseg; ++i) yeq(sys.node_offset(0) + 6 * (i - 1)) = chord * i / nseg;
    yeq(sys.body_offset()) = chord;
    for (int k = 1; k <= 3; ++k) {
      Eigen::VectorXd y0 = yeq;
      const int n = sys.nodes(0) - 1;
      for (int i = 1; i < n; ++i)
        y0(sys.node_offset(0) + 6 * (i - 1) + 1) = 1e-4 * std::sin(k * M_PI * i / n);
      const double f_exact = k / (2.0 * chord) * std::sqrt(T / rho_stretched);
      // The implicit methods at rtol 1e-7 (1 % on a period needs far less; at 1e-9 cvode_bdf
      // takes 1.5 s here).
      const Run r = Integrate(sys, y0, 4.0 / f_exact, 0.01 / f_exact, kind,
                              testing::Implicit(kind) ? 1e-7 : 1e-9, 1e-13);
      REQUIRE(r.outcome.ok());
      std::vector<double> s;
      for (const auto& y : r.y) {
        double proj = 0.0;
        for (int i = 1; i < n; ++i)
          proj += y(sys.node_offset(0) + 6 * (i - 1) + 1) * std::sin(k * M_PI * i / n);
        s.push_back(proj);
      }
      const double f = 1.0 / Period(r.t, s);
      INFO("scheme " << ToString(scheme) << " mode " << k << ": " << f << " Hz vs " << f_exact);
      CHECK(std::abs(f / f_exact - 1.0) < 0.01);
    }
  }
}

}  // namespace

TEST_CASE("release-only: taut string: first three transverse frequencies within 1 % at 41 nodes",
          "[dynamics]") {
  CheckTautStringModes(GENERATE(from_range(CableKinds(false))));
}

TEST_CASE("taut string: first three transverse frequencies within 1 % at 41 nodes, slow integrators",
          "[dynamics][slow]") {
  CheckTautStringModes(GENERATE(from_range(CableKinds(true))));
}

namespace {

// Relative error of the hanging mass's axial frequency against the closed form
// (w L / c) tan(w L / c) = rho L / M, c = sqrt(EA / rho): the discrete system's own eigenvalue
// (modal analysis at the equilibrium), so that nothing but the discretisation is measured.
double HangingMassFrequencyError(Scheme scheme, int nodes) {
  const double EA = 1e5, rho = 1.0, L = 10.0, M = 20.0, g = 9.8;
  const double cw = std::sqrt(EA / rho), ratio = rho * L / M;
  double x = 0.5;
  for (int it = 0; it < 100; ++it)
    x -= (x * std::tan(x) - ratio) / (std::tan(x) + x / std::pow(std::cos(x), 2));
  const double f_exact = x * cw / L / (2.0 * M_PI);
  const Case c = OneCable(EA, rho, L, {0, 0, 0}, {0, 0, -L * 1.003}, M, {0, 0, -g}, nodes, scheme);
  DynamicOptions o;
  o.scheme = scheme;
  const ModalAnalysis m = CalcModes(c, 0.0, o);
  INFO(m.message);
  REQUIRE(m.ok);
  // The axial mode: the body moves along z (the pendulum modes move it sideways).
  double f = 0.0, best = 0.0;
  for (const Mode& mode : m.modes) {
    const double share = std::abs(mode.body_shape(2)) * mode.body_fraction;
    if (share > best) best = share, f = mode.natural_frequency;
  }
  INFO("scheme " << ToString(scheme) << " " << nodes << " nodes: " << f << " Hz vs closed form " << f_exact);
  return f / f_exact - 1.0;
}

}  // namespace

TEST_CASE("hanging mass: axial frequency with the cable's mass within 1 %", "[dynamics]") {
  for (Scheme scheme : {Scheme::kLumped, Scheme::kDu2012}) {
    const double e = HangingMassFrequencyError(scheme, 41);
    INFO("scheme " << ToString(scheme) << ": relative error " << e);
    CHECK(std::abs(e) < 0.01);
  }
}

TEST_CASE("hanging mass: the frequency converges under refinement, the lumped scheme at second order",
          "[dynamics]") {
  for (Scheme scheme : {Scheme::kLumped, Scheme::kDu2012}) {
    const double e11 = HangingMassFrequencyError(scheme, 11), e21 = HangingMassFrequencyError(scheme, 21),
                 e41 = HangingMassFrequencyError(scheme, 41);
    const double p1 = std::log2(std::abs(e11 / e21)), p2 = std::log2(std::abs(e21 / e41));
    WARN("hanging mass, " << ToString(scheme) << ": errors " << e11 << " / " << e21 << " / " << e41
                          << " at 11 / 21 / 41 nodes, observed order " << p1 << ", " << p2);
    CHECK(std::abs(e21) < std::abs(e11));
    CHECK(std::abs(e41) < std::abs(e21));
    if (scheme == Scheme::kLumped) CHECK(p2 > 1.8);
  }
}

TEST_CASE("cable_damping: free axial decay gives the damping ratio c w / (2 EA) within 5 %", "[dynamics]") {
  const IntegratorKind kind = GENERATE(from_range(testing::AllKinds()));
  INFO("integrator " << ToString(kind));
  const double EA = 1e5, rho = 0.05, L = 10.0, M = 20.0, g = 9.8;
  // A light cable: the mode is the mass on the spring EA / L, w = sqrt(EA / (L M)) (cable mass
  // corrected through the exact equation as above).
  const double cw = std::sqrt(EA / rho), ratio = rho * L / M;
  double x = 0.1;
  for (int it = 0; it < 100; ++it)
    x -= (x * std::tan(x) - ratio) / (std::tan(x) + x / std::pow(std::cos(x), 2));
  const double w = x * cw / L;
  const double zeta_target = 0.02, coeff = 2.0 * zeta_target * EA / w;
  Case c = OneCable(EA, rho, L, {0, 0, 0}, {0, 0, -L}, M, {0, 0, -g}, 21, Scheme::kLumped);
  c.effects.cable.cable_damping = {true, coeff};
  const CableSystem sys(c, MakeLengthSchedule(c, Eigen::VectorXd::Constant(1, L)));
  bool ok = false;
  std::string msg;
  Eigen::VectorXd y0 =
      cdpm::test::SolvedState(sys.SolveEquilibrium(0.0, Pose::FromPosition({0, 0, -L * 1.003})), &ok, &msg);
  REQUIRE(ok);
  const double z_eq = sys.BodyPose(y0).p_W.z();
  Vector6d off = Vector6d::Zero();
  off(2) = -1e-3;
  sys.ApplyInitialOffset(y0, off, Vector6d::Zero());
  const double T = 2.0 * M_PI / w;
  const Run r = Integrate(sys, y0, 8.0 * T, T / 400.0, kind, 1e-9, 1e-13);
  REQUIRE(r.outcome.ok());
  // Logarithmic decrement over the peaks of the displacement.
  std::vector<double> peaks;
  for (size_t k = 1; k + 1 < r.y.size(); ++k) {
    const double a = std::abs(sys.BodyPose(r.y[k - 1]).p_W.z() - z_eq),
                 b = std::abs(sys.BodyPose(r.y[k]).p_W.z() - z_eq),
                 d = std::abs(sys.BodyPose(r.y[k + 1]).p_W.z() - z_eq);
    if (b > a && b >= d && b > 1e-6) peaks.push_back(b);
  }
  REQUIRE(peaks.size() >= 6);
  const double delta =
      std::log(peaks[1] / peaks[peaks.size() - 1]) / static_cast<double>(peaks.size() - 2) * 2.0;
  const double zeta = delta / std::sqrt(4.0 * M_PI * M_PI + delta * delta);
  INFO("measured zeta " << zeta << " vs c w / (2 EA) = " << zeta_target);
  CHECK(std::abs(zeta / zeta_target - 1.0) < 0.05);
}

namespace {

// Damping ratio from the logarithmic decrement of the peaks of |x(t) - x_eq| (the first peak
// dropped: it carries the start), delta = ln(x_k / x_{k+N}) / N per period, zeta = delta /
// sqrt(4 pi^2 + delta^2). Peaks of |x| come twice per period.
double DecayRatio(const std::vector<double>& x, double x_eq, int* n_peaks) {
  std::vector<double> peaks;
  for (size_t k = 1; k + 1 < x.size(); ++k) {
    const double a = std::abs(x[k - 1] - x_eq), b = std::abs(x[k] - x_eq), d = std::abs(x[k + 1] - x_eq);
    if (b > a && b >= d && b > 1e-9) peaks.push_back(b);
  }
  *n_peaks = static_cast<int>(peaks.size());
  if (peaks.size() < 4) return NAN;
  const double delta =
      std::log(peaks[1] / peaks[peaks.size() - 1]) / static_cast<double>(peaks.size() - 2) * 2.0;
  return delta / std::sqrt(4.0 * M_PI * M_PI + delta * delta);
}

}  // namespace

TEST_CASE(
    "release-only: body_damping: free decay of a mass on a light cable gives zeta = c / (2 sqrt(k m)) within "
    "3 %",
    "[dynamics]") {
  // Two modes of a point mass on one light vertical cable, each damped by its own axis of
  // body_damping.translational: the axial bounce (k = EA / L, m = M + rho L / 3, Rayleigh's
  // effective mass of the cable) and the pendulum swing (k = M g / L_stretched, m = M).
  const double EA = 2e4, rho = 0.01, L = 1.5, M = 2.0, g = 9.81, zeta_target = 0.02;
  // Every scheme (quasi_static ignored body_damping once: a rig record made with a full scheme
  // then differed from it by 20 noise units).
  const Scheme scheme = GENERATE(Scheme::kLumped, Scheme::kDu2012, Scheme::kQuasiStatic);
  const std::string mode = GENERATE(std::string("axial"), std::string("pendulum"));
  INFO(mode << " mode, scheme " << static_cast<int>(scheme));
  const bool axial = mode == "axial";
  const double L_stretched = L * (1.0 + (M + 0.5 * rho * L) * g / EA);
  const double k = axial ? EA / L : M * g / L_stretched, m = axial ? M + rho * L / 3.0 : M;
  const double coeff = zeta_target * 2.0 * std::sqrt(k * m);
  Case c = OneCable(EA, rho, L, {0, 0, 0}, {0, 0, -L}, M, {0, 0, -g}, 9, scheme);
  c.effects.body_damping.listed = true;
  c.effects.body_damping.translational = axial ? Eigen::Vector3d(0, 0, coeff) : Eigen::Vector3d(coeff, 0, 0);
  const CableSystem sys(c, MakeLengthSchedule(c, Eigen::VectorXd::Constant(1, L)));
  bool ok = false;
  std::string msg;
  Eigen::VectorXd y0 =
      cdpm::test::SolvedState(sys.SolveEquilibrium(0.0, Pose::FromPosition({0, 0, -L * 1.001})), &ok, &msg);
  INFO(msg);
  REQUIRE(ok);
  const int axis = axial ? 2 : 0;
  const double x_eq = sys.BodyPose(y0).p_W(axis);
  // A push, not an offset: the nodes start on their static shapes and only the mode is excited.
  Vector6d twist = Vector6d::Zero();
  twist(axis) = axial ? 1e-3 * std::sqrt(k / m) : 0.02;
  sys.ApplyInitialOffset(y0, Vector6d::Zero(), twist);
  const double T = 2.0 * M_PI / std::sqrt(k / m);
  const Run r = Integrate(sys, y0, 8.0 * T, T / 200.0, IntegratorKind::kCvodeBdf, 1e-9, 1e-12);
  REQUIRE(r.outcome.ok());
  std::vector<double> x;
  for (const Eigen::VectorXd& y : r.y) x.push_back(sys.BodyPose(y).p_W(axis));
  int n_peaks = 0;
  const double zeta = DecayRatio(x, x_eq, &n_peaks);
  INFO("peaks " << n_peaks << ", measured zeta " << zeta << " vs c / (2 sqrt(k m)) = " << zeta_target);
  REQUIRE(n_peaks >= 10);
  CHECK(std::abs(zeta / zeta_target - 1.0) < 0.03);
}

TEST_CASE(
    "release-only: body_damping: torsional decay of a quadrifilar pendulum gives zeta = c / (2 sqrt(k I)) "
    "within 3 %",
    "[dynamics]") {
  // A rigid body on four vertical light cables at radius r about its z axis: twisting it by theta
  // tilts each cable by r theta / L, so the restoring torque is M g r^2 theta / L (k), with the
  // inertia Izz; body_damping.rotational z damps it.
  const double EA = 5e4, L = 1.2, M = 2.0, g = 9.81, r = 0.15, Izz = 0.03,
               zeta_target = 0.015;  // rho 0.005 in the YAML
  const double L_stretched = L * (1.0 + 0.25 * M * g / EA);
  const double k = M * g * r * r / L_stretched;
  const double coeff = zeta_target * 2.0 * std::sqrt(k * Izz);
  std::string yaml =
      "format: cdpm-case/1\nname: quadrifilar\ngravity: [0, 0, -9.81]\n"
      "end_effector:\n  type: rigid_body\n  mass: 2.0\n  inertia: [0.02, 0.02, 0.03]\n"
      "  pose: [0, 0, 0, 0, 0, 0]\n"
      "cable_types:\n  t:\n    EA: 5.0e4\n    rho: 0.005\n"
      "discretization:\n  nodes: 5\n  scheme: " +
      std::string(GENERATE("lumped", "quasi_static")) + "\ncables:\n";
  const double at[4][2] = {{r, 0}, {0, r}, {-r, 0}, {0, -r}};
  for (const auto& a : at) {
    yaml += "  - type: t\n    anchor: [" + std::to_string(a[0]) + ", " + std::to_string(a[1]) +
            ", 1.2]\n    attachment: [" + std::to_string(a[0]) + ", " + std::to_string(a[1]) +
            ", 0]\n    length: 1.2\n";
  }
  yaml += "effects:\n  body_damping: {rotational: [0, 0, " + std::to_string(coeff) + "]}\n";
  const Case c = ParseCase(yaml, "quadrifilar.yaml", ".");
  const CableSystem sys(c, MakeLengthSchedule(c, Eigen::VectorXd::Constant(4, L)));
  bool ok = false;
  std::string msg;
  Eigen::VectorXd y0 =
      cdpm::test::SolvedState(sys.SolveEquilibrium(0.0, Pose::FromVector(c.end_effector.pose)), &ok, &msg);
  INFO(msg);
  REQUIRE(ok);
  Vector6d twist = Vector6d::Zero();
  twist(5) = 0.05;  // rad/s about z
  sys.ApplyInitialOffset(y0, Vector6d::Zero(), twist);
  const double T = 2.0 * M_PI / std::sqrt(k / Izz);
  const Run run = Integrate(sys, y0, 8.0 * T, T / 200.0, IntegratorKind::kCvodeBdf, 1e-9, 1e-12);
  REQUIRE(run.outcome.ok());
  std::vector<double> gamma;
  for (const Eigen::VectorXd& y : run.y) {
    const Eigen::Matrix3d R = sys.BodyPose(y).R_WB;
    gamma.push_back(std::atan2(R(1, 0), R(0, 0)));
  }
  int n_peaks = 0;
  const double zeta = DecayRatio(gamma, 0.0, &n_peaks);
  INFO("peaks " << n_peaks << ", measured zeta " << zeta << " vs c / (2 sqrt(k I)) = " << zeta_target);
  REQUIRE(n_peaks >= 10);
  CHECK(std::abs(zeta / zeta_target - 1.0) < 0.03);
}

TEST_CASE("body_damping: the force and moment follow the body axes", "[dynamics]") {
  // At a turned pose and a moving, spinning state, switching the effect on changes the body's
  // accelerations by exactly -R C_t R^T v / M and -I^-1 C_r omega_B (du2012: no end masses).
  Case c = LoadCase(Data("fast50m.yaml"));
  const Eigen::Vector3d ct(300.0, 800.0, 2000.0), cr(100.0, 400.0, 900.0);
  Case d = c;
  d.effects.body_damping = {true, ct, cr};
  DynamicOptions o;
  o.nodes = 5;
  o.scheme = Scheme::kDu2012;
  const Eigen::VectorXd L0 = InitialLengths(c, CableModel::kCatenary);
  const CableSystem off(c, MakeLengthSchedule(c, L0), o), on(d, MakeLengthSchedule(d, L0), o);
  bool ok = false;
  std::string msg;
  Eigen::VectorXd y =
      cdpm::test::SolvedState(off.SolveEquilibrium(0.0, Pose::FromVector(c.end_effector.pose)), &ok, &msg);
  INFO(msg);
  REQUIRE(ok);
  const int b = off.body_offset();
  const Eigen::Vector3d v(0.3, -0.2, 0.1), w_B(0.05, -0.1, 0.2);
  y.segment<3>(b + 3) = v;
  y.segment<3>(b + 10) = w_B;
  CableSystem::Workspace ws = off.MakeWorkspace();
  Eigen::VectorXd yd_off(off.size()), yd_on(on.size());
  REQUIRE(off.EvalRhs(0.0, y, yd_off, ws));
  REQUIRE(on.EvalRhs(0.0, y, yd_on, ws));
  const Eigen::Matrix3d R = off.BodyPose(y).R_WB;
  const Eigen::Vector3d dv = -R * ct.cwiseProduct(R.transpose() * v) / c.end_effector.mass;
  const Eigen::Vector3d dw = -c.end_effector.inertia_B.inverse() * cr.cwiseProduct(w_B);
  const Eigen::Vector3d got_v = yd_on.segment<3>(b + 3) - yd_off.segment<3>(b + 3);
  const Eigen::Vector3d got_w = yd_on.segment<3>(b + 10) - yd_off.segment<3>(b + 10);
  INFO("dv " << got_v.transpose() << " expected " << dv.transpose());
  INFO("dw " << got_w.transpose() << " expected " << dw.transpose());
  CHECK((got_v - dv).norm() < 1e-9 * dv.norm());
  CHECK((got_w - dw).norm() < 1e-9 * dw.norm());
}

// ---------------------------------------------------------------- string_damping, pulley_friction

TEST_CASE(
    "string_damping: first-mode free decay of a taut string gives zeta = c / (2 rho omega_1) within 3 %",
    "[dynamics]") {
  // The taut string of the frequency test above (no gravity, a practically immovable end mass,
  // chord 1 m, tension T), its first mode excited: the transverse force -c l P (v - v_chord) per
  // node of mass rho l damps every mode at the rate c / rho, so zeta_1 = c / (2 rho omega_1) with
  // omega_1 = (pi / chord) sqrt(T / rho_stretched) of the continuous string.
  const double EA = 1e4, rho = 1.0, chord = 1.0, L = 0.99, zeta_target = 0.02;
  const double T = EA * (chord - L) / L;
  const double w1 = M_PI / chord * std::sqrt(T / (rho * L / chord));
  const double coeff = 2.0 * zeta_target * rho * w1;
  const Scheme scheme = GENERATE(Scheme::kLumped, Scheme::kDu2012);
  INFO("scheme " << ToString(scheme));
  Case c = OneCable(EA, rho, L, {0, 0, 0}, {chord, 0, 0}, 1e12, {0, 0, 0}, 41, scheme);
  c.effects.cable.string_damping = {true, coeff};
  const CableSystem sys(c, MakeLengthSchedule(c, Eigen::VectorXd::Constant(1, L)));
  const int n = sys.nodes(0) - 1;
  Eigen::VectorXd y0 = Eigen::VectorXd::Zero(sys.size());
  for (int i = 1; i < n; ++i) {
    y0(sys.node_offset(0) + 6 * (i - 1)) = chord * i / n;
    y0(sys.node_offset(0) + 6 * (i - 1) + 1) = 1e-4 * std::sin(M_PI * i / n);
  }
  y0(sys.body_offset()) = chord;
  const double period = 2.0 * M_PI / w1;
  const Run r = Integrate(sys, y0, 8.0 * period, period / 200.0, IntegratorKind::kCvodeBdf, 1e-9, 1e-13);
  REQUIRE(r.outcome.ok());
  std::vector<double> s;  // the first mode's coordinate
  for (const auto& y : r.y) {
    double proj = 0.0;
    for (int i = 1; i < n; ++i) proj += y(sys.node_offset(0) + 6 * (i - 1) + 1) * std::sin(M_PI * i / n);
    s.push_back(proj);
  }
  int n_peaks = 0;
  const double zeta = DecayRatio(s, 0.0, &n_peaks);
  INFO("peaks " << n_peaks << ", measured zeta " << zeta << " vs c / (2 rho omega_1) = " << zeta_target);
  REQUIRE(n_peaks >= 10);
  CHECK(std::abs(zeta / zeta_target - 1.0) < 0.03);
}

TEST_CASE(
    "string_damping: no force on a cable moving with its chord, else exactly -c l P w on the "
    "nodes and its reaction on the body",
    "[dynamics]") {
  // A curved cable (so its local chords are not the end-to-end chord) to a point mass, at a
  // state built by hand (no equilibrium needed). (1) The cable moves with its chord: the anchor
  // is fixed, the body moves at U and every node at (i / n) U (the anchor's and the body's
  // velocities interpolated; a rigid swing of a straight cable about its anchor is one such
  // motion, a translation with both ends another where the anchor can move, e.g. a pulley's exit):
  // the effect changes nothing. (2) One node moves across the cable besides: its
  // acceleration changes by -c P w / rho (P normal to its local chord), the other nodes' not at
  // all, and the body's by s c l P w / M (s = i / n, du2012: no end masses).
  const Eigen::Vector3d end(3.0, 0.0, -9.0), bulge(0.8, 0.2, 0.3);
  auto at = [&](double s) { return Eigen::Vector3d(s * end + std::sin(M_PI * s) * bulge); };
  double arc = 0.0;  // the curve's length at the 8 segments: the cable 0.1 % shorter (taut)
  for (int i = 0; i < 8; ++i) arc += (at((i + 1) / 8.0) - at(i / 8.0)).norm();
  const double EA = 1e5, rho = 0.5, M = 2.0, c_t = 3.0, L = arc / 1.001;
  Case off = OneCable(EA, rho, L, {0, 0, 0}, end, M, {0, 0, -9.81}, 9, Scheme::kDu2012);
  Case on = off;
  on.effects.cable.string_damping = {true, c_t};
  const Eigen::VectorXd L0 = Eigen::VectorXd::Constant(1, L);
  const CableSystem a(off, MakeLengthSchedule(off, L0)), b(on, MakeLengthSchedule(on, L0));
  Eigen::VectorXd y = Eigen::VectorXd::Zero(a.size());
  for (int i = 1; i < a.nodes(0) - 1; ++i) {
    const double s = static_cast<double>(i) / (a.nodes(0) - 1);
    y.segment<3>(a.node_offset(0) + 6 * (i - 1)) = at(s);
  }
  y.segment<3>(a.body_offset()) = end;
  const int n = a.nodes(0) - 1, bo = a.body_offset();
  const Eigen::Vector3d U(0.3, -0.7, 0.2);
  for (int i = 1; i < n; ++i) y.segment<3>(a.node_offset(0) + 6 * (i - 1) + 3) = (double(i) / n) * U;
  y.segment<3>(bo + 3) = U;
  CableSystem::Workspace ws = a.MakeWorkspace();
  Eigen::VectorXd fa(a.size()), fb(b.size());
  REQUIRE(a.EvalRhs(0.0, y, fa, ws));
  REQUIRE(b.EvalRhs(0.0, y, fb, ws));
  CHECK((fb - fa).lpNorm<Eigen::Infinity>() <= 1e-12 * fa.lpNorm<Eigen::Infinity>());
  // (2) node 4 gets an extra velocity dv; the rest still moves with the chord.
  const int i = 4;
  const Eigen::Vector3d dv(0.1, 0.05, -0.2);
  y.segment<3>(a.node_offset(0) + 6 * (i - 1) + 3) += dv;
  REQUIRE(a.EvalRhs(0.0, y, fa, ws));
  REQUIRE(b.EvalRhs(0.0, y, fb, ws));
  const Eigen::Matrix3Xd R = a.NodePositions(0, y, ws);
  const Eigen::Vector3d t = (R.col(i + 1) - R.col(i - 1)).normalized();
  const Eigen::Vector3d Pw = dv - t * t.dot(dv);
  const double l = L / n, s = static_cast<double>(i) / n;
  for (int k = 1; k < n; ++k) {
    const Eigen::Vector3d got =
        fb.segment<3>(a.node_offset(0) + 6 * (k - 1) + 3) - fa.segment<3>(a.node_offset(0) + 6 * (k - 1) + 3);
    const Eigen::Vector3d want = k == i ? Eigen::Vector3d(-c_t * Pw / rho) : Eigen::Vector3d::Zero();
    INFO("node " << k << ": " << got.transpose() << " expected " << want.transpose());
    CHECK((got - want).norm() <= 1e-9 * (c_t * Pw.norm() / rho));
  }
  const Eigen::Vector3d got_body = fb.segment<3>(bo + 3) - fa.segment<3>(bo + 3);
  const Eigen::Vector3d want_body = s * c_t * l * Pw / M;
  INFO("body " << got_body.transpose() << " expected " << want_body.transpose());
  CHECK((got_body - want_body).norm() <= 1e-9 * want_body.norm());
}

namespace {

// A point mass M on one vertical cable (span L, EA) with a stored length E behind the anchor
// (extra_length) and pulley_friction; nodes 9 (element 1 of unstretched length l = L / 8, plus
// E). Returns the free bounce z(t) after a downward push and the body's equilibrium height.
struct Bounce {
  std::vector<double> z;
  double z_eq = 0.0, period = 0.0;
};
Bounce FreeBounce(Scheme scheme, double E, double viscous, double coulomb, double push, int periods) {
  const double EA = 2e4, rho = 0.002, L = 1.5, M = 2.0, g = 9.81;
  Case c = OneCable(EA, rho, L, {0, 0, 0}, {0, 0, -L}, M, {0, 0, -g}, 9, scheme);
  c.effects.cable.extra_length = {true, E};
  c.effects.cable.pulley_friction.listed = true;
  c.effects.cable.pulley_friction.viscous = viscous;
  c.effects.cable.pulley_friction.coulomb = coulomb;
  c.effects.cable.pulley_friction.velocity_scale = 1e-3;
  const CableSystem sys(c, MakeLengthSchedule(c, Eigen::VectorXd::Constant(1, L)));
  bool ok = false;
  std::string msg;
  Eigen::VectorXd y0 = cdpm::test::SolvedState(
      sys.SolveEquilibrium(0.0, Pose::FromPosition({0, 0, -L - (L + E) * M * g / EA})), &ok, &msg);
  INFO(msg);
  REQUIRE(ok);
  Bounce out;
  out.z_eq = sys.BodyPose(y0).p_W.z();
  Vector6d twist = Vector6d::Zero();
  twist(2) = -push;
  sys.ApplyInitialOffset(y0, Vector6d::Zero(), twist);
  // The nodes move as in the bounce: node i by the compliance share (E + i l) / (L + E).
  const int n = sys.nodes(0) - 1;
  for (int i = 1; i < n; ++i) y0(sys.node_offset(0) + 6 * (i - 1) + 5) = -push * (E + i * L / n) / (L + E);
  const double k = EA / (L + E);
  out.period = 2.0 * M_PI / std::sqrt(k / M);
  const Run r =
      Integrate(sys, y0, periods * out.period, out.period / 400.0, IntegratorKind::kCvodeBdf, 1e-9, 1e-13);
  REQUIRE(r.outcome.ok());
  for (const Eigen::VectorXd& y : r.y) out.z.push_back(sys.BodyPose(y).p_W.z());
  return out;
}

}  // namespace

TEST_CASE("pulley_friction, viscous: the bounce decays at the damping ratio of its closed form within 3 %",
          "[dynamics]") {
  // The friction is a dashpot c in parallel with the anchor-side element (stiffness k1 = EA /
  // (l + E)), in series with the rest of the cable (kr = EA / (L - l)), the mass M at the end
  // (cable mass 0.2 % of M, neglected): M c s^3 + M (kr + k1) s^2 + kr c s + kr k1 = 0, whose
  // complex pair gives zeta = -Re s / |s|. (For small c it is a spring-mass-dashpot with
  // k = EA / (L + E) and c_eff = c ((l + E) / (L + E))^2.) The lumped scheme, whose elements are
  // these springs, with a stored length E = L and with none (the element is then 1/8 of the
  // cable). du2012 is not tested against it: its tensions live on the nodes (central
  // differences, the anchor's strain one-sided), so a dashpot across the first node pair is not
  // one of its elements (measured: 1.9x this zeta at E = 0, 9 nodes; docs/models.md).
  const double E = GENERATE(1.5, 0.0);
  INFO("stored length " << E << " m");
  const double EA = 2e4, L = 1.5, M = 2.0, l = L / 8.0, c = E > 0.0 ? 20.0 : 100.0;
  const double k1 = EA / (l + E), kr = EA / (L - l);
  Eigen::Matrix3d companion = Eigen::Matrix3d::Zero();  // s^3 + a2 s^2 + a1 s + a0
  const double a2 = (kr + k1) / c, a1 = kr / M, a0 = kr * k1 / (M * c);
  companion << -a2, -a1, -a0, 1, 0, 0, 0, 1, 0;
  const Eigen::EigenSolver<Eigen::Matrix3d> es(companion);
  std::complex<double> s_osc(0.0, 0.0);
  for (int r = 0; r < 3; ++r)
    if (es.eigenvalues()(r).imag() > 0.0) s_osc = es.eigenvalues()(r);
  REQUIRE(s_osc.imag() > 0.0);
  const double zeta_exact = -s_osc.real() / std::abs(s_osc);
  const double phi = (l + E) / (L + E);
  const double zeta_small = c * phi * phi / (2.0 * std::sqrt(EA / (L + E) * M));
  const Bounce b = FreeBounce(Scheme::kLumped, E, c, 0.0, 0.05, 8);
  int n_peaks = 0;
  const double zeta = DecayRatio(b.z, b.z_eq, &n_peaks);
  INFO("peaks " << n_peaks << ", measured zeta " << zeta << " vs the cubic's " << zeta_exact
                << " (small-c spring-mass-dashpot " << zeta_small << ")");
  REQUIRE(n_peaks >= 10);
  CHECK(std::abs(zeta / zeta_exact - 1.0) < 0.03);
  // The modal analysis (eigenvalues of the analytic Jacobian at the equilibrium) gives the same.
  Case k = OneCable(EA, 0.002, L, {0, 0, 0}, {0, 0, -L - (L + E) * M * 9.81 / EA}, M, {0, 0, -9.81}, 9,
                    Scheme::kLumped);
  k.effects.cable.extra_length = {E > 0.0, E};
  k.effects.cable.pulley_friction = {true, c, 0.0, 1e-3};
  const ModalAnalysis m = CalcModes(k);
  INFO(m.message);
  REQUIRE(m.ok);
  double zeta_modal = 0.0, best = 0.0;
  for (const Mode& mode : m.modes) {
    const double share = std::abs(mode.body_shape(2)) * mode.body_fraction;
    if (share > best) best = share, zeta_modal = mode.damping_ratio;
  }
  INFO("modal zeta of the bounce " << zeta_modal);
  CHECK(std::abs(zeta_modal / zeta_exact - 1.0) < 0.01);
}

TEST_CASE(
    "pulley_friction, Coulomb: the bounce amplitude falls linearly, by 4 F_c phi / k per period, within 10 %",
    "[dynamics]") {
  // With a long stored length E the anchor-side element is nearly all of the cable's compliance:
  // the Coulomb force F_c (regularised over 1 mm/s, far below the travel speed) acts as on a
  // spring-mass with k = EA / (L + E), through the element's share phi = (l + E) / (L + E) of the
  // compliance; a spring-mass with Coulomb friction loses 4 F_c / k of amplitude per period.
  // (lumped: the stored length is the anchor-side element; see the viscous test for du2012.)
  const double EA = 2e4, L = 1.5, E = 30.0, l = L / 8.0, Fc = 0.05;
  const double k = EA / (L + E), phi = (l + E) / (L + E);
  const double drop_exact = 4.0 * Fc * phi / k;
  const Bounce b = FreeBounce(Scheme::kLumped, E, 0.0, Fc, 0.09, 6);
  // The upper peaks of z - z_eq (one per period) after the first.
  std::vector<double> peaks;
  for (size_t i = 1; i + 1 < b.z.size(); ++i) {
    const double x = b.z[i] - b.z_eq;
    if (x > 0.0 && x > b.z[i - 1] - b.z_eq && x >= b.z[i + 1] - b.z_eq) peaks.push_back(x);
  }
  REQUIRE(peaks.size() >= 5);
  std::vector<double> drops;
  for (size_t i = 1; i < peaks.size(); ++i) drops.push_back(peaks[i - 1] - peaks[i]);
  const double drop = (peaks.front() - peaks.back()) / static_cast<double>(peaks.size() - 1);
  INFO("peaks " << peaks.size() << " from " << peaks.front() << " m, mean drop per period " << drop
                << " m vs 4 F_c phi / k = " << drop_exact);
  CHECK(std::abs(drop / drop_exact - 1.0) < 0.1);
  // Linear, not exponential: every period loses the same amount.
  for (const double d : drops) CHECK(std::abs(d / drop_exact - 1.0) < 0.1);
}

TEST_CASE("string_damping and pulley_friction are refused by the quasi_static scheme", "[dynamics]") {
  for (const bool strings : {true, false}) {
    Case c = OneCable(1e5, 0.5, 10.0, {0, 0, 0}, {0, 0, -10.0}, 2.0, {0, 0, -9.81}, 9, Scheme::kQuasiStatic);
    if (strings) {
      c.effects.cable.string_damping = {true, 1.0};
    } else {
      c.effects.cable.pulley_friction.listed = true;
      c.effects.cable.pulley_friction.viscous = 1.0;
    }
    const std::string key = strings ? "effects.string_damping" : "effects.pulley_friction";
    CHECK_THROWS_WITH(CableSystem(c, MakeLengthSchedule(c, Eigen::VectorXd::Constant(1, 10.0))),
                      Catch::Contains(key) && Catch::Contains("quasi_static"));
  }
}

namespace {

void CheckEnergyConserved(IntegratorKind kind) {
  INFO("integrator " << ToString(kind));
  Case c = LoadCase(Data("planar2.yaml"));
  c.drive = Drive{};
  DynamicOptions o;
  o.scheme = Scheme::kLumped;
  const CableSystem sys(c, MakeLengthSchedule(c, InitialLengths(c, CableModel::kCatenary)), o);
  CableSystem::Workspace ws = sys.MakeWorkspace();
  bool ok = false;
  std::string msg;
  Eigen::VectorXd y0 = cdpm::test::SolvedState(
      sys.SolveEquilibrium(0.0, Pose::FromPosition(c.end_effector.pose.head<3>())), &ok, &msg);
  REQUIRE(ok);
  const double E_eq = sys.Energy(0.0, y0, ws);
  // Released from the equilibrium under a sideways force: a smooth start (every cable on its
  // own equilibrium shape), so the run resolves the motion rather than node-scale waves.
  Case pushed = c;
  pushed.effects.external_wrench = {true, Eigen::Vector3d(1.0, 0.5, 0.0), Eigen::Vector3d::Zero()};
  const CableSystem sys_pushed(pushed, MakeLengthSchedule(pushed, InitialLengths(c, CableModel::kCatenary)),
                               o);
  y0 = cdpm::test::SolvedState(
      sys_pushed.SolveEquilibrium(0.0, Pose::FromPosition(c.end_effector.pose.head<3>())), &ok, &msg);
  REQUIRE(ok);
  const double E0 = sys.Energy(0.0, y0, ws);
  // The implicit methods over 2 s: they resolve the axial modes as ERK does, at a higher cost
  // per step (20 s took cvode_bdf 10 s of CPU, arkode_dirk 108 s).
  const Run r = Integrate(sys, y0, testing::Implicit(kind) ? 2.0 : 20.0, 0.05, kind, 1e-8, 1e-11);
  REQUIRE(r.outcome.ok());
  double worst = 0.0;
  for (size_t k = 0; k < r.y.size(); ++k)
    worst = std::max(worst, std::abs(sys.Energy(r.t[k], r.y[k], ws) - E0));
  INFO("energy put in by the offset " << E0 - E_eq << " J, worst change " << worst << " J; total " << E0
                                      << " J");
  CHECK(worst < 1e-3 * std::abs(E0));
  CHECK(worst < 1e-3 * (E0 - E_eq));  // stricter: 0.1 % of the vibration energy itself
}

}  // namespace

TEST_CASE("release-only: without damping and at fixed lengths the energy is conserved (lumped scheme)",
          "[dynamics]") {
  CheckEnergyConserved(GENERATE(from_range(CableKinds(false))));
}

TEST_CASE("without damping and at fixed lengths the energy is conserved (lumped scheme), slow integrators",
          "[dynamics][slow]") {
  CheckEnergyConserved(GENERATE(from_range(CableKinds(true))));
}

TEST_CASE("energy is conserved with a turning rigid body whose lumped end masses outweigh it", "[dynamics]") {
  // The lumped scheme's half segments ride on the end-effector through the coupled 6x6 mass
  // matrix (with the centripetal terms): with FAST 50 m's geometry, cables 50x heavier and a body
  // 100x lighter they outweigh the body, and a wrong coupling would show as energy drift.
  Case c = LoadCase(Data("fast50m.yaml"));
  c.drive = Drive{};
  DynamicOptions o;
  o.scheme = Scheme::kLumped;
  o.nodes = 9;
  const CableSystem light(c, MakeLengthSchedule(c, InitialLengths(c, CableModel::kCatenary)), o);
  bool ok = false;
  std::string msg;
  Eigen::VectorXd y0 =
      cdpm::test::SolvedState(light.SolveEquilibrium(0.0, Pose::FromVector(c.end_effector.pose)), &ok, &msg);
  INFO(msg);
  REQUIRE(ok);
  Case heavy = c;
  for (CableType& type : heavy.cable_types) type.rho *= 50.0;
  heavy.end_effector.mass /= 100.0;
  heavy.end_effector.inertia_B /= 100.0;
  const CableSystem sys(heavy, MakeLengthSchedule(heavy, InitialLengths(c, CableModel::kCatenary)), o);
  CableSystem::Workspace ws = sys.MakeWorkspace();
  // Spin the body (the nodes follow by i/n of the attachment velocity) and let it go.
  Vector6d twist = Vector6d::Zero();
  twist.tail<3>() = Eigen::Vector3d(0.3, -0.2, 0.5);
  sys.ApplyInitialOffset(y0, Vector6d::Zero(), twist);
  const double E0 = sys.Energy(0.0, y0, ws);
  const Eigen::Vector3d w = y0.segment<3>(sys.body_offset() + 10);
  const double E_kin_body = 0.5 * w.dot(heavy.end_effector.inertia_B * w);
  const Run r = Integrate(sys, y0, 1.0, 0.01, IntegratorKind::kArkodeErk, 1e-12, 1e-15);
  INFO(r.outcome.message);
  REQUIRE(r.outcome.ok());
  double worst = 0.0;
  for (size_t k = 0; k < r.y.size(); ++k)
    worst = std::max(worst, std::abs(sys.Energy(r.t[k], r.y[k], ws) - E0));
  INFO("worst energy change " << worst << " J; the body's own rotational energy at t = 0 " << E_kin_body
                              << " J");
  CHECK(worst < 1e-7 * E_kin_body);  // integration error: 1.9e-9 J at rtol 1e-12, 3.7e-7 at 1e-10
}

TEST_CASE("external_wrench: the static offset matches the statics stiffness within 2 %", "[dynamics]") {
  Case c = LoadCase(Data("fast50m.yaml"));
  c.drive = Drive{};
  const Eigen::VectorXd L0 = InitialLengths(c, CableModel::kCatenary);
  const Pose q1 = Pose::FromVector(c.end_effector.pose);
  const CableSystem sys0(c, MakeLengthSchedule(c, L0));
  bool ok = false;
  std::string msg;
  const Eigen::VectorXd y_a = cdpm::test::SolvedState(sys0.SolveEquilibrium(0.0, q1), &ok, &msg);
  REQUIRE(ok);
  Case cw = c;
  cw.effects.external_wrench = {true, Eigen::Vector3d(20.0, -10.0, 5.0), Eigen::Vector3d(0.0, 0.0, 2.0)};
  const CableSystem sys1(cw, MakeLengthSchedule(cw, L0));
  const Eigen::VectorXd y_b = cdpm::test::SolvedState(sys1.SolveEquilibrium(0.0, q1), &ok, &msg);
  REQUIRE(ok);
  Vector6d d;
  d.head<3>() = sys1.BodyPose(y_b).p_W - sys0.BodyPose(y_a).p_W;
  d.tail<3>() = LogSO3(sys1.BodyPose(y_b).R_WB * sys0.BodyPose(y_a).R_WB.transpose());
  // Statics: catenary stiffness with the geometric part at the same lengths.
  const StaticSettings s = StaticSettingsFromCase(c, CableModel::kCatenary);
  const StaticsResult st = SolveInverseStatics(c, s, q1);
  REQUIRE(st.ok());
  const Stiffness K = CalcStiffness(c, q1, st.cables, {true, 1.0});
  Vector6d W;
  W << 20.0, -10.0, 5.0, 0.0, 0.0, 2.0;
  const Vector6d d_pred = K.K.lu().solve(W);
  INFO("dynamic model offset " << d.transpose() << "\nstatics prediction  " << d_pred.transpose());
  CHECK((d - d_pred).norm() < 0.02 * d_pred.norm());
}

TEST_CASE("a failing run says so: a slack cable whipping to NaN is reported with its time", "[dynamics]") {
  // The RHS refuses non-finite states; the integrator must report the failure, not output.
  const Case c = OneCable(1e5, 1.0, 10.0, {0, 0, 0}, {0, 0, -10.0}, 20.0, {0, 0, -9.8}, 11, Scheme::kLumped);
  const CableSystem sys(c, MakeLengthSchedule(c, Eigen::VectorXd::Constant(1, 10.0)));
  Eigen::VectorXd y0 = Eigen::VectorXd::Constant(sys.size(), std::nan(""));
  const Run r = Integrate(sys, y0, 1.0, 0.1, IntegratorKind::kArkodeErk);
  CHECK_FALSE(r.outcome.ok());
  CHECK(r.y.size() <= 1);
  CHECK_THAT(r.outcome.message, Catch::Matchers::Contains("t ="));
}

TEST_CASE("planar example (Du Sec. 5.1): displacement amplitudes of B against the paper", "[dynamics]") {
  // Paper: 0.10 m in x and 0.25 m in y, itself 8 % from an ADAMS model. The paper omits the mass
  // m; over m = 0.5..4 kg cdpm's amplitudes move by 0.097..0.108 m (x) and 0.28..0.32 m (y)
  // (scripts/dyn_studies.py), so the comparison allows 15 % in x and 30 % in y.
  const Case c = LoadCase(Data("planar2.yaml"));
  SimulationSettings s = SimulationSettingsFromCase(c);
  s.static_reference = false;
  const Trajectory tr = Simulate(c, s);
  INFO(tr.outcome.message);
  REQUIRE(tr.outcome.ok());
  const double ax = (tr.pose.col(0).array() - tr.pose(0, 0)).abs().maxCoeff();
  const double ay = (tr.pose.col(1).array() - tr.pose(0, 1)).abs().maxCoeff();
  INFO("amplitudes " << ax << " m (x), " << ay << " m (y)");
  CHECK(std::abs(ax / 0.10 - 1.0) < 0.15);
  CHECK(std::abs(ay / 0.25 - 1.0) < 0.30);
}

TEST_CASE("aero_drag: a steady wind holds a hanging mass at the drag angle", "[dynamics]") {
  // Light cable: tan(theta) = F_drag / (M g) with F_drag = rho_air CdA |w| w / 2 on the body.
  const double M = 20.0, g = 9.8, rho_air = 1.2, cda = 0.8, wind = 10.0;
  Case c = OneCable(1e6, 0.01, 10.0, {0, 0, 0}, {0, 0, -10.0}, M, {0, 0, -g}, 21, Scheme::kLumped);
  c.effects.cable.aero_drag.listed = true;
  c.effects.cable.aero_drag.air_density = rho_air;
  c.effects.cable.aero_drag.wind = Eigen::Vector3d(wind, 0.0, 0.0);
  c.effects.cable.aero_drag.body_cda = Eigen::Vector3d(cda, cda, cda);
  const CableSystem sys(c, MakeLengthSchedule(c, Eigen::VectorXd::Constant(1, 10.0)));
  CableSystem::Workspace ws = sys.MakeWorkspace();
  bool ok = false;
  std::string msg;
  const double F = 0.5 * rho_air * cda * wind * wind;
  // The equilibrium solver is a Newton method: it is given a guess near the answer.
  const double th = std::atan(F / (M * g));
  const Eigen::VectorXd y = cdpm::test::SolvedState(
      sys.SolveEquilibrium(0.0, Pose::FromPosition({10.003 * std::sin(th), 0, -10.003 * std::cos(th)})), &ok,
      &msg);
  INFO(msg);
  REQUIRE(ok);
  const Eigen::Vector3d p = sys.BodyPose(y).p_W;
  // The cable weighs 1 kg-force over its length; its own (node) drag is zero without cable_cd.
  const double tan_expected = F / (M * g + 0.5 * 0.01 * 10.0 * g);
  INFO("tan theta " << p.x() / -p.z() << " expected " << tan_expected);
  CHECK(std::abs(p.x() / -p.z() / tan_expected - 1.0) < 0.01);
  // Relative wind, not absolute: a body moving with the wind feels no drag.
  Eigen::VectorXd ymove = y, yd(sys.size()), yd_rest(sys.size());
  sys.EvalRhs(0.0, y, yd_rest, ws);
  ymove.segment<3>(sys.body_offset() + 3) = Eigen::Vector3d(wind, 0.0, 0.0);
  sys.EvalRhs(0.0, ymove, yd, ws);
  // The lumped scheme's half segment at the attachment (rho l / 2) moves with the body.
  const double M_moving = M + 0.5 * 0.01 * 10.0 / 20.0;
  CHECK(yd(sys.body_offset() + 3) - yd_rest(sys.body_offset() + 3) == Approx(-F / M_moving).epsilon(1e-6));
}

TEST_CASE("extra_length: the axial frequency follows the series compliance EA / (L + length)", "[dynamics]") {
  // Light cable, so the mass-on-spring frequency sqrt(EA / ((L + l) M)) / 2 pi applies.
  const double EA = 1e5, rho = 0.1, L = 10.0, M = 20.0, g = 9.8, extra = 5.0;
  for (double l_extra : {0.0, extra}) {
    Case c = OneCable(EA, rho, L, {0, 0, 0}, {0, 0, -L}, M, {0, 0, -g}, 11, Scheme::kLumped);
    c.effects.cable.extra_length = {l_extra > 0.0, l_extra};
    const CableSystem sys(c, MakeLengthSchedule(c, Eigen::VectorXd::Constant(1, L)));
    bool ok = false;
    std::string msg;
    Eigen::VectorXd y0 =
        cdpm::test::SolvedState(sys.SolveEquilibrium(0.0, Pose::FromPosition({0, 0, -L * 1.003})), &ok, &msg);
    REQUIRE(ok);
    const double z_eq = sys.BodyPose(y0).p_W.z();
    // Static: the free span gains l T / EA of length (the statics' extra_length rule).
    CHECK(-z_eq == Approx(L + (M * g + 0.5 * rho * L * g) * (L + l_extra) / EA).epsilon(2e-3));
    Vector6d off = Vector6d::Zero();
    off(2) = -1e-4;
    sys.ApplyInitialOffset(y0, off, Vector6d::Zero());
    const double f_exact = std::sqrt(EA / ((L + l_extra) * (M + rho * L / 3.0))) / (2.0 * M_PI);
    const Run r = Integrate(sys, y0, 6.0 / f_exact, 0.005 / f_exact, IntegratorKind::kArkodeErk, 1e-9, 1e-13);
    REQUIRE(r.outcome.ok());
    std::vector<double> s;
    for (const auto& y : r.y) s.push_back(sys.BodyPose(y).p_W.z() - z_eq);
    const double f = 1.0 / Period(r.t, s);
    INFO("extra length " << l_extra << ": " << f << " Hz vs " << f_exact);
    CHECK(std::abs(f / f_exact - 1.0) < 0.01);
  }
}

TEST_CASE("transport_terms: no effect at fixed lengths, an effect while reeling", "[dynamics]") {
  Case c = LoadCase(Data("fast50m.yaml"));
  const Eigen::VectorXd L0 = InitialLengths(c, CableModel::kCatenary);
  auto run = [&](bool transport, bool driven) {
    Case k = c;
    if (!driven) k.drive = Drive{};
    k.effects.transport_terms = {true, transport};
    const CableSystem sys(k, MakeLengthSchedule(k, L0));
    bool ok = false;
    std::string msg;
    Eigen::VectorXd y0 =
        cdpm::test::SolvedState(sys.SolveEquilibrium(0.0, Pose::FromVector(k.end_effector.pose)), &ok, &msg);
    REQUIRE(ok);
    Vector6d off = Vector6d::Zero();
    off(0) = 0.005;  // moving, so that the fixed-length run has dynamics to leave unchanged
    sys.ApplyInitialOffset(y0, off, Vector6d::Zero());
    const Run r = Integrate(sys, y0, 0.5, 0.1, IntegratorKind::kArkodeErk, 1e-6, 1e-9);
    REQUIRE(r.outcome.ok());
    return sys.BodyPose(r.y.back()).p_W;
  };
  CHECK((run(true, false) - run(false, false)).norm() == 0.0);
  const double d = (run(true, true) - run(false, true)).norm();
  INFO("driven difference " << d << " m");
  CHECK(d > 0.0);
  CHECK(d < 1e-3);  // the slow, smooth reeling of Du's case: the terms of Eq. 8 are small
}

// ---------------------------------------------------------------- the IMEX split

TEST_CASE("the IMEX split adds up to the right-hand side with every effect and both schemes", "[dynamics]") {
  // f_E + f_I = f at a moving, vibrating state: the split may only move terms between the
  // parts, never lose or double one (drag with wind on cables and body, body damping, an external wrench,
  // Eq. 8's transport terms, a pulley, Kelvin-Voigt damping, string damping, pulley friction, the
  // lumped end masses).
  Case c = LoadCase(Data("fast50m.yaml"));
  c.effects.external_wrench = {true, Eigen::Vector3d(30, -20, 10), Eigen::Vector3d(2, 1, -3)};
  c.effects.cable.cable_damping = {true, 500.0};
  c.effects.cable.aero_drag.listed = true;
  c.effects.cable.aero_drag.wind = Eigen::Vector3d(8, -3, 1);
  c.effects.cable.aero_drag.body_cda = Eigen::Vector3d(0.4, 0.4, 0.2);
  c.effects.transport_terms = {true, true};
  c.effects.body_damping = {true, Eigen::Vector3d(40, 60, 80), Eigen::Vector3d(5, 6, 7)};
  c.effects.cable.string_damping = {true, 30.0};                 // explicit
  c.effects.cable.pulley_friction = {true, 500.0, 100.0, 0.01};  // implicit
  for (Scheme scheme : {Scheme::kDu2012, Scheme::kLumped}) {
    INFO("scheme " << ToString(scheme));
    DynamicOptions o;
    o.scheme = scheme;
    const CableSystem sys(c, MakeLengthSchedule(c, InitialLengths(c, CableModel::kCatenary)), o);
    CableSystem::Workspace ws = sys.MakeWorkspace();
    bool ok = false;
    std::string msg;
    Eigen::VectorXd y =
        test::SolvedState(sys.SolveEquilibrium(3.0, Pose::FromVector(c.end_effector.pose)), &ok, &msg);
    INFO(msg);
    REQUIRE(ok);
    // A vibrating, moving state: every node and the body get a velocity, the nodes a kink.
    Vector6d twist;
    twist << 0.1, -0.05, 0.08, 0.02, -0.03, 0.05;
    sys.ApplyInitialOffset(y, Vector6d::Constant(1e-3), twist);
    for (Eigen::Index k = 0; k < sys.body_offset(); ++k)
      y(k) += 1e-4 * std::sin(0.7 * static_cast<double>(k));
    Eigen::VectorXd f(sys.size()), fe(sys.size()), fi(sys.size());
    REQUIRE(sys.EvalRhs(3.0, y, f, ws));
    REQUIRE(sys.EvalRhsPart(3.0, y, fe, RhsPart::kExplicit, ws));
    REQUIRE(sys.EvalRhsPart(3.0, y, fi, RhsPart::kImplicit, ws));
    CHECK((fe + fi - f).lpNorm<Eigen::Infinity>() <= 1e-10 * f.lpNorm<Eigen::Infinity>());
    // The explicit part carries no elastic force: with gravity, drag and transport off it
    // vanishes on the node positions (x' = v is implicit) and leaves g on the node velocities.
    for (int i = 0; i + 2 < sys.nodes(0) - 1; ++i)
      CHECK(fe.segment<3>(sys.node_offset(0) + 6 * i).norm() == 0.0);
    REQUIRE(sys.EvalRhsPart(3.0, y, fe, RhsPart::kFull, ws));
    CHECK(fe == f);
  }
}

TEST_CASE("arkode_imex damps the axial modes it steps over and does not alias them", "[dynamics]") {
  // A mass on one vertical cable (21 nodes, lumped) at rest, with the cable's fastest axial
  // mode excited (the alternating pattern of the nodes, omega = 2 sqrt(EA / rho) / l, about
  // 200 Hz, 30 nm on every node: its velocity amplitude, 4e-5 m/s, is below the tolerance).
  // The IMEX method steps over it (far fewer steps than its periods) and must damp it (the
  // implicit table is L-stable), not alias it into the slow band: the mass (slow axial mode
  // about 3.5 Hz) must stay as still as in the reference ERK run at rtol 1e-10, in which the
  // fast mode keeps ringing.
  const double EA = 1e5, rho = 1.0, L = 10.0, M = 20.0, g = 9.8;
  const int nodes = 21;
  const Case c = OneCable(EA, rho, L, {0, 0, 0}, {0, 0, -L * 1.003}, M, {0, 0, -g}, nodes, Scheme::kLumped);
  DynamicOptions o;
  o.scheme = Scheme::kLumped;
  const CableSystem sys(c, MakeLengthSchedule(c, Eigen::VectorXd::Constant(1, L)), o);
  bool ok = false;
  std::string msg;
  Eigen::VectorXd y0 =
      test::SolvedState(sys.SolveEquilibrium(0.0, Pose::FromPosition({0, 0, -L * 1.003})), &ok, &msg);
  REQUIRE(ok);
  const double z_eq = sys.BodyPose(y0).p_W.z();
  const Eigen::VectorXd y_eq = y0;
  const int n = nodes - 1;
  // The fast mode's amplitude: the projection of the nodes' axial (z) displacements from the
  // equilibrium on the alternating pattern.
  auto fast_amplitude = [&](const Eigen::VectorXd& y) {
    double p = 0.0;
    for (int i = 1; i < n; ++i) {
      const int k = sys.node_offset(0) + 6 * (i - 1) + 2;
      p += (i % 2 ? 1.0 : -1.0) * (y(k) - y_eq(k));
    }
    return std::abs(p) / (n - 1);
  };
  const double a0 = 3e-8;
  for (int i = 1; i < n; ++i) y0(sys.node_offset(0) + 6 * (i - 1) + 2) += (i % 2 ? a0 : -a0);
  const double p_fast = 2.0 * M_PI / (2.0 * std::sqrt(EA / rho) / (L / n));
  const double t_end = 1.0;
  const Run ref = Integrate(sys, y0, t_end, 0.005, IntegratorKind::kArkodeErk, 1e-10, 1e-13);
  const Run imex = Integrate(sys, y0, t_end, 0.005, IntegratorKind::kArkodeImex, 1e-4, 1e-4);
  REQUIRE(ref.outcome.ok());
  REQUIRE(imex.outcome.ok());
  INFO("imex: " << imex.outcome.stats.steps << " steps over " << t_end / p_fast
                << " periods of the fast mode");
  CHECK(static_cast<double>(imex.outcome.stats.steps) < 0.5 * t_end / p_fast);
  double body_ref = 0.0, body_imex = 0.0, fast_ref = 0.0, fast_imex = 0.0;
  for (size_t k = 0; k < ref.t.size(); ++k) {
    body_ref = std::max(body_ref, std::abs(sys.BodyPose(ref.y[k]).p_W.z() - z_eq));
    body_imex = std::max(body_imex, std::abs(sys.BodyPose(imex.y[k]).p_W.z() - z_eq));
    if (ref.t[k] >= 0.5) {
      fast_ref = std::max(fast_ref, fast_amplitude(ref.y[k]));
      fast_imex = std::max(fast_imex, fast_amplitude(imex.y[k]));
    }
  }
  INFO("fast mode after 0.5 s: ERK " << fast_ref << " m, IMEX " << fast_imex << " m (initially " << a0
                                     << " m); the mass moved by ERK " << body_ref << " m, IMEX " << body_imex
                                     << " m");
  CHECK(fast_ref > 0.5 * a0);  // undamped physics: it keeps ringing ...
  // ... and the method has damped it (measured: to 17 % of a0, the level of its tolerance on the
  // node positions, rtol 1e-4 of 5 m; undamped, a step of 20 periods would keep ~a0 or grow),
  CHECK(fast_imex < 0.5 * a0);
  // Without moving the mass: aliased, the fast mode would reappear as a slow oscillation of
  // the order of a0; the mass moves by a tenth of that at most (at rtol 1e-4 and 0.1 s steps).
  CHECK(body_imex < 0.1 * a0);
}

TEST_CASE("arkode_imex and arkode_erk converge to the same FAST 50 m trajectory", "[dynamics]") {
  // The line motion's first 2 s (the start's jump in velocity excites the cable and body modes)
  // at 11 nodes, both methods at tight tolerances: the body's path agrees to a small fraction of
  // its vibration (measured on the 14 s run at 21 nodes: 0.02 % of the amplitude at rtol 1e-6).
  const Case c = LoadCase(Data("fast50m.yaml"));
  DynamicOptions o;
  o.nodes = 11;
  const CableSystem sys(c, MakeLengthSchedule(c, InitialLengths(c, CableModel::kCatenary)), o);
  bool ok = false;
  std::string msg;
  const Eigen::VectorXd y0 =
      test::SolvedState(sys.SolveEquilibrium(0.0, Pose::FromVector(c.end_effector.pose)), &ok, &msg);
  INFO(msg);
  REQUIRE(ok);
  const Run erk = Integrate(sys, y0, 2.0, 0.02, IntegratorKind::kArkodeErk, 1e-10, 1e-12);
  const Run imex = Integrate(sys, y0, 2.0, 0.02, IntegratorKind::kArkodeImex, 1e-8, 1e-10);
  REQUIRE(erk.outcome.ok());
  REQUIRE(imex.outcome.ok());
  REQUIRE(erk.t.size() == imex.t.size());
  // The vibration: the deviation of the body from the straight line between its end points,
  // i.e. from the commanded path sampled by the run itself (the path is linear in time).
  const Eigen::Vector3d p0 = sys.BodyPose(erk.y.front()).p_W, p1 = sys.BodyPose(erk.y.back()).p_W;
  double vib = 0.0, diff = 0.0;
  for (size_t k = 0; k < erk.t.size(); ++k) {
    const Eigen::Vector3d pe = sys.BodyPose(erk.y[k]).p_W, pi = sys.BodyPose(imex.y[k]).p_W;
    const Eigen::Vector3d line = p0 + (p1 - p0) * (erk.t[k] / erk.t.back());
    vib = std::max(vib, (pe - line).norm());
    diff = std::max(diff, (pe - pi).norm());
  }
  INFO("vibration about the chord " << vib << " m, IMEX - ERK " << diff << " m; IMEX "
                                    << imex.outcome.stats.steps << " steps, ERK " << erk.outcome.stats.steps);
  CHECK(vib > 1e-3);
  CHECK(diff < 1e-3 * vib);
}

TEST_CASE("auto takes arkode_imex for a stiff cable dashpot whatever the tolerances, and it agrees with ERK",
          "[dynamics]") {
  // FAST 50 m at 11 nodes (5 m elements), rtol 1e-6, atol 1e-9 (where auto otherwise takes ERK):
  // a Kelvin-Voigt cable_damping of 3e5 N s has the rate 4 c / (rho l^2) ~ 3e5 1/s, an ERK
  // stability step of ~1e-5 s; the IMEX split treats it implicitly. string_damping as stiff is
  // explicit in the split: ERK stays.
  Case c = LoadCase(Data("fast50m.yaml"));
  c.discretization.nodes = 11;
  for (Cable& cb : c.cables) cb.nodes = 11;
  c.simulation.t_end = 0.3;
  SimulationSettings s = SimulationSettingsFromCase(c);
  s.static_reference = false;
  REQUIRE(s.rtol < 1e-5);
  REQUIRE(s.atol < 1e-6);
  const Trajectory soft = Simulate(c, s);
  REQUIRE(soft.outcome.ok());
  CHECK(soft.integrator == "arkode_erk");  // the case as given: ERK's step is set by the axial modes

  c.effects.cable.cable_damping.listed = true;
  c.effects.cable.cable_damping.coefficient = 3.0e5;
  const Trajectory imex = Simulate(c, s);
  INFO(imex.outcome.message);
  REQUIRE(imex.outcome.ok());
  CHECK(imex.integrator == "arkode_imex");
  SimulationSettings se = s;
  se.integrator = "arkode_erk";
  const Trajectory erk = Simulate(c, se);
  REQUIRE(erk.outcome.ok());
  REQUIRE(erk.pose.rows() == imex.pose.rows());
  const double dp = (imex.pose.leftCols(3) - erk.pose.leftCols(3)).cwiseAbs().maxCoeff();
  const double moved = (erk.pose.leftCols(3).bottomRows(1) - erk.pose.leftCols(3).topRows(1)).norm();
  const double dT =
      ((imex.T_anchor - erk.T_anchor).cwiseAbs().array() / erk.T_anchor.cwiseAbs().array()).maxCoeff();
  INFO("body moved " << moved << " m; IMEX - ERK: pose " << dp << " m, tension " << dT
                     << " (relative); steps IMEX " << imex.outcome.stats.steps << ", ERK "
                     << erk.outcome.stats.steps);
  CHECK(moved > 1e-3);
  CHECK(dp < 1e-3 * moved);
  CHECK(dT < 1e-4);
  CHECK(imex.outcome.stats.steps * 20 < erk.outcome.stats.steps);  // ERK is stability-bound

  c.effects.cable.cable_damping.listed = false;
  c.effects.cable.string_damping.listed = true;
  c.effects.cable.string_damping.coefficient = 3.0e4;  // c / rho ~ 2e5 1/s
  c.simulation.t_end = 0.02;
  SimulationSettings ss = SimulationSettingsFromCase(c);
  ss.static_reference = false;
  const Trajectory str = Simulate(c, ss);
  REQUIRE(str.outcome.ok());
  CHECK(str.integrator == "arkode_erk");
}

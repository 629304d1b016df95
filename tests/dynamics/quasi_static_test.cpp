// The quasi-static cable level (discretization.scheme quasi_static): the body on elastic
// catenaries solved at every evaluation. Checked against the catenary statics, closed-form
// frequencies of light and heavy cables, energy conservation, and the full du2012 model.
#include <cmath>
#include <string>
#include <vector>

#include <catch2/catch.hpp>

#include "cdpm/core/error.hpp"
#include "cdpm/dynamics/cable_system.hpp"
#include "cdpm/dynamics/integrator.hpp"
#include "cdpm/dynamics/modal.hpp"
#include "cdpm/dynamics/simulation.hpp"
#include "cdpm/io/case_reader.hpp"
#include "cdpm/model/effect_registry.hpp"
#include "cdpm/statics/inverse_statics.hpp"

using namespace cdpm;

namespace {

std::string Data(const std::string& name) { return std::string(CDPM_DATA_DIR) + "/" + name; }

std::string Vec(const Eigen::Vector3d& v) {
  return "[" + std::to_string(v.x()) + ", " + std::to_string(v.y()) + ", " + std::to_string(v.z()) + "]";
}

// A point mass on cables from the given anchors, each of free length L (case yaml).
Case PointMass(double EA, double rho, double L, const std::vector<Eigen::Vector3d>& anchors,
               const Eigen::Vector3d& at, double mass, double g, const std::string& cable_mass) {
  std::string yaml = "format: cdpm-case/1\nname: point mass\ngravity: [0, 0, " + std::to_string(-g) +
                     "]\nend_effector: {type: point_mass, mass: " + std::to_string(mass) +
                     ", pose: " + Vec(at) + "}\ncable_types: {t: {EA: " + std::to_string(EA) +
                     ", rho: " + std::to_string(rho) + "}}\ncables:\n";
  for (std::size_t j = 0; j < anchors.size(); ++j)
    yaml += "  - {name: c" + std::to_string(j + 1) + ", type: t, anchor: " + Vec(anchors[j]) +
            ", length: " + std::to_string(L) + "}\n";
  yaml += "discretization: {nodes: 21, scheme: quasi_static, quasi_static_cable_mass: " + cable_mass + "}\n";
  return ParseCase(yaml, "point_mass.yaml", ".");
}

// Natural frequency (Hz) of the body mode that moves most along `axis`.
double ModeAlong(const ModalAnalysis& m, int axis) {
  double f = 0.0, best = 0.0;
  for (const Mode& mode : m.modes) {
    const double share = std::abs(mode.body_shape(axis)) * mode.body_fraction;
    if (share > best) best = share, f = mode.natural_frequency;
  }
  return f;
}

// Mean period of a signal from its upward zero crossings (linear interpolation).
double Period(const std::vector<double>& t, const Eigen::VectorXd& s) {
  std::vector<double> up;
  for (Eigen::Index k = 1; k < s.size(); ++k) {
    if (s(k - 1) < 0.0 && s(k) >= 0.0)
      up.push_back(t[k - 1] + (t[k] - t[k - 1]) * (-s(k - 1)) / (s(k) - s(k - 1)));
  }
  REQUIRE(up.size() >= 3);
  return (up.back() - up.front()) / static_cast<double>(up.size() - 1);
}

// The first root of x tan x = r: the axial frequency of a mass M on a heavy cable, w L / c.
double HangingRoot(double r) {
  double x = 0.5;
  for (int it = 0; it < 100; ++it) x -= (x * std::tan(x) - r) / (std::tan(x) + x / std::pow(std::cos(x), 2));
  return x;
}

}  // namespace

TEST_CASE("quasi_static: the case key, the scheme name and their errors", "[quasi_static][dynamics]") {
  const Case c = PointMass(1e5, 0.1, 10.0, {{0, 0, 0}}, {0, 0, -10.0}, 10.0, 9.81, "none");
  CHECK(c.discretization.scheme == Scheme::kQuasiStatic);
  CHECK(c.discretization.quasi_static_cable_mass == QuasiStaticCableMass::kNone);
  CHECK(PointMass(1e5, 0.1, 10.0, {{0, 0, 0}}, {0, 0, -10.0}, 10.0, 9.81, "lumped")
            .discretization.quasi_static_cable_mass == QuasiStaticCableMass::kLumped);
  try {
    PointMass(1e5, 0.1, 10.0, {{0, 0, 0}}, {0, 0, -10.0}, 10.0, 9.81, "half");
    FAIL("an unknown quasi_static_cable_mass was accepted");
  } catch (const Error& e) {
    const std::string what = e.what();
    INFO(what);
    CHECK(what.find("point_mass.yaml:") == 0);
    CHECK(what.find("discretization.quasi_static_cable_mass") != std::string::npos);
    CHECK(what.find("none, lumped") != std::string::npos);
  }
  const CableSystem sys(c, MakeLengthSchedule(c, Eigen::VectorXd::Constant(1, 10.0)));
  CHECK(sys.size() == 6);  // the body's states only
  CHECK(sys.body_offset() == 0);
}

TEST_CASE("quasi_static: the t = 0 equilibrium is the catenary statics' pose (FAST 50 m)",
          "[quasi_static][dynamics]") {
  Case c = LoadCase(Data("fast50m.yaml"));
  c.drive = Drive{};  // the lengths of inverse statics at q1, held
  const Eigen::VectorXd L0 = InitialLengths(c, CableModel::kCatenary);
  DynamicOptions o;
  o.scheme = Scheme::kQuasiStatic;
  const CableSystem sys(c, MakeLengthSchedule(c, L0), o);
  // Start 5 cm and 0.05 rad away from the answer.
  const Pose q1 = Pose::FromVector(c.end_effector.pose);
  Vector6d off;
  off << 0.05, -0.03, 0.04, 0.02, -0.05, 0.03;
  const EquilibriumResult eq = sys.SolveEquilibrium(0.0, q1.Perturbed(off));
  INFO(eq.message);
  REQUIRE(eq.ok());
  const StaticsResult fs =
      SolveForwardStatics(c, StaticSettingsFromCase(c, CableModel::kCatenary), L0, q1.Perturbed(off));
  INFO(fs.message);
  REQUIRE(fs.ok());
  const Pose p = sys.BodyPose(eq.y);
  const double dp = (p.p_W - fs.pose.p_W).norm(), dr = LogSO3(p.R_WB * fs.pose.R_WB.transpose()).norm();
  INFO("quasi-static vs forward statics: " << dp << " m, " << dr << " rad; vs q1 " << (p.p_W - q1.p_W).norm()
                                           << " m");
  CHECK(dp < 1e-8);
  CHECK(dr < 1e-8);
  CHECK((p.p_W - q1.p_W).norm() < 1e-6);  // inverse statics made L0 for q1
  // The end tensions are the statics' catenary tensions.
  CableSystem::Workspace ws = sys.MakeWorkspace();
  Eigen::VectorXd TA(6), TB(6);
  sys.EndTensions(0.0, eq.y, TA, TB, ws);
  for (int j = 0; j < 6; ++j) {
    CHECK(TA(j) == Approx(fs.cables[j].tension_A).epsilon(1e-7));
    CHECK(TB(j) == Approx(fs.cables[j].tension_B).epsilon(1e-7));
  }
  CHECK(sys.SlackElements(0.0, eq.y, ws) == 0);
  // Held there by Simulate (t = 0 equilibrium, then no motion), explicit and implicit.
  for (const char* integrator : {"arkode_erk", "cvode_bdf"}) {
    SimulationSettings s;
    s.t_end = 1.0;
    s.output_dt = 0.1;
    s.integrator = integrator;
    s.model = o;
    const Trajectory tr = Simulate(c, s);
    INFO(integrator << ": " << tr.outcome.message);
    REQUIRE(tr.outcome.ok());
    const double drift = (tr.pose.row(tr.pose.rows() - 1) - tr.pose.row(0)).cwiseAbs().maxCoeff();
    INFO("drift " << drift);
    CHECK(drift < 1e-7);
    CHECK((tr.pose.row(0).head<3>().transpose() - fs.pose.p_W).norm() < 1e-8);
  }
}

TEST_CASE("quasi_static: light stiff cables give the closed-form spring-mass and pendulum frequencies",
          "[quasi_static][dynamics]") {
  const double EA = 2e5, rho = 1e-6, L = 10.0, M = 20.0, g = 9.81;
  SECTION("one vertical cable: axial sqrt(EA / (L M)), pendulum sqrt(g / chord)") {
    const double stretch = M * g * L / EA;
    const Case c = PointMass(EA, rho, L, {{0, 0, 0}}, {0, 0, -L - stretch}, M, g, "lumped");
    const ModalAnalysis m = CalcModes(c, 0.0, DynamicOptions{});
    INFO(m.message);
    REQUIRE(m.ok);
    const double f_axial = std::sqrt(EA / (L * M)) / (2 * M_PI);
    const double f_pend = std::sqrt(g / (L + stretch)) / (2 * M_PI);
    INFO("axial " << ModeAlong(m, 2) << " Hz vs " << f_axial << "; pendulum " << ModeAlong(m, 0) << " Hz vs "
                  << f_pend);
    // The cable's weight w L = 1e-4 N of the load 196 N (and its lumped third) is the error.
    CHECK(ModeAlong(m, 2) == Approx(f_axial).epsilon(1e-5));
    CHECK(ModeAlong(m, 0) == Approx(f_pend).epsilon(1e-5));
    CHECK(ModeAlong(m, 1) == Approx(f_pend).epsilon(1e-5));
    // The same period from an integration (Simulate: equilibrium, pose offset, integrator).
    for (const char* integrator : {"arkode_erk", "cvode_bdf", "arkode_dirk"}) {
      Case cs = c;
      cs.initial_state.pose_offset(2) = 1e-3;
      SimulationSettings s;
      s.t_end = 2.0;
      s.output_dt = 1e-3;
      s.rtol = 1e-9;
      s.atol = 1e-12;
      s.integrator = integrator;
      s.static_reference = false;
      const Trajectory tr = Simulate(cs, s);
      INFO(integrator << ": " << tr.outcome.message);
      REQUIRE(tr.outcome.ok());
      const Eigen::VectorXd z = tr.pose.col(2).array() - (-L - stretch);
      INFO(integrator << ": period " << Period(tr.t, z) << " s vs " << 1.0 / f_axial);
      CHECK(Period(tr.t, z) == Approx(1.0 / f_axial).epsilon(1e-4));
    }
  }
  SECTION(
      "two opposite taut cables without gravity: axial sqrt(2 EA / (L M)), transverse sqrt(2 T / (c M))") {
    const double a = 10.2;  // anchors at -+a: 2 % strain
    const Case c = PointMass(EA, rho, L, {{-a, 0, 0}, {a, 0, 0}}, {0, 0, 0}, M, 0.0, "none");
    const ModalAnalysis m = CalcModes(c, 0.0, DynamicOptions{});
    INFO(m.message);
    REQUIRE(m.ok);
    const double T = EA * (a - L) / L;
    const double f_axial = std::sqrt(2 * EA / (L * M)) / (2 * M_PI),
                 f_trans = std::sqrt(2 * T / (a * M)) / (2 * M_PI);
    INFO("axial " << ModeAlong(m, 0) << " Hz vs " << f_axial << "; transverse " << ModeAlong(m, 1)
                  << " Hz vs " << f_trans);
    CHECK(ModeAlong(m, 0) == Approx(f_axial).epsilon(1e-6));
    CHECK(ModeAlong(m, 1) == Approx(f_trans).epsilon(1e-6));
    CHECK(ModeAlong(m, 2) == Approx(f_trans).epsilon(1e-6));
  }
}

TEST_CASE(
    "quasi_static: a mass on a heavy vertical cable, lumped rho L / 3 against the closed form and du2012",
    "[quasi_static][dynamics]") {
  // The closed form (w L / c) tan(w L / c) = rho L / M of the axial mode; the lumped rule is
  // Rayleigh's quotient with the static (linear) displacement shape, w^2 = EA / (L (M + rho L / 3)),
  // exact to O(r^2) in r = rho L / M: its error is r^2 / 90 in w (0.28 % here, r = 0.5). Without
  // the cable's mass the error is about r / 6 (8 %).
  const double EA = 1e5, rho = 1.0, L = 10.0, M = 20.0, g = 9.8;
  const double r = rho * L / M, c = std::sqrt(EA / rho);
  const double f_exact = HangingRoot(r) * c / L / (2 * M_PI);
  const double f_rayleigh = std::sqrt(EA / (L * (M + rho * L / 3))) / (2 * M_PI);
  // The mass where a 10 m cable hangs (its own weight stretches it, the anchor carries it).
  const double z = -L - (M * g + 0.5 * rho * L * g) * L / EA;
  auto quasi = [&](const std::string& rule) {
    const Case cq = PointMass(EA, rho, L, {{0, 0, 0}}, {0, 0, z}, M, g, rule);
    const ModalAnalysis m = CalcModes(cq, 0.0, DynamicOptions{});
    INFO(m.message);
    REQUIRE(m.ok);
    return ModeAlong(m, 2);
  };
  const double f_lumped = quasi("lumped"), f_none = quasi("none");
  // du2012 at 81 nodes: the full model's own eigenvalue.
  Case cd = PointMass(EA, rho, L, {{0, 0, 0}}, {0, 0, z}, M, g, "none");
  DynamicOptions o;
  o.scheme = Scheme::kDu2012;
  o.nodes = 81;
  const ModalAnalysis md = CalcModes(cd, 0.0, o);
  INFO(md.message);
  REQUIRE(md.ok);
  const double f_du = ModeAlong(md, 2);
  INFO("closed form " << f_exact << " Hz, Rayleigh " << f_rayleigh << ", quasi_static lumped " << f_lumped
                      << ", none " << f_none << ", du2012 81 nodes " << f_du);
  CHECK(f_lumped == Approx(f_rayleigh).epsilon(1e-5));  // the rule is what the code does
  CHECK(std::abs(f_lumped / f_exact - 1.0) < 0.004);    // r^2 / 90 = 0.28 %
  CHECK(std::abs(f_none / f_exact - 1.0) > 0.05);       // the mass rule matters
  CHECK(std::abs(f_du / f_lumped - 1.0) < 0.005);       // the full model agrees
}

TEST_CASE("quasi_static: energy is conserved on heavy sagging cables (fixed lengths, no damping)",
          "[quasi_static][dynamics]") {
  // Three 14 m cables of 2 kg/m from anchors 10 m around and 8 m above a 30 kg point mass: the
  // catenary is the minimum of each cable's energy, so its end force is minus the gradient of
  // that energy and the body's motion conserves the total (kinetic, lumped inertia included).
  const double h = 8.0, a = 10.0;
  std::vector<Eigen::Vector3d> anchors;
  for (int k = 0; k < 3; ++k)
    anchors.emplace_back(a * std::cos(2 * M_PI * k / 3), a * std::sin(2 * M_PI * k / 3), h);
  Case c = PointMass(1e6, 2.0, 12.8, anchors, {0, 0, 0}, 30.0, 9.81, "lumped");
  c.initial_state.velocity << 0.3, -0.2, 0.1, 0, 0, 0;
  const CableSystem sys(c, MakeLengthSchedule(c, Eigen::VectorXd::Constant(3, 12.8)));
  const EquilibriumResult eq = sys.SolveEquilibrium(0.0, Pose::FromPosition(Eigen::Vector3d::Zero()));
  INFO(eq.message);
  REQUIRE(eq.ok());
  Eigen::VectorXd y = eq.y;
  sys.ApplyInitialOffset(y, Vector6d::Zero(), c.initial_state.velocity);
  std::vector<double> times;
  for (int k = 0; k <= 100; ++k) times.push_back(0.03 * k);
  CableSystem::Workspace ws = sys.MakeWorkspace(), we = sys.MakeWorkspace();
  IntegratorOptions io;
  io.kind = IntegratorKind::kArkodeErk;
  io.rtol = 1e-10;
  io.atol = 1e-12;
  const double E0 = sys.Energy(0.0, y, we);
  double worst = 0.0, kinetic = 0.0;
  const IntegrationOutcome out =
      cdpm::Integrate([&](double t, const Eigen::Ref<const Eigen::VectorXd>& yy,
                          Eigen::Ref<Eigen::VectorXd> yd) { return sys.EvalRhs(t, yy, yd, ws); },
                      0.0, y, times,
                      [&](double t, const Eigen::VectorXd& yy) {
                        worst = std::max(worst, std::abs(sys.Energy(t, yy, we) - E0));
                        kinetic = std::max(kinetic, yy.segment<3>(3).squaredNorm());
                        return true;
                      },
                      io);
  INFO(out.message);
  REQUIRE(out.ok());
  const double KE = 0.5 * 30.0 * 0.14;  // the initial kinetic energy of the body (J)
  INFO("energy drift " << worst << " J of " << KE << " J kinetic; E0 " << E0);
  CHECK(worst < 1e-5 * KE);
}

TEST_CASE("quasi_static: a catenary failure stops the evaluation and names the cable",
          "[quasi_static][dynamics]") {
  // A vertical cable longer than its chord has no catenary (it would fold on itself).
  const Case c = PointMass(1e5, 0.5, 10.0, {{0, 0, 0}}, {0, 0, -10.0}, 10.0, 9.81, "none");
  const CableSystem sys(c, MakeLengthSchedule(c, Eigen::VectorXd::Constant(1, 10.0)));
  CableSystem::Workspace ws = sys.MakeWorkspace();
  Eigen::VectorXd y = Eigen::VectorXd::Zero(6), yd(6);
  y(2) = -9.0;
  CHECK_FALSE(sys.EvalRhs(0.0, y, yd, ws));
  INFO(ws.failure());
  CHECK(ws.failure().find("cable c1") != std::string::npos);
  CHECK(ws.failure().find("catenary") != std::string::npos);
  y(2) = NAN;
  CHECK_FALSE(sys.EvalRhs(0.0, y, yd, ws));
}

TEST_CASE(
    "release-only: quasi_static vs du2012 at 81 nodes on FAST 50 m: what the cables' inertia contributes",
    "[quasi_static][dynamics][slow]") {
  // The first 2 s of the line motion q1 -> q2: the start of the ramp (a jump in the commanded
  // velocity) sets the body vibrating about its static path, undamped.
  Case c = LoadCase(Data("fast50m.yaml"));
  SimulationSettings s = SimulationSettingsFromCase(c);
  s.t_end = 2.0;
  s.model.scheme = Scheme::kQuasiStatic;
  const Trajectory q = Simulate(c, s);
  INFO(q.outcome.message);
  REQUIRE(q.outcome.ok());
  s.model.scheme = Scheme::kDu2012;
  s.model.nodes = 81;
  const Trajectory d = Simulate(c, s);
  INFO(d.outcome.message);
  REQUIRE(d.outcome.ok());
  REQUIRE(q.t.size() == d.t.size());
  double dp = 0.0, dr = 0.0, vib_t = 0.0, vib_r = 0.0, dp_first = 0.0, vib_first = 0.0;
  for (std::size_t k = 0; k < q.t.size(); ++k) {
    const auto K = static_cast<Eigen::Index>(k);
    const Pose pq = Pose::FromVector(q.pose.row(K).transpose()),
               pd = Pose::FromVector(d.pose.row(K).transpose());
    dp = std::max(dp, (pq.p_W - pd.p_W).norm());
    dr = std::max(dr, LogSO3(pq.R_WB * pd.R_WB.transpose()).norm());
    vib_t = std::max(vib_t, d.vib_trans(K));
    vib_r = std::max(vib_r, d.vib_rot(K));
    if (q.t[k] <= 0.1 + 1e-9) {
      dp_first = std::max(dp_first, (pq.p_W - pd.p_W).norm());
      vib_first = std::max(vib_first, d.vib_trans(K));
    }
  }
  const Eigen::VectorXd zq = q.pose.col(2) - q.static_pose.col(2), zd = d.pose.col(2) - d.static_pose.col(2);
  const double period_ratio = Period(q.t, zq) / Period(d.t, zd);
  WARN("FAST 50 m, 2 s of q1 -> q2, quasi_static (cable mass lumped) vs du2012 at 81 nodes: "
       << 1e3 * dp << " mm, " << 1e3 * dr << " mrad (" << 100 * dp / vib_t << " % / " << 100 * dr / vib_r
       << " % of du2012's vibration about the static pose, " << 1e3 * vib_t << " mm, " << 1e3 * vib_r
       << " mrad); first 0.1 s: " << 1e3 * dp_first << " mm; vertical period ratio " << period_ratio);
  // The first swing (t <= 0.1 s, a quarter of the vertical period) is the response to the same
  // start of the ramp: within 30 % of the vibration (measured 18 %).
  CHECK(dp_first < 0.3 * vib_first);
  // Then the periods part: the catenaries' static stiffness includes the sag compliance
  // (Irvine's lambda^2 ~ 6 for these cables: the axial stiffness down by 1 / (1 + lambda^2 / 12),
  // periods up to sqrt(1.5) = 1.22 longer), which the real cables cannot follow at the body's
  // 2.5 Hz, above their first transverse mode (~1.6 Hz): quasi_static's periods are longer, by
  // less than 30 % (measured 17 %). This is the cable dynamics the level leaves out.
  CHECK(period_ratio > 1.0);
  CHECK(period_ratio < 1.3);
  // Both vibrate about the same static path (du2012's discretised equilibrium tends to the
  // catenary's under refinement: 5e-5 m / rad at 81 nodes).
  CHECK((q.static_pose - d.static_pose).cwiseAbs().maxCoeff() < 1e-4);
}

TEST_CASE(
    "quasi_static: it refuses exactly the registry's cable-node effects, and RemoveCableNodeEffects drops "
    "them",
    "[quasi_static][dynamics]") {
  // Every cable effect of the dynamics switched on, one at a time, on a quasi_static case.
  const Case base = PointMass(1e5, 0.1, 10.0, {{0, 0, 0}}, {0, 0, -10.0}, 10.0, 9.81, "none");
  int refused = 0;
  for (const EffectSpec& spec : EffectRegistry()) {
    if (!spec.cable_fields || (spec.subsystems & kDynamics) == 0) continue;
    INFO(spec.key);
    Case c = base;
    const EffectFields f = spec.cable_fields(c.effects.cable);
    if (f.listed) *f.listed = true;
    for (const EffectField& p : f.params) {
      if (auto* d = std::get_if<double*>(&p)) **d = 1.0;
      if (auto* v = std::get_if<Eigen::Vector3d*>(&p)) **v = Eigen::Vector3d(0.1, 0.0, 0.0);
      if (auto* b = std::get_if<bool*>(&p)) **b = true;
    }
    std::string message;
    try {
      const CableSystem sys(c, MakeLengthSchedule(c, Eigen::VectorXd::Constant(1, 10.0)));
    } catch (const Error& e) {
      message = e.what();
    }
    INFO(message);
    const bool no_nodes = message.find("no cable nodes") != std::string::npos;
    CHECK(no_nodes == spec.cable_nodes_only);
    if (!spec.cable_nodes_only) continue;
    ++refused;
    CHECK(message.find("effects." + spec.key) != std::string::npos);
    // Listed per cable type too: both go.
    c.cable_types[0].effects = c.effects.cable;
    RemoveCableNodeEffects(c);
    CHECK_NOTHROW(CableSystem(c, MakeLengthSchedule(c, Eigen::VectorXd::Constant(1, 10.0))));
    CHECK_FALSE(IsListed(spec.cable_fields(c.effects.cable)));
    CHECK_FALSE(IsListed(spec.cable_fields(c.cable_types[0].effects)));
  }
  CHECK(refused == 2);  // string_damping, pulley_friction
}

// cdpm against an independent code: MoorDyn v2.7.2 (lumped mass, PyPI) on the single-cable
// system of data/reference/moordyn/compare/case.yaml (30 m cable, 50 kg point mass, paid out
// 0.5 m at 0.1 m/s; the mass bounces on the cable's axial mode, ~3 mm, ~+-200 N).
// MoorDyn's trajectory (80 segments, RK4 at CFL 0.15, near converged) is committed in
// data/reference/moordyn/single_moordyn80.csv, made by scripts/moordyn/make_compare_data.py.
//
// Tolerances from the discretisation error measured by scripts/moordyn/crossval.py against a
// converged reference (data/reference/moordyn/summary.csv, case single): cdpm du2012 at 21
// nodes is off by at most 3.0e-5 m (0.96 % of the 3.13 mm vibration amplitude) and 2.5 N
// (1.1 % of the 229 N tension change); MoorDyn at 80 segments by 1.0e-6 m and 0.41 N. The
// tolerances are 3x that: 1e-4 m and 8 N. MoorDyn's internal damping BA = 50 N s moves the
// trajectory by 2.5e-4 m and 20 N, so a model that missed or mis-scaled the damping, the mass,
// the cable's stiffness or its weight by a few per cent would fail.
#include <cmath>
#include <string>

#include <catch2/catch.hpp>

#include "cdpm/core/error.hpp"
#include "cdpm/dynamics/simulation.hpp"
#include "cdpm/io/case_reader.hpp"
#include "cdpm/io/csv.hpp"

using namespace cdpm;

namespace {

std::string Data(const std::string& name) { return std::string(CDPM_DATA_DIR) + "/" + name; }

constexpr double kTolZ = 1e-4;  // m
constexpr double kTolT = 8.0;   // N
constexpr double kBA = 50.0;    // N s, MoorDyn's BA in the _damped columns

struct Diff {
  double z = 0.0, T = 0.0;
};

// Largest differences between cdpm's run and MoorDyn's columns (suffix "" or "_damped").
Diff Compare(const Trajectory& tr, const CsvTable& md, const std::string& suffix) {
  const int cz = md.ColumnIndex("z" + suffix), cT = md.ColumnIndex("T1" + suffix),
            cP = md.ColumnIndex("P1" + suffix);
  REQUIRE(cz >= 0);
  REQUIRE(cT >= 0);
  REQUIRE(cP >= 0);
  REQUIRE(static_cast<Eigen::Index>(tr.t.size()) == md.values.rows());
  Diff d;
  for (Eigen::Index k = 0; k < md.values.rows(); ++k) {
    REQUIRE(std::abs(tr.t[static_cast<size_t>(k)] - md.values(k, 0)) < 1e-9);
    d.z = std::max(d.z, std::abs(tr.pose(k, 2) - md.values(k, cz)));
    d.T = std::max(d.T, std::abs(tr.T_anchor(k, 0) - md.values(k, cT)));
    d.T = std::max(d.T, std::abs(tr.T_attach(k, 0) - md.values(k, cP)));
  }
  return d;
}

Trajectory Run(Case c, const std::string& integrator = "", double rk4_step = 0.0) {
  SimulationSettings s = SimulationSettingsFromCase(c);
  s.static_reference = false;
  if (!integrator.empty()) s.integrator = integrator;
  s.rk4_step = rk4_step;
  Trajectory tr = Simulate(c, s);
  INFO(tr.outcome.message);
  REQUIRE(tr.outcome.ok());
  return tr;
}

}  // namespace

TEST_CASE("single cable paid out: cdpm du2012 follows MoorDyn's trajectory and tensions", "[dynamics]") {
  const CsvTable md = ReadCsv(Data("reference/moordyn/single_moordyn80.csv"));
  const Case c = LoadCase(Data("reference/moordyn/compare/case.yaml"));
  REQUIRE(c.discretization.nodes == 21);

  const Trajectory plain = Run(c);
  const Diff null = Compare(plain, md, "");
  INFO("undamped: max |dz| = " << null.z << " m, max |dT| = " << null.T << " N");
  CHECK(null.z < kTolZ);
  CHECK(null.T < kTolT);

  // The same with Kelvin-Voigt damping (cdpm's cable_damping = MoorDyn's BA).
  Case cd = c;
  cd.effects.cable.cable_damping.listed = true;
  cd.effects.cable.cable_damping.coefficient = kBA;
  const Trajectory damped = Run(cd);
  const Diff with = Compare(damped, md, "_damped");
  INFO("damped: max |dz| = " << with.z << " m, max |dT| = " << with.T << " N");
  CHECK(with.z < kTolZ);
  CHECK(with.T < kTolT);

  // The tolerance separates the two: the undamped run is outside it against damped data.
  const Diff wrong = Compare(plain, md, "_damped");
  INFO("undamped vs damped data: max |dz| = " << wrong.z << " m, max |dT| = " << wrong.T << " N");
  CHECK(wrong.z > 2.0 * kTolZ);
  CHECK(wrong.T > 2.0 * kTolT);
}

// Robustness (issue 6): fixed-step RK4 beyond its stability limit ran to the end with a 24 kN
// peak for 0.76 kN (du2012, h = 1.1e-3 s, MoorDyn's step at its default CFL 0.5, where MoorDyn
// itself stops with an error). cdpm must refuse such a step instead, and give the right answer
// at MoorDyn's RK4 step for CFL 0.15 (3.3e-4 s).
TEST_CASE("single cable: rk4 beyond its stability limit is refused, within it agrees with MoorDyn",
          "[dynamics]") {
  const CsvTable md = ReadCsv(Data("reference/moordyn/single_moordyn80.csv"));
  const Case c = LoadCase(Data("reference/moordyn/compare/case.yaml"));
  SimulationSettings s = SimulationSettingsFromCase(c);
  s.integrator = "rk4";
  s.rk4_step = 1.0 / 900.0;
  try {
    (void)Simulate(c, s);
    FAIL("an unstable rk4 step was accepted");
  } catch (const Error& e) {
    CHECK_THAT(e.what(), Catch::Contains("stability limit"));
  }
  const Trajectory tr = Run(c, "rk4", 1.0 / 3000.0);
  const Diff d = Compare(tr, md, "");
  INFO("rk4 h = 1/3000 s: max |dz| = " << d.z << " m, max |dT| = " << d.T << " N");
  CHECK(d.z < kTolZ);
  CHECK(d.T < kTolT);
}

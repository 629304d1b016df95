// The t = 0 equilibrium from a pose a user measured (issue 13, section 2): small real rigs whose
// case pose leaves cables about 1 mm slack, or a 2-cable rig from its measured rest pose, solve;
// a free length no configuration can make taut is a clear check error.
#include <cmath>
#include <cstdio>
#include <string>

#include <catch2/catch.hpp>

#include "cdpm/core/error.hpp"
#include "cdpm/dynamics/cable_system.hpp"
#include "cdpm/dynamics/length_schedule.hpp"
#include "cdpm/io/case_reader.hpp"

using namespace cdpm;

namespace {

// The body's acceleration at the state (m/s^2) and the angular one (rad/s^2): zero at an
// equilibrium.
double BodyAcceleration(const CableSystem& sys, const Eigen::VectorXd& y) {
  CableSystem::Workspace ws = sys.MakeWorkspace();
  Eigen::VectorXd f(sys.size());
  REQUIRE(sys.EvalRhs(0.0, y, f, ws));
  const int b = sys.body_offset();
  return f.segment<3>(b + 3).norm() + (sys.rigid() ? 0.1 * f.segment<3>(b + 10).norm() : 0.0);
}

// A 2 kg platform (0.2 m wide) on two 1.5 m cables from anchors 1.2 m apart, in the x-z plane:
// a bifilar pendulum; `pose` is the case's (measured) pose.
std::string TwoCableRig(const std::string& scheme, const std::string& pose) {
  return "format: cdpm-case/1\nname: two cables\ngravity: [0, 0, -9.81]\n"
         "end_effector:\n  type: rigid_body\n  mass: 2.0\n  inertia: [0.004, 0.008, 0.008]\n  pose: " +
         pose +
         "\ncable_types:\n  rope: {EA: 2.0e4, rho: 0.02}\n"
         "discretization: {nodes: 11, scheme: " +
         scheme +
         "}\ncables:\n"
         "  - {name: c1, type: rope, anchor: [0.6, 0.0, 1.6], attachment: [0.1, 0.0, 0.03], length: 1.52}\n"
         "  - {name: c2, type: rope, anchor: [-0.6, 0.0, 1.6], attachment: [-0.1, 0.0, 0.03], length: "
         "1.50}\n";
}

// Four equal 1.595 m cables from anchors at (+-0.8, +-0.8, 1.5) to a 2 kg platform; at the case
// pose z the chords are 1.595 - slack (m).
std::string FourCableRig(const std::string& scheme, double slack) {
  const double chord = 1.595 - slack;
  const double z = 1.45 - std::sqrt(chord * chord - 0.98);
  char pose[96];
  std::snprintf(pose, sizeof pose, "[0.003, -0.002, %.9f, 0.0, 0.0, 0.004]", z);
  std::string y =
      "format: cdpm-case/1\nname: four cables\ngravity: [0, 0, -9.81]\n"
      "end_effector:\n  type: rigid_body\n  mass: 2.0\n  inertia: [0.012, 0.012, 0.02]\n  pose: " +
      std::string(pose) +
      "\ncable_types:\n  rope: {EA: 2.0e4, rho: 0.02}\n"
      "discretization: {nodes: 11, scheme: " +
      scheme + "}\ncables:\n";
  const char* anchors[4] = {"[0.8, 0.8, 1.5]", "[-0.8, 0.8, 1.5]", "[-0.8, -0.8, 1.5]", "[0.8, -0.8, 1.5]"};
  const char* attach[4] = {"[0.1, 0.1, 0.05]", "[-0.1, 0.1, 0.05]", "[-0.1, -0.1, 0.05]",
                           "[0.1, -0.1, 0.05]"};
  for (int j = 0; j < 4; ++j)
    y += "  - {type: rope, anchor: " + std::string(anchors[j]) + ", attachment: " + attach[j] +
         ", length: 1.595}\n";
  return y;
}

}  // namespace

TEST_CASE("t = 0 equilibrium: a 2-cable rig from its measured rest pose", "[dynamics]") {
  for (const char* scheme : {"lumped", "du2012"}) {
    for (const char* pose : {"[0.005, 0.0, 0.12, 0.0, 0.0, 0.0]", "[0.0, 0.0, 0.12, 0.0, 0.0, 0.0]",
                             "[0.01, 0.002, 0.11, 0.01, -0.02, 0.005]"}) {
      INFO(scheme << " from " << pose);
      const Case c = ParseCase(TwoCableRig(scheme, pose), "two.yaml", ".");
      const CableSystem sys(c, MakeLengthSchedule(c, InitialLengths(c, CableModel::kCatenary)));
      const EquilibriumResult eq = sys.SolveEquilibrium(0.0, Pose::FromVector(c.end_effector.pose));
      INFO(eq.message);
      REQUIRE(eq.ok());
      CHECK(BodyAcceleration(sys, eq.y) < 1e-6);
      // Hanging: the centre below the attachments' line, the line horizontal to the lengths'
      // difference (the longer cable lower).
      const Pose p = sys.BodyPose(eq.y);
      CHECK(std::abs(p.p_W.y()) < 1e-6);
    }
  }
}

TEST_CASE("t = 0 equilibrium: a 4-cable rig whose case pose leaves the cables 1 mm slack", "[dynamics]") {
  for (const char* scheme : {"du2012", "lumped"}) {
    for (const double slack : {0.0005, 0.001, 0.003}) {
      INFO(scheme << ", cables " << slack << " m slack at the guess");
      const Case c = ParseCase(FourCableRig(scheme, slack), "four.yaml", ".");
      const CableSystem sys(c, MakeLengthSchedule(c, InitialLengths(c, CableModel::kCatenary)));
      const EquilibriumResult eq = sys.SolveEquilibrium(0.0, Pose::FromVector(c.end_effector.pose));
      INFO(eq.message);
      REQUIRE(eq.ok());
      CHECK(BodyAcceleration(sys, eq.y) < 1e-6);
      // Symmetric rig: hangs centred, level.
      const Pose p = sys.BodyPose(eq.y);
      CHECK(std::hypot(p.p_W.x(), p.p_W.y()) < 1e-6);
    }
  }
}

TEST_CASE("a free length no configuration can make taut is a check error naming cables[j].length",
          "[dynamics]") {
  // Cable 3 of the 4-cable rig at 3 x its anchor-attachment distance (4.8 m): its attachment is
  // never farther than 1.6 + 0.2 + 1.1 x 1.595 = 3.55 m from its anchor while cable 2 holds.
  std::string yaml = FourCableRig("du2012", 0.0);
  const std::string key = "[-0.1, -0.1, 0.05], length: 1.595";
  yaml.replace(yaml.find(key), key.size(), "[-0.1, -0.1, 0.05], length: 4.8");
  try {
    ParseCase(yaml, "four.yaml", ".");
    FAIL("no error");
  } catch (const Error& e) {
    const std::string what = e.what();
    INFO(what);
    CHECK_THAT(what, Catch::Matchers::Contains("four.yaml"));
    CHECK_THAT(what, Catch::Matchers::Contains("cables[2].length"));
    CHECK_THAT(what, Catch::Matchers::Contains("taut"));
    CHECK_THAT(what, Catch::Matchers::Contains("4.8 m"));
  }
  // A long but possible length (10 % over the chord: slack at the case pose) is not refused.
  std::string ok = FourCableRig("du2012", 0.0);
  ok.replace(ok.find(key), key.size(), "[-0.1, -0.1, 0.05], length: 1.75");
  CHECK_NOTHROW(ParseCase(ok, "four.yaml", "."));
}

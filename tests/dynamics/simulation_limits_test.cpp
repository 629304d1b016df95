// Sizes a user controls are bounded before anything is allocated: the number of output samples
// (t_end / output_dt) and the pose-path samples of the length schedule, which is built only up
// to the end of the run.
#include <cmath>
#include <limits>
#include <string>

#include <catch2/catch.hpp>

#include "cdpm/core/error.hpp"
#include "cdpm/dynamics/length_schedule.hpp"
#include "cdpm/dynamics/simulation.hpp"
#include "cdpm/io/case_reader.hpp"

using namespace cdpm;

namespace {

std::string Data(const std::string& name) { return std::string(CDPM_DATA_DIR) + "/" + name; }

// The point-mass rig of data/compare driven by a straight pose path whose last waypoint is at
// `t_last` (the mass moves 5 cm over the whole path).
Case PointPath(double t_last) {
  Case c = LoadCase(Data("compare/point4.yaml"));
  c.drive = Drive{};
  c.drive.kind = Drive::Kind::kPosePath;
  Vector6d q0 = Vector6d::Zero(), q1 = Vector6d::Zero();
  q0.head<3>() = c.end_effector.pose.head<3>();
  q1.head<3>() = q0.head<3>() + Eigen::Vector3d(0.05, 0.0, 0.0);
  c.drive.pose_path.waypoints = {{0.0, q0}, {t_last, q1}};
  c.drive.pose_path.statics = CableModel::kCatenary;
  for (Cable& cable : c.cables) cable.length.reset();
  return c;
}

}  // namespace

TEST_CASE("output samples are bounded: output_dt 1e-300, t_end 1e300 or 2^63 are bad input", "[dynamics]") {
  // Regression: static_cast<long>(t_end / output_dt) overflowed, the output-time list was empty
  // and Simulate dereferenced its back() (SIGSEGV); output_dt 1e-9 ran on for minutes.
  const Case c = LoadCase(Data("compare/point4.yaml"));
  struct Bad {
    double t_end, output_dt;
  };
  for (const Bad b : {Bad{5.0, 1e-300}, Bad{1e300, 0.01}, Bad{9223372036854775807.0, 0.01}, Bad{14.0, 1e-9},
                      Bad{1e300, 1e-300}}) {
    SimulationSettings s = SimulationSettingsFromCase(c);
    s.t_end = b.t_end;
    s.output_dt = b.output_dt;
    INFO("t_end " << b.t_end << ", output_dt " << b.output_dt);
    CHECK_THROWS_AS(Simulate(c, s), Error);
    CHECK_THROWS_WITH(Simulate(c, s), Catch::Matchers::Contains("simulation.output_dt") &&
                                          Catch::Matchers::Contains(std::to_string(kMaxOutputSamples)));
  }
  // Below the limit a fine output grid runs.
  SimulationSettings fine = SimulationSettingsFromCase(c);
  fine.t_end = 0.01;
  fine.output_dt = 1e-6;
  fine.static_reference = false;
  const Trajectory tr = Simulate(c, fine);
  INFO(tr.outcome.message);
  CHECK(tr.outcome.ok());
  CHECK(tr.t.size() == 10001);
}

TEST_CASE("a pose path is sampled only up to the end of the run", "[dynamics]") {
  // Regression: a waypoint at 1e7 s asked for 5e8 inverse-statics samples (bad_alloc); at 1e4 s,
  // 5e5 samples, minutes of work for a 0.2 s run.
  const Eigen::VectorXd L0 = Eigen::VectorXd::Zero(4);
  for (const double t_last : {1e4, 1e7, 1e12}) {
    INFO("last waypoint at " << t_last << " s");
    const Case c = PointPath(t_last);
    const LengthSchedule sched = MakeLengthSchedule(c, L0, kPathSampling, 0.2);
    CHECK(sched.num_knots() == 14);  // 0 .. 0.2 s every 0.02 s, and three past the end
    CHECK(sched.t_last() >= 0.2);
    // The whole path exceeds the documented limit: a clear error, before any allocation.
    if (t_last > kMaxPathSamples * kPathSampling) {
      CHECK_THROWS_WITH(MakeLengthSchedule(c, L0),
                        Catch::Matchers::Contains("drive.pose_path") &&
                            Catch::Matchers::Contains(std::to_string(kMaxPathSamples)));
    }
  }
  // Cut or not, the lengths up to the end are the same (the knots are those of the whole path).
  const Case c = PointPath(2.0);
  const LengthSchedule whole = MakeLengthSchedule(c, L0);
  const LengthSchedule cut = MakeLengthSchedule(c, L0, kPathSampling, 0.5);
  CHECK(whole.num_knots() == 101);
  CHECK(cut.num_knots() == 29);
  double worst = 0.0;
  for (double t = 0.0; t <= 0.5; t += 0.001)
    worst = std::max(worst, (whole.At(t) - cut.At(t)).cwiseAbs().maxCoeff());
  CHECK(worst == 0.0);
  // And a run of 0.2 s on a path to 1e7 s works (and needs only its 14 samples).
  const Case far = PointPath(1e7);
  SimulationSettings s = SimulationSettingsFromCase(far);
  s.t_end = 0.2;
  const Trajectory tr = Simulate(far, s);
  INFO(tr.outcome.message);
  CHECK(tr.outcome.ok());
  CHECK(tr.t.back() == 0.2);
}

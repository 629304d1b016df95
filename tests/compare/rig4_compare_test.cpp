// The small-rig case study of the README (data/rig4/README.md): a 2 kg plate on 4 cables over
// swivel pulleys, a free swing after a release from a measured held pose. The record was made
// by cdpm's *other* scheme (du2012, 21 nodes per cable, cvode_bdf rtol 1e-9; 0.23 noise units
// from 41 nodes) with three things the nominal case (quasi_static cables) does not have: body
// damping 0.12 N s/m along the plate's x and y axes, a 1 mm homing offset of cable 3, a motor
// current proxy of 0.55 A/N on T2 instead of 0.5. The truth is scripts/make_rig4_record.py's,
// not this code's output: stepwise, every candidate screened, each must come back within 10 %,
// the error must fall to the noise (1.0) and the held-out last 30 % must agree.
#include <cmath>
#include <map>
#include <string>

#include <catch2/catch.hpp>

#include "cdpm/compare/dynamic_compare.hpp"
#include "cdpm/io/case_reader.hpp"

using namespace cdpm;

TEST_CASE("release-only: data/rig4 stepwise recovers the damping, the homing offset and the proxy gain",
          "[compare][rig4]") {
  const std::string dir = std::string(CDPM_DATA_DIR) + "/rig4/";
  const Case c = LoadCase(dir + "rig4.yaml");
  const DynamicTable t = ReadDynamicTable(dir + "rig4_measured.csv", c);
  DynamicDiagnosisOptions o;
  o.stepwise = true;
  o.modes = false;
  o.threads = 0;
  const DynamicDiagnosis d = DiagnoseDynamic(c, t, DynamicNoise(t, {}), o);
  std::map<std::string, double> got;
  for (const DiagnosisStep& s : d.steps) {
    UNSCOPED_INFO(s.name << "." << s.parameter << " = " << s.value << " +- " << s.stderr_ << " -> error "
                         << s.error << (s.replaced.empty() ? "" : " (in place of " + s.replaced + ")"));
    got[s.name + "." + s.parameter] = s.value;
  }
  UNSCOPED_INFO("baseline error " << d.error << ", " << d.model_evaluations << " runs, " << d.seconds
                                  << " s");
  CHECK(d.error > 50.0);  // the hidden effects are far above the noise
  CHECK(d.verdict == "length_offset");
  REQUIRE(got.count("length_offset.L3"));
  CHECK(got["length_offset.L3"] == Approx(0.001).epsilon(0.1));
  REQUIRE(got.count("sensor_gain.T2"));
  CHECK(got["sensor_gain.T2"] == Approx(0.55).epsilon(0.1));
  CHECK_FALSE(got.count("sensor_bias.T2"));
  // The damping: along the body's x and y (or one coefficient on every axis), 0.12 N s/m.
  if (got.count("body_damping.translational")) {
    CHECK(got["body_damping.translational"] == Approx(0.12).epsilon(0.1));
  } else {
    REQUIRE(got.count("body_damping.translational_x"));
    REQUIRE(got.count("body_damping.translational_y"));
    CHECK(got["body_damping.translational_x"] == Approx(0.12).epsilon(0.1));
    CHECK(got["body_damping.translational_y"] == Approx(0.12).epsilon(0.1));
  }
  CHECK(d.steps.size() <= 4);
  // Step by step down to the noise, and the held-out part agrees.
  for (size_t k = 1; k < d.steps.size(); ++k) CHECK(d.steps[k].error < d.steps[k - 1].error);
  REQUIRE_FALSE(d.steps.empty());
  CHECK(d.steps.back().error < 1.1);
  CHECK(d.holdout_error_after < 1.1);
  CHECK_FALSE(d.holdout_rejected);
}

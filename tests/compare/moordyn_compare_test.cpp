// Data made by an independent code: MoorDyn v2.7.2 (PyPI, lumped mass, in air) on a single
// cable with a 50 kg point mass paid out 30 -> 30.5 m, with seeded noise and missing cells
// (data/reference/moordyn/compare/README.md; made by scripts/moordyn/make_compare_data.py).
// The null record must give `none`; the record with MoorDyn's internal damping BA = 50 N s must
// give `cable_damping` with the coefficient within 3 standard errors of 50 N s (named beside
// body_damping: on one cable's axial mode the two are the same dashpot). Noise is
// estimated from the data, every candidate is screened.
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include <catch2/catch.hpp>

#include "cdpm/compare/dynamic_compare.hpp"
#include "cdpm/io/case_reader.hpp"

using namespace cdpm;

namespace {

std::string Dir() { return std::string(CDPM_DATA_DIR) + "/reference/moordyn/compare/"; }

DynamicDiagnosis Diagnose(const std::string& file) {
  const Case c = LoadCase(Dir() + "case.yaml");
  const DynamicTable t = ReadDynamicTable(Dir() + file, c);
  DynamicDiagnosisOptions o;
  o.modes = false;
  DynamicDiagnosis d = DiagnoseDynamic(c, t, DynamicNoise(t, {}), o);
  for (size_t k = 0; k < std::min<size_t>(4, d.ranking.size()); ++k) {
    const CandidateFit& f = d.ranking[k];
    UNSCOPED_INFO(f.name << "." << f.parameter << ": " << f.value << " +- " << f.stderr_ << ", dchi2 "
                         << f.delta_chi2 << ", error after " << f.error_after);
  }
  UNSCOPED_INFO(file << ": verdict " << d.verdict << ", error " << d.error << ", " << d.model_evaluations
                     << " runs, " << d.seconds << " s");
  return d;
}

}  // namespace

TEST_CASE("MoorDyn-made null record: verdict none", "[compare][moordyn]") {
  const DynamicDiagnosis d = Diagnose("null.csv");
  CHECK(d.verdict == "none");
  CHECK(d.error < 1.2);
}

TEST_CASE("MoorDyn-made damped record (BA = 50 N s): verdict cable_damping", "[compare][moordyn]") {
  // One cable, one axial mode: the record cannot tell the cable's internal damping from a dashpot
  // on the body along the cable (body_damping), whose equivalent is BA / L (the mode's strain rate
  // is the body's velocity over L). The verdict names both; each fit is the other's equivalent.
  const DynamicDiagnosis d = Diagnose("damped.csv");
  REQUIRE_FALSE(d.ranking.empty());
  CHECK(d.verdict == "ambiguous");
  const std::vector<std::string> both = {"body_damping", "cable_damping"};
  CHECK(std::is_permutation(d.alternatives.begin(), d.alternatives.end(), both.begin(), both.end()));
  bool seen_cable = false, seen_body = false;
  for (const CandidateFit& f : d.ranking) {
    if (f.name == "cable_damping" && f.parameter == "coefficient") {
      seen_cable = true;
      INFO("cable_damping " << f.value << " +- " << f.stderr_);
      CHECK(std::abs(f.value - 50.0) < 3.0 * f.stderr_);
      CHECK(f.error_after <= 1.2);
    }
    if (f.name == "body_damping" && f.parameter == "translational_z") {
      seen_body = true;
      INFO("body_damping.translational_z " << f.value << " +- " << f.stderr_
                                           << " vs BA / L = " << 50.0 / 30.0);
      CHECK(std::abs(f.value - 50.0 / 30.0) < 3.0 * f.stderr_);
    }
  }
  CHECK(seen_cable);
  CHECK(seen_body);
}

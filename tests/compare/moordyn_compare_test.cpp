// Data made by an independent code: MoorDyn v2.7.2 (PyPI, lumped mass, in air) on a single
// cable with a 50 kg point mass paid out 30 -> 30.5 m, with seeded noise and missing cells
// (data/reference/moordyn/compare/README.md; made by scripts/moordyn/make_compare_data.py).
// The null record must give `none`; the record with MoorDyn's internal damping BA = 50 N s must
// give `cable_damping` with the coefficient within 3 standard errors of 50 N s. Noise is
// estimated from the data, every candidate is screened.
#include <cmath>
#include <string>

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
  const DynamicDiagnosis d = Diagnose("damped.csv");
  REQUIRE_FALSE(d.ranking.empty());
  CHECK(d.verdict == "cable_damping");
  CHECK(std::abs(d.ranking[0].value - 50.0) < 3.0 * d.ranking[0].stderr_);
  CHECK(d.ranking[0].error_after <= 1.2);
}

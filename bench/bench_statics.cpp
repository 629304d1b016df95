// Benchmarks of the statics kernels (Google Benchmark; speed is measured here, never in tests).
#include <string>

#include <benchmark/benchmark.h>

#include "cdpm/cables/cable_span.hpp"
#include "cdpm/io/case_reader.hpp"
#include "cdpm/statics/inverse_statics.hpp"

namespace {

// Elastic catenary: a FAST 50 m cable, cold start (no warm start), varied span so the
// compiler cannot hoist anything.
void BM_CatenaryCold(benchmark::State& st) {
  cdpm::CableSpan s;
  s.p_A = {-24.853, 0.016, 20.987};
  s.EA = 2.39e6;
  s.w = 0.14 * 9.8;
  s.L = 26.5;
  double k = 0.0;
  for (auto _ : st) {
    s.p_B = {1.0 + 1e-4 * k, 1.0, 15.0};
    k = (k > 1000.0) ? 0.0 : k + 1.0;
    benchmark::DoNotOptimize(cdpm::SolveCatenary(s));
  }
}
BENCHMARK(BM_CatenaryCold);

// A FAST prototype cable with a sag of ~1 m and extra length.
void BM_CatenaryProtoDeepSag(benchmark::State& st) {
  cdpm::CableSpan s;
  s.p_A = {300.0, 0.0, 265.0};
  s.p_B = {0.0, 0.0, 180.0};
  s.EA = 2.628e8;
  s.w = 7.716 * 9.8;
  s.L = 312.0;
  for (auto _ : st) benchmark::DoNotOptimize(cdpm::SolveCatenary(s));
}
BENCHMARK(BM_CatenaryProtoDeepSag);

void BM_InverseStaticsFast50m(benchmark::State& st, cdpm::CableModel model) {
  const cdpm::Case c = cdpm::LoadCase(std::string(CDPM_DATA_DIR) + "/fast50m.yaml");
  const cdpm::StaticSettings s = cdpm::StaticSettingsFromCase(c, model);
  const cdpm::Pose pose = cdpm::Pose::FromVector(c.end_effector.pose);
  for (auto _ : st) {
    const cdpm::StaticsResult r = cdpm::SolveInverseStatics(c, s, pose);
    if (!r.ok()) st.SkipWithError(r.message.c_str());
    benchmark::DoNotOptimize(r);
  }
}
BENCHMARK_CAPTURE(BM_InverseStaticsFast50m, straight, cdpm::CableModel::kStraight)
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_InverseStaticsFast50m, catenary, cdpm::CableModel::kCatenary)
    ->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();

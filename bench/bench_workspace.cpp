// Benchmarks of the workspace sweeps (Google Benchmark; speed is measured here, never in tests):
// poses per second per core (sampling + criteria) for each cable model on Yao's four-cable
// prototype and on the six-cable FAST 50 m rigid body, and the 2-thread speed-up of
// EvaluateSamples. Targets (issue 3): >= 5e6 straight and >= 2e5 catenary poses/s/core on
// the four-cable case, >= 1.8x on 2 threads.
#include <chrono>
#include <string>
#include <vector>

#include <benchmark/benchmark.h>

#include "cdpm/io/case_reader.hpp"
#include "cdpm/workspace/study.hpp"

namespace {

using cdpm::WorkspaceModel;

cdpm::Case Fast4() { return cdpm::LoadCase(std::string(CDPM_DATA_DIR) + "/fast4.yaml"); }

// FAST 50 m has no workspace section: a 1 m box about q1 with +-1.1 degree on every angle.
cdpm::Case Fast50m() {
  cdpm::Case c = cdpm::LoadCase(std::string(CDPM_DATA_DIR) + "/fast50m.yaml");
  c.workspace.listed = true;
  c.workspace.region.type = cdpm::WorkspaceRegion::Type::kBox;
  c.workspace.region.center = {1, 1, 15};
  c.workspace.region.size = {1, 1, 1};
  c.workspace.orientation_fixed = false;
  const cdpm::Vector6d& q1 = c.end_effector.pose;
  for (int k = 0; k < 3; ++k) {
    c.workspace.angle_ranges(0, k) = q1(3 + k) - 0.02;
    c.workspace.angle_ranges(1, k) = q1(3 + k) + 0.02;
  }
  return c;
}

// One pose per iteration: sample i, evaluate; i walks the sequence so nothing is hoisted.
void BM_Poses(benchmark::State& st, cdpm::Case (*make)(), WorkspaceModel model, bool stiffness) {
  const cdpm::Case c = make();
  const cdpm::PoseEvaluator ev(c, model, stiffness);
  const cdpm::PoseSampler s(c.workspace, c.end_effector.pose, 1L << 40, 1, cdpm::SamplingMethod::kRandom);
  long i = 0, failures = 0;
  cdpm::PoseResult r;
  cdpm::PoseScratch scratch;
  for (auto _ : st) {
    ev.Evaluate(s.Sample(i++), r, scratch);
    failures += r.status == cdpm::PoseStatus::kSolverFailure;
    benchmark::DoNotOptimize(r);
  }
  st.SetItemsProcessed(st.iterations());
  st.counters["failures"] = static_cast<double>(failures);
}

#define CDPM_POSES(name, make, model, stiffness) \
  BENCHMARK_CAPTURE(BM_Poses, name, make, model, stiffness)->Unit(benchmark::kNanosecond)

CDPM_POSES(fast4_straight, Fast4, WorkspaceModel::kStraight, true);
CDPM_POSES(fast4_straight_no_stiffness, Fast4, WorkspaceModel::kStraight, false);
CDPM_POSES(fast4_straight_payload, Fast4, WorkspaceModel::kStraightPayload, true);
CDPM_POSES(fast4_parabolic, Fast4, WorkspaceModel::kParabolic, true);
CDPM_POSES(fast4_catenary, Fast4, WorkspaceModel::kCatenary, true);
CDPM_POSES(fast4_catenary_no_stiffness, Fast4, WorkspaceModel::kCatenary, false);
CDPM_POSES(fast50m_straight, Fast50m, WorkspaceModel::kStraightPayload, true);
CDPM_POSES(fast50m_catenary, Fast50m, WorkspaceModel::kCatenary, true);

// The same samples on 1 and on 2 threads, alternately; `speedup` = time(1) / time(2).
void BM_SpeedUp(benchmark::State& st, WorkspaceModel model, long samples) {
  const cdpm::Case c = Fast4();
  const cdpm::PoseEvaluator ev(c, model, true);
  const cdpm::PoseSampler s(c.workspace, c.end_effector.pose, samples, 1, cdpm::SamplingMethod::kRandom);
  std::vector<cdpm::PoseResult> out(static_cast<std::size_t>(samples));
  double t1 = 0.0, t2 = 0.0;
  for (auto _ : st) {
    double both = 0.0;
    for (const int threads : {1, 2}) {
      const auto a = std::chrono::steady_clock::now();
      cdpm::EvaluateSamples(ev, s, c.workspace.region, 0, samples, threads, out.data());
      const double dt = std::chrono::duration<double>(std::chrono::steady_clock::now() - a).count();
      (threads == 1 ? t1 : t2) += dt;
      both += dt;
      benchmark::DoNotOptimize(out.data());
    }
    st.SetIterationTime(both);  // the time shown is that of one 1-thread plus one 2-thread pass
  }
  st.counters["speedup"] = t1 / t2;
  st.counters["poses_per_s_1thread"] =
      static_cast<double>(samples) * static_cast<double>(st.iterations()) / t1;
  st.counters["poses_per_s_2threads"] =
      static_cast<double>(samples) * static_cast<double>(st.iterations()) / t2;
}
// Blocks of 16 384 poses (3.5 MB of results), so the passes measure the evaluation, not memory
// traffic (RunStudy gathers 65 536 per block).
BENCHMARK_CAPTURE(BM_SpeedUp, fast4_straight, WorkspaceModel::kStraight, 1L << 14)
    ->UseManualTime()
    ->Iterations(200)
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_SpeedUp, fast4_catenary, WorkspaceModel::kCatenary, 1L << 14)
    ->UseManualTime()
    ->Iterations(10)
    ->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();

// Dynamics benchmarks (Google Benchmark): RHS and Jacobian cost against the number of cable
// nodes (must grow linearly), and the FAST 50 m 14 s line-motion run per integrator.
#include <string>

#include <benchmark/benchmark.h>

#include "../src/dynamics/sparse_fd_jacobian.hpp"
#include "cdpm/dynamics/cable_system.hpp"
#include "cdpm/dynamics/simulation.hpp"
#include "cdpm/io/case_reader.hpp"

namespace {

const cdpm::Case& Fast50m() {
  static const cdpm::Case c = cdpm::LoadCase(std::string(CDPM_DATA_DIR) + "/fast50m.yaml");
  return c;
}

cdpm::CableSystem MakeSystem(int nodes, cdpm::Scheme scheme) {
  const cdpm::Case& c = Fast50m();
  cdpm::DynamicOptions o;
  o.nodes = nodes;
  o.scheme = scheme;
  return cdpm::CableSystem(c, cdpm::MakeLengthSchedule(c, cdpm::InitialLengths(c, cdpm::CableModel::kCatenary)), o);
}

void BM_Rhs(benchmark::State& st, cdpm::Scheme scheme) {
  const cdpm::CableSystem sys = MakeSystem(static_cast<int>(st.range(0)), scheme);
  bool ok = false;
  std::string msg;
  const Eigen::VectorXd y = sys.SolveEquilibrium(0.0, cdpm::Pose::FromVector(Fast50m().end_effector.pose), &ok, &msg);
  Eigen::VectorXd yd(sys.size());
  for (auto _ : st) {
    sys.EvalRhs(1.0, y, yd);
    benchmark::DoNotOptimize(yd.data());
  }
  st.counters["ns_per_node"] = benchmark::Counter(static_cast<double>(6 * (st.range(0) - 1)),
                                                  benchmark::Counter::kIsIterationInvariantRate |
                                                      benchmark::Counter::kInvert);
}
BENCHMARK_CAPTURE(BM_Rhs, du2012, cdpm::Scheme::kDu2012)->Arg(11)->Arg(21)->Arg(41)->Arg(81)->Arg(161);
BENCHMARK_CAPTURE(BM_Rhs, lumped, cdpm::Scheme::kLumped)->Arg(11)->Arg(21)->Arg(41)->Arg(81)->Arg(161);

void BM_Jacobian(benchmark::State& st) {
  const cdpm::CableSystem sys = MakeSystem(static_cast<int>(st.range(0)), cdpm::Scheme::kDu2012);
  bool ok = false;
  std::string msg;
  const Eigen::VectorXd y = sys.SolveEquilibrium(0.0, cdpm::Pose::FromVector(Fast50m().end_effector.pose), &ok, &msg);
  cdpm::internal::SparseFdJacobian J(sys.JacobianPattern());
  std::vector<double> values(static_cast<size_t>(J.nnz()));
  Eigen::VectorXd f0(sys.size());
  sys.EvalRhs(1.0, y, f0);
  for (auto _ : st) {
    J.Fill(y, f0, [&](const Eigen::Ref<const Eigen::VectorXd>& yy, Eigen::Ref<Eigen::VectorXd> ff) {
      return sys.EvalRhs(1.0, yy, ff);
    }, values.data());
    benchmark::DoNotOptimize(values.data());
  }
  st.counters["colours"] = J.num_colours();
  st.counters["ns_per_node"] = benchmark::Counter(static_cast<double>(6 * (st.range(0) - 1)),
                                                  benchmark::Counter::kIsIterationInvariantRate |
                                                      benchmark::Counter::kInvert);
}
BENCHMARK(BM_Jacobian)->Arg(11)->Arg(21)->Arg(41)->Arg(81)->Arg(161);

void BM_Fast50mLine(benchmark::State& st, const char* integrator, cdpm::Scheme scheme) {
  cdpm::SimulationSettings s = cdpm::SimulationSettingsFromCase(Fast50m());
  s.integrator = integrator;
  s.static_reference = false;
  s.model.scheme = scheme;
  s.rk4_step = 1e-4;
  double wall = 0.0, t_end = 0.0;
  for (auto _ : st) {
    const cdpm::Trajectory tr = cdpm::Simulate(Fast50m(), s);
    if (!tr.outcome.ok()) st.SkipWithError(tr.outcome.message.c_str());
    wall += tr.wall_seconds;
    t_end = tr.t.back();
    st.counters["rhs_evals"] = static_cast<double>(tr.outcome.stats.rhs_evals);
    st.counters["steps"] = static_cast<double>(tr.outcome.stats.steps);
  }
  st.counters["real_time_factor"] = t_end * static_cast<double>(st.iterations()) / wall;
}
BENCHMARK_CAPTURE(BM_Fast50mLine, cvode_bdf_du2012, "cvode_bdf", cdpm::Scheme::kDu2012)->Unit(benchmark::kMillisecond)->Iterations(1);
BENCHMARK_CAPTURE(BM_Fast50mLine, cvode_bdf_lumped, "cvode_bdf", cdpm::Scheme::kLumped)->Unit(benchmark::kMillisecond)->Iterations(1);
BENCHMARK_CAPTURE(BM_Fast50mLine, arkode_erk_du2012, "arkode_erk", cdpm::Scheme::kDu2012)->Unit(benchmark::kMillisecond)->Iterations(1);
BENCHMARK_CAPTURE(BM_Fast50mLine, arkode_dirk_du2012, "arkode_dirk", cdpm::Scheme::kDu2012)->Unit(benchmark::kMillisecond)->Iterations(1);
BENCHMARK_CAPTURE(BM_Fast50mLine, rk4_1e-4_du2012, "rk4", cdpm::Scheme::kDu2012)->Unit(benchmark::kMillisecond)->Iterations(1);

}  // namespace

// Dynamics benchmarks (Google Benchmark): RHS, coloured-FD and analytic Jacobian cost against the
// number of cable nodes (must grow linearly), and the FAST 50 m 14 s line-motion run per
// integrator with its solver statistics; CDPM_BENCH_ACCURACY=1 adds the error against a tight
// reference run. On a shared machine read real_time_factor_cpu (CPU time of the integration).
#include <cstdlib>
#include <map>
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
  return cdpm::CableSystem(
      c, cdpm::MakeLengthSchedule(c, cdpm::InitialLengths(c, cdpm::CableModel::kCatenary)), o);
}

void BM_Rhs(benchmark::State& st, cdpm::Scheme scheme) {
  const cdpm::CableSystem sys = MakeSystem(static_cast<int>(st.range(0)), scheme);
  cdpm::CableSystem::Workspace ws = sys.MakeWorkspace();
  const cdpm::EquilibriumResult eq =
      sys.SolveEquilibrium(0.0, cdpm::Pose::FromVector(Fast50m().end_effector.pose));
  const Eigen::VectorXd& y = eq.y;
  Eigen::VectorXd yd(sys.size());
  for (auto _ : st) {
    sys.EvalRhs(1.0, y, yd, ws);
    benchmark::DoNotOptimize(yd.data());
  }
  st.counters["ns_per_node"] =
      benchmark::Counter(static_cast<double>(6 * (st.range(0) - 1)),
                         benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}
BENCHMARK_CAPTURE(BM_Rhs, du2012, cdpm::Scheme::kDu2012)->Arg(11)->Arg(21)->Arg(41)->Arg(81)->Arg(161);
BENCHMARK_CAPTURE(BM_Rhs, lumped, cdpm::Scheme::kLumped)->Arg(11)->Arg(21)->Arg(41)->Arg(81)->Arg(161);
// quasi_static: six warm-started catenaries and the body (no nodes: the node count is unused).
BENCHMARK_CAPTURE(BM_Rhs, quasi_static, cdpm::Scheme::kQuasiStatic)->Arg(21);

void BM_Jacobian(benchmark::State& st) {
  const cdpm::CableSystem sys = MakeSystem(static_cast<int>(st.range(0)), cdpm::Scheme::kDu2012);
  cdpm::CableSystem::Workspace ws = sys.MakeWorkspace();
  const cdpm::EquilibriumResult eq =
      sys.SolveEquilibrium(0.0, cdpm::Pose::FromVector(Fast50m().end_effector.pose));
  const Eigen::VectorXd& y = eq.y;
  cdpm::internal::SparseFdJacobian J(sys.JacobianPattern());
  std::vector<double> values(static_cast<size_t>(J.nnz()));
  Eigen::VectorXd f0(sys.size());
  sys.EvalRhs(1.0, y, f0, ws);
  for (auto _ : st) {
    J.Fill(
        y, f0,
        [&](const Eigen::Ref<const Eigen::VectorXd>& yy, Eigen::Ref<Eigen::VectorXd> ff) {
          return sys.EvalRhs(1.0, yy, ff, ws);
        },
        values.data());
    benchmark::DoNotOptimize(values.data());
  }
  st.counters["colours"] = J.num_colours();
  st.counters["ns_per_node"] =
      benchmark::Counter(static_cast<double>(6 * (st.range(0) - 1)),
                         benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_Jacobian)->Arg(11)->Arg(21)->Arg(41)->Arg(81)->Arg(161);

// The analytic Jacobian (Eq. 16 blocks and their tangent, arrow coupling), same states.
void BM_AnalyticJacobian(benchmark::State& st, cdpm::Scheme scheme) {
  const cdpm::CableSystem sys = MakeSystem(static_cast<int>(st.range(0)), scheme);
  cdpm::CableSystem::Workspace ws = sys.MakeWorkspace();
  const cdpm::EquilibriumResult eq =
      sys.SolveEquilibrium(0.0, cdpm::Pose::FromVector(Fast50m().end_effector.pose));
  const Eigen::VectorXd& y = eq.y;
  std::vector<double> values(static_cast<size_t>(sys.JacobianPattern().nonZeros()));
  for (auto _ : st) {
    sys.EvalJacobian(1.0, y, values.data(), ws);
    benchmark::DoNotOptimize(values.data());
  }
  st.counters["ns_per_node"] =
      benchmark::Counter(static_cast<double>(6 * (st.range(0) - 1)),
                         benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}
BENCHMARK_CAPTURE(BM_AnalyticJacobian, du2012, cdpm::Scheme::kDu2012)
    ->Arg(11)
    ->Arg(21)
    ->Arg(41)
    ->Arg(81)
    ->Arg(161);
BENCHMARK_CAPTURE(BM_AnalyticJacobian, lumped, cdpm::Scheme::kLumped)
    ->Arg(11)
    ->Arg(21)
    ->Arg(41)
    ->Arg(81)
    ->Arg(161);

// The 14 s line motion at the case's rtol 1e-6 / atol 1e-9. Counters: the real-time factor,
// the solver statistics, and the error against a tight reference (arkode_erk at rtol 1e-10,
// atol 1e-13, computed once): the largest body-position difference over the run (m), so that
// speed is never bought with accuracy unnoticed.
struct LineRun {
  const char* integrator;
  cdpm::Scheme scheme;
  int max_order = 0;
  bool fd_jacobian = false;
};

const cdpm::Trajectory& Reference(cdpm::Scheme scheme) {
  static std::map<cdpm::Scheme, cdpm::Trajectory> ref;
  auto it = ref.find(scheme);
  if (it == ref.end()) {
    cdpm::SimulationSettings s = cdpm::SimulationSettingsFromCase(Fast50m());
    s.integrator = "arkode_erk";
    s.rtol = 1e-10;
    s.atol = 1e-13;
    s.static_reference = false;
    s.model.scheme = scheme;
    it = ref.emplace(scheme, cdpm::Simulate(Fast50m(), s)).first;
  }
  return it->second;
}

void BM_Fast50mLine(benchmark::State& st, LineRun run) {
  cdpm::SimulationSettings s = cdpm::SimulationSettingsFromCase(Fast50m());
  s.integrator = run.integrator;
  s.static_reference = false;
  s.model.scheme = run.scheme;
  s.max_order = run.max_order;
  s.fd_jacobian = run.fd_jacobian;
  s.rk4_step = 1e-4;
  double wall = 0.0, cpu = 0.0, t_end = 0.0;
  cdpm::Trajectory tr;
  for (auto _ : st) {
    tr = cdpm::Simulate(Fast50m(), s);
    if (!tr.outcome.ok()) st.SkipWithError(tr.outcome.message.c_str());
    wall += tr.wall_seconds;
    cpu += tr.cpu_seconds;
    t_end = tr.t.back();
  }
  const cdpm::IntegratorStats& is = tr.outcome.stats;
  st.counters["real_time_factor"] = t_end * static_cast<double>(st.iterations()) / wall;
  // On a shared machine the wall clock includes waiting for the core: CPU time is the measure.
  st.counters["real_time_factor_cpu"] = t_end * static_cast<double>(st.iterations()) / cpu;
  st.counters["steps"] = static_cast<double>(is.steps);
  st.counters["rhs_evals"] = static_cast<double>(is.rhs_evals);
  st.counters["jac_evals"] = static_cast<double>(is.jac_evals);
  st.counters["lin_setups"] = static_cast<double>(is.linear_setups);
  st.counters["newton_iters"] = static_cast<double>(is.newton_iters);
  st.counters["err_fails"] = static_cast<double>(is.error_test_fails);
  st.counters["conv_fails"] = static_cast<double>(is.nonlinear_conv_fails);
  if (std::getenv("CDPM_BENCH_ACCURACY") != nullptr && tr.outcome.ok()) {
    const cdpm::Trajectory& ref = Reference(run.scheme);
    const Eigen::Index K = std::min<Eigen::Index>(ref.pose.rows(), tr.pose.rows());
    st.counters["pos_error_m"] =
        (tr.pose.topRows(K).leftCols(3) - ref.pose.topRows(K).leftCols(3)).rowwise().norm().maxCoeff();
    st.counters["rot_error_rad"] =
        (tr.pose.topRows(K).rightCols(3) - ref.pose.topRows(K).rightCols(3)).cwiseAbs().maxCoeff();
  }
}
BENCHMARK_CAPTURE(BM_Fast50mLine, cvode_bdf_du2012, LineRun{"cvode_bdf", cdpm::Scheme::kDu2012})
    ->Unit(benchmark::kMillisecond)
    ->Iterations(1);
BENCHMARK_CAPTURE(BM_Fast50mLine, cvode_bdf_fd_jacobian_du2012,
                  LineRun{"cvode_bdf", cdpm::Scheme::kDu2012, 0, true})
    ->Unit(benchmark::kMillisecond)
    ->Iterations(1);
BENCHMARK_CAPTURE(BM_Fast50mLine, cvode_bdf_order2_du2012, LineRun{"cvode_bdf", cdpm::Scheme::kDu2012, 2})
    ->Unit(benchmark::kMillisecond)
    ->Iterations(1);
BENCHMARK_CAPTURE(BM_Fast50mLine, cvode_bdf_lumped, LineRun{"cvode_bdf", cdpm::Scheme::kLumped})
    ->Unit(benchmark::kMillisecond)
    ->Iterations(1);
BENCHMARK_CAPTURE(BM_Fast50mLine, arkode_erk_du2012, LineRun{"arkode_erk", cdpm::Scheme::kDu2012})
    ->Unit(benchmark::kMillisecond)
    ->Iterations(1);
BENCHMARK_CAPTURE(BM_Fast50mLine, arkode_erk_lumped, LineRun{"arkode_erk", cdpm::Scheme::kLumped})
    ->Unit(benchmark::kMillisecond)
    ->Iterations(1);
BENCHMARK_CAPTURE(BM_Fast50mLine, arkode_dirk_du2012, LineRun{"arkode_dirk", cdpm::Scheme::kDu2012})
    ->Unit(benchmark::kMillisecond)
    ->Iterations(1);
BENCHMARK_CAPTURE(BM_Fast50mLine, rk4_1e - 4_du2012, LineRun{"rk4", cdpm::Scheme::kDu2012})
    ->Unit(benchmark::kMillisecond)
    ->Iterations(1);
// The quasi-static cable level (no cable nodes): a few ms per run, so ten runs per measurement.
BENCHMARK_CAPTURE(BM_Fast50mLine, arkode_erk_quasi_static, LineRun{"arkode_erk", cdpm::Scheme::kQuasiStatic})
    ->Unit(benchmark::kMillisecond)
    ->Iterations(10);
BENCHMARK_CAPTURE(BM_Fast50mLine, cvode_bdf_quasi_static, LineRun{"cvode_bdf", cdpm::Scheme::kQuasiStatic})
    ->Unit(benchmark::kMillisecond)
    ->Iterations(10);
BENCHMARK_CAPTURE(BM_Fast50mLine, arkode_dirk_quasi_static,
                  LineRun{"arkode_dirk", cdpm::Scheme::kQuasiStatic})
    ->Unit(benchmark::kMillisecond)
    ->Iterations(10);

}  // namespace

// Hot loops do not allocate: the cable solve, a workspace pose (every cable model) and the
// dynamic evaluations are run with every global operator new of this test program
// counting. Replacing operator new catches what EIGEN_RUNTIME_NO_MALLOC cannot (std::vector,
// std::string, std::function, code compiled without the macro), and needs no special build.
// Under AddressSanitizer the replacement fights ASan's own operator new (allocations made by
// its interceptor before ours is reached come back to our delete: alloc-dealloc-mismatch), so
// the file is empty there (CDPM_SANITIZED, set by CDPM_SANITIZE=ON); the Release run covers it.
#if !defined(CDPM_SANITIZED) && !defined(__SANITIZE_ADDRESS__)
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <new>
#include <string>
#include <vector>

#include <catch2/catch.hpp>

#include "cdpm/cables/cable_span.hpp"
#include "cdpm/dynamics/cable_system.hpp"
#include "cdpm/dynamics/length_schedule.hpp"
#include "cdpm/dynamics/simulation.hpp"
#include "cdpm/io/case_reader.hpp"
#include "cdpm/workspace/pose_evaluator.hpp"
#include "cdpm/workspace/sampler.hpp"

namespace {
std::atomic<bool> g_counting{false};
std::atomic<long> g_allocations{0};

void* Allocate(std::size_t n) {
  if (g_counting.load(std::memory_order_relaxed)) g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n == 0 ? 1 : n)) return p;
  throw std::bad_alloc();
}
void* AllocateAligned(std::size_t n, std::align_val_t a) {
  if (g_counting.load(std::memory_order_relaxed)) g_allocations.fetch_add(1, std::memory_order_relaxed);
  const std::size_t al = static_cast<std::size_t>(a);
  if (void* p = std::aligned_alloc(al, (n + al - 1) / al * al)) return p;
  throw std::bad_alloc();
}

// Counts the allocations made by f().
template <class F>
long Allocations(F&& f) {
  g_allocations = 0;
  g_counting = true;
  f();
  g_counting = false;
  return g_allocations.load();
}

std::string Data(const std::string& name) { return std::string(CDPM_DATA_DIR) + "/" + name; }
}  // namespace

void* operator new(std::size_t n) { return Allocate(n); }
void* operator new[](std::size_t n) { return Allocate(n); }
void* operator new(std::size_t n, std::align_val_t a) { return AllocateAligned(n, a); }
void* operator new[](std::size_t n, std::align_val_t a) { return AllocateAligned(n, a); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }

TEST_CASE("the counter sees an allocation (the test can fail)", "[core]") {
  const long n = Allocations([] {
    auto* v = new std::string(100, 'x');
    delete v;
  });
  CHECK(n >= 1);
}

TEST_CASE("SolveCatenary does not allocate", "[core]") {
  cdpm::CableSpan sp;
  sp.p_A = {0, 0, 0};
  sp.p_B = {200, 0, -120};
  sp.L = 236.0;
  sp.EA = 2.628e8;
  sp.w = 7.716 * 9.81;
  cdpm::CableSolution s = cdpm::SolveCatenary(sp);  // warm-up outside the count
  REQUIRE(s.ok());
  const long n = Allocations([&] {
    for (int k = 0; k < 100; ++k) {
      sp.L = 236.0 + 0.01 * k;
      s = cdpm::SolveCatenary(sp);
    }
  });
  CHECK(s.ok());
  CHECK(n == 0);
}

TEST_CASE("a workspace pose does not allocate, for every cable model", "[core]") {
  const cdpm::Case c = cdpm::LoadCase(Data("fast4.yaml"));
  const cdpm::PoseSampler sampler(c.workspace, c.end_effector.pose, 1L << 20, 1,
                                  cdpm::SamplingMethod::kRandom);
  for (const cdpm::WorkspaceModel m :
       {cdpm::WorkspaceModel::kStraight, cdpm::WorkspaceModel::kStraightPayload,
        cdpm::WorkspaceModel::kParabolic, cdpm::WorkspaceModel::kCatenary}) {
    INFO(cdpm::ToString(m));
    const cdpm::PoseEvaluator ev(c, m, true);
    cdpm::PoseResult r;
    cdpm::PoseScratch scratch;
    ev.Evaluate(sampler.Sample(0), r, scratch);  // warm-up: scratch may size itself once
    long ok = 0;
    const long n = Allocations([&] {
      for (long i = 1; i <= 200; ++i) {
        ev.Evaluate(sampler.Sample(i), r, scratch);
        ok += r.status == cdpm::PoseStatus::kOk;
      }
    });
    CHECK(ok > 100);
    CHECK(n == 0);
  }
}

TEST_CASE("the dynamic evaluations do not allocate, every scheme", "[core]") {
  // Right-hand side (whole and its two IMEX parts), Jacobian, end tensions, slack count and energy, each with
  // the caller's workspace (the model holds no scratch space); string damping and pulley friction on.
  cdpm::Case c = cdpm::LoadCase(Data("fast50m.yaml"));
  for (const cdpm::Scheme scheme :
       {cdpm::Scheme::kDu2012, cdpm::Scheme::kLumped, cdpm::Scheme::kQuasiStatic}) {
    INFO(cdpm::ToString(scheme));
    cdpm::DynamicOptions o;
    o.scheme = scheme;
    if (scheme != cdpm::Scheme::kQuasiStatic) {  // the losses on the nodes (quasi_static refuses them)
      c.effects.cable.string_damping = {true, 30.0};
      c.effects.cable.pulley_friction = {true, 500.0, 100.0, 0.01};
    } else {
      c.effects.cable.string_damping = {};
      c.effects.cable.pulley_friction = {};
    }
    const cdpm::CableSystem sys(
        c, cdpm::MakeLengthSchedule(c, cdpm::InitialLengths(c, cdpm::CableModel::kCatenary)), o);
    cdpm::CableSystem::Workspace ws = sys.MakeWorkspace();
    const cdpm::EquilibriumResult eq = sys.SolveEquilibrium(0.0, cdpm::Pose::FromVector(c.end_effector.pose));
    INFO(eq.message);
    REQUIRE(eq.ok());
    const Eigen::VectorXd& y = eq.y;
    Eigen::VectorXd ydot(y.size()), TA(sys.num_cables()), TB(sys.num_cables());
    std::vector<double> values(static_cast<std::size_t>(sys.JacobianPattern().nonZeros()));
    REQUIRE(sys.EvalRhs(0.0, y, ydot, ws));
    REQUIRE(sys.EvalJacobian(0.0, y, values.data(), ws));
    bool all = true;
    double sum = 0.0;
    const long n = Allocations([&] {
      for (int k = 0; k < 50; ++k) {
        const double t = 0.01 * k;
        all = sys.EvalRhs(t, y, ydot, ws) && all;
        all = sys.EvalRhsPart(t, y, ydot, cdpm::RhsPart::kExplicit, ws) && all;  // the IMEX split
        all = sys.EvalRhsPart(t, y, ydot, cdpm::RhsPart::kImplicit, ws) && all;
        all = sys.EvalJacobian(t, y, values.data(), ws) && all;
        sys.EndTensions(t, y, TA, TB, ws);
        sum += TA.sum() + TB.sum() + sys.SlackElements(t, y, ws) + sys.Energy(t, y, ws);
      }
    });
    CHECK(all);
    CHECK(std::isfinite(sum));
    CHECK(n == 0);
  }
}

#endif  // !CDPM_SANITIZED

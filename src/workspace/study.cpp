#include "cdpm/workspace/study.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>
#include <exception>
#include <mutex>
#include <thread>

#include "cdpm/core/error.hpp"

namespace cdpm {

namespace {

// Keeps the larger value; a tie goes to the smaller sample index (a total order, so the
// result does not depend on the order of the updates).
void KeepMax(double v, std::int64_t i, double& best, std::int64_t& best_i) {
  if (v > best || (v == best && best_i >= 0 && i < best_i) || (v == best && best_i < 0)) {
    best = v;
    best_i = i;
  }
}
void KeepMin(double v, std::int64_t i, double& best, std::int64_t& best_i) {
  if (v < best || (v == best && best_i >= 0 && i < best_i) || (v == best && best_i < 0)) {
    best = v;
    best_i = i;
  }
}

}  // namespace

void DesignStats::Add(const PoseResult& r) {
  ++samples;
  ++status_count[static_cast<int>(r.status)];
  feasible += r.feasible;
  criteria += r.pass;
  for (int k = 0; k < 4; ++k) passed[k] += (r.passed >> k) & 1;
  const bool solved = r.status == PoseStatus::kOk || r.status == PoseStatus::kSlack;
  if (r.status == PoseStatus::kOk && std::isfinite(r.eta)) KeepMax(r.eta, r.index, max_eta, max_eta_index);
  if (r.status == PoseStatus::kOk && std::isfinite(r.stiffness)) {
    KeepMin(r.stiffness, r.index, min_stiffness, min_stiffness_index);
  }
  if (solved) {
    max_tension = std::max(max_tension, r.tension_peak);
    min_tension = std::min(min_tension, r.tension_min);
  }
  if (!r.pass) criteria_radius = std::min(criteria_radius, r.radius);
  if (r.status == PoseStatus::kSolverFailure && (first_failure < 0 || r.index < first_failure)) {
    first_failure = r.index;
  }
}

void DesignStats::Merge(const DesignStats& o) {
  samples += o.samples;
  for (int k = 0; k < kNumPoseStatus; ++k) status_count[k] += o.status_count[k];
  feasible += o.feasible;
  criteria += o.criteria;
  for (int k = 0; k < 4; ++k) passed[k] += o.passed[k];
  if (o.max_eta_index >= 0) KeepMax(o.max_eta, o.max_eta_index, max_eta, max_eta_index);
  if (o.min_stiffness_index >= 0)
    KeepMin(o.min_stiffness, o.min_stiffness_index, min_stiffness, min_stiffness_index);
  max_tension = std::max(max_tension, o.max_tension);
  min_tension = std::min(min_tension, o.min_tension);
  criteria_radius = std::min(criteria_radius, o.criteria_radius);
  if (o.first_failure >= 0 && (first_failure < 0 || o.first_failure < first_failure))
    first_failure = o.first_failure;
}

void Communicator::Gather(const void* data, std::size_t bytes, std::vector<char>& out) {
  out.resize(bytes);
  if (bytes > 0) std::memcpy(out.data(), data, bytes);
}

std::int64_t StudyResult::solver_failures() const {
  std::int64_t n = 0;
  for (const DesignOutcome& d : designs) n += d.stats.solver_failures();
  return n;
}

void EvaluateSamples(const PoseEvaluator& ev, const PoseSampler& sampler, const WorkspaceRegion& region,
                     long begin, long end, int threads, PoseResult* out) {
  constexpr long kChunk = 256;
  std::atomic<long> next{begin};
  std::exception_ptr error;
  std::mutex error_mutex;
  auto work = [&]() {
    try {
      PoseScratch scratch;
      for (;;) {
        const long lo = next.fetch_add(kChunk, std::memory_order_relaxed);
        if (lo >= end) return;
        const long hi = std::min(end, lo + kChunk);
        for (long i = lo; i < hi; ++i) {
          PoseResult& r = out[i - begin];
          const Vector6d q = sampler.Sample(i);
          ev.Evaluate(q, r, scratch);
          r.index = i;
          for (int k = 0; k < 6; ++k) r.q[k] = q(k);
          r.radius = HorizontalRadius(region, q.head<3>());
        }
      }
    } catch (...) {
      const std::lock_guard<std::mutex> lock(error_mutex);
      if (!error) error = std::current_exception();
      next.store(end);
    }
  };
  const long count = end - begin;
  const int t = static_cast<int>(std::clamp<long>(threads, 1, std::max(1L, count / kChunk)));
  std::vector<std::thread> pool;
  pool.reserve(static_cast<std::size_t>(t - 1));
  for (int k = 1; k < t; ++k) pool.emplace_back(work);
  work();
  for (std::thread& th : pool) th.join();
  if (error) std::rethrow_exception(error);
}

StudyResult RunStudy(const Case& c, const StudyPlan& plan, const StudyOptions& opt, Communicator& comm,
                     PoseSink* sink, const std::function<void(double)>& progress) {
  StudyResult result;
  result.plan = plan;
  const int rank = comm.rank(), size = comm.size();
  const long block = std::max(1L, opt.block);
  std::vector<PoseResult> buffer;
  std::vector<char> gathered;
  const std::size_t designs = plan.designs.size();
  for (std::size_t k = 0; k < designs; ++k) {
    const Design& design = plan.designs[k];
    const Case dc = ApplyDesign(c, plan, design);
    const PoseEvaluator ev(dc, design.model, opt.stiffness);
    const PoseSampler sampler(dc.workspace, dc.end_effector.pose, opt.samples, opt.seed, opt.sampling);
    const long n = sampler.size();
    result.samples = n;
    // Every rank must take part in the same gathers: decided by the options, not by the sink
    // (which only rank 0 has).
    const bool poses = opt.poses && design.nominal;
    if (poses && rank == 0 && sink) sink->BeginDesign(dc, design, static_cast<int>(k));
    DesignStats stats;
    for (long b = 0; b < n; b += block) {
      const long len = std::min(block, n - b);
      // This rank's contiguous share of the block.
      const long lo = b + len * rank / size, hi = b + len * (rank + 1) / size;
      buffer.resize(static_cast<std::size_t>(std::max(0L, hi - lo)));
      if (hi > lo) EvaluateSamples(ev, sampler, dc.workspace.region, lo, hi, opt.threads, buffer.data());
      for (const PoseResult& r : buffer) stats.Add(r);
      if (poses) {
        comm.Gather(buffer.data(), buffer.size() * sizeof(PoseResult), gathered);
        if (rank == 0 && sink) {
          CDPM_DEMAND(gathered.size() == static_cast<std::size_t>(len) * sizeof(PoseResult),
                      "gathered block size");
          sink->Write(reinterpret_cast<const PoseResult*>(gathered.data()), len);
        }
      }
      if (progress && rank == 0) {
        progress((static_cast<double>(k) + static_cast<double>(b + len) / static_cast<double>(n)) /
                 static_cast<double>(designs));
      }
    }
    if (poses && rank == 0 && sink) sink->EndDesign();
    comm.Gather(&stats, sizeof stats, gathered);
    if (rank == 0) {
      DesignStats total;
      for (int r = 0; r < size; ++r) {
        DesignStats part;
        std::memcpy(&part, gathered.data() + static_cast<std::size_t>(r) * sizeof part, sizeof part);
        total.Merge(part);
      }
      result.designs.push_back({design, total});
    }
  }
  return result;
}

}  // namespace cdpm

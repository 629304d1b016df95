// The model / workspace split of CableSystem: one immutable model evaluated from two threads
// at once, each with its own workspace, gives bit-identical results to a serial evaluation.
// With scratch space inside the model (as before the split) the two threads overwrite each
// other's node positions, tensions and tangent blocks mid-evaluation.
#include <random>
#include <string>
#include <thread>
#include <vector>

#include <catch2/catch.hpp>

#include "cdpm/dynamics/cable_system.hpp"
#include "cdpm/dynamics/length_schedule.hpp"
#include "cdpm/io/case_reader.hpp"

using namespace cdpm;

namespace {

std::string Data(const std::string& name) { return std::string(CDPM_DATA_DIR) + "/" + name; }

// Everything one evaluation point gives: the right-hand side, the Jacobian values, the end
// tensions, the slack count and the energy.
struct Eval {
  Eigen::VectorXd f, T_anchor, T_attach;
  std::vector<double> J;
  int slack = 0;
  double energy = 0.0;
  bool ok = false;
  bool operator==(const Eval& o) const {
    return ok == o.ok && slack == o.slack && energy == o.energy && f == o.f && T_anchor == o.T_anchor &&
           T_attach == o.T_attach && J == o.J;
  }
};

// Evaluates every point `rounds` times (long enough for two threads to overlap); with `ref`,
// counts the evaluations of every round that differ from it in any bit.
std::vector<Eval> EvaluateAll(const CableSystem& sys, const std::vector<Eigen::VectorXd>& ys,
                              const std::vector<double>& ts, int rounds,
                              const std::vector<Eval>* ref = nullptr, int* mismatches = nullptr) {
  CableSystem::Workspace ws = sys.MakeWorkspace();
  const auto nnz = static_cast<std::size_t>(sys.JacobianPattern().nonZeros());
  std::vector<Eval> out(ys.size());
  for (int r = 0; r < rounds; ++r) {
    for (std::size_t k = 0; k < ys.size(); ++k) {
      Eval& e = out[k];
      e.f.resize(sys.size());
      e.T_anchor.resize(sys.num_cables());
      e.T_attach.resize(sys.num_cables());
      e.J.assign(nnz, 0.0);
      e.ok = sys.EvalRhs(ts[k], ys[k], e.f, ws);
      e.ok = sys.EvalJacobian(ts[k], ys[k], e.J.data(), ws) && e.ok;
      sys.EndTensions(ts[k], ys[k], e.T_anchor, e.T_attach, ws);
      e.slack = sys.SlackElements(ts[k], ys[k], ws);
      e.energy = sys.Energy(ts[k], ys[k], ws);
      if (ref && !(e == (*ref)[k])) ++*mismatches;
    }
  }
  return out;
}

}  // namespace

TEST_CASE("one model, two threads, two workspaces: bit-identical to the serial evaluation", "[dynamics]") {
  const Case c = LoadCase(Data("fast50m.yaml"));
  for (const Scheme scheme : {Scheme::kDu2012, Scheme::kLumped}) {
    INFO(ToString(scheme));
    DynamicOptions o;
    o.scheme = scheme;
    const CableSystem sys(c, MakeLengthSchedule(c, InitialLengths(c, CableModel::kCatenary)), o);
    const EquilibriumResult eq = sys.SolveEquilibrium(0.0, Pose::FromVector(c.end_effector.pose));
    INFO(eq.message);
    REQUIRE(eq.ok());
    // Distinct states and times, moving nodes and body (every term of the RHS and Jacobian).
    std::mt19937 rng(7);
    std::normal_distribution<double> n01(0.0, 1.0);
    std::vector<Eigen::VectorXd> ys;
    std::vector<double> ts;
    for (int k = 0; k < 16; ++k) {
      Eigen::VectorXd y = eq.y;
      for (Eigen::Index i = 0; i < sys.body_offset(); ++i) y(i) += ((i / 3) % 2 ? 0.05 : 1e-4) * n01(rng);
      for (int i = 0; i < 3; ++i) y(sys.body_offset() + 3 + i) += 0.1 * n01(rng);
      ys.push_back(y);
      ts.push_back(0.37 * k);
    }
    const std::vector<Eval> serial = EvaluateAll(sys, ys, ts, 1);
    int ok = 0;
    for (const Eval& e : serial) ok += e.ok;
    CHECK(ok == static_cast<int>(serial.size()));
    // The second thread goes through the points in reverse: the two work on different states
    // at the same time.
    const std::vector<Eigen::VectorXd> ys_rev(ys.rbegin(), ys.rend());
    const std::vector<double> ts_rev(ts.rbegin(), ts.rend());
    const std::vector<Eval> serial_rev(serial.rbegin(), serial.rend());
    int bad_a = 0, bad_b = 0;
    std::thread ta([&] { EvaluateAll(sys, ys, ts, 40, &serial, &bad_a); });
    std::thread tb([&] { EvaluateAll(sys, ys_rev, ts_rev, 40, &serial_rev, &bad_b); });
    ta.join();
    tb.join();
    CHECK(bad_a == 0);
    CHECK(bad_b == 0);
  }
}

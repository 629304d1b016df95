// The classical fixed-step 4th-order Runge-Kutta method of Du et al. (step h = max_step).
#include <algorithm>
#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "cdpm/core/finite.hpp"
#include "stepper.hpp"

namespace cdpm::internal {

namespace {

// The fixed step h = max_step restarts at t0 and at every output time: each interval between
// outputs is covered by steps of exactly h, the last one shortened to land on the output time
// (a remainder within 1e-9 h of a whole step counts as a whole step, so that output times that
// are multiples of h give equal steps despite rounding).
class Rk4Stepper final : public Stepper {
 public:
  explicit Rk4Stepper(const Problem& p)
      : f_(p.f), t0_(p.t0), h_(p.opt.max_step), max_steps_(p.opt.max_steps), y_(p.y0) {
    const Eigen::Index n = p.y0.size();
    yt_.resize(n);
    k1_.resize(n);
    k2_.resize(n);
    k3_.resize(n);
    k4_.resize(n);
  }

  IntegrationOutcome Run(const std::vector<double>& times, const OutputFunction& out) override {
    IntegrationOutcome res;
    res.t_reached = t0_;
    t_ = t0_;
    for (const double tk : times) {
      if (tk > t_) {
        const double ta = t_;
        const double m = std::max(1.0, std::ceil((tk - ta) / h_ - 1e-9));
        for (double i = 1.0; i <= m; i += 1.0) {
          if (stats_.steps >= max_steps_) {
            return Failed(IntegrationReason::kTooManySteps, t_,
                          "RK4: too much work: max_steps = " + std::to_string(max_steps_) +
                              " steps taken before t = " + TimeStr(tk) + " s (reached t = " + TimeStr(t_) +
                              " s)",
                          stats_);
          }
          const double t_next = (i == m) ? tk : ta + i * h_;
          if (IntegrationOutcome failed; !TakeStep(t_next, &failed)) return failed;
          res.t_reached = t_;
        }
      }
      if (!out(t_, y_)) {
        res.reason = IntegrationReason::kStoppedByOutput;
        res.t_reached = t_;
        res.stats = stats_;
        return res;
      }
    }
    res.stats = stats_;
    return res;
  }

 private:
  // One step from t_ to t_next; false (and *failed set) when a stage or the result is bad.
  bool TakeStep(double t_next, IntegrationOutcome* failed) {
    const double hs = t_next - t_;
    bool ok = Stage(1, t_, y_, k1_, hs, failed);
    if (ok) {
      yt_ = y_ + (0.5 * hs) * k1_;
      ok = Stage(2, t_ + 0.5 * hs, yt_, k2_, hs, failed);
    }
    if (ok) {
      yt_ = y_ + (0.5 * hs) * k2_;
      ok = Stage(3, t_ + 0.5 * hs, yt_, k3_, hs, failed);
    }
    if (ok) {
      yt_ = y_ + hs * k3_;
      ok = Stage(4, t_next, yt_, k4_, hs, failed);
    }
    if (!ok) return false;
    yt_ = y_ + (hs / 6.0) * (k1_ + 2.0 * k2_ + 2.0 * k3_ + k4_);
    if (!AllFinite(yt_)) {
      *failed = Failed(IntegrationReason::kNonFinite, t_,
                       "RK4: non-finite state at t = " + TimeStr(t_next) +
                           " s (step from t = " + TimeStr(t_) + " s, h = " + StepStr(hs) + ")",
                       stats_);
      return false;
    }
    y_.swap(yt_);
    t_ = t_next;
    ++stats_.steps;
    stats_.last_step = hs;
    return true;
  }

  bool Stage(int index, double ts, const Eigen::VectorXd& ys, Eigen::VectorXd& ks, double hs,
             IntegrationOutcome* failed) {
    ++stats_.rhs_evals;
    const char* cause = nullptr;
    IntegrationReason reason = IntegrationReason::kOk;
    if (!f_(ts, ys, ks)) {
      cause = "the right-hand side rejected the state (returned false)";
      reason = IntegrationReason::kRhsFailure;
    } else if (!AllFinite(ks)) {
      cause = "non-finite derivative";
      reason = IntegrationReason::kNonFinite;
    }
    if (cause == nullptr) return true;
    *failed = Failed(reason, t_,
                     std::string("RK4: ") + cause + " at t = " + TimeStr(ts) + " s (stage " +
                         std::to_string(index) + " of the step from t = " + TimeStr(t_) +
                         " s, h = " + StepStr(hs) + ")",
                     stats_);
    return false;
  }

  const RhsFunction& f_;
  double t0_, h_;
  long max_steps_;
  double t_ = 0.0;
  Eigen::VectorXd y_, yt_, k1_, k2_, k3_, k4_;
  IntegratorStats stats_;
};

}  // namespace

std::unique_ptr<Stepper> MakeRk4Stepper(const Problem& p) { return std::make_unique<Rk4Stepper>(p); }

}  // namespace cdpm::internal

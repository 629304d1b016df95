// ARKODE ERKStep: adaptive explicit Runge-Kutta (Dormand-Prince 5(4)).
#include <arkode/arkode_erkstep.h>

#include <memory>

#include "sundials_stepper.hpp"

namespace cdpm::internal {

namespace {

class ArkodeErkStepper final : public SundialsStepper {
 public:
  explicit ArkodeErkStepper(const Problem& p) : SundialsStepper(p, "ARKODE ERKStep", false) {
    KeepLastGoodState();  // for the restarts after a rejected stage (Recover)
    mem_ = CheckPtr(ERKStepCreate(RhsCallback, p.t0, y(), ctx()), "ERKStepCreate");
    free_mem_ = ERKStepFree;
    Check(ERKStepSetUserData(mem_, this), "ERKStepSetUserData");
    Check(ERKStepSetErrHandlerFn(mem_, ErrorHandler, this), "ERKStepSetErrHandlerFn");
    // Dormand-Prince 5(4), 7 stages (FSAL): the table behind MATLAB's ode45 and SciPy's RK45.
    // At rtol ~ 1e-6 a fifth-order propagated solution takes markedly fewer steps than the
    // ARKODE default for order 4 (Zonneveld 5-3-4, whose 4th-order solution is advanced with a
    // 3rd-order error estimate), DP's coefficients minimise the error of the propagated
    // 5th-order solution (local extrapolation), and its stability region is among the largest
    // of the 4/5 pairs, which matters for the mildly stiff cable modes. Verner 6(5) would only
    // pay off at tighter tolerances.
    Check(ERKStepSetTableNum(mem_, ARKODE_DORMAND_PRINCE_7_4_5), "ERKStepSetTableNum");
    if (atol() != nullptr) {
      Check(ERKStepSVtolerances(mem_, p.opt.rtol, atol()), "ERKStepSVtolerances");
    } else {
      Check(ERKStepSStolerances(mem_, p.opt.rtol, p.opt.atol), "ERKStepSStolerances");
    }
    if (p.opt.max_step > 0.0) Check(ERKStepSetMaxStep(mem_, p.opt.max_step), "ERKStepSetMaxStep");
    if (p.opt.initial_step > 0.0) Check(ERKStepSetInitStep(mem_, p.opt.initial_step), "ERKStepSetInitStep");
    Check(ERKStepSetMinStep(mem_, hmin()), "ERKStepSetMinStep");
    Check(ERKStepSetStopTime(mem_, t_stop()), "ERKStepSetStopTime");
  }

 private:
  int Step(double* t_ret) override { return ERKStepEvolve(mem_, t_stop(), y(), t_ret, ARK_ONE_STEP); }
  void Interpolate(double t, N_Vector out) override {
    Check(ERKStepGetDky(mem_, t, 0, out), "ERKStepGetDky");
  }
  double CurrentStep() override {
    double h = 0.0;
    Check(ERKStepGetCurrentStep(mem_, &h), "ERKStepGetCurrentStep");
    return h;
  }
  IntegratorStats SolverStats() override {
    IntegratorStats s;
    Check(ERKStepGetNumSteps(mem_, &s.steps), "ERKStepGetNumSteps");
    Check(ERKStepGetNumRhsEvals(mem_, &s.rhs_evals), "ERKStepGetNumRhsEvals");
    Check(ERKStepGetNumErrTestFails(mem_, &s.error_test_fails), "ERKStepGetNumErrTestFails");
    Check(ERKStepGetLastStep(mem_, &s.last_step), "ERKStepGetLastStep");
    return s;
  }
  char* ReturnFlagName(int flag) override { return ERKStepGetReturnFlagName(flag); }

  // ERKStep, unlike CVODE and ARKStep, treats a recoverable RHS failure as unrecoverable. To
  // keep the contract (a rejected state makes adaptive methods retry with a smaller step) it is
  // restarted from the last good step with a step that ends before the failing stage time, at
  // most kMaxRetries times in a row (CVODE's limit for convergence failures).
  bool Recover(int, double t_good, double t_failed, int attempts) override {
    constexpr int kMaxRetries = 10;
    const double h_retry = 0.5 * (t_failed - t_good);
    if (attempts >= kMaxRetries || !(h_retry > hmin())) return false;
    Check(ERKStepReset(mem_, t_good, y_good()), "ERKStepReset");
    Check(ERKStepSetInitStep(mem_, h_retry), "ERKStepSetInitStep");
    Check(ERKStepSetStopTime(mem_, t_stop()), "ERKStepSetStopTime");
    return true;
  }
  const char* DescribeRhsGiveUp(int flag) const override {
    return IsRhsFailureFlag(flag)
               ? "it kept failing as the step was cut (ERKStep restarted from the last good step)"
               : SundialsStepper::DescribeRhsGiveUp(flag);
  }
};

}  // namespace

std::unique_ptr<Stepper> MakeArkodeErkStepper(const Problem& p) {
  return std::make_unique<ArkodeErkStepper>(p);
}

}  // namespace cdpm::internal

// CVODE BDF with Newton iterations and the sparse KLU Jacobian (analytic or coloured FD).
#include <cvode/cvode.h>
#include <cvode/cvode_ls.h>

#include <memory>

#include "sundials_stepper.hpp"

namespace cdpm::internal {

namespace {

class CvodeBdfStepper final : public SundialsStepper {
 public:
  explicit CvodeBdfStepper(const Problem& p) : SundialsStepper(p, "CVODE", true) {
    const IntegratorOptions& opt = p.opt;
    mem_ = CheckPtr(CVodeCreate(CV_BDF, ctx()), "CVodeCreate");
    free_mem_ = CVodeFree;
    Check(CVodeInit(mem_, RhsCallback, p.t0, y()), "CVodeInit");
    Check(CVodeSetUserData(mem_, this), "CVodeSetUserData");
    Check(CVodeSetErrHandlerFn(mem_, ErrorHandler, this), "CVodeSetErrHandlerFn");
    if (atol() != nullptr) {
      Check(CVodeSVtolerances(mem_, opt.rtol, atol()), "CVodeSVtolerances");
    } else {
      Check(CVodeSStolerances(mem_, opt.rtol, opt.atol), "CVodeSStolerances");
    }
    Check(CVodeSetLinearSolver(mem_, linear_solver(), matrix()), "CVodeSetLinearSolver");
    Check(CVodeSetJacFn(mem_, JacobianCallback), "CVodeSetJacFn");
    if (opt.max_step > 0.0) Check(CVodeSetMaxStep(mem_, opt.max_step), "CVodeSetMaxStep");
    if (opt.initial_step > 0.0) Check(CVodeSetInitStep(mem_, opt.initial_step), "CVodeSetInitStep");
    Check(CVodeSetMinStep(mem_, hmin()), "CVodeSetMinStep");
    if (opt.max_order > 0) Check(CVodeSetMaxOrd(mem_, opt.max_order), "CVodeSetMaxOrd");
    if (opt.jac_eval_frequency > 0) {
      Check(CVodeSetJacEvalFrequency(mem_, opt.jac_eval_frequency), "CVodeSetJacEvalFrequency");
    }
    if (opt.lsetup_frequency > 0)
      Check(CVodeSetLSetupFrequency(mem_, opt.lsetup_frequency), "CVodeSetLSetupFrequency");
    if (opt.dgmax_lsetup > 0.0) {
      Check(CVodeSetDeltaGammaMaxLSetup(mem_, opt.dgmax_lsetup), "CVodeSetDeltaGammaMaxLSetup");
    }
    Check(CVodeSetStopTime(mem_, t_stop()), "CVodeSetStopTime");
  }

 private:
  int Step(double* t_ret) override { return CVode(mem_, t_stop(), y(), t_ret, CV_ONE_STEP); }
  void Interpolate(double t, N_Vector out) override { Check(CVodeGetDky(mem_, t, 0, out), "CVodeGetDky"); }
  double CurrentStep() override {
    double h = 0.0;
    Check(CVodeGetCurrentStep(mem_, &h), "CVodeGetCurrentStep");
    return h;
  }
  IntegratorStats SolverStats() override {
    IntegratorStats s;
    Check(CVodeGetNumSteps(mem_, &s.steps), "CVodeGetNumSteps");
    Check(CVodeGetNumRhsEvals(mem_, &s.rhs_evals), "CVodeGetNumRhsEvals");
    Check(CVodeGetNumJacEvals(mem_, &s.jac_evals), "CVodeGetNumJacEvals");
    Check(CVodeGetNumErrTestFails(mem_, &s.error_test_fails), "CVodeGetNumErrTestFails");
    Check(CVodeGetNumNonlinSolvConvFails(mem_, &s.nonlinear_conv_fails), "CVodeGetNumNonlinSolvConvFails");
    Check(CVodeGetNumLinSolvSetups(mem_, &s.linear_setups), "CVodeGetNumLinSolvSetups");
    Check(CVodeGetNumNonlinSolvIters(mem_, &s.newton_iters), "CVodeGetNumNonlinSolvIters");
    Check(CVodeGetNumLinIters(mem_, &s.linear_iters), "CVodeGetNumLinIters");
    Check(CVodeGetLastOrder(mem_, &s.last_order), "CVodeGetLastOrder");
    Check(CVodeGetLastStep(mem_, &s.last_step), "CVodeGetLastStep");
    return s;
  }
  char* ReturnFlagName(int flag) override { return CVodeGetReturnFlagName(flag); }
};

}  // namespace

std::unique_ptr<Stepper> MakeCvodeBdfStepper(const Problem& p) {
  return std::make_unique<CvodeBdfStepper>(p);
}

}  // namespace cdpm::internal

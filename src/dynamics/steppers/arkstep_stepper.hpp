#pragma once
// What the ARKODE ARKStep methods share (the DIRK method now, an IMEX pair next): creation
// with an explicit and / or an implicit right-hand side, the tolerances, the sparse linear
// solver and the step limits, and the ARKStep calls of the driver. A method derives from it,
// picks its tables and calls ConfigureCommon().
#include <arkode/arkode_arkstep.h>

#include "sundials_stepper.hpp"

namespace cdpm::internal {

class ArkStepStepper : public SundialsStepper {
 protected:
  /// fe / fi: the explicit and implicit parts (either may be null, not both), e.g.
  /// SundialsStepper::RhsCallback. With an implicit part the KLU linear solver is set up.
  ArkStepStepper(const Problem& p, const char* solver_name, ARKRhsFn fe, ARKRhsFn fi)
      : SundialsStepper(p, solver_name, fi != nullptr) {
    mem_ = CheckPtr(ARKStepCreate(fe, fi, p.t0, y(), ctx()), "ARKStepCreate");
    free_mem_ = ARKStepFree;
    Check(ARKStepSetUserData(mem_, this), "ARKStepSetUserData");
    Check(ARKStepSetErrHandlerFn(mem_, ErrorHandler, this), "ARKStepSetErrHandlerFn");
  }

  /// Tolerances, the linear solver with the Jacobian callback (with an implicit part), the
  /// step limits and the stop time.
  void ConfigureCommon(const IntegratorOptions& opt, bool implicit_part) {
    if (atol() != nullptr) {
      Check(ARKStepSVtolerances(mem_, opt.rtol, atol()), "ARKStepSVtolerances");
    } else {
      Check(ARKStepSStolerances(mem_, opt.rtol, opt.atol), "ARKStepSStolerances");
    }
    if (implicit_part) {
      Check(ARKStepSetLinearSolver(mem_, linear_solver(), matrix()), "ARKStepSetLinearSolver");
      Check(ARKStepSetJacFn(mem_, JacobianCallback), "ARKStepSetJacFn");
      // The Newton iteration of the stages (the typed damped-oscillator test in
      // tests/dynamics/integrator_test.cpp checks it). With ARKODE's defaults (a Newton matrix kept until
      // gamma = h a_ii changes by 20 %, the trivial predictor, 3 iterations) a stale matrix
      // converges slowly and the convergence test accepts unconverged stages: on a damped
      // oscillator the global error was 9e-6 at rtol 1e-10 (CVODE: 2e-9), and on FAST 50 m one
      // step in three failed to converge. A new matrix when gamma changes by 1 %, the
      // maximum-order predictor and up to 6 iterations: 7e-12 on the oscillator, and no
      // convergence failure on FAST 50 m.
      Check(ARKStepSetDeltaGammaMax(mem_, 0.01), "ARKStepSetDeltaGammaMax");
      Check(ARKStepSetPredictorMethod(mem_, 1), "ARKStepSetPredictorMethod");
      Check(ARKStepSetMaxNonlinIters(mem_, 6), "ARKStepSetMaxNonlinIters");
    }
    if (opt.max_step > 0.0) Check(ARKStepSetMaxStep(mem_, opt.max_step), "ARKStepSetMaxStep");
    if (opt.initial_step > 0.0) Check(ARKStepSetInitStep(mem_, opt.initial_step), "ARKStepSetInitStep");
    Check(ARKStepSetMinStep(mem_, hmin()), "ARKStepSetMinStep");
    Check(ARKStepSetStopTime(mem_, t_stop()), "ARKStepSetStopTime");
  }

  int Step(double* t_ret) override { return ARKStepEvolve(mem_, t_stop(), y(), t_ret, ARK_ONE_STEP); }
  void Interpolate(double t, N_Vector out) override {
    Check(ARKStepGetDky(mem_, t, 0, out), "ARKStepGetDky");
  }
  double CurrentStep() override {
    double h = 0.0;
    Check(ARKStepGetCurrentStep(mem_, &h), "ARKStepGetCurrentStep");
    return h;
  }
  IntegratorStats SolverStats() override {
    IntegratorStats s;
    long nfe = 0, nfi = 0;
    Check(ARKStepGetNumSteps(mem_, &s.steps), "ARKStepGetNumSteps");
    Check(ARKStepGetNumRhsEvals(mem_, &nfe, &nfi), "ARKStepGetNumRhsEvals");
    s.rhs_evals = nfe + nfi;
    Check(ARKStepGetNumErrTestFails(mem_, &s.error_test_fails), "ARKStepGetNumErrTestFails");
    if (matrix() != nullptr) {
      Check(ARKStepGetNumJacEvals(mem_, &s.jac_evals), "ARKStepGetNumJacEvals");
      Check(ARKStepGetNumNonlinSolvConvFails(mem_, &s.nonlinear_conv_fails),
            "ARKStepGetNumNonlinSolvConvFails");
      Check(ARKStepGetNumLinSolvSetups(mem_, &s.linear_setups), "ARKStepGetNumLinSolvSetups");
      Check(ARKStepGetNumNonlinSolvIters(mem_, &s.newton_iters), "ARKStepGetNumNonlinSolvIters");
    }
    Check(ARKStepGetLastStep(mem_, &s.last_step), "ARKStepGetLastStep");
    return s;
  }
  char* ReturnFlagName(int flag) override { return ARKStepGetReturnFlagName(flag); }
};

}  // namespace cdpm::internal

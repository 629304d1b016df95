#pragma once
// What the SUNDIALS methods share: the context, the state vectors (with Eigen kernels for the
// hot vector operations), the sparse KLU linear solver and the coloured finite-difference or
// analytic Jacobian of the implicit methods, the C callbacks (no exception crosses into C), one
// helper that checks every SUNDIALS return code and records the call, and the driver loop
// (one-step mode, dense output at the requested times, failure -> IntegrationReason).
// A method derives from it, creates its solver memory in its constructor, frees it in its
// destructor and implements the few calls that differ between ERKStep, ARKStep and CVODE.
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sundials/sundials_linearsolver.h>
#include <sundials/sundials_matrix.h>

#include <exception>
#include <memory>
#include <string>
#include <vector>

#include "../sparse_fd_jacobian.hpp"
#include "stepper.hpp"

namespace cdpm::internal {

class SundialsStepper : public Stepper {
 public:
  ~SundialsStepper() override;
  SundialsStepper(const SundialsStepper&) = delete;
  SundialsStepper& operator=(const SundialsStepper&) = delete;

  IntegrationOutcome Run(const std::vector<double>& times, const OutputFunction& out) final;
  std::exception_ptr TakeError() final { return std::move(error_); }

  // The C callbacks' targets (user_data is the stepper); they never throw.
  int EvalRhs(const RhsFunction& g, double t, N_Vector y, N_Vector ydot) noexcept;
  int EvalJacobian(double t, N_Vector y, N_Vector fy, SUNMatrix J) noexcept;
  void RecordSundialsMessage(int code, const char* module, const char* function, const char* msg) noexcept;

  // The callbacks to register with the solvers (signatures of ARKRhsFn / CVRhsFn, ARKLsJacFn /
  // CVLsJacFn and ARKErrHandlerFn / CVErrHandlerFn): f, the Jacobian, the error messages.
  static int RhsCallback(double t, N_Vector y, N_Vector ydot, void* user_data);
  static int JacobianCallback(double t, N_Vector y, N_Vector fy, SUNMatrix J, void* user_data, N_Vector,
                              N_Vector, N_Vector);
  static void ErrorHandler(int code, const char* module, const char* function, char* msg, void* user_data);

 protected:
  /// Creates the context and the vectors; with `linear_solver` also the CSC matrix over the
  /// pattern, KLU and the Jacobian (analytic or coloured FD). `solver_name` starts messages.
  SundialsStepper(const Problem& p, const char* solver_name, bool linear_solver);

  /// The one helper every SUNDIALS call goes through: records the call and turns a negative
  /// return code into a SetupError naming the call, the code and SUNDIALS' own message.
  void Check(int flag, const char* call);
  template <class P>
  P CheckPtr(P p, const char* call) {
    last_call_ = call;
    if (p == nullptr)
      throw SetupError(std::string(solver_name_) + ": SUNDIALS call " + call + " returned null");
    return p;
  }

  // ---- what differs between the methods
  /// One internal step towards t_stop (ARK_ONE_STEP / CV_ONE_STEP): the solver's return flag.
  virtual int Step(double* t_ret) = 0;
  /// The dense-output interpolant at t (within the last step) into `out`, through Check().
  virtual void Interpolate(double t, N_Vector out) = 0;
  virtual double CurrentStep() = 0;
  /// The solver's counters (through Check()); the FD Jacobian's evaluations are added by the base.
  virtual IntegratorStats SolverStats() = 0;
  /// The solver's name for a return flag, malloc'ed by SUNDIALS (freed by the caller) or null.
  virtual char* ReturnFlagName(int flag) = 0;
  /// A step that failed because the right-hand side rejected a stage at t_failed, which the
  /// method can recover from by itself (ERKStep): true to try again. `attempts` counts the
  /// recoveries since the last accepted step. The default recovers nothing.
  virtual bool Recover(int /*flag*/, double /*t_good*/, double /*t_failed*/, int /*attempts*/) {
    return false;
  }
  /// The phrase for "the right-hand side kept failing" in a failure message.
  virtual const char* DescribeRhsGiveUp(int flag) const;
  /// One of the (shared CVODE / ARKODE) flags for a failing right-hand side.
  static bool IsRhsFailureFlag(int flag);

  // ---- for the methods' constructors
  SUNContext ctx() const { return ctx_; }
  N_Vector y() const { return y_; }
  N_Vector y_good() const { return y_good_; }
  N_Vector atol() const { return atol_nv_; }  ///< null: scalar atol
  SUNMatrix matrix() const { return A_; }
  SUNLinearSolver linear_solver() const { return LS_; }
  double t0() const { return t0_; }
  double t_stop() const { return t_stop_; }
  double hmin() const { return hmin_; }
  /// Keeps a copy of the state after every accepted step (for methods that restart from it).
  void KeepLastGoodState();
  /// The function the finite-difference Jacobian differentiates (default: the problem's f); a
  /// method with a split right-hand side (IMEX) passes its implicit part. `g` must outlive the stepper.
  void DifferentiateForJacobian(const RhsFunction& g) { jac_rhs_ = &g; }

  /// The method's solver memory and its free function (ERKStepFree, CVodeFree, ...): freed
  /// first by the destructor, also when the method's constructor throws.
  void* mem_ = nullptr;
  void (*free_mem_)(void**) = nullptr;

 private:
  enum class RhsFailure { kNone, kRejected, kNonFiniteState, kNonFiniteDerivative };
  static const char* Describe(RhsFailure r);
  void RecordRhsFailure(double t, RhsFailure cause) noexcept {
    last_rhs_failure_ = cause;
    last_rhs_failure_t_ = t;
  }
  IntegrationOutcome Drive(const std::vector<double>& times, const OutputFunction& out);
  IntegratorStats Stats();
  std::string FlagName(int flag);
  IntegrationOutcome Failure(int flag, double t_good);
  void FreeAll() noexcept;

  const char* solver_name_;
  const RhsFunction& f_;
  Eigen::Index n_;
  double t0_, t_stop_, hmin_;
  long max_steps_;
  // SUNDIALS objects, freed in reverse order by the destructor (after the method's memory).
  SUNContext ctx_ = nullptr;
  N_Vector y_ = nullptr, y_good_ = nullptr, y_out_nv_ = nullptr, atol_nv_ = nullptr;
  SUNMatrix A_ = nullptr;
  SUNLinearSolver LS_ = nullptr;
  // Sparse FD Jacobian (implicit methods only).
  std::unique_ptr<SparseFdJacobian> jac_;
  JacobianFunction jac_fn_;     // analytic Jacobian (empty: jac_ by finite differences)
  const RhsFunction* jac_rhs_;  // what jac_ differentiates
  long fd_rhs_evals_ = 0;
  // The output vector handed to the output callback; y_out_nv_ wraps its storage.
  Eigen::VectorXd y_out_;
  double t_good_ = 0.0;
  // Callback state.
  std::exception_ptr error_;
  RhsFailure last_rhs_failure_ = RhsFailure::kNone;
  double last_rhs_failure_t_ = 0.0;
  std::string sundials_message_;
  const char* last_call_ = "";
};

}  // namespace cdpm::internal

#pragma once
/// @file
/// Time integration of y' = f(t, y) for the coupled cable-plus-body system, behind a small
/// interface that keeps SUNDIALS out of public headers. The methods are listed by Integrators()
/// (name, description, explicit or implicit, what they need); each is one stepper class in
/// src/dynamics/steppers/.
///  - kArkodeErk: ARKODE ERKStep, adaptive explicit Runge-Kutta (Dormand-Prince 5(4))
///  - kCvodeBdf:  CVODE BDF with Newton iterations and a sparse (KLU) Jacobian: the caller's
///                analytic one (IntegratorOptions::jacobian) or finite differences with column
///                colouring over the structure's sparsity pattern (never dense)
///  - kArkodeDirk: ARKODE ARKStep, adaptive diagonally implicit RK with the same sparse Jacobian
///  - kArkodeImex: ARKODE ARKStep, the additive IMEX pair ARK4(3)6L (Kennedy & Carpenter): the
///                stiff part (IntegratorOptions::implicit_part) by its L-stable ESDIRK table with
///                Newton and the same sparse KLU Jacobian, the rest (explicit_part) by its ERK table
///  - kRk4:       the classical fixed-step 4th-order Runge-Kutta of Du et al. (step = max_step)

#include <functional>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/SparseCore>

namespace cdpm {

enum class IntegratorKind { kArkodeErk, kCvodeBdf, kArkodeDirk, kArkodeImex, kRk4 };

/// One integration method as the case reader, the command-line usage texts, the docs and the
/// typed tests see it.
struct IntegratorInfo {
  IntegratorKind kind;
  const char* name;         ///< the `simulation.integrator` / `--integrator` value
  const char* description;  ///< one line, for usage texts and docs
  bool implicit;            ///< solves a nonlinear system per step (Newton with a sparse KLU solve)
  bool needs_pattern;       ///< Integrate() needs the Jacobian's sparsity pattern
  bool adaptive;            ///< error-controlled steps (rtol, atol); false: fixed h = max_step
};

/// Every method, in a fixed order (the order usage texts list them in).
std::span<const IntegratorInfo> Integrators();
/// The entry of `k`; aborts on a value outside the enum.
const IntegratorInfo& InfoOf(IntegratorKind k);
/// The names of Integrators() joined with `separator`, e.g. "arkode_erk, cvode_bdf, ...".
std::string IntegratorNames(const std::string& separator = ", ");
const char* ToString(IntegratorKind k);
std::optional<IntegratorKind> IntegratorKindFromString(const std::string& s);

/// The right-hand side. Returns false when the state is not admissible (e.g. non-finite or a
/// cable model failure): adaptive methods then retry with a smaller step; a persistent failure
/// ends the run with kRhsFailure (kNonFinite for a non-finite derivative). Exceptions thrown
/// inside are caught, end the run and are rethrown from Integrate() after the solver has been
/// cleaned up.
using RhsFunction = std::function<bool(double t, const Eigen::Ref<const Eigen::VectorXd>& y,
                                       Eigen::Ref<Eigen::VectorXd> ydot)>;

/// An analytic Jacobian for the implicit methods: writes df/dy at (t, y) as the values of the
/// sparsity pattern passed to Integrate(), in its compressed-column order (the pattern must then
/// contain the diagonal). Returns false for an inadmissible state (the step is retried smaller).
using JacobianFunction =
    std::function<bool(double t, const Eigen::Ref<const Eigen::VectorXd>& y, double* values)>;

struct IntegratorOptions {
  IntegratorKind kind = IntegratorKind::kArkodeErk;
  double rtol = 1e-6;
  double atol = 1e-9;           ///< scalar absolute tolerance (used when atol_vector is empty)
  Eigen::VectorXd atol_vector;  ///< optional per-component absolute tolerance
  double max_step = 0.0;        ///< s; 0 = no limit (kRk4: the fixed step, required > 0)
  double initial_step = 0.0;    ///< s; 0 = solver's choice
  long max_steps = 10'000'000;  ///< total internal steps allowed over the run
  /// kCvodeBdf: highest BDF order (0 = CVODE's 5). Orders 3-5 are not A-stable: on lightly
  /// damped oscillators (cable modes) they force steps near 1 / omega_max; order 2 is A-stable.
  int max_order = 0;
  /// kCvodeBdf / kArkodeDirk / kArkodeImex: analytic Jacobian (kArkodeImex: of the implicit
  /// part; an approximation only slows the Newton iteration); empty = coloured finite differences.
  JacobianFunction jacobian;
  /// kArkodeImex: the additive split f = explicit_part + implicit_part (set both, or neither:
  /// then all of f is implicit). The other methods integrate f and ignore these.
  RhsFunction explicit_part, implicit_part;
  /// kCvodeBdf: steps between Jacobian evaluations (0 = CVODE's 51; CVodeSetJacEvalFrequency)
  /// and between linear-solver setups (0 = CVODE's 20; CVodeSetLSetupFrequency).
  long jac_eval_frequency = 0;
  long lsetup_frequency = 0;
  /// kCvodeBdf: relative change of gamma = h * beta_0 that forces a linear-solver setup
  /// (0 = CVODE's 0.3; CVodeSetDeltaGammaMaxLSetup).
  double dgmax_lsetup = 0.0;
  /// KLU fill-reducing ordering: -1 = SUNDIALS' default (COLAMD), 0 = AMD, 1 = COLAMD, 2 = natural.
  int klu_ordering = -1;
};

struct IntegratorStats {
  long steps = 0;
  long rhs_evals = 0;
  long jac_evals = 0;  ///< Jacobian assemblies (implicit methods)
  long error_test_fails = 0;
  long nonlinear_conv_fails = 0;
  long linear_setups = 0;
  long newton_iters = 0;  ///< nonlinear (Newton) iterations (implicit methods)
  long linear_iters = 0;
  int last_order = 0;  ///< method order of the last step (CVODE)
  double last_step = 0.0;
};

/// Why a run ended. kOk and kStoppedByOutput are successes; every other value is a failure,
/// with the details (time, step, solver flag) in IntegrationOutcome::message.
enum class IntegrationReason {
  kOk,                   ///< every output time reached
  kStoppedByOutput,      ///< the output callback returned false
  kInvalidInput,         ///< the arguments or options were rejected before any step
  kSetupFailure,         ///< a SUNDIALS set-up call failed (the message names the call)
  kTooManySteps,         ///< IntegratorOptions::max_steps reached
  kTooMuchAccuracy,      ///< the tolerances cannot be met in double precision
  kErrorTestFailures,    ///< the local error test failed repeatedly on one step
  kConvergenceFailures,  ///< the Newton iteration failed to converge repeatedly on one step
  kStepTooSmall,         ///< error-test or convergence failures with the step at its minimum
  kLinearSolverFailure,  ///< the Jacobian / KLU set-up or the linear solve failed
  kRhsFailure,           ///< the right-hand side (or Jacobian) kept returning false
  kNonFinite,            ///< a non-finite state or derivative that smaller steps did not cure
  kSolverFailure,        ///< any other solver error (the message has the SUNDIALS flag)
  kInitialStateFailure,  ///< no integration: the initial state (t = 0 equilibrium) was not found
};
const char* ToString(IntegrationReason r);

struct IntegrationOutcome {
  IntegrationReason reason = IntegrationReason::kOk;
  double t_reached = 0.0;  ///< the last time the solution is valid at
  std::string message;     ///< empty when ok; else the cause, with the time
  IntegratorStats stats;
  bool ok() const {
    return reason == IntegrationReason::kOk || reason == IntegrationReason::kStoppedByOutput;
  }
};

/// Called at each requested output time with the solution there; return false to stop.
using OutputFunction = std::function<bool(double t, const Eigen::VectorXd& y)>;

/// Integrates from t0 with y0 and reports y at each time in `output_times` (increasing, > t0
/// or == t0 for the first sample). `pattern` is the Jacobian's sparsity (structural nonzeros
/// of df/dy, n x n); needed by the methods whose IntegratorInfo::needs_pattern, ignored by the
/// others. Every failure (error-test or convergence failures, NaN, step-size collapse, too many
/// steps, invalid options, a failed SUNDIALS set-up) is reported in the outcome with its reason,
/// the time and the cause: nothing after t_reached is output.
IntegrationOutcome Integrate(const RhsFunction& f, double t0, const Eigen::VectorXd& y0,
                             const std::vector<double>& output_times, const OutputFunction& out,
                             const IntegratorOptions& opt,
                             const Eigen::SparseMatrix<double>* pattern = nullptr);

}  // namespace cdpm

#include "sundials_stepper.hpp"

#include <arkode/arkode.h>
#include <cvode/cvode.h>
#include <sunlinsol/sunlinsol_klu.h>
#include <sunmatrix/sunmatrix_sparse.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <utility>

#include "cdpm/core/finite.hpp"

namespace cdpm::internal {

namespace {

static_assert(sizeof(sunindextype) == sizeof(std::int64_t),
              "SparseFdJacobian stores 64-bit CSC indices, copied straight into SUNSparseMatrix");

// CVODE and ARKODE share the values of the step-failure flags (CV_ and ARK_ prefixes): the
// driver classifies both with the CV_ names.
static_assert(CV_TOO_MUCH_WORK == ARK_TOO_MUCH_WORK && CV_TOO_MUCH_ACC == ARK_TOO_MUCH_ACC &&
              CV_ERR_FAILURE == ARK_ERR_FAILURE && CV_CONV_FAILURE == ARK_CONV_FAILURE &&
              CV_LSETUP_FAIL == ARK_LSETUP_FAIL && CV_LSOLVE_FAIL == ARK_LSOLVE_FAIL &&
              CV_RHSFUNC_FAIL == ARK_RHSFUNC_FAIL && CV_FIRST_RHSFUNC_ERR == ARK_FIRST_RHSFUNC_ERR &&
              CV_REPTD_RHSFUNC_ERR == ARK_REPTD_RHSFUNC_ERR &&
              CV_UNREC_RHSFUNC_ERR == ARK_UNREC_RHSFUNC_ERR && CV_WARNING == ARK_WARNING);

const char* DescribeFlag(int flag) {
  switch (flag) {
    case CV_TOO_MUCH_WORK:
      return "too much work (internal step limit)";
    case CV_TOO_MUCH_ACC:
      return "the requested accuracy cannot be reached in double precision";
    case CV_ERR_FAILURE:
      return "the error test failed repeatedly or with |h| = hmin";
    case CV_CONV_FAILURE:
      return "the Newton convergence test failed repeatedly or with |h| = hmin";
    case CV_LSETUP_FAIL:
      return "the linear solver set-up (Jacobian or KLU factorisation) failed";
    case CV_LSOLVE_FAIL:
      return "the linear solve failed";
    case CV_RHSFUNC_FAIL:
      return "the right-hand side failed unrecoverably";
    case CV_FIRST_RHSFUNC_ERR:
      return "the right-hand side failed at the first call";
    case CV_REPTD_RHSFUNC_ERR:
      return "the right-hand side failed repeatedly";
    case CV_UNREC_RHSFUNC_ERR:
      return "the right-hand side failed and the solver could not recover";
    default:
      return nullptr;
  }
}

bool IsRhsFlag(int flag) {
  return flag == CV_RHSFUNC_FAIL || flag == CV_FIRST_RHSFUNC_ERR || flag == CV_REPTD_RHSFUNC_ERR ||
         flag == CV_UNREC_RHSFUNC_ERR;
}

// The reason for a failed step whose cause was not the right-hand side.
IntegrationReason ReasonOfFlag(int flag, bool step_at_minimum) {
  switch (flag) {
    case CV_TOO_MUCH_WORK:
      return IntegrationReason::kTooManySteps;
    case CV_TOO_MUCH_ACC:
      return IntegrationReason::kTooMuchAccuracy;
    case CV_ERR_FAILURE:
      return step_at_minimum ? IntegrationReason::kStepTooSmall : IntegrationReason::kErrorTestFailures;
    case CV_CONV_FAILURE:
      return step_at_minimum ? IntegrationReason::kStepTooSmall : IntegrationReason::kConvergenceFailures;
    case CV_LSETUP_FAIL:
    case CV_LSOLVE_FAIL:
      return IntegrationReason::kLinearSolverFailure;
    default:
      return IsRhsFlag(flag) ? IntegrationReason::kRhsFailure : IntegrationReason::kSolverFailure;
  }
}

// Vector kernels for the serial N_Vector: the distribution's SUNDIALS build's N_VLinearSum is
// slow (measured: docs/benchmarks.md, "Code history"),
// so the hot operations are replaced by Eigen's vectorised loops. Every vector the solvers
// use is a clone of y_ and inherits these ops; all are contiguous serial arrays.
using VecMap = Eigen::Map<Eigen::VectorXd>;
VecMap Vec(N_Vector v) {
  return VecMap(N_VGetArrayPointer(v), static_cast<Eigen::Index>(N_VGetLength_Serial(v)));
}

void FastLinearSum(sunrealtype a, N_Vector x, sunrealtype b, N_Vector y, N_Vector z) {
  VecMap zz = Vec(z);
  zz = a * Vec(x) + b * Vec(y);  // element-wise: aliasing of z with x or y is safe
}
void FastScale(sunrealtype c, N_Vector x, N_Vector z) {
  VecMap zz = Vec(z);
  zz = c * Vec(x);
}
sunrealtype FastWrmsNorm(N_Vector x, N_Vector w) {
  const VecMap xx = Vec(x);
  return std::sqrt(xx.cwiseProduct(Vec(w)).squaredNorm() / static_cast<double>(xx.size()));
}
int FastLinearCombination(int nv, sunrealtype* c, N_Vector* X, N_Vector z) {
  VecMap zz = Vec(z);
  int k0 = 1;
  if (X[0] == z) {
    if (c[0] != 1.0) zz *= c[0];
  } else {
    // z may be one of the other X[i]: then accumulate it first, in place.
    int alias = -1;
    for (int i = 1; i < nv; ++i) alias = (X[i] == z) ? i : alias;
    if (alias < 0) {
      zz = c[0] * Vec(X[0]);
    } else {
      zz = c[alias] * zz + c[0] * Vec(X[0]);
      for (int i = 1; i < nv; ++i) {
        if (i != alias) zz += c[i] * Vec(X[i]);
      }
      return 0;
    }
  }
  // Two vectors per pass: half the passes over z.
  int i = k0;
  for (; i + 1 < nv; i += 2) zz += c[i] * Vec(X[i]) + c[i + 1] * Vec(X[i + 1]);
  if (i < nv) zz += c[i] * Vec(X[i]);
  return 0;
}
void UseFastOps(N_Vector v) {
  v->ops->nvlinearsum = FastLinearSum;
  v->ops->nvscale = FastScale;
  v->ops->nvwrmsnorm = FastWrmsNorm;
  v->ops->nvlinearcombination = FastLinearCombination;
}

}  // namespace

// ---------------------------------------------------------------- C callbacks

int SundialsStepper::RhsCallback(double t, N_Vector y, N_Vector ydot, void* user_data) {
  auto* self = static_cast<SundialsStepper*>(user_data);
  return self->EvalRhs(self->f_, t, y, ydot);
}
int SundialsStepper::JacobianCallback(double t, N_Vector y, N_Vector fy, SUNMatrix J, void* user_data,
                                      N_Vector, N_Vector, N_Vector) {
  return static_cast<SundialsStepper*>(user_data)->EvalJacobian(t, y, fy, J);
}
void SundialsStepper::ErrorHandler(int code, const char* module, const char* function, char* msg,
                                   void* user_data) {
  static_cast<SundialsStepper*>(user_data)->RecordSundialsMessage(code, module, function, msg);
}

// ---------------------------------------------------------------- set-up

SundialsStepper::SundialsStepper(const Problem& p, const char* solver_name, bool linear_solver)
    : solver_name_(solver_name),
      f_(p.f),
      n_(p.y0.size()),
      t0_(p.t0),
      t_stop_(p.t_end),
      max_steps_(p.opt.max_steps),
      jac_rhs_(&p.f),
      y_out_(p.y0.size()),
      t_good_(p.t0) {
  // Step-size collapse: a step below 1e-14 of the run's time scale cannot make progress in
  // double precision (it is ~50 ulps of t) and means the solution cannot be continued; the
  // solvers then report an error- or convergence-test failure instead of creeping on.
  const double t_scale = std::max({std::abs(t0_), std::abs(t_stop_), t_stop_ - t0_});
  hmin_ = 1e-14 * t_scale;
  if (p.opt.initial_step > 0.0) hmin_ = std::min(hmin_, 0.5 * p.opt.initial_step);

  try {
    Check(SUNContext_Create(nullptr, &ctx_), "SUNContext_Create");
    const auto n = static_cast<sunindextype>(n_);
    y_ = CheckPtr(N_VNew_Serial(n, ctx_), "N_VNew_Serial");
    UseFastOps(y_);
    Eigen::Map<Eigen::VectorXd>(N_VGetArrayPointer(y_), n_) = p.y0;
    y_out_nv_ = CheckPtr(N_VMake_Serial(n, y_out_.data(), ctx_), "N_VMake_Serial");
    if (p.opt.atol_vector.size() > 0) {
      atol_nv_ = CheckPtr(N_VNew_Serial(n, ctx_), "N_VNew_Serial");
      Eigen::Map<Eigen::VectorXd>(N_VGetArrayPointer(atol_nv_), n_) = p.opt.atol_vector;
    }
    if (linear_solver) {
      jac_ = std::make_unique<SparseFdJacobian>(*p.pattern);
      A_ = CheckPtr(SUNSparseMatrix(n, n, jac_->nnz(), CSC_MAT, ctx_), "SUNSparseMatrix");
      std::copy(jac_->col_ptr().begin(), jac_->col_ptr().end(), SUNSparseMatrix_IndexPointers(A_));
      std::copy(jac_->row_idx().begin(), jac_->row_idx().end(), SUNSparseMatrix_IndexValues(A_));
      std::fill_n(SUNSparseMatrix_Data(A_), jac_->nnz(), 0.0);
      LS_ = CheckPtr(SUNLinSol_KLU(y_, A_, ctx_), "SUNLinSol_KLU");
      if (p.opt.klu_ordering >= 0) {
        Check(SUNLinSol_KLUSetOrdering(LS_, p.opt.klu_ordering), "SUNLinSol_KLUSetOrdering");
      }
      jac_fn_ = p.opt.jacobian;
    }
  } catch (...) {
    FreeAll();  // a throwing constructor runs no destructor: free what exists
    throw;
  }
}

SundialsStepper::~SundialsStepper() { FreeAll(); }

void SundialsStepper::FreeAll() noexcept {
  // The solver memory first: it references the vectors and the linear solver.
  if (mem_ != nullptr && free_mem_ != nullptr) free_mem_(&mem_);
  mem_ = nullptr;
  if (LS_ != nullptr) SUNLinSolFree(LS_);
  if (A_ != nullptr) SUNMatDestroy(A_);
  if (atol_nv_ != nullptr) N_VDestroy(atol_nv_);
  if (y_out_nv_ != nullptr) N_VDestroy(y_out_nv_);  // does not own y_out_'s storage
  if (y_good_ != nullptr) N_VDestroy(y_good_);
  if (y_ != nullptr) N_VDestroy(y_);
  if (ctx_ != nullptr) SUNContext_Free(&ctx_);
  LS_ = nullptr;
  A_ = nullptr;
  atol_nv_ = y_out_nv_ = y_good_ = y_ = nullptr;
  ctx_ = nullptr;
}

void SundialsStepper::KeepLastGoodState() {
  y_good_ = CheckPtr(N_VClone(y_), "N_VClone");
  N_VScale(1.0, y_, y_good_);
}

void SundialsStepper::Check(int flag, const char* call) {
  last_call_ = call;
  if (flag < 0) {
    throw SetupError(std::string(solver_name_) + ": SUNDIALS call " + call + " returned " +
                     std::to_string(flag) + (sundials_message_.empty() ? "" : ": " + sundials_message_));
  }
}

// ---------------------------------------------------------------- callbacks

const char* SundialsStepper::Describe(RhsFailure r) {
  switch (r) {
    case RhsFailure::kNone:
      return "";
    case RhsFailure::kRejected:
      return "the right-hand side rejected the state (returned false)";
    case RhsFailure::kNonFiniteState:
      return "non-finite state";
    case RhsFailure::kNonFiniteDerivative:
      return "non-finite derivative";
  }
  return "";
}

int SundialsStepper::EvalRhs(const RhsFunction& g, double t, N_Vector y, N_Vector ydot) noexcept {
  try {
    // Maps onto SUNDIALS' storage: no copy, no allocation.
    const Eigen::Map<const Eigen::VectorXd> y_map(N_VGetArrayPointer(y), n_);
    Eigen::Map<Eigen::VectorXd> ydot_map(N_VGetArrayPointer(ydot), n_);
    if (!AllFinite(y_map)) {
      RecordRhsFailure(t, RhsFailure::kNonFiniteState);
      return 1;  // recoverable: the solver retries with a smaller step
    }
    if (!g(t, y_map, ydot_map)) {
      RecordRhsFailure(t, RhsFailure::kRejected);
      return 1;
    }
    if (!AllFinite(ydot_map)) {
      RecordRhsFailure(t, RhsFailure::kNonFiniteDerivative);
      return 1;
    }
    return 0;
  } catch (...) {
    error_ = std::current_exception();  // never let an exception cross into C
    return -1;                          // unrecoverable: the solver returns at once
  }
}

int SundialsStepper::EvalJacobian(double t, N_Vector y, N_Vector fy, SUNMatrix J) noexcept {
  try {
    // The linear solver interface zeroes the whole CSC matrix, structure included, before
    // asking for the Jacobian: restore the structure in place, then fill the values.
    if (SUNSparseMatrix_NNZ(J) < jac_->nnz()) return -1;  // cannot happen: same pattern throughout
    std::copy(jac_->col_ptr().begin(), jac_->col_ptr().end(), SUNSparseMatrix_IndexPointers(J));
    std::copy(jac_->row_idx().begin(), jac_->row_idx().end(), SUNSparseMatrix_IndexValues(J));
    const Eigen::Map<const Eigen::VectorXd> y_map(N_VGetArrayPointer(y), n_);
    if (jac_fn_) {
      if (!jac_fn_(t, y_map, SUNSparseMatrix_Data(J))) {
        RecordRhsFailure(t, RhsFailure::kRejected);
        return 1;  // recoverable
      }
      return 0;
    }
    const Eigen::Map<const Eigen::VectorXd> fy_map(N_VGetArrayPointer(fy), n_);
    auto eval = [&](const Eigen::Ref<const Eigen::VectorXd>& yp, Eigen::Ref<Eigen::VectorXd> fp) {
      ++fd_rhs_evals_;
      if (!(*jac_rhs_)(t, yp, fp)) {
        RecordRhsFailure(t, RhsFailure::kRejected);
        return false;
      }
      if (!AllFinite(fp)) {
        RecordRhsFailure(t, RhsFailure::kNonFiniteDerivative);
        return false;
      }
      return true;
    };
    const bool ok = jac_->Fill(y_map, fy_map, eval, SUNSparseMatrix_Data(J));
    return ok ? 0 : 1;  // recoverable: the solver retries with a smaller step
  } catch (...) {
    error_ = std::current_exception();
    return -1;
  }
}

void SundialsStepper::RecordSundialsMessage(int code, const char* module, const char* function,
                                            const char* msg) noexcept {
  if (code < 0 || code == CV_WARNING) {  // keep errors; warnings are not printed either
    try {
      sundials_message_ = std::string(module) + "::" + function + ": " + msg;
    } catch (...) {
    }
  }
}

// ---------------------------------------------------------------- the driver

IntegratorStats SundialsStepper::Stats() {
  IntegratorStats s = SolverStats();
  // The solvers do not see the evaluations our finite-difference Jacobian makes: count them.
  s.rhs_evals += fd_rhs_evals_;
  return s;
}

std::string SundialsStepper::FlagName(int flag) {
  char* name = ReturnFlagName(flag);
  std::string s = name != nullptr ? name : std::to_string(flag);
  std::free(name);  // SUNDIALS mallocs the name
  return s;
}

const char* SundialsStepper::DescribeRhsGiveUp(int flag) const { return DescribeFlag(flag); }
bool SundialsStepper::IsRhsFailureFlag(int flag) { return IsRhsFlag(flag); }

IntegrationOutcome SundialsStepper::Failure(int flag, double t_good) {
  const double h = std::abs(CurrentStep());
  const bool at_minimum = h <= hmin_ * (1.0 + 1e-6);
  std::string msg = solver_name_;
  msg += ": ";
  IntegrationReason reason;
  const bool rhs_cause = last_rhs_failure_ != RhsFailure::kNone;
  if (rhs_cause &&
      (IsRhsFlag(flag) || flag == CV_CONV_FAILURE || flag == CV_ERR_FAILURE || flag == CV_LSETUP_FAIL)) {
    // The right-hand side kept failing while the solver cut the step: report what it said.
    reason = last_rhs_failure_ == RhsFailure::kRejected ? IntegrationReason::kRhsFailure
                                                        : IntegrationReason::kNonFinite;
    msg += std::string(Describe(last_rhs_failure_)) + " at t = " + TimeStr(last_rhs_failure_t_) + " s";
    const char* d = DescribeRhsGiveUp(flag);
    msg += std::string("; ") + (d != nullptr ? d : "the solver gave up") +
           " (last good t = " + TimeStr(t_good) + " s, h = " + StepStr(h) + ")";
  } else {
    reason = ReasonOfFlag(flag, at_minimum);
    const char* d = DescribeFlag(flag);
    msg += std::string(d != nullptr ? d : "failed") + " at t = " + TimeStr(t_good) + " s (h = " + StepStr(h) +
           ")";
    if (d == nullptr && !sundials_message_.empty()) msg += ": " + sundials_message_;
  }
  if ((flag == CV_ERR_FAILURE || flag == CV_CONV_FAILURE || IsRhsFlag(flag)) && at_minimum) {
    msg += "; the step size collapsed to the minimum " + StepStr(hmin_) + " s (1e-14 x the time scale)";
  }
  msg += " [" + FlagName(flag) + "]";
  return Failed(reason, t_good, msg, Stats());
}

IntegrationOutcome SundialsStepper::Run(const std::vector<double>& times, const OutputFunction& out) {
  try {
    return Drive(times, out);
  } catch (const SetupError& e) {
    // A query or interpolation call failed mid-run: the solution is good up to t_good_.
    return Failed(IntegrationReason::kSolverFailure, t_good_, e.what());
  }
}

IntegrationOutcome SundialsStepper::Drive(const std::vector<double>& times, const OutputFunction& out) {
  IntegrationOutcome res;
  res.t_reached = t0_;
  auto stop = [&](double t) {
    res.reason = IntegrationReason::kStoppedByOutput;
    res.t_reached = t;
    res.stats = Stats();
    return res;
  };
  std::size_t k = 0;
  if (k < times.size() && times[k] == t0_) {
    y_out_ = Eigen::Map<const Eigen::VectorXd>(N_VGetArrayPointer(y_), n_);
    if (!out(t0_, y_out_)) return stop(t0_);
    ++k;
  }
  t_good_ = t0_;
  long steps = 0;
  int recoveries = 0;  // since the last accepted step
  while (k < times.size()) {
    if (steps >= max_steps_) {
      return Failed(IntegrationReason::kTooManySteps, t_good_,
                    std::string(solver_name_) + ": too much work: max_steps = " + std::to_string(max_steps_) +
                        " internal steps taken before t = " + TimeStr(times[k]) + " s (reached t = " +
                        TimeStr(t_good_) + " s, h = " + StepStr(std::abs(CurrentStep())) + ")",
                    Stats());
    }
    last_rhs_failure_ = RhsFailure::kNone;
    double t_ret = t_good_;
    const int flag = Step(&t_ret);
    if (error_) return res;  // a callback threw: Integrate() rethrows once the solver is freed
    if (flag < 0) {
      if (IsRhsFlag(flag) && last_rhs_failure_ != RhsFailure::kNone &&
          Recover(flag, t_good_, last_rhs_failure_t_, recoveries)) {
        ++recoveries;
        continue;
      }
      return Failure(flag, t_good_);
    }
    ++steps;
    recoveries = 0;
    t_good_ = t_ret;
    if (y_good_ != nullptr) N_VScale(1.0, y_, y_good_);
    for (; k < times.size() && times[k] <= t_ret; ++k) {
      if (times[k] == t_ret) {
        y_out_ = Eigen::Map<const Eigen::VectorXd>(N_VGetArrayPointer(y_), n_);
      } else {
        Interpolate(times[k], y_out_nv_);  // within the step just taken
      }
      if (!out(times[k], y_out_)) return stop(times[k]);
      res.t_reached = times[k];
    }
  }
  res.stats = Stats();
  return res;
}

}  // namespace cdpm::internal

#include "cdpm/dynamics/integrator.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <limits>
#include <stdexcept>
#include <utility>

#include <arkode/arkode_arkstep.h>
#include <arkode/arkode_erkstep.h>
#include <cvode/cvode.h>
#include <cvode/cvode_ls.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sunlinsol/sunlinsol_klu.h>
#include <sunmatrix/sunmatrix_sparse.h>

#include "cdpm/core/error.hpp"
#include "cdpm/core/finite.hpp"
#include "sparse_fd_jacobian.hpp"

namespace cdpm {

// ---------------------------------------------------------------- enum names

const char* ToString(IntegratorKind k) {
  switch (k) {
    case IntegratorKind::kArkodeErk: return "arkode_erk";
    case IntegratorKind::kCvodeBdf: return "cvode_bdf";
    case IntegratorKind::kArkodeDirk: return "arkode_dirk";
    case IntegratorKind::kRk4: return "rk4";
  }
  return "unknown";
}

std::optional<IntegratorKind> IntegratorKindFromString(const std::string& s) {
  static constexpr IntegratorKind kAll[] = {IntegratorKind::kArkodeErk, IntegratorKind::kCvodeBdf,
                                            IntegratorKind::kArkodeDirk, IntegratorKind::kRk4};
  for (const IntegratorKind k : kAll) {
    if (s == ToString(k)) return k;
  }
  return std::nullopt;
}

namespace {

static_assert(sizeof(sunindextype) == sizeof(std::int64_t),
              "SparseFdJacobian stores 64-bit CSC indices, copied straight into SUNSparseMatrix");

std::string Num(const char* format, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, format, v);
  return buf;
}
std::string TimeStr(double t) { return Num("%.12g", t); }
std::string StepStr(double h) { return Num("%.3g", h); }

IntegrationOutcome Failed(double t, std::string message, IntegratorStats stats = {}) {
  IntegrationOutcome r;
  r.status = IntegratorStatus::kFailed;
  r.t_reached = t;
  r.message = std::move(message);
  r.stats = stats;
  return r;
}

// Checks the arguments once, before any solver exists. Returns an empty string when valid.
std::string ValidateInputs(double t0, const Eigen::VectorXd& y0, const std::vector<double>& times,
                           const IntegratorOptions& opt, const Eigen::SparseMatrix<double>* pattern) {
  const Eigen::Index n = y0.size();
  if (n == 0) return "the initial state is empty";
  if (!std::isfinite(t0)) return "t0 is not finite";
  if (!y0.allFinite()) return "non-finite initial state at t = " + TimeStr(t0) + " s";
  for (std::size_t k = 0; k < times.size(); ++k) {
    if (!std::isfinite(times[k])) return "output_times[" + std::to_string(k) + "] is not finite";
    if (k == 0 ? times[k] < t0 : times[k] <= times[k - 1]) {
      return "output_times must increase from t0 = " + TimeStr(t0) + " (output_times[" + std::to_string(k) +
             "] = " + TimeStr(times[k]) + ")";
    }
  }
  if (!(opt.max_step >= 0.0) || !std::isfinite(opt.max_step)) {
    return "max_step must be >= 0 (got " + Num("%g", opt.max_step) + ")";
  }
  if (!(opt.max_steps > 0)) return "max_steps must be > 0 (got " + std::to_string(opt.max_steps) + ")";
  if (opt.kind == IntegratorKind::kRk4) {
    if (!(opt.max_step > 0.0)) {
      return "RK4 takes fixed steps h = max_step: IntegratorOptions::max_step must be > 0 (got " +
             Num("%g", opt.max_step) + ")";
    }
    return {};
  }
  if (!(opt.initial_step >= 0.0) || !std::isfinite(opt.initial_step)) {
    return "initial_step must be >= 0 (got " + Num("%g", opt.initial_step) + ")";
  }
  if (!(opt.rtol >= 0.0) || !std::isfinite(opt.rtol)) {
    return "rtol must be >= 0 (got " + Num("%g", opt.rtol) + ")";
  }
  if (opt.atol_vector.size() > 0) {
    if (opt.atol_vector.size() != n) {
      return "atol_vector has " + std::to_string(opt.atol_vector.size()) + " components, the state has " +
             std::to_string(n);
    }
    if (!opt.atol_vector.allFinite() || opt.atol_vector.minCoeff() < 0.0) {
      return "atol_vector must be finite and >= 0";
    }
    if (opt.rtol == 0.0 && opt.atol_vector.minCoeff() == 0.0) {
      return "rtol = 0 needs every atol_vector entry > 0";
    }
  } else {
    if (!(opt.atol >= 0.0) || !std::isfinite(opt.atol)) {
      return "atol must be >= 0 (got " + Num("%g", opt.atol) + ")";
    }
    if (opt.rtol == 0.0 && opt.atol == 0.0) return "rtol and atol cannot both be 0";
  }
  if (opt.kind == IntegratorKind::kCvodeBdf || opt.kind == IntegratorKind::kArkodeDirk) {
    if (pattern == nullptr) {
      return std::string(ToString(opt.kind)) + " needs the Jacobian's sparsity pattern (pattern == nullptr)";
    }
    if (pattern->rows() != n || pattern->cols() != n) {
      return "the sparsity pattern is " + std::to_string(pattern->rows()) + " x " +
             std::to_string(pattern->cols()) + ", the state has " + std::to_string(n) + " components";
    }
    if (opt.jacobian) {
      // The analytic Jacobian writes the pattern's own entries: they must be the CSC structure
      // the solver uses, which always has the diagonal.
      if (!pattern->isCompressed()) return "an analytic Jacobian needs a compressed sparsity pattern";
      for (Eigen::Index j = 0; j < n; ++j) {
        if (pattern->coeff(j, j) == 0.0) {
          bool found = false;
          for (Eigen::SparseMatrix<double>::InnerIterator it(*pattern, j); it; ++it) found |= it.row() == j;
          if (!found) return "an analytic Jacobian needs the diagonal in the sparsity pattern (missing at " + std::to_string(j) + ")";
        }
      }
    }
  }
  return {};
}

// ---------------------------------------------------------------- classical RK4 (fixed step)

// The fixed step h = max_step restarts at t0 and at every output time: each interval between
// outputs is covered by steps of exactly h, the last one shortened to land on the output time
// (a remainder within 1e-9 h of a whole step counts as a whole step, so that output times that
// are multiples of h give equal steps despite rounding).
IntegrationOutcome IntegrateRk4(const RhsFunction& f, double t0, const Eigen::VectorXd& y0,
                                const std::vector<double>& times, const OutputFunction& out,
                                const IntegratorOptions& opt) {
  const Eigen::Index n = y0.size();
  const double h = opt.max_step;
  Eigen::VectorXd y = y0, yt(n), k1(n), k2(n), k3(n), k4(n);
  IntegrationOutcome res;
  res.t_reached = t0;
  IntegratorStats& st = res.stats;
  double t = t0;

  // Evaluates one stage; an empty string means success.
  auto stage = [&](int index, double ts, const Eigen::VectorXd& ys, Eigen::VectorXd& ks) -> std::string {
    ++st.rhs_evals;
    const char* cause = nullptr;
    if (!f(ts, ys, ks)) {
      cause = "the right-hand side rejected the state (returned false)";
    } else if (!AllFinite(ks)) {
      cause = "non-finite derivative";
    }
    if (cause == nullptr) return {};
    return std::string("RK4: ") + cause + " at t = " + TimeStr(ts) + " s (stage " + std::to_string(index) +
           " of the step from t = " + TimeStr(t) + " s, h = " + StepStr(h) + ")";
  };

  for (const double tk : times) {
    if (tk > t) {
      const double ta = t;
      const double ratio = (tk - ta) / h;
      const double m = std::max(1.0, std::ceil(ratio - 1e-9));
      for (double i = 1.0; i <= m; i += 1.0) {
        if (st.steps >= opt.max_steps) {
          return Failed(t,
                        "RK4: too much work: max_steps = " + std::to_string(opt.max_steps) +
                            " steps taken before t = " + TimeStr(tk) + " s (reached t = " + TimeStr(t) +
                            " s)",
                        st);
        }
        const double t_next = (i == m) ? tk : ta + i * h;
        const double hs = t_next - t;
        std::string err = stage(1, t, y, k1);
        if (err.empty()) {
          yt = y + (0.5 * hs) * k1;
          err = stage(2, t + 0.5 * hs, yt, k2);
        }
        if (err.empty()) {
          yt = y + (0.5 * hs) * k2;
          err = stage(3, t + 0.5 * hs, yt, k3);
        }
        if (err.empty()) {
          yt = y + hs * k3;
          err = stage(4, t_next, yt, k4);
        }
        if (!err.empty()) return Failed(t, err, st);
        yt = y + (hs / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
        if (!AllFinite(yt)) {
          return Failed(t,
                        "RK4: non-finite state at t = " + TimeStr(t_next) + " s (step from t = " +
                            TimeStr(t) + " s, h = " + StepStr(hs) + ")",
                        st);
        }
        y.swap(yt);
        t = t_next;
        ++st.steps;
        st.last_step = hs;
        res.t_reached = t;
      }
    }
    if (!out(t, y)) {
      res.t_reached = t;
      return res;
    }
  }
  return res;
}

// ---------------------------------------------------------------- SUNDIALS solvers

// A SUNDIALS set-up or query call failed: an internal error turned into a failed outcome.
class SundialsCallError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

enum class RhsFailure { kNone, kRejected, kNonFiniteState, kNonFiniteDerivative };

const char* Describe(RhsFailure r) {
  switch (r) {
    case RhsFailure::kNone: return "";
    case RhsFailure::kRejected: return "the right-hand side rejected the state (returned false)";
    case RhsFailure::kNonFiniteState: return "non-finite state";
    case RhsFailure::kNonFiniteDerivative: return "non-finite derivative";
  }
  return "";
}

// The return codes shared by CVODE and ARKODE (same values, CV_ and ARK_ prefixes).
const char* DescribeFlag(int flag) {
  switch (flag) {
    case CV_TOO_MUCH_WORK: return "too much work (internal step limit)";
    case CV_TOO_MUCH_ACC: return "the requested accuracy cannot be reached in double precision";
    case CV_ERR_FAILURE: return "the error test failed repeatedly or with |h| = hmin";
    case CV_CONV_FAILURE: return "the Newton convergence test failed repeatedly or with |h| = hmin";
    case CV_LSETUP_FAIL: return "the linear solver set-up (Jacobian or KLU factorisation) failed";
    case CV_LSOLVE_FAIL: return "the linear solve failed";
    case CV_RHSFUNC_FAIL: return "the right-hand side failed unrecoverably";
    case CV_FIRST_RHSFUNC_ERR: return "the right-hand side failed at the first call";
    case CV_REPTD_RHSFUNC_ERR: return "the right-hand side failed repeatedly";
    case CV_UNREC_RHSFUNC_ERR: return "the right-hand side failed and the solver could not recover";
    default: return nullptr;
  }
}

bool IsRhsFlag(int flag) {
  return flag == CV_RHSFUNC_FAIL || flag == CV_FIRST_RHSFUNC_ERR || flag == CV_REPTD_RHSFUNC_ERR ||
         flag == CV_UNREC_RHSFUNC_ERR;
}

// Owns one SUNDIALS integrator (context, vectors, sparse matrix, KLU, solver memory) for one
// Integrate() call, and drives it in one-step mode: each call takes one internal step, outputs
// are interpolated with the solver's dense output, and the last good time and state stay known
// for the failure report (and for ERKStep's retries, below).
// Vector kernels for the serial N_Vector: the distribution's SUNDIALS build's N_VLinearSum is
// slow (measured: docs/benchmarks.md, "Code history"), so the hot operations are replaced by
// Eigen's vectorised loops. Every vector the solvers
// use is a clone of y_ and inherits these ops; all are contiguous serial arrays.
using VecMap = Eigen::Map<Eigen::VectorXd>;
VecMap Vec(N_Vector v) { return VecMap(N_VGetArrayPointer(v), static_cast<Eigen::Index>(N_VGetLength_Serial(v))); }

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

class SundialsIntegrator {
 public:
  SundialsIntegrator(const RhsFunction& f, double t0, const Eigen::VectorXd& y0, double t_stop,
                     const IntegratorOptions& opt, const Eigen::SparseMatrix<double>* pattern);
  ~SundialsIntegrator();
  SundialsIntegrator(const SundialsIntegrator&) = delete;
  SundialsIntegrator& operator=(const SundialsIntegrator&) = delete;

  IntegrationOutcome Run(const std::vector<double>& times, const OutputFunction& out);
  /// The exception a callback threw, to be rethrown once the solver is freed.
  std::exception_ptr error() const { return error_; }

  // Called from the C callbacks; they never throw.
  int EvalRhs(double t, N_Vector y, N_Vector ydot) noexcept;
  int EvalJacobian(double t, N_Vector y, N_Vector fy, SUNMatrix J) noexcept;
  void RecordSundialsMessage(int code, const char* module, const char* function, const char* msg) noexcept;

 private:
  // Every SUNDIALS set-up and query call goes through here: the call is recorded, and a
  // failure becomes a SundialsCallError (reported as a failed outcome by Integrate()).
  void Check(int flag, const char* call);
  template <class P>
  P CheckPtr(P p, const char* call) {
    last_call_ = call;
    if (p == nullptr) throw SundialsCallError(std::string("SUNDIALS call returned null: ") + call);
    return p;
  }

  int Step(double* t_ret);
  void Interpolate(double t);
  void ResetTo(double t, N_Vector y, double h0);
  double CurrentStep();
  IntegratorStats Stats();
  std::string FlagName(int flag) const;
  IntegrationOutcome Failure(int flag, double t_good);
  void RecordRhsFailure(double t, RhsFailure cause) noexcept {
    last_rhs_failure_ = cause;
    last_rhs_failure_t_ = t;
  }

  IntegratorKind kind_;
  const char* solver_name_;
  const RhsFunction& f_;
  Eigen::Index n_;
  double t0_, t_stop_, hmin_;
  long max_steps_;
  // SUNDIALS objects, freed in reverse order by the destructor.
  SUNContext ctx_ = nullptr;
  N_Vector y_ = nullptr, y_good_ = nullptr, y_out_nv_ = nullptr, atol_nv_ = nullptr;
  SUNMatrix A_ = nullptr;
  SUNLinearSolver LS_ = nullptr;
  void* mem_ = nullptr;
  // Sparse FD Jacobian (implicit methods only).
  std::unique_ptr<internal::SparseFdJacobian> jac_;
  JacobianFunction jac_fn_;  // analytic Jacobian (empty: jac_ by finite differences)
  long fd_rhs_evals_ = 0;
  // The output vector handed to the output callback; y_out_nv_ wraps its storage.
  Eigen::VectorXd y_out_;
  // Callback state.
  std::exception_ptr error_;
  RhsFailure last_rhs_failure_ = RhsFailure::kNone;
  double last_rhs_failure_t_ = 0.0;
  std::string sundials_message_;
  const char* last_call_ = "";
};

extern "C" {
static int RhsCallback(sunrealtype t, N_Vector y, N_Vector ydot, void* user_data) {
  return static_cast<SundialsIntegrator*>(user_data)->EvalRhs(t, y, ydot);
}
static int JacobianCallback(sunrealtype t, N_Vector y, N_Vector fy, SUNMatrix J, void* user_data, N_Vector,
                            N_Vector, N_Vector) {
  return static_cast<SundialsIntegrator*>(user_data)->EvalJacobian(t, y, fy, J);
}
static void ErrorHandler(int code, const char* module, const char* function, char* msg, void* user_data) {
  static_cast<SundialsIntegrator*>(user_data)->RecordSundialsMessage(code, module, function, msg);
}
}

SundialsIntegrator::SundialsIntegrator(const RhsFunction& f, double t0, const Eigen::VectorXd& y0,
                                       double t_stop, const IntegratorOptions& opt,
                                       const Eigen::SparseMatrix<double>* pattern)
    : kind_(opt.kind),
      solver_name_(opt.kind == IntegratorKind::kCvodeBdf ? "CVODE"
                   : opt.kind == IntegratorKind::kArkodeErk ? "ARKODE ERKStep"
                                                            : "ARKODE ARKStep"),
      f_(f),
      n_(y0.size()),
      t0_(t0),
      t_stop_(t_stop),
      max_steps_(opt.max_steps),
      y_out_(y0.size()) {
  // Step-size collapse: a step below 1e-14 of the run's time scale cannot make progress in
  // double precision (it is ~50 ulps of t) and means the solution cannot be continued; the
  // solvers then report an error- or convergence-test failure instead of creeping on.
  const double t_scale = std::max({std::abs(t0), std::abs(t_stop), t_stop - t0});
  hmin_ = 1e-14 * t_scale;
  if (opt.initial_step > 0.0) hmin_ = std::min(hmin_, 0.5 * opt.initial_step);

  Check(SUNContext_Create(nullptr, &ctx_), "SUNContext_Create");
  const auto n = static_cast<sunindextype>(n_);
  y_ = CheckPtr(N_VNew_Serial(n, ctx_), "N_VNew_Serial");
  UseFastOps(y_);
  Eigen::Map<Eigen::VectorXd>(N_VGetArrayPointer(y_), n_) = y0;
  y_out_nv_ = CheckPtr(N_VMake_Serial(n, y_out_.data(), ctx_), "N_VMake_Serial");
  if (opt.atol_vector.size() > 0) {
    atol_nv_ = CheckPtr(N_VNew_Serial(n, ctx_), "N_VNew_Serial");
    Eigen::Map<Eigen::VectorXd>(N_VGetArrayPointer(atol_nv_), n_) = opt.atol_vector;
  }

  if (kind_ != IntegratorKind::kArkodeErk) {
    jac_ = std::make_unique<internal::SparseFdJacobian>(*pattern);
    A_ = CheckPtr(SUNSparseMatrix(n, n, jac_->nnz(), CSC_MAT, ctx_), "SUNSparseMatrix");
    std::copy(jac_->col_ptr().begin(), jac_->col_ptr().end(), SUNSparseMatrix_IndexPointers(A_));
    std::copy(jac_->row_idx().begin(), jac_->row_idx().end(), SUNSparseMatrix_IndexValues(A_));
    std::fill_n(SUNSparseMatrix_Data(A_), jac_->nnz(), 0.0);
    LS_ = CheckPtr(SUNLinSol_KLU(y_, A_, ctx_), "SUNLinSol_KLU");
    if (opt.klu_ordering >= 0) Check(SUNLinSol_KLUSetOrdering(LS_, opt.klu_ordering), "SUNLinSol_KLUSetOrdering");
    jac_fn_ = opt.jacobian;
  }

  switch (kind_) {
    case IntegratorKind::kArkodeErk:
      y_good_ = CheckPtr(N_VClone(y_), "N_VClone");
      N_VScale(1.0, y_, y_good_);
      mem_ = CheckPtr(ERKStepCreate(RhsCallback, t0, y_, ctx_), "ERKStepCreate");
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
      if (atol_nv_ != nullptr) {
        Check(ERKStepSVtolerances(mem_, opt.rtol, atol_nv_), "ERKStepSVtolerances");
      } else {
        Check(ERKStepSStolerances(mem_, opt.rtol, opt.atol), "ERKStepSStolerances");
      }
      if (opt.max_step > 0.0) Check(ERKStepSetMaxStep(mem_, opt.max_step), "ERKStepSetMaxStep");
      if (opt.initial_step > 0.0) Check(ERKStepSetInitStep(mem_, opt.initial_step), "ERKStepSetInitStep");
      Check(ERKStepSetMinStep(mem_, hmin_), "ERKStepSetMinStep");
      Check(ERKStepSetStopTime(mem_, t_stop_), "ERKStepSetStopTime");
      break;
    case IntegratorKind::kCvodeBdf:
      mem_ = CheckPtr(CVodeCreate(CV_BDF, ctx_), "CVodeCreate");
      Check(CVodeInit(mem_, RhsCallback, t0, y_), "CVodeInit");
      Check(CVodeSetUserData(mem_, this), "CVodeSetUserData");
      Check(CVodeSetErrHandlerFn(mem_, ErrorHandler, this), "CVodeSetErrHandlerFn");
      if (atol_nv_ != nullptr) {
        Check(CVodeSVtolerances(mem_, opt.rtol, atol_nv_), "CVodeSVtolerances");
      } else {
        Check(CVodeSStolerances(mem_, opt.rtol, opt.atol), "CVodeSStolerances");
      }
      Check(CVodeSetLinearSolver(mem_, LS_, A_), "CVodeSetLinearSolver");
      Check(CVodeSetJacFn(mem_, JacobianCallback), "CVodeSetJacFn");
      if (opt.max_step > 0.0) Check(CVodeSetMaxStep(mem_, opt.max_step), "CVodeSetMaxStep");
      if (opt.initial_step > 0.0) Check(CVodeSetInitStep(mem_, opt.initial_step), "CVodeSetInitStep");
      Check(CVodeSetMinStep(mem_, hmin_), "CVodeSetMinStep");
      if (opt.max_order > 0) Check(CVodeSetMaxOrd(mem_, opt.max_order), "CVodeSetMaxOrd");
      if (opt.jac_eval_frequency > 0) Check(CVodeSetJacEvalFrequency(mem_, opt.jac_eval_frequency), "CVodeSetJacEvalFrequency");
      if (opt.lsetup_frequency > 0) Check(CVodeSetLSetupFrequency(mem_, opt.lsetup_frequency), "CVodeSetLSetupFrequency");
      if (opt.dgmax_lsetup > 0.0) Check(CVodeSetDeltaGammaMaxLSetup(mem_, opt.dgmax_lsetup), "CVodeSetDeltaGammaMaxLSetup");
      Check(CVodeSetStopTime(mem_, t_stop_), "CVodeSetStopTime");
      break;
    case IntegratorKind::kArkodeDirk:
      // Implicit only (no explicit part): ARKStep's default order-4 DIRK table (SDIRK 5-3-4,
      // L-stable) with Newton iterations and the same KLU / sparse FD Jacobian as CVODE.
      mem_ = CheckPtr(ARKStepCreate(nullptr, RhsCallback, t0, y_, ctx_), "ARKStepCreate");
      Check(ARKStepSetUserData(mem_, this), "ARKStepSetUserData");
      Check(ARKStepSetErrHandlerFn(mem_, ErrorHandler, this), "ARKStepSetErrHandlerFn");
      // ARKODE's advice for stiff problems: the Lagrange interpolant does not use f, which can
      // be large and noisy there, for the dense output.
      Check(ARKStepSetInterpolantType(mem_, ARK_INTERP_LAGRANGE), "ARKStepSetInterpolantType");
      if (atol_nv_ != nullptr) {
        Check(ARKStepSVtolerances(mem_, opt.rtol, atol_nv_), "ARKStepSVtolerances");
      } else {
        Check(ARKStepSStolerances(mem_, opt.rtol, opt.atol), "ARKStepSStolerances");
      }
      Check(ARKStepSetLinearSolver(mem_, LS_, A_), "ARKStepSetLinearSolver");
      Check(ARKStepSetJacFn(mem_, JacobianCallback), "ARKStepSetJacFn");
      if (opt.max_step > 0.0) Check(ARKStepSetMaxStep(mem_, opt.max_step), "ARKStepSetMaxStep");
      if (opt.initial_step > 0.0) Check(ARKStepSetInitStep(mem_, opt.initial_step), "ARKStepSetInitStep");
      Check(ARKStepSetMinStep(mem_, hmin_), "ARKStepSetMinStep");
      Check(ARKStepSetStopTime(mem_, t_stop_), "ARKStepSetStopTime");
      break;
    case IntegratorKind::kRk4:
      CDPM_DEMAND(false, "SundialsIntegrator: RK4 is not a SUNDIALS method");
  }
}

SundialsIntegrator::~SundialsIntegrator() {
  if (mem_ != nullptr) {
    switch (kind_) {
      case IntegratorKind::kArkodeErk: ERKStepFree(&mem_); break;
      case IntegratorKind::kCvodeBdf: CVodeFree(&mem_); break;
      case IntegratorKind::kArkodeDirk: ARKStepFree(&mem_); break;
      case IntegratorKind::kRk4: break;
    }
  }
  if (LS_ != nullptr) SUNLinSolFree(LS_);
  if (A_ != nullptr) SUNMatDestroy(A_);
  if (atol_nv_ != nullptr) N_VDestroy(atol_nv_);
  if (y_out_nv_ != nullptr) N_VDestroy(y_out_nv_);  // does not own y_out_'s storage
  if (y_good_ != nullptr) N_VDestroy(y_good_);
  if (y_ != nullptr) N_VDestroy(y_);
  if (ctx_ != nullptr) SUNContext_Free(&ctx_);
}

void SundialsIntegrator::Check(int flag, const char* call) {
  last_call_ = call;
  if (flag < 0) {
    throw SundialsCallError(std::string(solver_name_) + ": SUNDIALS call " + call + " returned " +
                            std::to_string(flag) +
                            (sundials_message_.empty() ? "" : ": " + sundials_message_));
  }
}

int SundialsIntegrator::EvalRhs(double t, N_Vector y, N_Vector ydot) noexcept {
  try {
    // Maps onto SUNDIALS' storage: no copy, no allocation.
    const Eigen::Map<const Eigen::VectorXd> y_map(N_VGetArrayPointer(y), n_);
    Eigen::Map<Eigen::VectorXd> ydot_map(N_VGetArrayPointer(ydot), n_);
    if (!AllFinite(y_map)) {
      RecordRhsFailure(t, RhsFailure::kNonFiniteState);
      return 1;  // recoverable: the solver retries with a smaller step
    }
    if (!f_(t, y_map, ydot_map)) {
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

int SundialsIntegrator::EvalJacobian(double t, N_Vector y, N_Vector fy, SUNMatrix J) noexcept {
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
      if (!f_(t, yp, fp)) {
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

void SundialsIntegrator::RecordSundialsMessage(int code, const char* module, const char* function,
                                               const char* msg) noexcept {
  if (code < 0 || code == CV_WARNING) {  // keep errors; warnings are not printed either
    try {
      sundials_message_ = std::string(module) + "::" + function + ": " + msg;
    } catch (...) {
    }
  }
}

int SundialsIntegrator::Step(double* t_ret) {
  switch (kind_) {
    case IntegratorKind::kArkodeErk: return ERKStepEvolve(mem_, t_stop_, y_, t_ret, ARK_ONE_STEP);
    case IntegratorKind::kCvodeBdf: return CVode(mem_, t_stop_, y_, t_ret, CV_ONE_STEP);
    case IntegratorKind::kArkodeDirk: return ARKStepEvolve(mem_, t_stop_, y_, t_ret, ARK_ONE_STEP);
    case IntegratorKind::kRk4: break;
  }
  return CV_ILL_INPUT;
}

void SundialsIntegrator::Interpolate(double t) {
  switch (kind_) {
    case IntegratorKind::kArkodeErk: Check(ERKStepGetDky(mem_, t, 0, y_out_nv_), "ERKStepGetDky"); break;
    case IntegratorKind::kCvodeBdf: Check(CVodeGetDky(mem_, t, 0, y_out_nv_), "CVodeGetDky"); break;
    case IntegratorKind::kArkodeDirk: Check(ARKStepGetDky(mem_, t, 0, y_out_nv_), "ARKStepGetDky"); break;
    case IntegratorKind::kRk4: break;
  }
}

void SundialsIntegrator::ResetTo(double t, N_Vector y, double h0) {
  Check(ERKStepReset(mem_, t, y), "ERKStepReset");
  Check(ERKStepSetInitStep(mem_, h0), "ERKStepSetInitStep");
  Check(ERKStepSetStopTime(mem_, t_stop_), "ERKStepSetStopTime");
}

double SundialsIntegrator::CurrentStep() {
  double h = 0.0;
  switch (kind_) {
    case IntegratorKind::kArkodeErk: Check(ERKStepGetCurrentStep(mem_, &h), "ERKStepGetCurrentStep"); break;
    case IntegratorKind::kCvodeBdf: Check(CVodeGetCurrentStep(mem_, &h), "CVodeGetCurrentStep"); break;
    case IntegratorKind::kArkodeDirk: Check(ARKStepGetCurrentStep(mem_, &h), "ARKStepGetCurrentStep"); break;
    case IntegratorKind::kRk4: break;
  }
  return h;
}

IntegratorStats SundialsIntegrator::Stats() {
  IntegratorStats s;
  switch (kind_) {
    case IntegratorKind::kArkodeErk: {
      Check(ERKStepGetNumSteps(mem_, &s.steps), "ERKStepGetNumSteps");
      Check(ERKStepGetNumRhsEvals(mem_, &s.rhs_evals), "ERKStepGetNumRhsEvals");
      Check(ERKStepGetNumErrTestFails(mem_, &s.error_test_fails), "ERKStepGetNumErrTestFails");
      Check(ERKStepGetLastStep(mem_, &s.last_step), "ERKStepGetLastStep");
      break;
    }
    case IntegratorKind::kCvodeBdf: {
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
      break;
    }
    case IntegratorKind::kArkodeDirk: {
      long nfe = 0, nfi = 0;
      Check(ARKStepGetNumSteps(mem_, &s.steps), "ARKStepGetNumSteps");
      Check(ARKStepGetNumRhsEvals(mem_, &nfe, &nfi), "ARKStepGetNumRhsEvals");
      s.rhs_evals = nfe + nfi;
      Check(ARKStepGetNumJacEvals(mem_, &s.jac_evals), "ARKStepGetNumJacEvals");
      Check(ARKStepGetNumErrTestFails(mem_, &s.error_test_fails), "ARKStepGetNumErrTestFails");
      Check(ARKStepGetNumNonlinSolvConvFails(mem_, &s.nonlinear_conv_fails),
            "ARKStepGetNumNonlinSolvConvFails");
      Check(ARKStepGetNumLinSolvSetups(mem_, &s.linear_setups), "ARKStepGetNumLinSolvSetups");
      Check(ARKStepGetNumNonlinSolvIters(mem_, &s.newton_iters), "ARKStepGetNumNonlinSolvIters");
      Check(ARKStepGetLastStep(mem_, &s.last_step), "ARKStepGetLastStep");
      break;
    }
    case IntegratorKind::kRk4: break;
  }
  // The solvers do not see the evaluations our finite-difference Jacobian makes: count them.
  s.rhs_evals += fd_rhs_evals_;
  return s;
}

std::string SundialsIntegrator::FlagName(int flag) const {
  char* name = nullptr;
  switch (kind_) {
    case IntegratorKind::kArkodeErk: name = ERKStepGetReturnFlagName(flag); break;
    case IntegratorKind::kCvodeBdf: name = CVodeGetReturnFlagName(flag); break;
    case IntegratorKind::kArkodeDirk: name = ARKStepGetReturnFlagName(flag); break;
    case IntegratorKind::kRk4: break;
  }
  std::string s = name != nullptr ? name : std::to_string(flag);
  std::free(name);  // SUNDIALS mallocs the name
  return s;
}

IntegrationOutcome SundialsIntegrator::Failure(int flag, double t_good) {
  const double h = std::abs(CurrentStep());
  std::string msg = solver_name_;
  msg += ": ";
  const bool rhs_cause = last_rhs_failure_ != RhsFailure::kNone;
  if (rhs_cause && (IsRhsFlag(flag) || flag == CV_CONV_FAILURE || flag == CV_ERR_FAILURE ||
                    flag == CV_LSETUP_FAIL)) {
    // The right-hand side kept failing while the solver cut the step: report what it said.
    msg += std::string(Describe(last_rhs_failure_)) + " at t = " + TimeStr(last_rhs_failure_t_) + " s";
    const char* d = kind_ == IntegratorKind::kArkodeErk && IsRhsFlag(flag)
                        ? "it kept failing as the step was cut (ERKStep restarted from the last good step)"
                        : DescribeFlag(flag);
    msg += std::string("; ") + (d != nullptr ? d : "the solver gave up") + " (last good t = " +
           TimeStr(t_good) + " s, h = " + StepStr(h) + ")";
  } else {
    const char* d = DescribeFlag(flag);
    msg += std::string(d != nullptr ? d : "failed") + " at t = " + TimeStr(t_good) + " s (h = " + StepStr(h) +
           ")";
    if (d == nullptr && !sundials_message_.empty()) msg += ": " + sundials_message_;
  }
  if ((flag == CV_ERR_FAILURE || flag == CV_CONV_FAILURE || IsRhsFlag(flag)) && h <= hmin_ * (1.0 + 1e-6)) {
    msg += "; the step size collapsed to the minimum " + StepStr(hmin_) + " s (1e-14 x the time scale)";
  }
  msg += " [" + FlagName(flag) + "]";
  return Failed(t_good, msg, Stats());
}

IntegrationOutcome SundialsIntegrator::Run(const std::vector<double>& times, const OutputFunction& out) {
  IntegrationOutcome res;
  res.t_reached = t0_;
  std::size_t k = 0;
  if (k < times.size() && times[k] == t0_) {
    y_out_ = Eigen::Map<const Eigen::VectorXd>(N_VGetArrayPointer(y_), n_);
    if (!out(t0_, y_out_)) {
      res.stats = Stats();
      return res;
    }
    ++k;
  }
  double t_good = t0_;
  long steps = 0;
  // ERKStep, unlike CVODE and ARKStep, treats a recoverable RHS failure as unrecoverable. To
  // keep the contract (a rejected state makes adaptive methods retry with a smaller step) the
  // driver restarts it from the last good step with a step that ends before the failing stage
  // time, at most kMaxErkRetries times in a row (CVODE's limit for convergence failures).
  constexpr int kMaxErkRetries = 10;
  int erk_retries = 0;

  while (k < times.size()) {
    if (steps >= max_steps_) {
      return Failed(t_good,
                    std::string(solver_name_) + ": too much work: max_steps = " + std::to_string(max_steps_) +
                        " internal steps taken before t = " + TimeStr(times[k]) + " s (reached t = " +
                        TimeStr(t_good) + " s, h = " + StepStr(std::abs(CurrentStep())) + ")",
                    Stats());
    }
    last_rhs_failure_ = RhsFailure::kNone;
    double t_ret = t_good;
    const int flag = Step(&t_ret);
    if (error_) return res;  // a callback threw: Integrate() rethrows once the solver is freed
    if (flag < 0) {
      if (kind_ == IntegratorKind::kArkodeErk && IsRhsFlag(flag) && last_rhs_failure_ != RhsFailure::kNone &&
          erk_retries < kMaxErkRetries) {
        const double h_retry = 0.5 * (last_rhs_failure_t_ - t_good);
        if (h_retry > hmin_) {
          ++erk_retries;
          ResetTo(t_good, y_good_, h_retry);
          continue;
        }
      }
      return Failure(flag, t_good);
    }
    ++steps;
    erk_retries = 0;
    t_good = t_ret;
    if (y_good_ != nullptr) N_VScale(1.0, y_, y_good_);
    for (; k < times.size() && times[k] <= t_ret; ++k) {
      if (times[k] == t_ret) {
        y_out_ = Eigen::Map<const Eigen::VectorXd>(N_VGetArrayPointer(y_), n_);
      } else {
        Interpolate(times[k]);  // within the step just taken
      }
      if (!out(times[k], y_out_)) {
        res.t_reached = times[k];
        res.stats = Stats();
        return res;
      }
      res.t_reached = times[k];
    }
  }
  res.stats = Stats();
  return res;
}

}  // namespace

IntegrationOutcome Integrate(const RhsFunction& f, double t0, const Eigen::VectorXd& y0,
                             const std::vector<double>& output_times, const OutputFunction& out,
                             const IntegratorOptions& opt, const Eigen::SparseMatrix<double>* pattern) {
  if (const std::string invalid = ValidateInputs(t0, y0, output_times, opt, pattern); !invalid.empty()) {
    return Failed(t0, std::string("Integrate (") + ToString(opt.kind) + "): " + invalid);
  }
  if (output_times.empty()) {
    IntegrationOutcome r;
    r.t_reached = t0;
    return r;
  }
  if (opt.kind == IntegratorKind::kRk4) return IntegrateRk4(f, t0, y0, output_times, out, opt);
  if (output_times.back() == t0) {  // only the initial sample: no solver needed
    IntegrationOutcome r;
    r.t_reached = t0;
    out(t0, y0);
    return r;
  }

  std::exception_ptr error;
  IntegrationOutcome res;
  try {
    SundialsIntegrator solver(f, t0, y0, output_times.back(), opt, pattern);
    res = solver.Run(output_times, out);  // an exception from `out` unwinds through ~SundialsIntegrator
    error = solver.error();
  } catch (const SundialsCallError& e) {
    return Failed(t0, e.what());
  }
  // The solver is freed: now the callback's exception may continue.
  if (error) std::rethrow_exception(error);
  return res;
}

}  // namespace cdpm

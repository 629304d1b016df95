#include "kinsol_solver.hpp"

#include <algorithm>
#include <cmath>
#include <exception>
#include <limits>

#include <kinsol/kinsol.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sunlinsol/sunlinsol_band.h>
#include <sunlinsol/sunlinsol_dense.h>
#include <sunmatrix/sunmatrix_band.h>
#include <sunmatrix/sunmatrix_dense.h>

#include "cdpm/core/error.hpp"

namespace cdpm::internal {

struct KinsolSolver::Impl {
  int n = 0;
  bool band = false;
  int bandwidth = 0;
  Eigen::VectorXd x_pert, f0, f_pert;
  SUNContext ctx = nullptr;
  N_Vector u = nullptr, scale = nullptr;
  SUNMatrix J = nullptr;
  SUNLinearSolver LS = nullptr;
  void* mem = nullptr;
  // Per-solve callback state.
  const Residual* f = nullptr;
  const Jacobian* jac = nullptr;
  Eigen::VectorXd x, fx;
  Eigen::MatrixXd Jx;
  std::exception_ptr error;
  std::string kinsol_message;
};

namespace {

// Every SUNDIALS call goes through here: a failure during set-up is an internal error.
void Check(int flag, const char* call) {
  CDPM_DEMAND(flag >= 0, std::string("SUNDIALS call failed: ") + call + " returned " + std::to_string(flag));
}
void CheckPtr(const void* p, const char* call) {
  CDPM_DEMAND(p != nullptr, std::string("SUNDIALS call returned null: ") + call);
}

int ResidualCallback(N_Vector uu, N_Vector fval, void* user_data) {
  auto* im = static_cast<KinsolSolver::Impl*>(user_data);
  try {
    im->x = Eigen::Map<const Eigen::VectorXd>(N_VGetArrayPointer(uu), im->n);
    if (!(*im->f)(im->x, im->fx) || !im->fx.allFinite()) return 1;  // recoverable: backtrack
    Eigen::Map<Eigen::VectorXd>(N_VGetArrayPointer(fval), im->n) = im->fx;
    return 0;
  } catch (...) {
    im->error = std::current_exception();  // never let an exception cross into C
    return -1;
  }
}

int JacobianCallback(N_Vector uu, N_Vector, SUNMatrix J, void* user_data, N_Vector, N_Vector) {
  auto* im = static_cast<KinsolSolver::Impl*>(user_data);
  try {
    im->x = Eigen::Map<const Eigen::VectorXd>(N_VGetArrayPointer(uu), im->n);
    if (!(*im->jac)(im->x, im->Jx) || !im->Jx.allFinite()) return 1;
    // SUNDenseMatrix is column-major like Eigen's default.
    Eigen::Map<Eigen::MatrixXd>(SUNDenseMatrix_Data(J), im->n, im->n) = im->Jx;
    return 0;
  } catch (...) {
    im->error = std::current_exception();
    return -1;
  }
}

// Difference-quotient Jacobian with increments sqrt(eps) max(|u_j|, 1): KINSOL's own DQ uses
// max(sqrt(eps)|u_j|, 1/uscale_j), a full unit step for components near zero, which is far too
// coarse for node coordinates and pose offsets. Band matrices perturb every (2 bw + 1)-th
// column together (their rows do not overlap).
int DqJacobianCallback(N_Vector uu, N_Vector fu, SUNMatrix J, void* user_data, N_Vector, N_Vector) {
  auto* im = static_cast<KinsolSolver::Impl*>(user_data);
  try {
    const int n = im->n;
    const Eigen::Map<const Eigen::VectorXd> u(N_VGetArrayPointer(uu), n);
    im->f0 = Eigen::Map<const Eigen::VectorXd>(N_VGetArrayPointer(fu), n);
    const double sq = std::sqrt(std::numeric_limits<double>::epsilon());
    const int stride = im->band ? 2 * im->bandwidth + 1 : n;  // dense: one column at a time
    for (int g = 0; g < std::min(stride, n); ++g) {
      im->x_pert = u;
      for (int j = g; j < n; j += stride) im->x_pert(j) += sq * std::max(std::abs(u(j)), 1.0);
      if (!(*im->f)(im->x_pert, im->f_pert) || !im->f_pert.allFinite()) return 1;
      for (int j = g; j < n; j += stride) {
        const double inc = im->x_pert(j) - u(j);
        const int lo = im->band ? std::max(0, j - im->bandwidth) : 0;
        const int hi = im->band ? std::min(n - 1, j + im->bandwidth) : n - 1;
        for (int i = lo; i <= hi; ++i) {
          const double v = (im->f_pert(i) - im->f0(i)) / inc;
          if (im->band)
            SM_ELEMENT_B(J, i, j) = v;
          else
            SM_ELEMENT_D(J, i, j) = v;
        }
      }
    }
    return 0;
  } catch (...) {
    im->error = std::current_exception();
    return -1;
  }
}

void ErrorHandler(int, const char*, const char* function, char* msg, void* user_data) {
  auto* im = static_cast<KinsolSolver::Impl*>(user_data);
  im->kinsol_message = std::string(function) + ": " + msg;
}

}  // namespace

KinsolSolver::KinsolSolver(int n, int bandwidth) : impl_(std::make_unique<Impl>()) {
  Impl& im = *impl_;
  im.n = n;
  Check(SUNContext_Create(nullptr, &im.ctx), "SUNContext_Create");
  im.u = N_VNew_Serial(n, im.ctx);
  CheckPtr(im.u, "N_VNew_Serial");
  im.scale = N_VNew_Serial(n, im.ctx);
  CheckPtr(im.scale, "N_VNew_Serial");
  N_VConst(1.0, im.scale);
  if (bandwidth >= 0) {
    im.band = true;
    im.bandwidth = bandwidth;
    im.J = SUNBandMatrix(n, bandwidth, bandwidth, im.ctx);
    CheckPtr(im.J, "SUNBandMatrix");
    im.LS = SUNLinSol_Band(im.u, im.J, im.ctx);
    CheckPtr(im.LS, "SUNLinSol_Band");
  } else {
    im.J = SUNDenseMatrix(n, n, im.ctx);
    CheckPtr(im.J, "SUNDenseMatrix");
    im.LS = SUNLinSol_Dense(im.u, im.J, im.ctx);
    CheckPtr(im.LS, "SUNLinSol_Dense");
  }
  im.mem = KINCreate(im.ctx);
  CheckPtr(im.mem, "KINCreate");
  Check(KINInit(im.mem, ResidualCallback, im.u), "KINInit");
  Check(KINSetUserData(im.mem, &im), "KINSetUserData");
  Check(KINSetLinearSolver(im.mem, im.LS, im.J), "KINSetLinearSolver");
  Check(KINSetErrHandlerFn(im.mem, ErrorHandler, &im), "KINSetErrHandlerFn");
  Check(KINSetMaxSetupCalls(im.mem, 1), "KINSetMaxSetupCalls");  // exact Newton
  im.x.resize(n);
  im.x_pert.resize(n);
  im.f0.resize(n);
  im.f_pert.resize(n);
  im.fx.resize(n);
  // The user Jacobian's scratch: dense solvers only (a band solver takes none). An n x n
  // matrix here made every banded cable solve quadratic in memory (65 GB per cable at 30000 nodes).
  if (!im.band) im.Jx.resize(n, n);
}

long KinsolSolver::matrix_entries() const {
  const Impl& im = *impl_;
  // SUNBandMatrix stores (mu + ml + ml + 1) entries per column: the LU fill included.
  return im.band ? static_cast<long>(im.n) * (3 * im.bandwidth + 1) : 2L * im.n * im.n;
}

KinsolSolver::~KinsolSolver() {
  Impl& im = *impl_;
  if (im.mem) KINFree(&im.mem);
  if (im.LS) SUNLinSolFree(im.LS);
  if (im.J) SUNMatDestroy(im.J);
  if (im.scale) N_VDestroy(im.scale);
  if (im.u) N_VDestroy(im.u);
  if (im.ctx) SUNContext_Free(&im.ctx);
}

KinsolOutcome KinsolSolver::Solve(Eigen::VectorXd& x, const Residual& f, const Jacobian& J, double fnorm_tol,
                                  double step_tol, long max_iterations, double max_newton_step) {
  Impl& im = *impl_;
  CDPM_DEMAND(x.size() == im.n, "KinsolSolver: wrong vector size");
  im.f = &f;
  im.jac = &J;
  CDPM_DEMAND(!(im.band && J), "KinsolSolver: a band solver takes no user Jacobian");
  Check(KINSetJacFn(im.mem, J ? JacobianCallback : DqJacobianCallback), "KINSetJacFn");
  im.error = nullptr;
  im.kinsol_message.clear();
  Check(KINSetFuncNormTol(im.mem, fnorm_tol), "KINSetFuncNormTol");
  Check(KINSetScaledStepTol(im.mem, step_tol), "KINSetScaledStepTol");
  Check(KINSetNumMaxIters(im.mem, max_iterations), "KINSetNumMaxIters");
  if (max_newton_step > 0.0) Check(KINSetMaxNewtonStep(im.mem, max_newton_step), "KINSetMaxNewtonStep");
  Eigen::Map<Eigen::VectorXd>(N_VGetArrayPointer(im.u), im.n) = x;
  const int flag = KINSol(im.mem, im.u, KIN_LINESEARCH, im.scale, im.scale);
  if (im.error) std::rethrow_exception(im.error);
  KinsolOutcome out;
  out.flag = flag;
  KINGetNumNonlinSolvIters(im.mem, &out.iterations);
  KINGetNumFuncEvals(im.mem, &out.function_evals);
  x = Eigen::Map<const Eigen::VectorXd>(N_VGetArrayPointer(im.u), im.n);
  // KIN_SUCCESS: ||f|| <= fnormtol. KIN_INITIAL_GUESS_OK: already solved. KIN_STEP_LT_STPTOL
  // is only a stall, not a solution: the caller checks the residual itself.
  out.converged = (flag == KIN_SUCCESS || flag == KIN_INITIAL_GUESS_OK);
  out.message = im.kinsol_message.empty() ? ("KINSol flag " + std::to_string(flag)) : im.kinsol_message;
  return out;
}

}  // namespace cdpm::internal

#pragma once
// A small owning wrapper around SUNDIALS KINSOL (Newton with line search, dense direct
// linear solver, user Jacobian) for the square nonlinear systems of the statics. Private to
// src/: no public header includes SUNDIALS.
#include <functional>
#include <memory>
#include <string>

#include <Eigen/Core>

namespace cdpm::internal {

struct KinsolOutcome {
  bool converged = false;
  int flag = 0;  // KINSol's return flag
  long iterations = 0;
  long function_evals = 0;
  std::string message;  // what KINSOL said, or the exception a callback threw
};

class KinsolSolver {
 public:
  /// residual(x, f) fills f; returns false when x is not admissible (KINSOL then backtracks).
  using Residual = std::function<bool(const Eigen::VectorXd& x, Eigen::VectorXd& f)>;
  /// jacobian(x, J) fills the dense n x n Jacobian df/dx. An empty function builds it by
  /// difference quotients with increments sqrt(eps) max(|x_j|, 1) (dense, or grouped columns
  /// for a band).
  using Jacobian = std::function<bool(const Eigen::VectorXd& x, Eigen::MatrixXd& J)>;

  /// Dense direct solver; with `bandwidth` >= 0 a band solver of that upper/lower bandwidth.
  explicit KinsolSolver(int n, int bandwidth = -1);
  ~KinsolSolver();
  KinsolSolver(const KinsolSolver&) = delete;
  KinsolSolver& operator=(const KinsolSolver&) = delete;

  /// Entries (doubles) of the linear-solver storage: n (3 bw + 1) for a band, 2 n^2 dense
  /// (the SUNDIALS matrix and the user Jacobian's scratch).
  long matrix_entries() const;

  /// Solves f(x) = 0 from x (updated in place) to max-norm(f) <= fnorm_tol.
  KinsolOutcome Solve(Eigen::VectorXd& x, const Residual& f, const Jacobian& J, double fnorm_tol,
                      double step_tol, long max_iterations, double max_newton_step = 0.0);

  struct Impl;  // public so the C callbacks can reach it; defined in the .cpp only

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace cdpm::internal

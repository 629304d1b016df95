#pragma once
// Finite-difference Jacobian df/dy over a fixed sparsity pattern, with greedy column colouring
// (Curtis-Powell-Reid): columns that share no row are perturbed together, so one extra RHS
// evaluation per colour fills every structural nonzero. The structure is kept in compressed
// sparse column form with 64-bit indices, the layout of a SUNDIALS CSC SUNSparseMatrix, so the
// integrator copies it in place; nothing is ever densified. Private to src/ (no SUNDIALS
// include): the tests reach it as a test hook.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include <Eigen/Core>
#include <Eigen/SparseCore>

namespace cdpm::internal {

class SparseFdJacobian {
 public:
  /// `pattern` is n x n; its stored entries (values ignored, explicit zeros count) are the
  /// structural nonzeros. The diagonal is always added: the Newton matrix I - gamma J needs it,
  /// and SUNDIALS would otherwise reallocate the matrix to insert it.
  explicit SparseFdJacobian(const Eigen::SparseMatrix<double>& pattern);

  Eigen::Index n() const { return n_; }
  std::int64_t nnz() const { return static_cast<std::int64_t>(row_idx_.size()); }
  const std::vector<std::int64_t>& col_ptr() const { return col_ptr_; }  ///< n + 1 entries
  const std::vector<std::int64_t>& row_idx() const { return row_idx_; }  ///< sorted per column
  const std::vector<int>& colour() const { return colour_; }             ///< colour of column j
  int num_colours() const { return static_cast<int>(colour_ptr_.size()) - 1; }

  /// Scale below which |y_j| is not used for the perturbation: dy_j = sqrt(eps) max(|y_j|, s).
  /// The states are in SI units of order one (m, m/s, rad), hence the default 1.
  void set_typical_scale(double s) { typical_ = s; }

  /// Fills values[k] (nnz entries, CSC order) with forward differences
  ///   J(i, j) = (f_i(y + dy_j e_j) - f0_i) / dy_j,
  /// perturbing all columns of one colour at once: exactly num_colours() calls of `f`.
  /// f(y, fy) -> bool with y an Eigen::Ref<const VectorXd> and fy an Eigen::Ref<VectorXd>;
  /// a false return (or a non-finite difference) stops and returns false. Allocation-free.
  template <class F>
  bool Fill(const Eigen::Ref<const Eigen::VectorXd>& y, const Eigen::Ref<const Eigen::VectorXd>& f0, F&& f,
            double* values);

  /// The Jacobian as an Eigen matrix, for tests (allocates).
  Eigen::SparseMatrix<double> ToSparse(const double* values) const;

 private:
  Eigen::Index n_ = 0;
  std::vector<std::int64_t> col_ptr_, row_idx_;
  std::vector<int> colour_;
  std::vector<int> colour_ptr_, colour_cols_;  // columns of colour c: colour_cols_[ptr[c]..ptr[c+1])
  double typical_ = 1.0;
  Eigen::VectorXd y_pert_, f_pert_, dy_;
};

template <class F>
bool SparseFdJacobian::Fill(const Eigen::Ref<const Eigen::VectorXd>& y,
                            const Eigen::Ref<const Eigen::VectorXd>& f0, F&& f, double* values) {
  const double sqrt_eps = std::sqrt(std::numeric_limits<double>::epsilon());
  y_pert_ = y;  // same size: no allocation
  for (int c = 0; c < num_colours(); ++c) {
    for (int k = colour_ptr_[c]; k < colour_ptr_[c + 1]; ++k) {
      const int j = colour_cols_[k];
      const double yj_pert = y[j] + sqrt_eps * std::max(std::abs(y[j]), typical_);
      dy_[j] = yj_pert - y[j];  // the increment actually represented in floating point
      y_pert_[j] = yj_pert;
    }
    if (!f(Eigen::Ref<const Eigen::VectorXd>(y_pert_), Eigen::Ref<Eigen::VectorXd>(f_pert_))) {
      return false;
    }
    for (int k = colour_ptr_[c]; k < colour_ptr_[c + 1]; ++k) {
      const int j = colour_cols_[k];
      for (std::int64_t p = col_ptr_[j]; p < col_ptr_[j + 1]; ++p) {
        const auto i = static_cast<Eigen::Index>(row_idx_[p]);
        values[p] = (f_pert_[i] - f0[i]) / dy_[j];
        if (!std::isfinite(values[p])) return false;
      }
      y_pert_[j] = y[j];
    }
  }
  return true;
}

}  // namespace cdpm::internal

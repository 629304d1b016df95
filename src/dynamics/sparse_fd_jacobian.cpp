#include "sparse_fd_jacobian.hpp"

#include <algorithm>

#include "cdpm/core/error.hpp"

namespace cdpm::internal {

SparseFdJacobian::SparseFdJacobian(const Eigen::SparseMatrix<double>& pattern) : n_(pattern.cols()) {
  CDPM_DEMAND(pattern.rows() == pattern.cols(), "SparseFdJacobian: the pattern must be square");
  const Eigen::Index n = n_;

  // CSC structure: the pattern's entries plus the diagonal, rows sorted and unique per column.
  col_ptr_.assign(static_cast<std::size_t>(n) + 1, 0);
  row_idx_.clear();
  row_idx_.reserve(static_cast<std::size_t>(pattern.nonZeros() + n));
  std::vector<std::int64_t> rows;
  for (Eigen::Index j = 0; j < n; ++j) {
    rows.clear();
    rows.push_back(j);
    for (Eigen::SparseMatrix<double>::InnerIterator it(pattern, j); it; ++it) rows.push_back(it.row());
    std::sort(rows.begin(), rows.end());
    rows.erase(std::unique(rows.begin(), rows.end()), rows.end());
    row_idx_.insert(row_idx_.end(), rows.begin(), rows.end());
    col_ptr_[j + 1] = static_cast<std::int64_t>(row_idx_.size());
  }

  // Row -> columns (the transpose's structure), to find the columns a column conflicts with.
  std::vector<std::int64_t> row_ptr(static_cast<std::size_t>(n) + 1, 0), row_cols(row_idx_.size());
  for (const std::int64_t i : row_idx_) ++row_ptr[i + 1];
  for (Eigen::Index i = 0; i < n; ++i) row_ptr[i + 1] += row_ptr[i];
  {
    std::vector<std::int64_t> next(row_ptr.begin(), row_ptr.end() - 1);
    for (Eigen::Index j = 0; j < n; ++j) {
      for (std::int64_t p = col_ptr_[j]; p < col_ptr_[j + 1]; ++p) row_cols[next[row_idx_[p]]++] = j;
    }
  }

  // Greedy colouring in natural column order: column j takes the smallest colour not used by an
  // earlier column sharing a row with it. Optimal (2b + 1 colours) for a band of half-width b.
  colour_.assign(static_cast<std::size_t>(n), -1);
  std::vector<Eigen::Index> forbidden_by;  // forbidden_by[c] == j: colour c is taken for column j
  int num_colours = 0;
  for (Eigen::Index j = 0; j < n; ++j) {
    for (std::int64_t p = col_ptr_[j]; p < col_ptr_[j + 1]; ++p) {
      const std::int64_t i = row_idx_[p];
      for (std::int64_t q = row_ptr[i]; q < row_ptr[i + 1]; ++q) {
        const int c = colour_[row_cols[q]];
        if (c >= 0) forbidden_by[c] = j;
      }
    }
    int c = 0;
    while (c < num_colours && forbidden_by[c] == j) ++c;
    if (c == num_colours) {
      ++num_colours;
      forbidden_by.push_back(-1);
    }
    colour_[j] = c;
  }

  colour_ptr_.assign(static_cast<std::size_t>(num_colours) + 1, 0);
  for (const int c : colour_) ++colour_ptr_[c + 1];
  for (int c = 0; c < num_colours; ++c) colour_ptr_[c + 1] += colour_ptr_[c];
  colour_cols_.resize(static_cast<std::size_t>(n));
  {
    std::vector<int> next(colour_ptr_.begin(), colour_ptr_.end() - 1);
    for (Eigen::Index j = 0; j < n; ++j) colour_cols_[next[colour_[j]]++] = static_cast<int>(j);
  }

  y_pert_.resize(n);
  f_pert_.resize(n);
  dy_.setZero(n);
}

Eigen::SparseMatrix<double> SparseFdJacobian::ToSparse(const double* values) const {
  std::vector<Eigen::Triplet<double>> triplets;
  triplets.reserve(row_idx_.size());
  for (Eigen::Index j = 0; j < n_; ++j) {
    for (std::int64_t p = col_ptr_[j]; p < col_ptr_[j + 1]; ++p) {
      triplets.emplace_back(static_cast<Eigen::Index>(row_idx_[p]), j, values[p]);
    }
  }
  Eigen::SparseMatrix<double> J(n_, n_);
  J.setFromTriplets(triplets.begin(), triplets.end());
  return J;
}

}  // namespace cdpm::internal

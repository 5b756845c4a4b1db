#pragma once
/// @file
/// Assembly of element matrices into a global sparse matrix whose pattern is built once.

#include <Eigen/SparseCore>

#include <span>
#include <vector>

#include "entangle/core/types.hpp"

namespace entangle::solver {

using SparseMatrix = Eigen::SparseMatrix<double, Eigen::ColMajor, int>;

/// Builds the compressed-column pattern of sum_e P_e^T K_e P_e for elements whose local
/// unknowns map to global rows (-1: an unknown that is not in the system, e.g. prescribed),
/// and the position of every local entry in the value array, so that assembly is a plain
/// scatter. Both triangles are stored (the LU solver needs them). Elements may have
/// different sizes (beams: 18 unknowns, contact elements: 36).
class SparseAssembler {
public:
  /// `element_dofs` holds `dofs_per_element` global indices per element, flat.
  SparseAssembler(int n_rows, int dofs_per_element, std::span<const int> element_dofs);
  /// Element e has the indices element_dofs[offsets[e] .. offsets[e + 1]).
  SparseAssembler(int n_rows, std::span<const int> element_dofs, std::span<const int> offsets);

  int n_rows() const { return static_cast<int>(matrix_.rows()); }
  /// Sets every stored value to zero (keeps the pattern).
  void zero() { std::fill(matrix_.valuePtr(), matrix_.valuePtr() + matrix_.nonZeros(), 0.0); }
  /// Adds the local matrix of element `e` (column-major, size^2 values).
  void add(int e, const double* local);
  /// Adds `diagonal(i)` to entry (i, i) for every row (the diagonal is always in the pattern).
  void add_diagonal(const VecX& diagonal);
  const SparseMatrix& matrix() const { return matrix_; }

private:
  void build(int n_rows, std::span<const int> element_dofs, std::span<const int> offsets);
  SparseMatrix matrix_;
  std::vector<int> sizes_;                  ///< unknowns of each element
  std::vector<std::size_t> first_position_; ///< start of each element's block in positions_
  std::vector<int> positions_; ///< per element, per local (row, col): value index or -1
  std::vector<int> diagonal_;  ///< value index of each (i, i)
};

} // namespace entangle::solver

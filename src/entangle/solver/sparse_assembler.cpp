#include "entangle/solver/sparse_assembler.hpp"

#include <algorithm>
#include <stdexcept>

namespace entangle::solver {

SparseAssembler::SparseAssembler(int n_rows, int dofs_per_element,
                                 std::span<const int> element_dofs) {
  if (dofs_per_element <= 0 ||
      element_dofs.size() % static_cast<std::size_t>(dofs_per_element) != 0)
    throw std::invalid_argument("SparseAssembler: element dof list size");
  std::vector<int> offsets;
  for (std::size_t k = 0; k <= element_dofs.size(); k += static_cast<std::size_t>(dofs_per_element))
    offsets.push_back(static_cast<int>(k));
  build(n_rows, element_dofs, offsets);
}

SparseAssembler::SparseAssembler(int n_rows, std::span<const int> element_dofs,
                                 std::span<const int> offsets) {
  build(n_rows, element_dofs, offsets);
}

void SparseAssembler::build(int n_rows, std::span<const int> element_dofs,
                            std::span<const int> offsets) {
  matrix_.resize(n_rows, n_rows);
  const auto rows = static_cast<std::size_t>(n_rows);
  const std::size_t n_elements = offsets.empty() ? 0 : offsets.size() - 1;
  sizes_.resize(n_elements);
  first_position_.resize(n_elements);
  std::size_t total = 0;
  for (std::size_t e = 0; e < n_elements; ++e) {
    sizes_[e] = offsets[e + 1] - offsets[e];
    first_position_[e] = total;
    total += static_cast<std::size_t>(sizes_[e]) * static_cast<std::size_t>(sizes_[e]);
  }
  positions_.assign(total, -1);

  // Where each unknown appears: its flat indices into element_dofs, grouped by unknown.
  std::vector<int> incidence_start(rows + 1, 0);
  for (std::size_t e = 0; e < n_elements; ++e)
    for (int k = offsets[e]; k < offsets[e + 1]; ++k)
      if (element_dofs[static_cast<std::size_t>(k)] >= 0)
        ++incidence_start[static_cast<std::size_t>(element_dofs[static_cast<std::size_t>(k)]) + 1];
  for (std::size_t c = 0; c < rows; ++c) incidence_start[c + 1] += incidence_start[c];
  std::vector<int> incidence(static_cast<std::size_t>(incidence_start[rows]));
  {
    std::vector<int> next(incidence_start.begin(), incidence_start.end() - 1);
    for (std::size_t e = 0; e < n_elements; ++e)
      for (int k = offsets[e]; k < offsets[e + 1]; ++k) {
        const int dof = element_dofs[static_cast<std::size_t>(k)];
        if (dof >= 0)
          incidence[static_cast<std::size_t>(next[static_cast<std::size_t>(dof)]++)] = k;
      }
  }
  // The element that holds the flat index k of element_dofs.
  std::vector<int> owner(element_dofs.size());
  for (std::size_t e = 0; e < n_elements; ++e)
    for (int k = offsets[e]; k < offsets[e + 1]; ++k)
      owner[static_cast<std::size_t>(k)] = static_cast<int>(e);

  // Column by column: the rows of every element holding the column's unknown, each once (a
  // stamp per row), sorted; then each local entry's value index from a row -> index map.
  // The diagonal is kept even for an unknown no element touches, so the matrix stays square
  // and a missing stiffness shows as a zero pivot rather than a structural hole.
  std::vector<int> outer(rows + 1, 0);
  std::vector<int> inner;
  inner.reserve(static_cast<std::size_t>(incidence_start[rows]) * 8 + rows);
  std::vector<int> stamp(rows, -1);
  std::vector<int> where(rows, -1);
  diagonal_.resize(rows);
  for (std::size_t c = 0; c < rows; ++c) {
    const auto column = static_cast<int>(c);
    const std::size_t begin = inner.size();
    stamp[c] = column;
    inner.push_back(column);
    for (int a = incidence_start[c]; a < incidence_start[c + 1]; ++a) {
      const auto e = static_cast<std::size_t>(
          owner[static_cast<std::size_t>(incidence[static_cast<std::size_t>(a)])]);
      for (int k = offsets[e]; k < offsets[e + 1]; ++k) {
        const int row = element_dofs[static_cast<std::size_t>(k)];
        if (row >= 0 && stamp[static_cast<std::size_t>(row)] != column) {
          stamp[static_cast<std::size_t>(row)] = column;
          inner.push_back(row);
        }
      }
    }
    std::sort(inner.begin() + static_cast<std::ptrdiff_t>(begin), inner.end());
    outer[c + 1] = static_cast<int>(inner.size());
    for (std::size_t k = begin; k < inner.size(); ++k)
      where[static_cast<std::size_t>(inner[k])] = static_cast<int>(k);
    diagonal_[c] = where[c];
    for (int a = incidence_start[c]; a < incidence_start[c + 1]; ++a) {
      const int flat = incidence[static_cast<std::size_t>(a)];
      const auto e = static_cast<std::size_t>(owner[static_cast<std::size_t>(flat)]);
      const int n = sizes_[e];
      const int j = flat - offsets[e];
      const int* dofs = element_dofs.data() + offsets[e];
      int* pos = positions_.data() + first_position_[e] + static_cast<std::size_t>(j * n);
      for (int i = 0; i < n; ++i)
        if (dofs[i] >= 0) pos[i] = where[static_cast<std::size_t>(dofs[i])];
    }
  }
  matrix_.resizeNonZeros(outer.back());
  std::copy(outer.begin(), outer.end(), matrix_.outerIndexPtr());
  std::copy(inner.begin(), inner.end(), matrix_.innerIndexPtr());
  zero();
}

void SparseAssembler::add(int e, const double* local) {
  const int n = sizes_[static_cast<std::size_t>(e)];
  const int* pos = positions_.data() + first_position_[static_cast<std::size_t>(e)];
  double* values = matrix_.valuePtr();
  for (int k = 0; k < n * n; ++k)
    if (pos[k] >= 0) values[pos[k]] += local[k];
}

void SparseAssembler::add_diagonal(const VecX& diagonal) {
  double* values = matrix_.valuePtr();
  for (std::size_t i = 0; i < diagonal_.size(); ++i)
    values[diagonal_[i]] += diagonal(static_cast<Eigen::Index>(i));
}

} // namespace entangle::solver

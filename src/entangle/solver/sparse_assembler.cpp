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
  const std::size_t n_elements = offsets.empty() ? 0 : offsets.size() - 1;
  // Column lists of row indices, deduplicated.
  std::vector<std::vector<int>> columns(static_cast<std::size_t>(n_rows));
  for (std::size_t e = 0; e < n_elements; ++e) {
    const int* dofs = element_dofs.data() + offsets[e];
    const int n = offsets[e + 1] - offsets[e];
    for (int j = 0; j < n; ++j) {
      if (dofs[j] < 0) continue;
      auto& col = columns[static_cast<std::size_t>(dofs[j])];
      for (int i = 0; i < n; ++i)
        if (dofs[i] >= 0) col.push_back(dofs[i]);
    }
  }
  std::vector<int> outer(static_cast<std::size_t>(n_rows) + 1, 0);
  for (std::size_t c = 0; c < columns.size(); ++c) {
    auto& col = columns[c];
    // Keep the diagonal even for an unknown no element touches, so the matrix stays square
    // and a missing stiffness shows as a zero pivot rather than a structural hole.
    col.push_back(static_cast<int>(c));
    std::sort(col.begin(), col.end());
    col.erase(std::unique(col.begin(), col.end()), col.end());
    outer[c + 1] = outer[c] + static_cast<int>(col.size());
  }
  matrix_.resizeNonZeros(outer.back());
  std::copy(outer.begin(), outer.end(), matrix_.outerIndexPtr());
  int* inner = matrix_.innerIndexPtr();
  diagonal_.resize(columns.size());
  for (std::size_t c = 0; c < columns.size(); ++c) {
    std::copy(columns[c].begin(), columns[c].end(), inner + outer[c]);
    diagonal_[c] = static_cast<int>(
        std::lower_bound(inner + outer[c], inner + outer[c + 1], static_cast<int>(c)) - inner);
  }
  zero();

  sizes_.resize(n_elements);
  first_position_.resize(n_elements);
  std::size_t total = 0;
  for (std::size_t e = 0; e < n_elements; ++e) {
    sizes_[e] = offsets[e + 1] - offsets[e];
    first_position_[e] = total;
    total += static_cast<std::size_t>(sizes_[e]) * static_cast<std::size_t>(sizes_[e]);
  }
  positions_.assign(total, -1);
  for (std::size_t e = 0; e < n_elements; ++e) {
    const int* dofs = element_dofs.data() + offsets[e];
    const int n = sizes_[e];
    int* pos = positions_.data() + first_position_[e];
    for (int j = 0; j < n; ++j) {
      if (dofs[j] < 0) continue;
      const int* begin = inner + outer[static_cast<std::size_t>(dofs[j])];
      const int* end = inner + outer[static_cast<std::size_t>(dofs[j]) + 1];
      for (int i = 0; i < n; ++i) {
        if (dofs[i] < 0) continue;
        pos[j * n + i] = static_cast<int>(std::lower_bound(begin, end, dofs[i]) - inner);
      }
    }
  }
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

#include "entangle/solver/sparse_assembler.hpp"

#include <algorithm>
#include <stdexcept>

namespace entangle::solver {

SparseAssembler::SparseAssembler(int n_rows, int dofs_per_element,
                                 std::span<const int> element_dofs)
    : dofs_per_element_(dofs_per_element), matrix_(n_rows, n_rows) {
  const int n = dofs_per_element;
  if (element_dofs.size() % static_cast<std::size_t>(n) != 0)
    throw std::invalid_argument("SparseAssembler: element dof list size");
  const std::size_t n_elements = element_dofs.size() / static_cast<std::size_t>(n);
  // Column lists of row indices, deduplicated.
  std::vector<std::vector<int>> columns(static_cast<std::size_t>(n_rows));
  for (std::size_t e = 0; e < n_elements; ++e) {
    const int* dofs = element_dofs.data() + e * static_cast<std::size_t>(n);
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
    std::sort(col.begin(), col.end());
    col.erase(std::unique(col.begin(), col.end()), col.end());
    // Keep the diagonal even for an unknown no element touches, so the matrix stays square
    // and a missing stiffness shows as a zero pivot rather than a structural hole.
    if (!std::binary_search(col.begin(), col.end(), static_cast<int>(c))) {
      col.insert(std::lower_bound(col.begin(), col.end(), static_cast<int>(c)),
                 static_cast<int>(c));
    }
    outer[c + 1] = outer[c] + static_cast<int>(col.size());
  }
  matrix_.resizeNonZeros(outer.back());
  std::copy(outer.begin(), outer.end(), matrix_.outerIndexPtr());
  int* inner = matrix_.innerIndexPtr();
  for (std::size_t c = 0; c < columns.size(); ++c)
    std::copy(columns[c].begin(), columns[c].end(), inner + outer[c]);
  zero();

  positions_.assign(n_elements * static_cast<std::size_t>(n * n), -1);
  for (std::size_t e = 0; e < n_elements; ++e) {
    const int* dofs = element_dofs.data() + e * static_cast<std::size_t>(n);
    int* pos = positions_.data() + e * static_cast<std::size_t>(n * n);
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
  const int nn = dofs_per_element_ * dofs_per_element_;
  const int* pos = positions_.data() + static_cast<std::size_t>(e) * static_cast<std::size_t>(nn);
  double* values = matrix_.valuePtr();
  for (int k = 0; k < nn; ++k)
    if (pos[k] >= 0) values[pos[k]] += local[k];
}

} // namespace entangle::solver

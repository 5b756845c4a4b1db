#pragma once
/// @file
/// Sparse direct solvers behind one interface.

#include <memory>
#include <string>

#include "entangle/core/types.hpp"
#include "entangle/solver/sparse_assembler.hpp"

namespace entangle::solver {

/// Factorizes and solves A x = b for a sparse A whose pattern may be reused across calls.
class LinearSolver {
public:
  virtual ~LinearSolver() = default;
  /// Factorizes `a`; the symbolic analysis is redone only when the pattern changed (detected
  /// by a pattern signature). Returns false when `a` is singular for every method tried.
  virtual bool factorize(const SparseMatrix& a, bool symmetric = true) = 0;
  /// Solves with the last successful factorization.
  virtual VecX solve(const VecX& b) const = 0;
  /// Which method the last factorization used ("cholmod-supernodal", "umfpack-lu").
  virtual std::string last_method() const = 0;
};

/// Symmetric tangents: CHOLMOD supernodal Cholesky (AMD/METIS ordering chosen by CHOLMOD);
/// when the matrix is not positive definite (buckling, a Newton iterate off equilibrium)
/// the factorization falls back to UMFPACK LU for that call. Unsymmetric tangents (friction)
/// go to UMFPACK LU directly.
std::unique_ptr<LinearSolver> make_direct_solver();

} // namespace entangle::solver

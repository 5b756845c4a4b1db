#pragma once
/// @file
/// Sparse direct solvers behind one interface.

#include <memory>
#include <string>

#include "entangle/core/types.hpp"
#include "entangle/solver/sparse_assembler.hpp"

namespace entangle::solver {

/// Where a linear solver's time went, accumulated since its creation (wall-clock seconds).
struct LinearSolverStats {
  double analysis_seconds = 0.0;      ///< symbolic analyses (orderings)
  double factorization_seconds = 0.0; ///< numeric factorizations
  double solve_seconds = 0.0;         ///< triangular solves
  long analyses = 0;
  long factorizations = 0;
  long solves = 0;
};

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
  /// Time spent so far (all zero for a solver that does not measure it).
  virtual LinearSolverStats stats() const { return {}; }
};

/// Symmetric tangents: CHOLMOD supernodal Cholesky (AMD/METIS ordering chosen by CHOLMOD);
/// when the matrix is not positive definite (buckling, a Newton iterate off equilibrium)
/// the factorization falls back to UMFPACK LU for that call. Unsymmetric tangents (friction)
/// go to UMFPACK LU directly.
std::unique_ptr<LinearSolver> make_direct_solver();

} // namespace entangle::solver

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
  double krylov_seconds = 0.0;        ///< Krylov iterations around a reused factorization (matrix
                               ///< products and orthogonalization; its solves count in solve)
  long analyses = 0;
  long factorizations = 0;
  long solves = 0;
  long reuses = 0;            ///< solves with an earlier matrix's factorization as preconditioner
  long krylov_iterations = 0; ///< over those
  long krylov_failures = 0;   ///< Krylov solves that did not converge (the matrix factorized)
};

/// Factorizes and solves A x = b for a sparse A whose pattern may be reused across calls.
class LinearSolver {
public:
  virtual ~LinearSolver() = default;
  /// Factorizes `a`; the symbolic analysis is redone only when the pattern changed (detected
  /// by a pattern signature). Returns false when `a` is singular for every method tried.
  virtual bool factorize(const SparseMatrix& a, bool symmetric = true) = 0;
  /// Solves with the last successful factorization (a reusing solver may factorize then).
  virtual VecX solve(const VecX& b) = 0;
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

/// When to reuse a factorization (make_reusing_solver).
struct ReuseSettings {
  int max_iterations = 20;  ///< Krylov iterations before the matrix is factorized afresh
  double tolerance = 1e-10; ///< relative residual of a Krylov solve, ||A x - b|| <= tol ||b||
};

/// A solver that factorizes a matrix only when it must: a matrix of the size of the last
/// factorized one is not factorized; its systems are solved by GMRES (flexible, right
/// preconditioned, without restart) with that factorization as preconditioner, to a relative
/// residual of `tolerance`. Where GMRES needs more than `max_iterations`, the matrix is
/// factorized (and that factorization kept for the next ones); after a solve that needed more
/// than half of them, so is the next matrix. A factorization that fails, or a matrix that is
/// not finite, is reported by factorize() only when the matrix is factorized. Exact to the
/// tolerance: Newton's iterates are those of a direct solve but for round-off.
std::unique_ptr<LinearSolver> make_reusing_solver(std::unique_ptr<LinearSolver> inner,
                                                  ReuseSettings settings = {});

} // namespace entangle::solver

#pragma once
/// @file
/// A Krylov solver for large systems: GMRES preconditioned by the factorization of the
/// matrix's strong part (for fibres: the beams, each fibre chain a band), whose cost grows
/// about linearly with the size, where a direct factorization of the whole coupled matrix
/// grows faster (docs/performance.md, "Scale").

#include <memory>

#include "entangle/solver/linear_solver.hpp"

namespace entangle::solver {

/// Settings of make_iterative_solver.
struct IterativeSettings {
  int restart = 60;         ///< GMRES iterations between restarts
  int max_iterations = 300; ///< in all, before the matrix goes to the direct fallback
  double tolerance = 1e-9;  ///< relative residual, ||A x - b|| <= tol ||b||
};

/// Solves A x = b by restarted flexible GMRES, right-preconditioned by the factorization of
/// the strong part of A: its entries inside `strong_pattern` (a pattern of the caller's: for
/// fibres, the beam elements' couplings; what it leaves out, the contacts between fibres,
/// GMRES takes), made symmetric, (P + P^T) / 2, where A's pattern is structurally symmetric;
/// CHOLMOD supernodal Cholesky, or UMFPACK LU where that part is not positive definite
/// (counted as `shifts` in the stats). The strong part's pattern is the same at every call as
/// long as the strong pattern holds, so its symbolic
/// analysis is done once. With a `coarse_basis` B (columns: coarse modes, e.g. each fibre's
/// translations; zero columns: none) the preconditioner has two levels: after the strong
/// part's solve z = P^-1 r, the correction z += B (B^T A B)^-1 B^T (r - A z), which takes the
/// motions of whole fibres held together by contacts that P alone misses.
///
/// Where GMRES does not reach the tolerance in `max_iterations`, or the strong part cannot be
/// factorized, the matrix is solved by `fallback` (factorized then), and so are the next 4
/// matrices, 8 after a second such event in a row, and so on up to 256: the choice depends on
/// iteration counts only, so it is the same on every run. Exact to the tolerance.
std::unique_ptr<LinearSolver> make_iterative_solver(SparseMatrix strong_pattern,
                                                    SparseMatrix coarse_basis,
                                                    std::unique_ptr<LinearSolver> fallback,
                                                    IterativeSettings settings = {});

} // namespace entangle::solver

#pragma once
/// @file
/// A Krylov solver for large systems: GMRES preconditioned by an incomplete factorization and
/// a coarse correction, whose cost grows more slowly with the size than a direct
/// factorization of the whole contact-coupled matrix (docs/performance.md, "Scale").

#include <memory>

#include "entangle/solver/linear_solver.hpp"

namespace entangle::solver {

/// Settings of make_iterative_solver.
struct IterativeSettings {
  int restart = 60;         ///< GMRES iterations between restarts
  int max_iterations = 300; ///< in all, before the matrix goes to the direct fallback
  double tolerance = 1e-9;  ///< relative residual, ||A x - b|| <= tol ||b||
  /// A solve that stops short of `tolerance` (at max_iterations, or stalled: a restart cycle
  /// that did not halve a residual already below this) is kept when its relative residual is
  /// below this: near round-off the tolerance can be out of reach, and Newton's next iteration
  /// corrects what is left (an inexact Newton step). 0: never kept.
  double accept_tolerance = 1e-6;
  /// The first level of the preconditioner: an incomplete LU of the whole matrix with
  /// threshold dropping (Eigen's IncompleteLUT, Saad's ILUT), or the factorization of the
  /// strong part (the entries inside the strong pattern).
  enum class FirstLevel { ilut, strong_part };
  FirstLevel first_level = FirstLevel::ilut;
  int ilut_fill = 40;                ///< ILUT: entries kept per row, times the row's own
  double ilut_drop_tolerance = 1e-7; ///< ILUT: entries below this times the row's norm dropped
};

/// Solves A x = b by restarted flexible GMRES, right-preconditioned in two levels. The first
/// is, by default (FirstLevel::ilut), an incomplete LU factorization of A (without its
/// explicit zeros off the diagonal, as GMRES's products: the ordering then follows the entries
/// that are there) with threshold
/// dropping (fill and drop tolerance of the settings; its cost grows more slowly with the
/// matrix than the complete factorization's, whose fronts grow with the separators of the
/// contact network; `strong_pattern` is not used then and may be empty); or
/// (FirstLevel::strong_part) the factorization of the strong part of A:
/// its entries inside `strong_pattern` (a pattern of the caller's: for fibres, the beam
/// elements' couplings; what it leaves out, the contacts between fibres, GMRES takes), made
/// symmetric, (P + P^T) / 2, where A's pattern is structurally symmetric, by CHOLMOD
/// supernodal Cholesky, or UMFPACK LU where that part is not positive definite (counted as
/// `shifts` in the stats); its pattern is the same at every call as long as the strong pattern
/// holds, so its symbolic analysis is done once. With a `coarse_basis` B (columns: coarse
/// modes, e.g. each fibre's translations; zero columns: none) the second level follows the
/// first's solve z = M^-1 r: the correction z += B (B^T A B)^-1 B^T (r - A z), for the motions
/// of whole fibres that the first level leaves.
///
/// Below `accept_tolerance`, a restart cycle that does not halve the true residual ends the
/// solve (stalled). A solve that ends short of the tolerance below `accept_tolerance` is kept
/// (counted in `krylov_inexact`). Where GMRES ends above it, or the strong part cannot be
/// factorized, the matrix is solved by `fallback` (factorized then), and so are the next 4
/// matrices, 8 after a second such event in a row, and so on up to 256: the choice depends on
/// iteration counts and residuals only, so it is the same on every run. Exact to the tolerance
/// but for the solves kept short of it. A matrix that does not fit the strong pattern
/// (strong_part) or the coarse basis is a programming error: std::invalid_argument.
std::unique_ptr<LinearSolver> make_iterative_solver(SparseMatrix strong_pattern,
                                                    SparseMatrix coarse_basis,
                                                    std::unique_ptr<LinearSolver> fallback,
                                                    IterativeSettings settings = {});

} // namespace entangle::solver

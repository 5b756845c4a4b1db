#pragma once
/// @file
/// Sparse direct solvers behind one interface.

#include <functional>
#include <limits>
#include <memory>
#include <string>
#include <vector>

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
  long krylov_inexact = 0;    ///< Krylov solves kept short of their tolerance (near round-off)
  long shifts = 0;            ///< diagonal shifts raised to make a symmetric part positive definite
  long padded = 0;         ///< factorizations on an earlier analysis's pattern, which held theirs
  long delayed_pivots = 0; ///< MUMPS's pivots delayed by its threshold test, over the LUs
  /// make_auto_solver: 1 once it went on with the iterative solver (this session, or the
  /// checkpoint it restarted from), 0 before.
  long switched = 0;
};

/// Factorizes and solves A x = b for a sparse A whose pattern may be reused across calls.
class LinearSolver {
public:
  virtual ~LinearSolver() = default;
  /// Factorizes `a`; the symbolic analysis is redone only when the pattern changed (detected
  /// by a pattern signature; a direct LU also keeps its analysis for a pattern within the
  /// analysed one, see make_direct_solver). Returns false when `a` is singular for every
  /// method tried.
  virtual bool factorize(const SparseMatrix& a, bool symmetric = true) = 0;
  /// Solves with the last successful factorization (a reusing solver may factorize then).
  virtual VecX solve(const VecX& b) = 0;
  /// For the next solves: the relative residual ||A x - b|| / ||b|| at which a solver that
  /// iterates (GMRES) may stop, where it is above the solver's own tolerance (the forcing
  /// term of an inexact Newton method); 0: the solver's own tolerance. Direct solves ignore it.
  virtual void set_forcing(double relative_residual) { (void)relative_residual; }
  /// Which method the last factorization used ("cholmod-supernodal", "mumps-lu", "umfpack-lu").
  virtual std::string last_method() const = 0;
  /// Time spent so far (all zero for a solver that does not measure it).
  virtual LinearSolverStats stats() const { return {}; }
  /// What the solver learnt along the path that decides its later choices (empty: nothing),
  /// for a checkpoint: restored, a restarted run makes the choices of one that did not stop.
  virtual std::vector<double> adaptive_state() const { return {}; }
  /// Back to an adaptive_state() (empty, or of another kind of solver: ignored).
  virtual void restore_adaptive_state(const std::vector<double>& state) { (void)state; }
  /// An attempt at an increment starts from a committed state: from here on the solver uses
  /// of its earlier factorizations only what a run restarted from that state would have (an
  /// analysis of the same pattern gives the same ordering), so that a restarted run factorizes
  /// bit for bit as one that did not stop.
  virtual void begin_attempt() {}
  /// Why the last factorize() was declined without being tried (a direct solver whose analysis
  /// estimated more than its DirectLimits); empty where it was not.
  virtual std::string declined() const { return {}; }
};

/// What a direct solver may take on (make_direct_solver): a factorization whose symbolic
/// analysis estimates more memory, or more floating-point operations per entry of the matrix,
/// is declined before its numeric phase (factorize() returns false, declined() says why). The
/// estimates: the factors' entries, 8 bytes each (MUMPS's INFOG(3), CHOLMOD's entries of L),
/// and the operations (MUMPS's RINFOG(1), CHOLMOD's count). UMFPACK's LU is never declined.
/// Counts, not timings: the same choices on every run, a restarted one included.
/// `loading.direct_memory_limit` is in GiB: this many bytes each.
inline constexpr double kBytesPerGiB = 1024.0 * 1024.0 * 1024.0;
struct DirectLimits {
  double memory_bytes = std::numeric_limits<double>::infinity();
  double flops_per_entry = std::numeric_limits<double>::infinity();
};

/// How a direct solver takes an unsymmetric matrix (make_direct_solver).
enum class UnsymmetricMethod {
  lu,            ///< UMFPACK LU
  symmetric_part ///< GMRES preconditioned by the Cholesky factorization of (A + A^T) / 2
};

/// Which library factorizes the LU of a direct solver (make_direct_solver).
enum class LuPackage {
  umfpack, ///< UMFPACK's symmetric strategy without row scaling (SuiteSparse)
  mumps    ///< MUMPS's sequential multifrontal LU (detail::MumpsLu)
};

/// Symmetric tangents: CHOLMOD supernodal Cholesky (AMD/METIS ordering chosen by CHOLMOD);
/// when the matrix is not positive definite (buckling, a Newton iterate off equilibrium)
/// the factorization falls back to the LU for that call (`lu`: MUMPS's by default, or
/// UMFPACK's). Both factorize the matrix without
/// its explicit zeros off the diagonal (the same matrix; its ordering, and the fill, from the
/// entries that are there), the symbolic analysis redone when those change.
///
/// Unsymmetric tangents (friction): the LU, or with `symmetric_part` GMRES (flexible,
/// without restart) to a relative residual of 1e-10 in at most 60 iterations, preconditioned
/// by the CHOLMOD factorization of the symmetric part (A + A^T) / 2. Friction makes a tangent
/// unsymmetric only in the blocks of the sliding contacts, so the symmetric part is close to
/// it; its Cholesky factorization costs about a third of UMFPACK's LU of the same pattern and
/// its solves a tenth of LU's (measured on the paper's sample at 53% strain: 25-30 GMRES
/// iterations to 1e-10, docs/performance.md). Where the symmetric part is not positive
/// definite (compressed fibres: their geometric stiffness), its diagonal is raised by a
/// relative shift (1e-6, tenfold up to 1e-3; the shift that worked is kept and lowered tenfold
/// after 20 factorizations with it): GMRES takes the difference too. Where even that fails,
/// GMRES does not converge, or the solve cost more operations (factorization attempts and
/// GMRES iterations, counted, not timed: the same choices on every run) than an LU would, the
/// next 4 unsymmetric matrices get the LU, 8 after a second such event in a row, and so on up
/// to 256. A pattern that is not structurally symmetric always gets the LU. Exact to the
/// tolerance.
///
/// `limits`: factorizations estimated beyond them are declined (DirectLimits); by default none.
std::unique_ptr<LinearSolver>
make_direct_solver(UnsymmetricMethod unsymmetric = UnsymmetricMethod::lu,
                   LuPackage lu = LuPackage::mumps, DirectLimits limits = {});

/// `loading.linear_solver: auto`: `direct` (a direct solver made with DirectLimits) until it
/// declines a factorization, then, for that matrix and every later one, the solver that
/// `make_large` makes (the iterative one); the switch is logged, kept in adaptive_state() (a
/// restarted run makes it where the run that did not stop made it) and never undone. Its stats
/// add both solvers'.
std::unique_ptr<LinearSolver>
make_auto_solver(std::unique_ptr<LinearSolver> direct,
                 std::function<std::unique_ptr<LinearSolver>()> make_large);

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

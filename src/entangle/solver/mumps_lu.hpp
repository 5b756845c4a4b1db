#pragma once
/// @file
/// MUMPS's sequential multifrontal LU behind the interface of Eigen's sparse factorizations
/// (analyzePattern, factorize, info, solve), for DirectSolver (an implementation detail of
/// solver/).

#include <Eigen/SparseCore>

#include <cstdint>
#include <memory>
#include <vector>

#include "entangle/core/types.hpp"
#include "entangle/solver/sparse_assembler.hpp"

namespace entangle::solver::detail {

/// LU factorization of a square sparse matrix by MUMPS (sequential, Debian's
/// libmumps-seq): an ordering of A + A^T (approximate minimum fill), no column permutation,
/// threshold partial pivoting inside the fronts (MUMPS's default threshold 0.01, delayed
/// pivots where it fails) and no iterative refinement of the solves. MUMPS factorizes
/// D A D, D = diag(w_i^-1/2) with w_i = |a_ii|, or the largest |a_ji| of column i where the
/// diagonal is below 1e-8 of that: the unknowns of a problem in any units come to the same
/// scale. Without it a beam's tangent in SI units (radius 1.5e-5 m: the director rows 1e-10
/// of the centroid ones) failed the threshold test on most diagonal pivots, and the delayed
/// pivots made each factorization 12 times dearer (docs/performance.md, "Session 30").
/// Deterministic: the sequential library runs no threads of its own.
class MumpsLu {
public:
  MumpsLu();
  ~MumpsLu();
  MumpsLu(const MumpsLu&) = delete;
  MumpsLu& operator=(const MumpsLu&) = delete;

  /// The symbolic analysis (ordering, tree) of `a`'s pattern.
  void analyzePattern(const SparseMatrix& a);
  /// The numeric factorization of `a`, whose pattern is the analysed one (analysed again where
  /// the last analysis failed or had another number of entries). Where the workspace that the
  /// analysis estimated is too small, the factorization is tried again with MUMPS's relaxation
  /// ICNTL(14) doubled (up to six times; it stays raised for the next ones). Throws
  /// std::bad_alloc where MUMPS cannot allocate memory.
  void factorize(const SparseMatrix& a);
  /// Success after an analysis that succeeded, and after a factorization that can be solved
  /// with; NumericalIssue where the matrix was found singular; InvalidInput on any other MUMPS
  /// error (a workspace still too small after the retries included), or on a matrix that is
  /// not square or not compressed.
  Eigen::ComputationInfo info() const { return info_; }
  /// x with A x = b, for the last successful factorization.
  VecX solve(const VecX& b);
  /// MUMPS's error code of the last call (INFOG(1); 0 when it succeeded).
  int error() const { return error_; }
  /// Pivots of the last factorization that failed the threshold test where the ordering put
  /// them and were delayed to a later front (INFOG(13)).
  int delayed_pivots() const;
  /// What the last successful analysis estimated for a factorization: the memory of the
  /// factors in bytes (INFOG(3) entries, 8 bytes each: unlike MUMPS's estimate of all its data,
  /// INFOG(17), it does not depend on the relaxation ICNTL(14) raised after a workspace retry,
  /// so a restarted run sees what the run that did not stop saw) and the floating-point
  /// operations of the elimination (RINFOG(1)); 0 before an analysis succeeded.
  double estimated_bytes() const { return estimated_bytes_; }
  double estimated_flops() const { return estimated_flops_; }

private:
  struct Instance;
  void start(); ///< MUMPS's instance, made at the first analysis
  void call(int job);
  /// scale_ from values_ (the matrix as given), then values_ scaled to D A D.
  void scale();
  std::unique_ptr<Instance> mumps_;
  std::vector<int> rows_, columns_;       ///< the pattern, 1-based coordinates in column order
  std::vector<double> values_;            ///< the values of the matrix being factorized, scaled
  std::vector<std::int64_t> diagonal_;    ///< each column's diagonal entry in values_ (-1: none)
  std::vector<std::size_t> column_start_; ///< each column's first entry in values_, then nnz
  VecX scale_;                            ///< D of the factorized D A D
  Eigen::ComputationInfo info_ = Eigen::InvalidInput;
  bool analysed_ = false;
  bool factorized_ = false;
  int error_ = 0;
  double estimated_bytes_ = 0.0;
  double estimated_flops_ = 0.0;
};

} // namespace entangle::solver::detail

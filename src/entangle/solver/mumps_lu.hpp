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
/// libmumps-seq): an ordering of A + A^T (approximate minimum fill), no scaling, no
/// column permutation, threshold partial pivoting inside the fronts (MUMPS's default
/// threshold 0.01, delayed pivots where it fails) and no iterative refinement of the solves.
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

private:
  struct Instance;
  void start(); ///< MUMPS's instance, made at the first analysis
  void call(int job);
  std::unique_ptr<Instance> mumps_;
  std::vector<int> rows_, columns_; ///< the pattern, 1-based coordinates in column order
  std::vector<double> values_;      ///< the values of the matrix being factorized
  Eigen::ComputationInfo info_ = Eigen::InvalidInput;
  bool analysed_ = false;
  bool factorized_ = false;
  int error_ = 0;
};

} // namespace entangle::solver::detail

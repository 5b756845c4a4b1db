#include "entangle/solver/linear_solver.hpp"

#include <Eigen/CholmodSupport>
#include <Eigen/UmfPackSupport>

#include <cstdint>

#include "entangle/core/timer.hpp"

namespace entangle::solver {

namespace {

/// A cheap fingerprint of a sparsity pattern (sizes and a hash of the indices).
std::uint64_t pattern_signature(const SparseMatrix& a) {
  std::uint64_t h = 1469598103934665603ull ^ static_cast<std::uint64_t>(a.rows());
  auto mix = [&h](std::uint64_t v) { h = (h ^ v) * 1099511628211ull; };
  mix(static_cast<std::uint64_t>(a.nonZeros()));
  for (Eigen::Index c = 0; c <= a.outerSize(); ++c)
    mix(static_cast<std::uint64_t>(a.outerIndexPtr()[c]));
  for (Eigen::Index k = 0; k < a.nonZeros(); ++k)
    mix(static_cast<std::uint64_t>(a.innerIndexPtr()[k]));
  return h;
}

class DirectSolver final : public LinearSolver {
public:
  DirectSolver() {
    // Quiet: a non-positive-definite matrix is an expected event handled by the fallback.
    cholesky_.cholmod().print = 0;
  }

  bool factorize(const SparseMatrix& a, bool symmetric) override {
    const std::uint64_t signature = pattern_signature(a);
    if (!symmetric) return factorize_lu(a, signature);
    if (signature != cholesky_pattern_) {
      const ScopedTimer timer(stats_.analysis_seconds);
      ++stats_.analyses;
      cholesky_.analyzePattern(a);
      cholesky_pattern_ = signature;
    }
    {
      const ScopedTimer timer(stats_.factorization_seconds);
      ++stats_.factorizations;
      cholesky_.factorize(a);
    }
    if (cholesky_.info() == Eigen::Success) {
      use_lu_ = false;
      return true;
    }
    return factorize_lu(a, signature);
  }

  bool factorize_lu(const SparseMatrix& a, std::uint64_t signature) {
    if (signature != lu_pattern_) {
      const ScopedTimer timer(stats_.analysis_seconds);
      ++stats_.analyses;
      lu_.analyzePattern(a);
      lu_pattern_ = signature;
    }
    const ScopedTimer timer(stats_.factorization_seconds);
    ++stats_.factorizations;
    lu_.factorize(a);
    use_lu_ = true;
    return lu_.info() == Eigen::Success;
  }

  VecX solve(const VecX& b) const override {
    const ScopedTimer timer(stats_.solve_seconds);
    ++stats_.solves;
    return use_lu_ ? VecX(lu_.solve(b)) : VecX(cholesky_.solve(b));
  }

  LinearSolverStats stats() const override { return stats_; }

  std::string last_method() const override { return use_lu_ ? "umfpack-lu" : "cholmod-supernodal"; }

private:
  Eigen::CholmodSupernodalLLT<SparseMatrix, Eigen::Lower> cholesky_;
  Eigen::UmfPackLU<SparseMatrix> lu_;
  std::uint64_t cholesky_pattern_ = 0;
  std::uint64_t lu_pattern_ = 0;
  bool use_lu_ = false;
  mutable LinearSolverStats stats_; // solve() is const
};

} // namespace

std::unique_ptr<LinearSolver> make_direct_solver() {
  return std::make_unique<DirectSolver>();
}

} // namespace entangle::solver

#include "entangle/solver/linear_solver.hpp"

#include <Eigen/CholmodSupport>
#include <Eigen/UmfPackSupport>

#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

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

  VecX solve(const VecX& b) override {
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
  LinearSolverStats stats_;
};

/// Flexible GMRES (Saad 1993) for A x = b with the right preconditioner M^-1 = `precondition`,
/// from x = 0, at most `max_iterations` iterations (no restart): modified Gram-Schmidt Arnoldi,
/// Givens rotations. Returns the iterations taken and sets `x`, or returns -1 when the
/// relative residual `tolerance` is not reached (x untouched).
template <class Precondition>
int fgmres(const SparseMatrix& a, const VecX& b, const Precondition& precondition,
           int max_iterations, double tolerance, VecX& x) {
  const double beta = b.norm();
  if (!(beta > 0.0)) {
    x = VecX::Zero(b.size());
    return 0;
  }
  const int m = max_iterations;
  std::vector<VecX> v(static_cast<std::size_t>(m + 1)), z(static_cast<std::size_t>(m));
  Eigen::MatrixXd h = Eigen::MatrixXd::Zero(m + 1, m);
  VecX cs = VecX::Zero(m), sn = VecX::Zero(m), g = VecX::Zero(m + 1);
  g(0) = beta;
  v[0] = b / beta;
  for (int j = 0; j < m; ++j) {
    const auto uj = static_cast<std::size_t>(j);
    z[uj] = precondition(v[uj]);
    VecX w = a * z[uj];
    for (int i = 0; i <= j; ++i) {
      h(i, j) = w.dot(v[static_cast<std::size_t>(i)]);
      w -= h(i, j) * v[static_cast<std::size_t>(i)];
    }
    const double w_norm = w.norm();
    h(j + 1, j) = w_norm;
    if (!std::isfinite(w_norm)) return -1;
    for (int i = 0; i < j; ++i) {
      const double t = cs(i) * h(i, j) + sn(i) * h(i + 1, j);
      h(i + 1, j) = -sn(i) * h(i, j) + cs(i) * h(i + 1, j);
      h(i, j) = t;
    }
    const double r = std::hypot(h(j, j), h(j + 1, j));
    if (!(r > 0.0)) return -1;
    cs(j) = h(j, j) / r;
    sn(j) = h(j + 1, j) / r;
    h(j, j) = r;
    h(j + 1, j) = 0.0;
    g(j + 1) = -sn(j) * g(j);
    g(j) = cs(j) * g(j);
    const bool done = std::abs(g(j + 1)) <= tolerance * beta;
    if (done || j + 1 == m) {
      if (!done) return -1;
      const VecX y =
          h.topLeftCorner(j + 1, j + 1).triangularView<Eigen::Upper>().solve(g.head(j + 1));
      x = VecX::Zero(b.size());
      for (int i = 0; i <= j; ++i) x += y(i) * z[static_cast<std::size_t>(i)];
      return j + 1;
    }
    if (!(w_norm > 0.0)) return -1; // breakdown short of the tolerance
    v[uj + 1] = w / w_norm;
  }
  return -1;
}

class ReusingSolver final : public LinearSolver {
public:
  ReusingSolver(std::unique_ptr<LinearSolver> inner, ReuseSettings settings)
      : inner_(std::move(inner)), settings_(settings) {}

  bool factorize(const SparseMatrix& a, bool symmetric) override {
    symmetric_ = symmetric;
    if (factorized_ && !refresh_ && a.rows() == size_) {
      matrix_ = a; // solved against the factorization of an earlier one
      reusing_ = true;
      return true;
    }
    return factorize_now(a);
  }

  VecX solve(const VecX& b) override {
    if (!reusing_) return inner_->solve(b);
    VecX x;
    int iterations = -1;
    {
      // The preconditioner's solves count as the inner solver's solve time, not here.
      const double solves_before = inner_->stats().solve_seconds;
      const Stopwatch clock;
      iterations = fgmres(
          matrix_, b, [this](const VecX& r) { return inner_->solve(r); }, settings_.max_iterations,
          settings_.tolerance, x);
      krylov_seconds_ += clock.seconds() - (inner_->stats().solve_seconds - solves_before);
    }
    if (iterations >= 0) {
      ++reuses_;
      krylov_iterations_ += iterations;
      refresh_ = 2 * iterations > settings_.max_iterations;
      return x;
    }
    // Too far from the factorized matrix: this one is factorized.
    ++failures_;
    factorized_matrix_.swap(matrix_);
    if (!factorize_now(factorized_matrix_))
      return VecX::Constant(b.size(), std::numeric_limits<double>::quiet_NaN());
    return inner_->solve(b);
  }

  std::string last_method() const override {
    return inner_->last_method() + (reusing_ ? "+gmres" : "");
  }

  LinearSolverStats stats() const override {
    LinearSolverStats s = inner_->stats();
    s.krylov_seconds += krylov_seconds_;
    s.reuses += reuses_;
    s.krylov_iterations += krylov_iterations_;
    s.krylov_failures += failures_;
    return s;
  }

private:
  bool factorize_now(const SparseMatrix& a) {
    reusing_ = false;
    refresh_ = false;
    // Its own copy: a factorization may keep pointers to the matrix it was given (UMFPACK
    // refines its solves with it), and the caller's matrix changes before the next solves.
    if (&a != &factorized_matrix_) factorized_matrix_ = a;
    factorized_ = inner_->factorize(factorized_matrix_, symmetric_);
    size_ = a.rows();
    return factorized_;
  }

  std::unique_ptr<LinearSolver> inner_;
  ReuseSettings settings_;
  SparseMatrix factorized_matrix_; ///< the matrix of the factorization
  SparseMatrix matrix_;            ///< the matrix solved against it
  bool symmetric_ = true;
  bool factorized_ = false;
  bool reusing_ = false;
  bool refresh_ = false; ///< factorize the next matrix
  Eigen::Index size_ = -1;
  double krylov_seconds_ = 0.0;
  long reuses_ = 0;
  long krylov_iterations_ = 0;
  long failures_ = 0;
};

} // namespace

std::unique_ptr<LinearSolver> make_direct_solver() {
  return std::make_unique<DirectSolver>();
}

std::unique_ptr<LinearSolver> make_reusing_solver(std::unique_ptr<LinearSolver> inner,
                                                  ReuseSettings settings) {
  return std::make_unique<ReusingSolver>(std::move(inner), settings);
}

} // namespace entangle::solver

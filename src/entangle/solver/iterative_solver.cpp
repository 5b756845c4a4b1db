#include "entangle/solver/iterative_solver.hpp"

#include <Eigen/CholmodSupport>
#include <Eigen/IterativeLinearSolvers>
#include <Eigen/UmfPackSupport>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <utility>
#include <vector>

#include "entangle/core/timer.hpp"
#include "entangle/solver/krylov.hpp"
#include "entangle/solver/runtime.hpp"

namespace entangle::solver {

namespace {

class IterativeSolver final : public LinearSolver {
public:
  IterativeSolver(SparseMatrix strong_pattern, SparseMatrix coarse_basis,
                  std::unique_ptr<LinearSolver> fallback, IterativeSettings settings)
      : strong_pattern_(std::move(strong_pattern)), coarse_basis_(std::move(coarse_basis)),
        fallback_(std::move(fallback)), coarse_solver_(make_direct_solver()), settings_(settings) {
    cholesky_.cholmod().print = 0; // a failed factorization is expected: the LU then
    lu_.umfpackControl()(UMFPACK_IRSTEP) = 0;
    strong_pattern_.makeCompressed();
    coarse_basis_.makeCompressed();
    coarse_basis_t_ = coarse_basis_.transpose();
  }

  bool factorize(const SparseMatrix& a, bool symmetric) override {
    const bool strong_level = settings_.first_level == IterativeSettings::FirstLevel::strong_part;
    if (strong_level && (a.rows() != strong_pattern_.rows() || a.cols() != strong_pattern_.cols()))
      throw std::invalid_argument("iterative solver: the matrix does not fit the strong pattern");
    if (coarse_basis_.cols() > 0 && coarse_basis_.rows() != a.rows())
      throw std::invalid_argument("iterative solver: the matrix does not fit the coarse basis");
    if (strong_level) {
      matrix_ = a;
    } else {
      // Without its explicit zeros (the blocks of contact elements out of contact): the
      // incomplete LU orders the unknowns by the pattern it is given (AMD), and GMRES
      // multiplies by fewer entries (DirectSolver::factorize, docs/performance.md).
      const ScopedTimer timer(strong_stats_.factorization_seconds);
      detail::drop_explicit_zeros(a, matrix_);
    }
    symmetric_ = symmetric;
    if (fallback_for_ > 0) {
      --fallback_for_;
      return use_fallback();
    }
    if (strong_level) {
      const ScopedTimer timer(krylov_seconds_);
      const std::uint64_t signature = detail::pattern_signature(matrix_);
      if (signature != pattern_) {
        build_strong_part();
        pattern_ = signature;
      }
    }
    if (!factorize_strong_part() || !factorize_coarse()) {
      back_off();
      return use_fallback();
    }
    mode_ = Mode::iterative;
    return true;
  }

  VecX solve(const VecX& b) override {
    if (mode_ == Mode::fallback) return fallback_->solve(b);
    VecX x = VecX::Zero(b.size());
    const double b_norm = b.norm();
    if (!(b_norm > 0.0)) return x;
    int total = 0;
    bool converged = false;
    double residual = b_norm;
    const double tolerance = std::max(settings_.tolerance, forcing_);
    {
      // The preconditioner's solves count as solve time (stats()), not here.
      const double solves_before = preconditioner_solve_seconds();
      const Stopwatch clock;
      VecX r = b;
      double last_norm = INFINITY;
      for (;;) {
        const double r_norm = r.norm();
        if (!std::isfinite(r_norm)) break;
        residual = r_norm;
        if (r_norm <= tolerance * b_norm) {
          converged = true;
          break;
        }
        if (total >= settings_.max_iterations) break;
        // Within the acceptance, a cycle that did not halve the residual: stalled (round-off).
        if (r_norm <= settings_.accept_tolerance * b_norm && !(r_norm < 0.5 * last_norm)) break;
        last_norm = r_norm;
        const int cycle = std::min(settings_.restart, settings_.max_iterations - total);
        VecX dx;
        const int taken = detail::fgmres(
            matrix_, r, [this](const VecX& v) { return precondition(v); }, cycle,
            tolerance * b_norm / r_norm, dx, true);
        if (dx.size() != b.size() || !dx.allFinite()) break; // breakdown
        x += dx;
        total += taken >= 0 ? taken : cycle;
        r = b - matrix_ * x; // the true residual, not GMRES's estimate
      }
      krylov_seconds_ += clock.seconds() - (preconditioner_solve_seconds() - solves_before);
    }
    krylov_iterations_ += total;
    // Short of the tolerance but close (round-off): kept, Newton corrects the rest.
    const bool kept =
        !converged && x.allFinite() && residual <= settings_.accept_tolerance * b_norm;
    spdlog::debug(
        "      gmres: {} iterations, relative residual {:.2e}, {}", total, residual / b_norm,
        converged ? "converged" : (kept ? "kept short of the tolerance" : "to the fallback"));
    if (converged || kept) {
      ++reuses_;
      if (kept) ++inexact_;
      backoff_ = kBackoff;
      return x;
    }
    // The preconditioner is too far from the matrix: the direct solver, now and for a while.
    ++failures_;
    back_off();
    if (!use_fallback()) return VecX::Constant(b.size(), std::numeric_limits<double>::quiet_NaN());
    return fallback_->solve(b);
  }

  void set_forcing(double relative_residual) override {
    forcing_ = relative_residual;
    fallback_->set_forcing(relative_residual);
  }

  std::string declined() const override { return fallback_->declined(); }

  std::string last_method() const override {
    if (mode_ == Mode::fallback) return fallback_->last_method();
    if (settings_.first_level == IterativeSettings::FirstLevel::ilut) return "gmres+ilut";
    return strong_lu_ ? "gmres+strong-part-umfpack-lu" : "gmres+strong-part-cholmod";
  }

  LinearSolverStats stats() const override {
    LinearSolverStats s = fallback_->stats();
    for (const LinearSolverStats& p : {strong_stats_, coarse_solver_->stats()}) {
      s.analysis_seconds += p.analysis_seconds;
      s.factorization_seconds += p.factorization_seconds;
      s.solve_seconds += p.solve_seconds;
      s.krylov_seconds += p.krylov_seconds;
      s.analyses += p.analyses;
      s.factorizations += p.factorizations;
      s.solves += p.solves;
      s.padded += p.padded;
      s.delayed_pivots += p.delayed_pivots;
    }
    s.krylov_seconds += krylov_seconds_;
    s.shifts += strong_stats_.shifts;
    s.reuses += reuses_;
    s.krylov_iterations += krylov_iterations_;
    s.krylov_failures += failures_;
    s.krylov_inexact += inexact_;
    return s;
  }

  std::vector<double> adaptive_state() const override {
    std::vector<double> state{kStateTag, static_cast<double>(fallback_for_),
                              static_cast<double>(backoff_)};
    const std::vector<double> inner = fallback_->adaptive_state();
    state.insert(state.end(), inner.begin(), inner.end());
    return state;
  }

  void restore_adaptive_state(const std::vector<double>& state) override {
    if (state.size() < kOwnState || state[0] != kStateTag) return;
    fallback_for_ = static_cast<int>(state[1]);
    backoff_ = static_cast<int>(state[2]);
    fallback_->restore_adaptive_state(std::vector<double>(state.begin() + kOwnState, state.end()));
  }

  void begin_attempt() override {
    fallback_->begin_attempt();
    coarse_solver_->begin_attempt();
  }

private:
  enum class Mode { iterative, fallback };
  static constexpr double kStateTag = 3.0; ///< the first entry of adaptive_state()
  static constexpr int kBackoff = 4;
  static constexpr int kMaxBackoff = 256;
  static constexpr std::size_t kOwnState = 3; ///< entries of adaptive_state() before the fallback's

  /// The strong part's factorization: CHOLMOD supernodal Cholesky, or where the strong part is
  /// not positive definite UMFPACK's LU (without iterative refinement: a preconditioner needs
  /// none). Each pattern is analysed once per strong pattern. (A shifted Cholesky instead of
  /// the LU made GMRES fail on the paper's material: docs/performance.md, "Scale".)
  bool factorize_strong_part() {
    if (settings_.first_level == IterativeSettings::FirstLevel::ilut) {
      const ScopedTimer timer(strong_stats_.factorization_seconds);
      ++strong_stats_.factorizations;
      ilut_.setFillfactor(settings_.ilut_fill);
      ilut_.setDroptol(settings_.ilut_drop_tolerance);
      ilut_.compute(matrix_);
      return ilut_.info() == Eigen::Success;
    }
    fill_strong_part();
    if (detail::analyse_and_factorize(cholesky_, cholesky_analysed_, strong_,
                                      strong_pattern_signature_, strong_stats_)) {
      strong_lu_ = false;
      return true;
    }
    ++strong_stats_.shifts; // counted as a fallback of the strong part
    strong_lu_ = true;
    return detail::analyse_and_factorize(lu_, lu_analysed_, strong_, strong_pattern_signature_,
                                         strong_stats_);
  }

  VecX strong_solve(const VecX& r) {
    const ScopedTimer timer(strong_stats_.solve_seconds);
    ++strong_stats_.solves;
    if (settings_.first_level == IterativeSettings::FirstLevel::ilut) return ilut_.solve(r);
    return strong_lu_ ? VecX(lu_.solve(r)) : VecX(cholesky_.solve(r));
  }

  /// The two-level preconditioner: the strong part's solve, then the coarse correction of
  /// what it leaves, z += B (B^T A B)^-1 B^T (r - A z).
  VecX precondition(const VecX& r) {
    VecX z = strong_solve(r);
    if (coarse_basis_.cols() == 0) return z;
    const VecX q = r - matrix_ * z;
    z += coarse_basis_ * coarse_solver_->solve(coarse_basis_t_ * q);
    return z;
  }

  /// B^T A B and its factorization (none without a coarse basis).
  bool factorize_coarse() {
    if (coarse_basis_.cols() == 0) return true;
    {
      const ScopedTimer timer(krylov_seconds_);
      coarse_ = SparseMatrix(coarse_basis_t_ * SparseMatrix(matrix_ * coarse_basis_));
      coarse_.makeCompressed();
    }
    return coarse_solver_->factorize(coarse_, symmetric_);
  }

  double preconditioner_solve_seconds() const {
    return strong_stats_.solve_seconds + coarse_solver_->stats().solve_seconds;
  }

  bool use_fallback() {
    mode_ = Mode::fallback;
    return fallback_->factorize(matrix_, symmetric_);
  }

  void back_off() {
    fallback_for_ = backoff_;
    backoff_ = std::min(2 * backoff_, kMaxBackoff);
  }

  /// The pattern of the strong part: matrix_'s entries inside strong_pattern_, column by column
  /// (both sorted), and where each comes from in matrix_'s values.
  void build_strong_part() {
    transpose_ = detail::transpose_map(matrix_);
    const Eigen::Index n = matrix_.cols();
    const int* a_outer = matrix_.outerIndexPtr();
    const int* a_inner = matrix_.innerIndexPtr();
    const int* s_outer = strong_pattern_.outerIndexPtr();
    const int* s_inner = strong_pattern_.innerIndexPtr();
    std::vector<int> outer(static_cast<std::size_t>(n) + 1, 0);
    std::vector<int> inner;
    source_.clear();
    for (Eigen::Index j = 0; j < n; ++j) {
      // Rows of matrix_ may be unsorted only where transpose_map gave up; search the strong
      // column then (sorted: strong_pattern_ is compressed from sorted insertions or not, so
      // sort a copy).
      std::vector<int> strong_rows(s_inner + s_outer[j], s_inner + s_outer[j + 1]);
      std::sort(strong_rows.begin(), strong_rows.end());
      for (int k = a_outer[j]; k < a_outer[j + 1]; ++k)
        if (std::binary_search(strong_rows.begin(), strong_rows.end(), a_inner[k])) {
          inner.push_back(a_inner[k]);
          source_.push_back(k);
        }
      outer[static_cast<std::size_t>(j) + 1] = static_cast<int>(inner.size());
    }
    strong_.resize(n, n);
    strong_.resizeNonZeros(static_cast<Eigen::Index>(inner.size()));
    std::copy(outer.begin(), outer.end(), strong_.outerIndexPtr());
    std::copy(inner.begin(), inner.end(), strong_.innerIndexPtr());
    strong_pattern_signature_ = detail::pattern_signature(strong_);
  }

  /// The strong part's values: (A + A^T) / 2 (A where its pattern is not structurally
  /// symmetric).
  void fill_strong_part() {
    const ScopedTimer timer(krylov_seconds_);
    const double* v = matrix_.valuePtr();
    double* s = strong_.valuePtr();
    for (Eigen::Index j = 0; j < strong_.outerSize(); ++j)
      for (int p = strong_.outerIndexPtr()[j]; p < strong_.outerIndexPtr()[j + 1]; ++p) {
        const auto k = static_cast<std::size_t>(source_[static_cast<std::size_t>(p)]);
        s[p] =
            transpose_.empty() ? v[k] : 0.5 * (v[k] + v[static_cast<std::size_t>(transpose_[k])]);
      }
  }

  SparseMatrix strong_pattern_;
  SparseMatrix coarse_basis_;   ///< B: columns of coarse modes (none: one level)
  SparseMatrix coarse_basis_t_; ///< B^T
  std::unique_ptr<LinearSolver> fallback_;
  Eigen::CholmodSupernodalLLT<SparseMatrix, Eigen::Lower> cholesky_; ///< of the strong part
  Eigen::UmfPackLU<SparseMatrix> lu_;      ///< of the strong part, where cholesky_ fails
  bool strong_lu_ = false;                 ///< the strong part's factorization is lu_
  Eigen::IncompleteLUT<double, int> ilut_; ///< the first level with FirstLevel::ilut
  std::uint64_t cholesky_analysed_ = 0;
  std::uint64_t lu_analysed_ = 0;
  std::unique_ptr<LinearSolver> coarse_solver_;
  SparseMatrix coarse_; ///< B^T A B
  IterativeSettings settings_;
  SparseMatrix matrix_; ///< the matrix being solved
  bool symmetric_ = true;
  SparseMatrix strong_; ///< its strong part
  std::uint64_t strong_pattern_signature_ = 0;
  LinearSolverStats strong_stats_;
  std::uint64_t pattern_ = 0;           ///< matrix_'s pattern that strong_ was built for
  std::vector<Eigen::Index> transpose_; ///< of that pattern (empty: not structurally symmetric)
  std::vector<int> source_;             ///< per strong_ entry, its index in matrix_'s values
  Mode mode_ = Mode::iterative;
  int fallback_for_ = 0; ///< matrices left that go to the fallback directly
  int backoff_ = kBackoff;
  double forcing_ = 0.0; ///< set_forcing
  double krylov_seconds_ = 0.0;
  long reuses_ = 0;
  long krylov_iterations_ = 0;
  long failures_ = 0;
  long inexact_ = 0;
};

} // namespace

std::unique_ptr<LinearSolver> make_iterative_solver(SparseMatrix strong_pattern,
                                                    SparseMatrix coarse_basis,
                                                    std::unique_ptr<LinearSolver> fallback,
                                                    IterativeSettings settings) {
  keep_freed_memory_for_reuse();
  return std::make_unique<IterativeSolver>(std::move(strong_pattern), std::move(coarse_basis),
                                           std::move(fallback), settings);
}

} // namespace entangle::solver

#include "entangle/solver/linear_solver.hpp"

#include <Eigen/CholmodSupport>
#include <Eigen/UmfPackSupport>
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include "entangle/core/timer.hpp"
#include "entangle/solver/krylov.hpp"
#include "entangle/solver/mumps_lu.hpp"
#include "entangle/solver/runtime.hpp"

namespace entangle::solver {

namespace {

class DirectSolver final : public LinearSolver {
public:
  DirectSolver(UnsymmetricMethod unsymmetric, LuPackage lu, DirectLimits limits)
      : unsymmetric_(unsymmetric), package_(lu), limits_(limits) {
    // Quiet: a non-positive-definite matrix is an expected event handled by the fallback.
    cholesky_.cholmod().print = 0;
    // No iterative refinement of the LU's solves: Newton's next iteration corrects what is
    // left of round-off, and UMFPACK's refinement (a residual with A and a solve per step, up
    // to 2) took about four fifths of the solve time (docs/performance.md, "Session 12").
    lu_.umfpackControl()(UMFPACK_IRSTEP) = 0;
    // The tangents are structurally symmetric, their values nearly so (friction): UMFPACK's
    // symmetric strategy (an ordering of A + A^T, diagonal pivots where they pass the
    // threshold test, off the diagonal otherwise) without row scaling. Measured on the
    // paper's sample (docs/performance.md, "Session 25"): 6.65 ms a factorization against 7.35
    // over its first 400 increments; on twelve of its tangents from 5% to 90% strain alone,
    // 23% faster, the solves' residuals the same. The threshold test keeps the pivoting
    // stable without the scaling (DirectSolver.LuPivotsOffTheDiagonalOnBadlyScaledUnknowns).
    lu_.umfpackControl()(UMFPACK_STRATEGY) = UMFPACK_STRATEGY_SYMMETRIC;
    lu_.umfpackControl()(UMFPACK_SCALE) = UMFPACK_SCALE_NONE;
  }

  bool factorize(const SparseMatrix& given, bool symmetric) override {
    // The factorizations take the matrix without its explicit zeros: the contact elements out
    // of contact leave their blocks in the pattern (ContactSet keeps them for the increment)
    // with zero values, and in the pattern they couple the fibres into the network whose
    // separators make the fronts dense (docs/performance.md, "Session 24"). Their pattern
    // changes as contacts open and close, and with it the symbolic analysis is redone (an
    // entry kept once not zero until the pattern given changed cost more in fill than it
    // saved in analyses), but for the LU where the new pattern lies within the analysed one
    // (factorize_lu). The diagonal stays, zero or not (SparseAssembler). The symmetric
    // part's GMRES needs the whole pattern (structurally symmetric).
    declined_.clear();
    const bool split = !symmetric && unsymmetric_ == UnsymmetricMethod::symmetric_part;
    if (!split) {
      const ScopedTimer timer(stats_.factorization_seconds);
      detail::drop_explicit_zeros(given, pruned_);
    }
    const SparseMatrix& a = split ? given : pruned_;
    const std::uint64_t signature = detail::pattern_signature(a);
    mode_ = Mode::cholesky;
    if (!symmetric) {
      if (unsymmetric_ == UnsymmetricMethod::symmetric_part && lu_only_for_ == 0 &&
          factorize_split(a, signature))
        return true;
      if (!declined_.empty()) return false;
      if (lu_only_for_ > 0) --lu_only_for_;
      return factorize_lu(a, signature);
    }
    if (factorize_cholesky(a, signature)) return true;
    if (!declined_.empty()) return false;
    return factorize_lu(a, signature);
  }

  std::string declined() const override { return declined_; }

  VecX solve(const VecX& b) override {
    if (mode_ == Mode::split) {
      VecX x;
      int iterations = -1;
      {
        const double solves_before = stats_.solve_seconds;
        const Stopwatch clock;
        iterations = detail::fgmres(
            matrix_, b,
            [this](const VecX& r) {
              const ScopedTimer timer(stats_.solve_seconds);
              ++stats_.solves;
              return VecX(cholesky_.solve(r));
            },
            kSplitIterations, std::max(kSplitTolerance, forcing_), x);
        stats_.krylov_seconds += clock.seconds() - (stats_.solve_seconds - solves_before);
      }
      if (iterations >= 0) {
        ++stats_.reuses;
        stats_.krylov_iterations += iterations;
        if (split_cost(iterations) > kLuCost * cholesky_.cholmod().fl)
          back_off();
        else
          backoff_ = kBackoff;
        return x;
      }
      // The symmetric part is too far from the matrix: LU, now and for a while.
      ++stats_.krylov_failures;
      back_off();
      if (!factorize_lu(matrix_, split_pattern_))
        return VecX::Constant(b.size(), std::numeric_limits<double>::quiet_NaN());
    }
    const ScopedTimer timer(stats_.solve_seconds);
    ++stats_.solves;
    if (mode_ != Mode::lu) return VecX(cholesky_.solve(b));
    return package_ == LuPackage::mumps ? mumps_.solve(b) : VecX(lu_.solve(b));
  }

  LinearSolverStats stats() const override { return stats_; }
  void set_forcing(double relative_residual) override { forcing_ = relative_residual; }

  std::vector<double> adaptive_state() const override {
    if (unsymmetric_ != UnsymmetricMethod::symmetric_part) return {};
    return {kStateTag, shift_, static_cast<double>(since_shift_change_),
            static_cast<double>(lu_only_for_), static_cast<double>(backoff_)};
  }

  void restore_adaptive_state(const std::vector<double>& state) override {
    if (unsymmetric_ != UnsymmetricMethod::symmetric_part || state.size() != 5 ||
        state[0] != kStateTag)
      return;
    shift_ = state[1];
    since_shift_change_ = static_cast<int>(state[2]);
    lu_only_for_ = static_cast<int>(state[3]);
    backoff_ = static_cast<int>(state[4]);
  }

  void begin_attempt() override { anchor_ = true; }

  std::string last_method() const override {
    switch (mode_) {
    case Mode::lu:
      return package_ == LuPackage::mumps ? "mumps-lu" : "umfpack-lu";
    case Mode::split:
      return "cholmod-symmetric-part+gmres";
    default:
      return "cholmod-supernodal";
    }
  }

private:
  enum class Mode { cholesky, lu, split };
  static constexpr double kStateTag = 1.0; ///< the first entry of adaptive_state()
  static constexpr int kSplitIterations = 100;
  static constexpr double kSplitTolerance = 1e-10;
  /// Unsymmetric factorizations that go to the LU after the symmetric part did not pay:
  /// kBackoff, doubled at each such event in a row up to kMaxBackoff.
  static constexpr int kBackoff = 4;
  static constexpr int kMaxBackoff = 256;
  /// The LU's cost in units of the Cholesky factorization's floating-point operations
  /// (measured on the paper's sample: UMFPACK does 1.4 times CHOLMOD's operations, at about
  /// half the rate).
  static constexpr double kLuCost = 3.0;
  /// How much faster the operations of the GMRES iterations run than those of a factorization
  /// (measured there: triangular solves, products and orthogonalization at about 2.8 GFlop/s,
  /// the supernodal factorization at about 1).
  static constexpr double kIterationSpeed = 3.0;
  static constexpr double kMinShift = 1e-6; ///< relative to |diagonal|
  static constexpr double kMaxShift = 1e-3;
  static constexpr int kShiftRelax = 20; ///< factorizations before the shift is lowered
  /// The largest share of the LU's analysed pattern that a matrix factorized on it may lack
  /// (factorize_lu). Measured on the same tangents of the paper's sample (docs/performance.md,
  /// "Session 29"): 0.3, 1 and 3% saved 5, 8 and 9% of the analyses' and factorizations'
  /// time, the factorizations themselves no dearer at 3%; on the 1000-fibre box 8% at 3%.
  static constexpr double kMaxMissing = 0.03;

  /// The operations of a solve by the symmetric part: its factorization attempts and the
  /// GMRES iterations (a triangular solve pair, a product with A, the orthogonalization).
  /// Counted, not timed, so that the choice of method is the same on every run.
  double split_cost(int iterations) { // not const: Eigen gives cholmod() only so
    const auto& c = cholesky_.cholmod();
    const double n = static_cast<double>(matrix_.rows());
    const double per_iteration =
        4.0 * c.lnz + 2.0 * static_cast<double>(matrix_.nonZeros()) + 2.0 * iterations * n;
    return split_attempts_ * c.fl + iterations * per_iteration / kIterationSpeed;
  }

  void back_off() {
    lu_only_for_ = backoff_;
    backoff_ = std::min(2 * backoff_, kMaxBackoff);
  }

  /// Whether a factorization of `a` whose analysis estimated `bytes` and `flops` is within
  /// limits_; where it is not, declined_ says so.
  bool fits(const char* what, const SparseMatrix& a, double bytes, double flops) {
    const double entries = std::max<double>(1.0, static_cast<double>(a.nonZeros()));
    if (stats_.analyses != logged_analyses_) {
      logged_analyses_ = stats_.analyses;
      spdlog::debug("direct solver: {} analysed, {} unknowns, {} entries: {:.3g} GiB of factors "
                    "and {:.3g} operations estimated, {:.0f} an entry",
                    what, a.rows(), a.nonZeros(), bytes / kBytesPerGiB, flops, flops / entries);
    }
    if (bytes <= limits_.memory_bytes && flops <= limits_.flops_per_entry * entries) return true;
    declined_ =
        fmt::format("the {} of {} unknowns ({} entries): its analysis estimated {:.3g} GiB "
                    "of factors and {:.3g} operations, {:.0f} an entry (limits: {:.3g} "
                    "GiB, {:.0f} an entry)",
                    what, a.rows(), a.nonZeros(), bytes / kBytesPerGiB, flops, flops / entries,
                    limits_.memory_bytes / kBytesPerGiB, limits_.flops_per_entry);
    return false;
  }

  bool factorize_cholesky(const SparseMatrix& a, std::uint64_t signature) {
    // CHOLMOD's analysis counts the entries of L and the operations of its factorization.
    if (!detail::analyse_and_factorize(cholesky_, cholesky_pattern_, a, signature, stats_, [&] {
          auto& c = cholesky_.cholmod();
          return fits("Cholesky factorization", a, 8.0 * c.lnz, c.fl);
        }))
      return false;
    mode_ = Mode::cholesky;
    return true;
  }

  /// The Cholesky factorization of the symmetric part (A + A^T) / 2, as the preconditioner
  /// of GMRES on A; false (and LU for a while) where that part is not positive definite.
  bool factorize_split(const SparseMatrix& a, std::uint64_t signature) {
    {
      const ScopedTimer timer(stats_.factorization_seconds);
      if (signature != split_pattern_) {
        transpose_ = detail::transpose_map(a);
        split_pattern_ = signature;
      }
      if (transpose_.empty()) return false; // not structurally symmetric: LU
      matrix_ = a;
    }
    // From the shift that made the last one positive definite (lowered tenfold after
    // kShiftRelax successes with it), raised tenfold while the factorization fails; a symmetric
    // part that fails at the largest shift leaves it there, so that the next try costs one
    // factorization.
    if (shift_ > 0.0 && since_shift_change_ >= kShiftRelax) {
      shift_ = shift_ > kMinShift ? 0.1 * shift_ : 0.0;
      since_shift_change_ = 0;
    }
    split_attempts_ = 0;
    for (;;) {
      shifted_symmetric_part(a, shift_);
      ++split_attempts_;
      if (factorize_cholesky(symmetric_part_, signature)) break;
      if (!declined_.empty()) return false;
      since_shift_change_ = 0;
      if (shift_ >= kMaxShift) {
        back_off();
        return false;
      }
      shift_ = shift_ > 0.0 ? 10.0 * shift_ : kMinShift;
      ++stats_.shifts;
    }
    ++since_shift_change_;
    mode_ = Mode::split;
    return true;
  }

  /// symmetric_part_ = (A + A^T) / 2 + shift |diag| on a's pattern (structurally symmetric).
  void shifted_symmetric_part(const SparseMatrix& a, double shift) {
    const ScopedTimer timer(stats_.factorization_seconds);
    symmetric_part_ = a;
    const double* v = a.valuePtr();
    double* sv = symmetric_part_.valuePtr();
    for (std::size_t k = 0; k < transpose_.size(); ++k) {
      const auto t = static_cast<std::size_t>(transpose_[k]);
      sv[k] = t == k ? v[k] * (1.0 + shift * (v[k] < 0.0 ? -1.0 : 1.0)) : 0.5 * (v[k] + v[t]);
    }
  }

  bool factorize_lu(const SparseMatrix& a, std::uint64_t signature) {
    mode_ = Mode::lu;
    // A pattern within the analysed one (contacts opened since) is factorized on it, the
    // entries it lacks as zeros, without an analysis (docs/theory.md section 3).
    // The first LU of an attempt (begin_attempt) is not padded: the pattern it analyses, or
    // the analysed one it has, is the one later matrices may be padded to (a restarted run
    // analyses it too).
    const bool first = anchor_;
    anchor_ = false;
    bool padded = false;
    if (!first && signature != lu_pattern_ && lu_pattern_ != 0) {
      const ScopedTimer timer(stats_.factorization_seconds);
      padded = detail::pad_to_pattern(a, lu_analysed_, kMaxMissing);
    }
    if (padded) ++stats_.padded;
    if (!padded && (first || signature != lu_pattern_)) lu_analysed_ = a;
    const SparseMatrix& m = padded ? lu_analysed_ : a;
    const std::uint64_t pattern = padded ? lu_pattern_ : signature;
    if (package_ != LuPackage::mumps)
      return detail::analyse_and_factorize(lu_, lu_pattern_, m, pattern, stats_);
    const bool factorized =
        detail::analyse_and_factorize(mumps_, lu_pattern_, m, pattern, stats_, [&] {
          return fits("LU", m, mumps_.estimated_bytes(), mumps_.estimated_flops());
        });
    if (declined_.empty()) stats_.delayed_pivots += mumps_.delayed_pivots();
    return factorized;
  }

  UnsymmetricMethod unsymmetric_;
  LuPackage package_;
  DirectLimits limits_;
  std::string declined_;     ///< why the last factorize() was declined (empty: it was not)
  long logged_analyses_ = 0; ///< stats_.analyses when fits() last logged its estimates
  Eigen::CholmodSupernodalLLT<SparseMatrix, Eigen::Lower> cholesky_;
  Eigen::UmfPackLU<SparseMatrix> lu_; ///< LuPackage::umfpack
  detail::MumpsLu mumps_;             ///< LuPackage::mumps
  std::uint64_t cholesky_pattern_ = 0;
  std::uint64_t lu_pattern_ = 0;
  std::uint64_t split_pattern_ = 0;
  std::vector<Eigen::Index> transpose_; ///< of split_pattern_
  SparseMatrix matrix_;                 ///< the unsymmetric matrix GMRES solves
  SparseMatrix symmetric_part_;
  SparseMatrix pruned_;      ///< the matrix given to factorize() without its explicit zeros
  SparseMatrix lu_analysed_; ///< of the LU's last analysis (its pattern; values padded)
  bool anchor_ = true;       ///< the next LU sets lu_analysed_ (begin_attempt)
  int lu_only_for_ = 0;      ///< unsymmetric factorizations left that go to LU directly
  int backoff_ = kBackoff;
  int split_attempts_ = 0; ///< Cholesky factorizations of the last symmetric part
  double shift_ = 0.0;     ///< of the symmetric part's diagonal, relative
  int since_shift_change_ = 0;
  Mode mode_ = Mode::cholesky;
  double forcing_ = 0.0; ///< set_forcing
  LinearSolverStats stats_;
};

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
      iterations = detail::fgmres(
          matrix_, b, [this](const VecX& r) { return inner_->solve(r); }, settings_.max_iterations,
          std::max(settings_.tolerance, forcing_), x);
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

  std::vector<double> adaptive_state() const override { return inner_->adaptive_state(); }
  void set_forcing(double relative_residual) override {
    forcing_ = relative_residual;
    inner_->set_forcing(relative_residual);
  }
  void restore_adaptive_state(const std::vector<double>& state) override {
    inner_->restore_adaptive_state(state);
  }
  void begin_attempt() override {
    inner_->begin_attempt();
    refresh_ = true; // nor a factorization of before the attempt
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
  double forcing_ = 0.0; ///< set_forcing
  double krylov_seconds_ = 0.0;
  long reuses_ = 0;
  long krylov_iterations_ = 0;
  long failures_ = 0;
};

/// a + b, field by field.
LinearSolverStats combined(LinearSolverStats a, const LinearSolverStats& b) {
  a.analysis_seconds += b.analysis_seconds;
  a.factorization_seconds += b.factorization_seconds;
  a.solve_seconds += b.solve_seconds;
  a.krylov_seconds += b.krylov_seconds;
  a.analyses += b.analyses;
  a.factorizations += b.factorizations;
  a.solves += b.solves;
  a.reuses += b.reuses;
  a.krylov_iterations += b.krylov_iterations;
  a.krylov_failures += b.krylov_failures;
  a.krylov_inexact += b.krylov_inexact;
  a.shifts += b.shifts;
  a.padded += b.padded;
  a.delayed_pivots += b.delayed_pivots;
  a.switched += b.switched;
  return a;
}

class AutoSolver final : public LinearSolver {
public:
  AutoSolver(std::unique_ptr<LinearSolver> direct,
             std::function<std::unique_ptr<LinearSolver>()> make_large)
      : direct_(std::move(direct)), make_large_(std::move(make_large)) {}

  bool factorize(const SparseMatrix& a, bool symmetric) override {
    if (!large_) {
      if (direct_->factorize(a, symmetric)) return true;
      const std::string why = direct_->declined();
      if (why.empty()) return false;
      spdlog::info("linear solver: the direct one declined {}; the iterative one from here on",
                   why);
      switch_to_large();
      large_->begin_attempt();
    }
    return large_->factorize(a, symmetric);
  }

  VecX solve(const VecX& b) override { return active().solve(b); }
  void set_forcing(double relative_residual) override {
    forcing_ = relative_residual;
    active().set_forcing(relative_residual);
  }
  std::string last_method() const override {
    return large_ ? large_->last_method() : direct_->last_method();
  }
  LinearSolverStats stats() const override {
    if (!large_) return direct_->stats();
    LinearSolverStats s = combined(direct_stats_, large_->stats());
    s.switched = 1;
    return s;
  }
  std::vector<double> adaptive_state() const override {
    std::vector<double> state{kStateTag, large_ ? 1.0 : 0.0};
    const std::vector<double> inner = active().adaptive_state();
    state.insert(state.end(), inner.begin(), inner.end());
    return state;
  }
  void restore_adaptive_state(const std::vector<double>& state) override {
    if (!state.empty() && state[0] == kIterativeTag) {
      // A checkpoint of a version whose `auto` had taken the iterative solver: it goes on.
      if (!large_) switch_to_large();
      large_->restore_adaptive_state(state);
      return;
    }
    if (state.size() < 2 || state[0] != kStateTag) {
      active().restore_adaptive_state(state); // of another kind: ignored there
      return;
    }
    if (state[1] != 0.0 && !large_) switch_to_large();
    active().restore_adaptive_state(std::vector<double>(state.begin() + 2, state.end()));
  }
  void begin_attempt() override { active().begin_attempt(); }
  std::string declined() const override { return active().declined(); }

private:
  /// The first entry of adaptive_state() (DirectSolver's is 1, the iterative solver's 3).
  static constexpr double kStateTag = 4.0;
  static constexpr double kIterativeTag = 3.0; ///< the iterative solver's state

  LinearSolver& active() const { return large_ ? *large_ : *direct_; }

  void switch_to_large() {
    // Made first: where it cannot be (out of memory), the direct solver stays, whole.
    std::unique_ptr<LinearSolver> large = make_large_();
    large->set_forcing(forcing_);
    direct_stats_ = direct_->stats();
    direct_.reset(); // its factors and analyses freed
    large_ = std::move(large);
  }

  std::unique_ptr<LinearSolver> direct_;
  std::function<std::unique_ptr<LinearSolver>()> make_large_;
  std::unique_ptr<LinearSolver> large_;
  LinearSolverStats direct_stats_; ///< the direct solver's, at the switch
  double forcing_ = 0.0;
};

} // namespace

std::unique_ptr<LinearSolver>
make_auto_solver(std::unique_ptr<LinearSolver> direct,
                 std::function<std::unique_ptr<LinearSolver>()> make_large) {
  return std::make_unique<AutoSolver>(std::move(direct), std::move(make_large));
}

std::unique_ptr<LinearSolver> make_direct_solver(UnsymmetricMethod unsymmetric, LuPackage lu,
                                                 DirectLimits limits) {
  keep_freed_memory_for_reuse();
  return std::make_unique<DirectSolver>(unsymmetric, lu, limits);
}

std::unique_ptr<LinearSolver> make_reusing_solver(std::unique_ptr<LinearSolver> inner,
                                                  ReuseSettings settings) {
  return std::make_unique<ReusingSolver>(std::move(inner), settings);
}

} // namespace entangle::solver

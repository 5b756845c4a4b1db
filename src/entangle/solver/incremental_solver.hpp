#pragma once
/// @file
/// Incremental loading with Newton-Raphson: a generic driver that knows nothing about fibres.
/// The problem gives residuals and tangents at (free unknowns u, load factor t); the driver
/// steps t from 0 to 1, with a tangent predictor, line search, cut-back on divergence and
/// growth after easy increments.

#include <functional>
#include <memory>
#include <string>

#include "entangle/core/types.hpp"
#include "entangle/solver/linear_solver.hpp"
#include "entangle/solver/sparse_assembler.hpp"

namespace entangle::solver {

/// What an evaluation must produce.
struct EvaluationRequest {
  bool tangent = false;
  /// When set, also the linearized change of the residual if the load went from t to
  /// `*load_target` with u held: K_(free,prescribed) dx_prescribed - df_ext.
  const double* load_target = nullptr;
};

/// What an evaluation returns (the tangent, when requested, stays owned by the problem).
struct Evaluation {
  VecX residual;                         ///< f_int - f_ext on the free unknowns
  double force_scale = 0.0;              ///< a norm of the forces in play, for relative tolerances
  double residual_floor = 0.0;           ///< round-off level of the residual: below it, converged
  const SparseMatrix* tangent = nullptr; ///< d residual / du
  bool symmetric = true;                 ///< whether the tangent is symmetric
  VecX load_change;                      ///< see EvaluationRequest::load_target
};

/// A quasi-static problem r(u, t) = 0.
class IncrementalProblem {
public:
  virtual ~IncrementalProblem() = default;
  virtual int size() const = 0;
  virtual Evaluation evaluate(const VecX& u, double t, const EvaluationRequest& request) = 0;
  /// Called before every attempt of an increment, from the last converged state (u, t): the
  /// place to rebuild what depends on the configuration, such as contact elements. When the
  /// driver extrapolates the path (its secant predictor), `predicted` is where that puts the
  /// free unknowns at the increment's end `t_new` (null otherwise): configuration-dependent
  /// parts may be built there, closer to where the increment will converge.
  virtual void begin_increment(const VecX& /*u*/, double /*t*/, const VecX* /*predicted*/,
                               double /*t_new*/) {}
  /// Called during a solve after an evaluation at (u, t) whose residual is within
  /// SolverSettings::rebuild_near of convergence (not converged): whether the problem changed
  /// its parameters there (contact elements built again where the fibres slid past them); the
  /// solve then goes on from u with them. False by default.
  virtual bool rebuild_in_solve(const VecX& /*u*/, double /*t*/) { return false; }
  /// What the problem makes of a converged increment.
  enum class Verdict {
    accept, ///< commit it
    redo,   ///< it changed its own parameters (an adaptive penalty): solve again from u at t
    /// it moved unknowns of its own load (free box lengths) towards their balance: solve
    /// again from u at t, as redo; the iterations of these solves do not count against the
    /// step's growth (they follow the same path, not a hard step)
    rebalance,
    reject ///< the step was too long for it (a contact missed): cut the step back
  };
  /// Called when an increment has converged at (u, t), before commit.
  virtual Verdict adapt(const VecX& /*u*/, double /*t*/) { return Verdict::accept; }
  /// After a rebalance verdict: where the solve again starts from `u` (e.g. u moved by its
  /// linearized response to the problem's own move); u itself by default.
  virtual VecX rebalanced_start(const VecX& u) const { return u; }
  /// Called when adapt() has asked for a redo too many times in one increment: whether the
  /// last converged solution may be committed as it is (false: the step is cut back, and
  /// rejection() says why).
  virtual bool keep_unadapted(const VecX& /*u*/, double /*t*/) { return true; }
  /// Why the last adapt() or keep_unadapted() rejected (for the log and the error message).
  virtual std::string rejection() const { return {}; }
  /// Asks the problem to hold the parameters of its last committed state through the next
  /// attempts, until the next commit: no rebuild at begin_increment, in the solve or after it
  /// (contact elements kept as they converged). The driver asks once an increment, where a
  /// step would be cut back below SolverSettings::min_step, whatever failed (after the last
  /// resort's iterations where those apply): a problem whose rebuilt parameters put its
  /// committed state far out of equilibrium then starts from a nearly balanced one. After an
  /// increment committed so, the driver asks for the hold again for the first attempt of each
  /// of the next increments, up to kHeldRun held increments in a row, that one included: where
  /// the parameters built again at that state failed once, they fail again from a state a short
  /// step further (the step would stay at min_step, each increment solved three times). It
  /// releases the hold (release_parameters) where such an attempt fails; the next run of held
  /// increments starts again from a failure of the built ones. Whether it can (false by
  /// default: the driver then stops as before).
  virtual bool hold_parameters() { return false; }
  /// Ends a hold before the commit: the next attempt builds the parameters again (a problem
  /// that can hold must release too; nothing to do for one that cannot).
  virtual void release_parameters() {}
  /// A converged state at load factor t (it ends a hold_parameters()).
  virtual void commit(const VecX& u, double t) = 0;
};

/// Newton and increment settings (case keys `loading.*`, docs/case-format.md).
struct SolverSettings {
  int increments = 20;     ///< initial number of increments; the largest step is 1/increments
  double min_step = 1e-6;  ///< smallest load-factor step before giving up
  int max_iterations = 25; ///< Newton iterations per increment before a cut-back
  /// A Newton solve gives up before max_iterations when it has stalled: when none of its last
  /// stall_iterations residuals is below 0.9 times the smallest of the stall_iterations before
  /// them (the first iteration's left out: checked from iteration 2 stall_iterations + 1 on;
  /// 0: never, the default). Where the contacts make Newton cycle, it does so from the fourth
  /// to sixth iteration on, at a residual far above the tolerance, and the iterations up to
  /// max_iterations are lost; but slender beams under large rotations may wander for a dozen
  /// iterations before they converge, and inexact (iterative) linear solves slow the last
  /// iterations down: not on by default (docs/theory.md, section 3).
  int stall_iterations = 0;
  double residual_tolerance = 1e-8; ///< ||r|| <= tol * force scale
  /// Inexact Newton: where the linear solver iterates (GMRES: `symmetric_part` on unsymmetric
  /// tangents, `reuse`, `iterative`), a Newton correction is solved to a relative residual of
  /// min(linear_forcing, ||r|| / force scale) rather than to the solver's own tolerance (the
  /// forcing term; it falls with the residual, so the last iterations stay quadratic); the
  /// predictor to linear_forcing. 0: to the solver's own tolerance.
  double linear_forcing = 0.0;
  /// IncrementalProblem::rebuild_in_solve is asked after evaluations whose residual is below
  /// this times the force scale (0: never).
  double rebuild_near = 0.0;
  double energy_tolerance = 1e-16; ///< |du . r| <= tol * the increment's first |du . r|
  bool line_search = false;        ///< energy line search (off: see docs/theory.md)
  /// A Newton solve that does not converge where a cut-back would go below
  /// max(min_step, line_search_step) is tried again at the same step with the line search
  /// (kept on for the rest of the increment, or of the path: keep_line_search).
  bool line_search_on_failure = true;
  /// See line_search_on_failure: a load-factor step short enough for the stabilization to
  /// hold an instability back (its viscous force grows as 1 / step), so that a line search
  /// does not jump across it; the steps that the contacts cut back over and over without end
  /// stay above min_step.
  double line_search_step = 1e-5;
  /// Once line_search_on_failure was needed, the line search stays on for the rest of the path
  /// (false: for that increment only). Where the contacts first make Newton cycle whatever the
  /// step, a denser contact state follows that does the same at every increment.
  bool keep_line_search = true;
  /// A Newton solve that used up max_iterations or stalled (stall_iterations), where a cut-back
  /// would go below min_step, is tried once more at the same step with this many iterations
  /// and no stall rule (0, or not above max_iterations: never). Where the elements built again
  /// at an increment's start find the fibres overlapping, the first residual is the same at
  /// any step, and Newton may need more iterations than max_iterations to push them apart, its
  /// residual still falling, or may wander for a dozen iterations at one level before it
  /// falls: the cut-backs down to min_step cannot help, a longer solve can.
  int last_resort_iterations = 100;
  int easy_iterations =
      4; ///< increments whose first solve converges within this many iterations are easy
  double growth = 1.5; ///< step growth after two easy increments in a row
  /// The step grows too after this many converged increments without a cut-back whose first
  /// solves took at most steady_iterations (on average or each: steady_rule; 0: never). A step
  /// left short by a
  /// cut-back is tried longer again even where each increment costs a few iterations at any
  /// step (the problem's parameters rebuilt at every increment's start: contact elements).
  int steady_increments = 10;
  /// See steady_increments: the most iterations of a steady increment's first solve.
  int steady_iterations = 8;
  /// How steady_increments and steady_iterations combine: `in_a_row` (every one of
  /// steady_increments increments in a row within steady_iterations) or `mean` (windows of
  /// steady_increments increments without a cut-back: the step grows at a window's end when
  /// their first solves took at most steady_iterations on average). Where every increment
  /// costs about steady_iterations whatever its step (large samples: each increment meets
  /// contact events in proportion to the fibres), one increment above it in ten resets
  /// `in_a_row`, and the step stays where the last cut-back left it.
  enum class SteadyRule { in_a_row, mean };
  SteadyRule steady_rule = SteadyRule::mean;
  /// After a cut-back, once this many increments in a row have converged without one, the
  /// step goes back to the one that was cut back (if it is longer than the step then): the
  /// solve that failed met an event (a snap-through, a contact network cycling) that the
  /// shorter steps have passed. Once per cut-back: if the step gone back to is cut back too,
  /// the path goes on from the shorter step with the growth rules alone. 0: never (the step
  /// grows back by the growth rules only).
  int step_recovery = 0;
  /// The linear solver the caller makes for this path: "symmetric_part" (make_direct_solver
  /// with UnsymmetricMethod::symmetric_part: symmetric tangents factorized, unsymmetric ones
  /// solved by GMRES around the Cholesky factorization of their symmetric part), "direct"
  /// (every tangent factorized, the unsymmetric ones by LU) or "reuse" (make_reusing_solver
  /// around "direct": a tangent is solved by GMRES with the last factorization as
  /// preconditioner while that converges fast), "iterative" (make_iterative_solver: GMRES
  /// preconditioned by an incomplete LU, for large samples) or "auto" (make_auto_solver:
  /// "direct" until its analysis estimates a factorization beyond direct_memory_limit or
  /// direct_operations_limit, "iterative" from there on).
  std::string linear_solver = "auto";
  /// The library of the direct solvers' LU factorizations: "umfpack" or "mumps" (LuPackage).
  std::string lu = "mumps";
  /// "auto": the most memory (GiB, 2^30 bytes) a direct factorization may take (DirectLimits);
  /// also the limit of the iterative solver's direct fallback after the switch.
  double direct_memory_limit = 8.0;
  /// "auto": the most floating-point operations per entry of the matrix a direct
  /// factorization may take (DirectLimits).
  double direct_operations_limit = 1e4;
};

/// The case file's name of a steady rule (`loading.steady_rule`).
inline const char* to_string(SolverSettings::SteadyRule rule) {
  return rule == SolverSettings::SteadyRule::mean ? "mean" : "in_a_row";
}

/// What the driver reports after each converged increment.
struct IncrementReport {
  int increment = 0;      ///< 1-based count of converged increments
  double load_factor = 0; ///< t reached
  int iterations = 0;     ///< Newton iterations of this increment
  double residual = 0;    ///< final residual norm
  int cutbacks = 0;       ///< cut-backs before this increment converged
  int total_cutbacks = 0;
  std::string linear_method;
};

/// Where the driver stands between two increments: all it needs to go on exactly as it would
/// have (a restart from a checkpoint continues bit for bit from it).
struct SolverState {
  double origin = 0.0;           ///< load factor the path started from (no secant from that state)
  double load_factor = 0.0;      ///< t of the last converged increment
  double step = 0.0;             ///< the next step to try (at t = 1: the last one before it was
                                 ///< shortened to end there); <= 0: 1 / increments
  int increment = 0;             ///< converged increments so far
  int easy_in_a_row = 0;         ///< easy increments in a row just before (step growth)
  int steady_in_a_row = 0;       ///< steady ones since a growth (SteadyRule::mean: the window's)
  int steady_iterations_sum = 0; ///< their first solves' iterations (SteadyRule::mean)
  int total_cutbacks = 0;        ///< cut-backs so far
  /// SolverSettings::step_recovery: the step to go back to (0: none), the increments converged
  /// without a cut-back since the last one, and whether the step is one gone back to (a
  /// cut-back of it sets no step to go back to).
  double recovery_step = 0.0;
  int recovery_wait = 0;
  bool recovering = false;
  /// The line search has been turned on for the rest of the path
  /// (SolverSettings::keep_line_search).
  bool line_search_kept = false;
  VecX unknowns;                      ///< free unknowns of the last converged increment
  VecX previous_unknowns;             ///< ... of the one before (secant predictor); empty when none
  double previous_load_factor = -1.0; ///< its load factor; < 0 while there is none
  /// The last converged increment needed SolverSettings::last_resort_iterations: the next one
  /// starts from the tangent predictor, not the secant through it (its motion held a jump that
  /// no step could shorten, fibres found overlapping pushed apart).
  bool previous_last_resort = false;
  /// Increments committed in a row with the problem's parameters held (hold_parameters).
  int held_in_a_row = 0;

  /// The start of a path at load factor `t` from the free unknowns `u`.
  static SolverState start(const VecX& u, double t = 0.0);
};

/// Held increments in a row at most: the one that needed the hold
/// (IncrementalProblem::hold_parameters) and the next ones, whose first attempt holds.
inline constexpr int kHeldRun = 8;

/// Steps the load factor from `start` to 1. Calls `on_increment` after each converged
/// increment (after `problem.commit`). Throws SolverError when the step falls below
/// `min_step`; the last committed state is then the last converged one.
void solve_incrementally(IncrementalProblem& problem, VecX& u, const SolverSettings& settings,
                         LinearSolver& linear_solver,
                         const std::function<void(const IncrementReport&)>& on_increment,
                         double start = 0.0);

/// The same from `state` (its unknowns, not `u`, are where it starts), which is kept up to date:
/// after each converged increment, before `on_increment` is called, it holds what a later call
/// needs to go on as this one would (the step for the next increment included). After each
/// converged increment `stop` (if given) is asked whether to stop there; the function then
/// returns with `state` at that increment. Returns whether load factor 1 was reached.
bool solve_incrementally(IncrementalProblem& problem, SolverState& state,
                         const SolverSettings& settings, LinearSolver& linear_solver,
                         const std::function<void(const IncrementReport&)>& on_increment,
                         const std::function<bool()>& stop = nullptr);

} // namespace entangle::solver

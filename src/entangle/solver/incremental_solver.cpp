#include "entangle/solver/incremental_solver.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <vector>

#include "entangle/core/error.hpp"

namespace entangle::solver {

namespace {

/// Why `linear` could not factorize the tangent: singular, or declined beyond its limits.
std::string factorization_failure(const LinearSolver& linear) {
  const std::string why = linear.declined();
  return why.empty() ? std::string("singular tangent") : "the linear solver declined " + why;
}

/// Rounds of a problem's adaptation of one increment before it is taken as it is.
constexpr int kMaxRedo = 10;

/// SolverSettings::stall_iterations: the smallest residual of a window of iterations below
/// this fraction of the smallest of the window before counts as progress.
constexpr double kStallRatio = 0.9;

/// Whether the residuals of a solve's iterations so far show no progress from one window of
/// `window` iterations to the next. The first residual (the predicted state, before any
/// correction) is left out: on slender beams Newton's first corrections may raise the residual
/// far above it on the way to the solution.
bool stalled(const std::vector<double>& residuals, int window) {
  const auto n = static_cast<std::ptrdiff_t>(residuals.size());
  if (window <= 0 || n < 2 * window + 1) return false;
  const auto end = residuals.end();
  const double before = *std::min_element(end - 2 * window, end - window);
  const double recent = *std::min_element(end - window, end);
  return recent > kStallRatio * before;
}

struct NewtonOutcome {
  bool converged = false;
  int iterations = 0;
  double residual = 0.0;
  std::string why;
  bool out_of_iterations = false; ///< it used up max_iterations, neither stalled nor failed
  bool stalled = false;           ///< it gave up on SolverSettings::stall_iterations
  /// The iteration after which IncrementalProblem::rebuild_in_solve first changed the problem
  /// (0: never).
  int first_rebuild = 0;
};

bool finite(const VecX& v) {
  return v.allFinite();
}

/// Energy line search (Bonet and Wood, Nonlinear Continuum Mechanics, 2008, sect. 9.5):
/// s(a) = du . r(u + a du) is the slope of the potential along du, s(0) < 0 for a descent
/// direction. The full step is kept when |s(1)| <= 0.5 |s(0)|; otherwise the root of s is
/// sought within [0.1, 1] (below), and the first trial with |s| <= 0.5 |s(0)| is taken, or the
/// trial of smallest |s|. The residual norm is not used as merit: for slender beams it may rise
/// on the way to the solution.
double line_search(IncrementalProblem& problem, const VecX& u, const VecX& du, double t,
                   double slope_at_zero) {
  const double s0 = slope_at_zero;
  if (!(s0 < 0.0)) return 1.0;
  constexpr double kMinStep = 0.1; // the smallest step taken
  constexpr int kTrials = 6;       // residuals evaluated at most
  constexpr double kAccept = 0.5;  // a step where |s| <= kAccept |s(0)| is taken
  // The root of s(a) = du . r(u + a du) bracketed in [lo, hi] once a trial overshot it
  // (s > 0), by regula falsi with the Illinois rule (an end kept twice in a row has its s
  // halved, so that a convex s, a contact coming in, does not pin the root estimate at lo).
  double lo = 0.0;
  double s_lo = s0;
  double hi = 1.0;
  double s_hi = 0.0;
  bool bracketed = false;
  int kept_end = 0; // -1: lo kept last time, +1: hi kept
  double step = 1.0;
  double best_step = kMinStep;
  double best = INFINITY;
  for (int trial = 0; trial < kTrials; ++trial) {
    const Evaluation ev = problem.evaluate(u + step * du, t, EvaluationRequest{});
    const double s = du.dot(ev.residual);
    if (!std::isfinite(s)) {
      hi = step;
      bracketed = false;
      step = std::max(kMinStep, 0.5 * (lo + hi));
      if (step >= hi) break;
      continue;
    }
    if (std::abs(s) <= kAccept * std::abs(s0)) return step;
    if (std::abs(s) < best) {
      best = std::abs(s);
      best_step = step;
    }
    if (s < 0.0) {
      if (!bracketed && step >= 1.0) return step; // s still falling: the full step is best
      if (kept_end == +1) s_hi *= 0.5;
      kept_end = +1;
      lo = step;
      s_lo = s;
    } else {
      if (bracketed && kept_end == -1) s_lo *= 0.5;
      kept_end = bracketed ? -1 : 0;
      hi = step;
      s_hi = s;
      bracketed = true;
    }
    if (!bracketed) {
      step = std::max(kMinStep, 0.5 * (lo + hi));
      continue;
    }
    const double root = lo + (hi - lo) * (-s_lo) / (s_hi - s_lo);
    if (!(root > lo && root < hi)) break;
    if (root <= kMinStep) {
      // The root below the smallest step: a trial there if not made yet, else the trial of
      // smallest |s| (0.1 itself, unless the full step's |s| was smaller).
      if (lo >= kMinStep || hi <= kMinStep) break;
      step = kMinStep;
      continue;
    }
    step = root;
  }
  return best_step;
}

/// Whether the next residual is expected below `tolerance`: the last two fell by a factor q
/// below kPredictRatio, and the last times q^2 (Newton's quadratic rate: r_next = C r^2 with
/// C from the last two) is below kPredictMargin times the tolerance (docs/performance.md,
/// "Session 17": right at the last iteration of nearly every solve of the paper's sample).
bool converges_next(const std::vector<double>& residuals, double tolerance) {
  constexpr double kPredictRatio = 0.5;
  constexpr double kPredictMargin = 0.5;
  if (residuals.size() < 2) return false;
  const double last = residuals.back();
  const double q = last / residuals[residuals.size() - 2];
  return q < kPredictRatio && last * q * q < kPredictMargin * tolerance;
}

/// One increment from (u, t_old) to t_new. On success `u` holds the converged state.
NewtonOutcome newton_increment(IncrementalProblem& problem, VecX& u, double t_old, double t_new,
                               const VecX* secant, const SolverSettings& settings,
                               LinearSolver& linear, std::string& method) {
  NewtonOutcome out;
  Evaluation ev;
  VecX du;
  if (secant) {
    // Secant predictor: extrapolate the path through the last two converged states. On a
    // smooth path it lands far closer to equilibrium than the tangent, which for slender
    // beams under large rotations predicts large spurious stretches.
    u += *secant;
  } else {
    // Tangent predictor: move the prescribed values and loads to t_new linearly.
    EvaluationRequest predictor_request{true, &t_new};
    ev = problem.evaluate(u, t_old, predictor_request);
    if (!finite(ev.residual)) return {false, 0, NAN, "non-finite residual at the start"};
    if (!linear.factorize(*ev.tangent, ev.symmetric))
      return {false, 0, NAN, factorization_failure(linear)};
    method = linear.last_method();
    linear.set_forcing(settings.linear_forcing);
    du = linear.solve(-(ev.residual + ev.load_change));
    if (!finite(du)) return {false, 0, NAN, "non-finite predictor"};
    u += du;
  }

  double first_energy = 0.0;
  std::vector<double> residuals;
  const EvaluationRequest request{true, nullptr};
  // Converged: ||r|| <= tol * force scale, or at the round-off floor.
  auto tolerance_of = [&settings](const Evaluation& e) {
    return std::max(settings.residual_tolerance * e.force_scale, e.residual_floor);
  };
  for (int iteration = 1; iteration <= settings.max_iterations; ++iteration) {
    // Where the last two residuals say this one will pass the tolerance, the residual alone
    // (the tangent of the iteration that converges is never used): a tangent costs about four
    // residuals in the beam kernel; a wrong guess costs one residual more.
    const bool likely_converged =
        ev.force_scale > 0.0 && converges_next(residuals, tolerance_of(ev));
    ev = problem.evaluate(u, t_new, likely_converged ? EvaluationRequest{} : request);
    double norm = ev.residual.norm();
    if (likely_converged && std::isfinite(norm) && !(norm <= tolerance_of(ev))) {
      ev = problem.evaluate(u, t_new, request);
      norm = ev.residual.norm();
    }
    out.iterations = iteration;
    out.residual = norm;
    spdlog::debug("    newton {:2d}  residual {:.3e}  force scale {:.3e}", iteration, norm,
                  ev.force_scale);
    if (!std::isfinite(norm)) return {false, iteration, norm, "non-finite residual"};
    if (norm <= tolerance_of(ev)) {
      out.converged = true;
      return out;
    }
    if (settings.rebuild_near > 0.0 && norm <= settings.rebuild_near * ev.force_scale &&
        problem.rebuild_in_solve(u, t_new)) {
      // The problem changed at u: a fresh start of the solve's measures from there (the next
      // iteration evaluates u again).
      residuals.clear();
      first_energy = 0.0;
      if (out.first_rebuild == 0) out.first_rebuild = iteration;
      continue;
    }
    residuals.push_back(norm);
    if (stalled(residuals, settings.stall_iterations)) {
      out.why = fmt::format("stalled: no residual of the last {0} iterations below {1} times the "
                            "smallest of the {0} before (residual {2:.3e})",
                            settings.stall_iterations, kStallRatio, norm);
      out.stalled = true;
      return out;
    }
    if (!linear.factorize(*ev.tangent, ev.symmetric))
      return {false, iteration, norm, factorization_failure(linear)};
    method = linear.last_method();
    // Inexact Newton: the correction to a relative residual of min(forcing, |r| / force scale),
    // so that the last iterations stay quadratic.
    linear.set_forcing(settings.linear_forcing > 0.0
                           ? std::min(settings.linear_forcing, norm / ev.force_scale)
                           : 0.0);
    du = linear.solve(-ev.residual);
    if (!finite(du)) return {false, iteration, norm, "non-finite correction"};
    const double energy = std::abs(du.dot(ev.residual));
    first_energy = std::max(first_energy, energy);
    if (energy <= settings.energy_tolerance * first_energy && iteration > 1) {
      u += du;
      out.converged = true;
      return out;
    }
    double step = 1.0;
    if (settings.line_search) {
      step = line_search(problem, u, du, t_new, du.dot(ev.residual));
      if (step != 1.0) spdlog::debug("      line search: step {:.3g}", step);
    }
    u += step * du;
  }
  out.why = fmt::format("no convergence in {} iterations (residual {:.3e})",
                        settings.max_iterations, out.residual);
  out.out_of_iterations = true;
  return out;
}

} // namespace

SolverState SolverState::start(const VecX& u, double t) {
  SolverState s;
  s.origin = t;
  s.load_factor = t;
  s.unknowns = u;
  return s;
}

void solve_incrementally(IncrementalProblem& problem, VecX& u, const SolverSettings& settings,
                         LinearSolver& linear_solver,
                         const std::function<void(const IncrementReport&)>& on_increment,
                         double start) {
  SolverState state = SolverState::start(u, start);
  try {
    solve_incrementally(problem, state, settings, linear_solver, on_increment);
  } catch (...) {
    u = state.unknowns;
    throw;
  }
  u = state.unknowns;
}

bool solve_incrementally(IncrementalProblem& problem, SolverState& state,
                         const SolverSettings& settings, LinearSolver& linear_solver,
                         const std::function<void(const IncrementReport&)>& on_increment,
                         const std::function<bool()>& stop) {
  const double max_step = 1.0 / settings.increments;
  const double start = state.origin;
  double t = state.load_factor;
  double step = state.step > 0.0 ? std::min(state.step, max_step) : max_step;
  int easy_in_a_row = state.easy_in_a_row;
  int steady_in_a_row = state.steady_in_a_row;
  int steady_sum = state.steady_iterations_sum;
  int increment = state.increment;
  int cutbacks_here = 0;
  int total_cutbacks = state.total_cutbacks;
  double recovery_step = state.recovery_step;
  int recovery_wait = state.recovery_wait;
  bool recovering = state.recovering;
  VecX u = state.unknowns;
  VecX u_committed = u;
  VecX u_previous = state.previous_unknowns;      // the converged state before u_committed
  double t_previous = state.previous_load_factor; // its load factor; < 0 while there is none
  std::string method;
  double step_unclamped = step; // before the step was shortened to end at 1
  // Where the step would be cut back below min_step (or line_search_step), the same step is
  // tried again with the line search (settings.line_search_on_failure); it stays on for the
  // rest of the increment, and with keep_line_search for the rest of the path.
  SolverSettings with_line_search = settings;
  with_line_search.line_search = true;
  bool kept = state.line_search_kept;
  bool searching = settings.line_search || kept;
  // settings.last_resort_iterations: this increment's step is tried with them.
  bool last_resort = false;
  SolverSettings longer;
  bool previous_last_resort = state.previous_last_resort;
  bool held = false; // the problem holds its parameters for this increment (hold_parameters)
  int held_in_a_row = state.held_in_a_row;
  bool held_first = false; // held for this increment's first attempt (after a held increment)
  while (t < 1.0 - 1e-12) {
    if (last_resort) {
      longer = searching ? with_line_search : settings;
      longer.max_iterations = settings.last_resort_iterations;
      longer.stall_iterations = 0; // it may wander before it converges
    }
    if (!held && cutbacks_here == 0 && !last_resort && held_in_a_row > 0 &&
        held_in_a_row < kHeldRun && problem.hold_parameters()) {
      held = true;
      held_first = true;
    }
    const SolverSettings& now = last_resort ? longer : searching ? with_line_search : settings;
    step_unclamped = step;
    step = std::min(step, 1.0 - t);
    const double t_new = (1.0 - t - step < 1e-12) ? 1.0 : t + step;
    VecX secant;
    VecX predicted;
    // Not from the start state: it need not be in equilibrium (a contact set up with a small
    // penetration), and the first increment then holds a jump that must not be extrapolated;
    // nor through an increment that needed last_resort_iterations, for the same reason
    // (docs/theory.md section 3).
    const bool use_secant = t_previous > start && cutbacks_here == 0 && !previous_last_resort;
    if (use_secant) {
      secant = (u_committed - u_previous) * ((t_new - t) / (t - t_previous));
      predicted = u_committed + secant;
    }
    problem.begin_increment(u_committed, t, use_secant ? &predicted : nullptr, t_new);
    linear_solver.begin_attempt();
    NewtonOutcome outcome = newton_increment(problem, u, t, t_new, use_secant ? &secant : nullptr,
                                             now, linear_solver, method);
    // How hard the step was: the first solve's iterations (the repeats re-balance the same
    // load factor after the problem changed its parameters, whatever the step).
    const int step_iterations =
        outcome.first_rebuild > 0 ? outcome.first_rebuild : outcome.iterations;
    // The problem may adapt its parameters to the converged state and ask for the same
    // load factor again (a few times at most).
    // After kMaxRedo rounds the last solution (with the problem's last parameters) is kept
    // without asking again, if the problem agrees: what is committed is always in
    // equilibrium with them.
    bool settled = false;
    for (int redo = 0; outcome.converged && redo < kMaxRedo; ++redo) {
      const IncrementalProblem::Verdict verdict = problem.adapt(u, t_new);
      if (verdict == IncrementalProblem::Verdict::reject) {
        outcome.converged = false;
        outcome.why = problem.rejection();
        spdlog::debug("    increment rejected: {}", outcome.why);
        break;
      }
      if (verdict == IncrementalProblem::Verdict::accept) {
        settled = true;
        break;
      }
      const int iterations = outcome.iterations;
      if (verdict == IncrementalProblem::Verdict::rebalance) u = problem.rebalanced_start(u);
      outcome = newton_increment(problem, u, t_new, t_new, nullptr, now, linear_solver, method);
      outcome.iterations += iterations;
    }
    if (outcome.converged && !settled && !problem.keep_unadapted(u, t_new)) {
      outcome.converged = false;
      outcome.why = problem.rejection();
      spdlog::debug("    increment rejected after {} redos: {}", kMaxRedo, outcome.why);
    }
    if (!outcome.converged && held_first) {
      // The parameters held since the last increment failed: the same step with them built
      // again, and the rules below from there.
      spdlog::debug("    the held parameters released: {}", outcome.why);
      problem.release_parameters();
      held = false;
      held_first = false;
      held_in_a_row = 0;
      u = u_committed;
      continue;
    }
    if (!outcome.converged && !searching && settings.line_search_on_failure &&
        0.5 * step < std::max(settings.min_step, settings.line_search_step)) {
      // Newton cycling between contact states whatever the step: the same step again, with
      // the line search (not at long steps: through an instability the line search converges
      // at a long step, where a short one lets the stabilization take the energy the fibres
      // release; a random sample's work balance then lost 2.5 to 4%).
      spdlog::debug("    again with the line search: {}", outcome.why);
      u = u_committed;
      searching = true;
      if (settings.keep_line_search && !kept) {
        kept = true;
        spdlog::info("line search on for the rest of the path (from load factor {:.6g}: {})", t,
                     outcome.why);
      }
      continue;
    }
    if (!outcome.converged && !last_resort && (outcome.out_of_iterations || outcome.stalled) &&
        settings.last_resort_iterations > settings.max_iterations &&
        0.5 * step < settings.min_step) {
      spdlog::info("load factor {:.6g}: the step {:.3g} again with {} iterations ({})", t, step,
                   settings.last_resort_iterations, outcome.why);
      u = u_committed;
      last_resort = true;
      continue;
    }
    if (!outcome.converged) {
      spdlog::debug("    cut back: {}", outcome.why);
      u = u_committed;
      if (cutbacks_here == 0) {
        // The step this increment was first tried at: the one to go back to, unless it was
        // one gone back to already.
        recovery_step = recovering ? 0.0 : std::max(recovery_step, step_unclamped);
        recovering = false;
      }
      recovery_wait = 0;
      ++cutbacks_here;
      ++total_cutbacks;
      easy_in_a_row = 0;
      steady_in_a_row = 0;
      steady_sum = 0;
      step *= 0.5;
      if (step < settings.min_step && !held && problem.hold_parameters()) {
        // The step that would be cut back below min_step (after the last resort, where that
        // applied), once more with the parameters of the last converged state.
        spdlog::info("load factor {:.6g}: the step {:.3g} again with the problem's parameters "
                     "of the last converged state ({})",
                     t, 2.0 * step, outcome.why);
        held = true;
        step *= 2.0;
        --cutbacks_here;
        --total_cutbacks;
        continue;
      }
      if (step < settings.min_step) {
        throw SolverError(fmt::format(
            "cannot go past load factor {:.6g}: {} after {} cut-backs (step {:.3g} < "
            "loading.min_step = {:.3g}); try more loading.increments, or a smaller load",
            t, outcome.why, cutbacks_here, step, settings.min_step));
      }
      continue;
    }
    searching = settings.line_search || kept;
    previous_last_resort = last_resort || held;
    // A hold asked for after failures starts a run of held increments; a first attempt held
    // goes on with it.
    held_in_a_row = held ? (held_first ? held_in_a_row + 1 : 1) : 0;
    last_resort = false;
    held = false;
    held_first = false;
    t_previous = t;
    t = t_new;
    ++increment;
    problem.commit(u, t);
    u_previous = u_committed;
    u_committed = u;
    const int cutbacks = cutbacks_here;
    cutbacks_here = 0;
    bool steady_window_ends = false; // SteadyRule::mean: a window is full
    if (settings.steady_rule == SolverSettings::SteadyRule::mean) {
      steady_in_a_row = cutbacks == 0 ? steady_in_a_row + 1 : 0;
      steady_sum = cutbacks == 0 ? steady_sum + step_iterations : 0;
      steady_window_ends =
          settings.steady_increments > 0 && steady_in_a_row >= settings.steady_increments;
    } else {
      const bool steady = cutbacks == 0 && step_iterations <= settings.steady_iterations;
      steady_in_a_row = steady ? steady_in_a_row + 1 : 0;
    }
    bool grow = false;
    if (step_iterations <= settings.easy_iterations) {
      grow = ++easy_in_a_row >= 2;
    } else {
      easy_in_a_row = 0;
      if (settings.steady_rule == SolverSettings::SteadyRule::in_a_row)
        grow = settings.steady_increments > 0 && steady_in_a_row >= settings.steady_increments;
    }
    if (steady_window_ends &&
        steady_sum <= static_cast<long long>(settings.steady_iterations) * steady_in_a_row)
      grow = true;
    if (grow || steady_window_ends) {
      steady_in_a_row = 0;
      steady_sum = 0;
    }
    if (grow) step = std::min(step * settings.growth, max_step);
    recovering = false;
    if (cutbacks == 0) ++recovery_wait;
    if (settings.step_recovery > 0 && recovery_step > 0.0 &&
        recovery_wait >= settings.step_recovery) {
      if (recovery_step > step) {
        step = std::min(recovery_step, max_step);
        recovering = true;
        // A new window for the growth rules from the step gone back to.
        easy_in_a_row = 0;
        steady_in_a_row = 0;
        steady_sum = 0;
      }
      recovery_step = 0.0;
    }
    state.load_factor = t;
    // At the end, the step the path was going at (for a restart that takes it further).
    state.step = t < 1.0 - 1e-12 ? step : step_unclamped;
    state.increment = increment;
    state.easy_in_a_row = easy_in_a_row;
    state.steady_in_a_row = steady_in_a_row;
    state.steady_iterations_sum = steady_sum;
    state.total_cutbacks = total_cutbacks;
    state.recovery_step = recovery_step;
    state.recovery_wait = recovery_wait;
    state.recovering = recovering;
    state.line_search_kept = kept;
    state.unknowns = u_committed;
    state.previous_unknowns = u_previous;
    state.previous_load_factor = t_previous;
    state.previous_last_resort = previous_last_resort;
    state.held_in_a_row = held_in_a_row;
    on_increment(
        {increment, t, outcome.iterations, outcome.residual, cutbacks, total_cutbacks, method});
    if (t < 1.0 - 1e-12 && stop && stop()) return false;
  }
  return true;
}

} // namespace entangle::solver

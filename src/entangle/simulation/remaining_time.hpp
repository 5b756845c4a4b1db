#pragma once
/// @file
/// The time a run has left, from its recent pace. A compression's increments grow dearer along
/// its path (the paper's sample spends half its time beyond 70% strain, docs/performance.md,
/// "Session 39"): the mean pace since the start (elapsed time over load factor) promised the
/// study's nine samples a tenth to a half of the time they had left, from 10 to 95% of their
/// load (docs/performance.md, "Session 40"), and a jammed sample crawls at steps a hundredth of
/// its first ones.

#include <deque>
#include <utility>

namespace entangle::simulation {

/// Seconds left to load factor 1 at the pace of the last `window` of load factor covered
/// (at least the last `min_reports` increments, at most all those reported). In a compression
/// test (`strain` > 0: the load factor is the strain over `strain`) the pace, seconds per unit
/// of load factor, is taken to grow as (1 - strain now)^-kPaceGrowth from the window's middle
/// on. Before two reports, the pace since load factor `origin` at elapsed time 0 (a run from
/// its start), or unknown (a restart: `origin` negative).
class RemainingTime {
public:
  /// Measured on the study's nine samples (docs/performance.md, "Session 40"): with the window
  /// of a twentieth of the load the estimates at 10, 25, 50, 75, 90 and 95% of it were 0.43 to
  /// 2.6 times the time left (median 1.08), against 0.14 to 1.23 (median 0.34) with the pace
  /// of the window held, 0.10 to 0.51 with the mean pace since the start.
  static constexpr double kPaceGrowth = 1.5;

  explicit RemainingTime(double origin = 0.0, double strain = 0.0, double window = 0.05,
                         int min_reports = 5);
  /// A converged increment: the run's elapsed seconds and the load factor it reached.
  void add(double elapsed, double load_factor);
  /// The estimate; negative where unknown (no progress in the window).
  double seconds() const;

private:
  double origin_;
  double strain_;
  double window_;
  int min_reports_;
  std::deque<std::pair<double, double>> reports_; ///< (elapsed, load factor), oldest first
};

/// The same from the whole path so far: `elapsed` seconds from load factor 0 to `load_factor`,
/// the pace growing with the strain as in RemainingTime (held constant without a `strain`).
/// On the study's nine samples 0.52 to 2.9 times the time left (median 1.26), where the mean
/// pace said 0.10 to 0.51. Negative where unknown.
double remaining_from_start(double elapsed, double load_factor, double strain);

} // namespace entangle::simulation

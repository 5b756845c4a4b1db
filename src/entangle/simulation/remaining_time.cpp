#include "entangle/simulation/remaining_time.hpp"

#include <algorithm>
#include <cmath>

namespace entangle::simulation {

RemainingTime::RemainingTime(double origin, double strain, double window, int min_reports)
    : origin_(origin), strain_(std::clamp(strain, 0.0, 0.999)), window_(window),
      min_reports_(std::max(1, min_reports)) {}

void RemainingTime::add(double elapsed, double load_factor) {
  reports_.emplace_back(elapsed, load_factor);
  // The oldest report goes while the window without it still spans `window_` of load factor
  // and holds `min_reports_` increments (the oldest report is their start).
  while (static_cast<int>(reports_.size()) > min_reports_ + 1 &&
         load_factor - reports_[1].second >= window_)
    reports_.pop_front();
}

namespace {

/// The integral of (1 - s x)^-p from a to b (s in (0, 1), p = RemainingTime::kPaceGrowth).
double pace_integral(double a, double b, double s) {
  const double p = RemainingTime::kPaceGrowth;
  return (std::pow(1.0 - s * b, 1.0 - p) - std::pow(1.0 - s * a, 1.0 - p)) / ((p - 1.0) * s);
}

} // namespace

double remaining_from_start(double elapsed, double load_factor, double strain) {
  if (!(load_factor > 0.0) || !(elapsed >= 0.0)) return -1.0;
  if (load_factor >= 1.0) return 0.0;
  const double s = std::clamp(strain, 0.0, 0.999);
  if (!(s > 0.0)) return elapsed * (1.0 - load_factor) / load_factor;
  return elapsed * pace_integral(load_factor, 1.0, s) / pace_integral(0.0, load_factor, s);
}

double RemainingTime::seconds() const {
  if (reports_.empty()) return -1.0;
  const auto& [t1, l1] = reports_.back();
  if (l1 >= 1.0) return 0.0;
  double t0 = 0.0;
  double l0 = origin_;
  if (reports_.size() >= 2) {
    t0 = reports_.front().first;
    l0 = reports_.front().second;
  } else if (origin_ < 0.0) {
    return -1.0;
  }
  if (!(l1 > l0) || !(t1 >= t0)) return -1.0;
  const double pace = (t1 - t0) / (l1 - l0); // at the window's middle
  if (!(strain_ > 0.0)) return pace * (1.0 - l1);
  // pace(x) = pace (1 - s x)^-p / (1 - s m)^-p, integrated from l1 to 1.
  const double m = 0.5 * (l0 + l1);
  return pace * std::pow(1.0 - strain_ * m, kPaceGrowth) * pace_integral(l1, 1.0, strain_);
}

} // namespace entangle::simulation

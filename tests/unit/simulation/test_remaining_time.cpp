/// @file
/// The time a run has left (simulation/remaining_time.hpp): at the pace of its last twentieth
/// of load (growing with the strain in a compression test), not its mean pace since the start.
#include <gtest/gtest.h>

#include <cmath>

#include "entangle/simulation/remaining_time.hpp"

namespace entangle::simulation {
namespace {

TEST(RemainingTime, AtASteadyPaceIsTheMeanPace) {
  RemainingTime r;
  for (int k = 1; k <= 40; ++k) {
    r.add(2.0 * k, 0.01 * k); // 200 s a unit of load factor
    EXPECT_NEAR(r.seconds(), 200.0 * (1.0 - 0.01 * k), 1e-9) << k;
  }
}

TEST(RemainingTime, FollowsARunThatSlowsDown) {
  // Half the load in 50 s, then steps of 1e-4 of load factor at 1 s each: 1e4 s a unit.
  RemainingTime r;
  for (int k = 1; k <= 50; ++k) r.add(k, 0.01 * k);
  double t = 50.0;
  double load = 0.5;
  for (int k = 0; k < 2000; ++k) {
    t += 1.0;
    load += 1e-4;
    r.add(t, load);
  }
  // 0.7 of load left at 1e4 s each: the mean pace since the start would say 0.7 * t / 0.7 = 2050 s.
  EXPECT_NEAR(r.seconds(), 1e4 * (1.0 - load), 1e-6 * 1e4);
}

TEST(RemainingTime, WindowSpansATwentiethOfTheLoadAndAtLeastFiveIncrements) {
  // Long steps: a twentieth of the load is less than a step, yet the pace is that of the last
  // five.
  RemainingTime r;
  const double times[] = {10, 20, 30, 40, 50, 60, 160};
  const double loads[] = {0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7};
  for (int k = 0; k < 7; ++k) r.add(times[k], loads[k]);
  // The last five increments: from (20, 0.2) to (160, 0.7): 280 s a unit, 0.3 left.
  EXPECT_NEAR(r.seconds(), 280.0 * 0.3, 1e-9);
}

TEST(RemainingTime, InACompressionThePaceGrowsWithTheStrain) {
  // A run whose pace grows as the model says, c (1 - s x)^-1.5 seconds a unit of load factor:
  // elapsed t(x) = (2 c / s) ((1 - s x)^-1/2 - 1).
  const double s = 0.9;
  const double c = 30.0;
  const auto t = [&](double x) { return 2.0 * c / s * (1.0 / std::sqrt(1.0 - s * x) - 1.0); };
  RemainingTime r(0.0, s);
  RemainingTime constant_pace;
  for (int k = 1; k <= 500; ++k) {
    const double x = 0.002 * k;
    r.add(t(x), x);
    constant_pace.add(t(x), x);
    if (k % 100 == 0 && k < 500) {
      const double left = t(1.0) - t(x);
      // Exact but for the window's mean pace read as its middle's (the pace is convex): 0.15%
      // at x = 0.6, 0.35% at 0.8.
      EXPECT_NEAR(r.seconds() / left, 1.0, 5e-3) << x;
      // The same reports read at a constant pace: less than half the time left.
      EXPECT_LT(constant_pace.seconds() / left, 0.5) << x;
    }
  }
  EXPECT_EQ(r.seconds(), 0.0);
}

TEST(RemainingTime, FromTheStartWithThePaceGrowingWithTheStrain) {
  const double s = 0.8;
  const double c = 12.0;
  const auto t = [&](double x) { return 2.0 * c / s * (1.0 / std::sqrt(1.0 - s * x) - 1.0); };
  for (const double x : {0.05, 0.3, 0.6, 0.95})
    EXPECT_NEAR(remaining_from_start(t(x), x, s), t(1.0) - t(x), 1e-9 * t(1.0)) << x;
  EXPECT_NEAR(remaining_from_start(30.0, 0.25, 0.0), 90.0, 1e-12); // no compression: the mean pace
  EXPECT_EQ(remaining_from_start(30.0, 1.0, s), 0.0);
  EXPECT_LT(remaining_from_start(30.0, 0.0, s), 0.0);
}

TEST(RemainingTime, UnknownWithoutAPace) {
  RemainingTime fresh;
  EXPECT_LT(fresh.seconds(), 0.0);
  fresh.add(5.0, 0.25); // from load factor 0 at time 0
  EXPECT_NEAR(fresh.seconds(), 15.0, 1e-12);
  RemainingTime restart(-1.0); // the first increment after a restart: no pace yet
  restart.add(500.0, 0.8);
  EXPECT_LT(restart.seconds(), 0.0);
  restart.add(510.0, 0.81);
  EXPECT_NEAR(restart.seconds(), 1000.0 * 0.19, 1e-9);
  restart.add(510.0, 1.0);
  EXPECT_EQ(restart.seconds(), 0.0);
  RemainingTime stuck;
  stuck.add(1.0, 0.0);
  stuck.add(2.0, 0.0);
  EXPECT_LT(stuck.seconds(), 0.0);
}

} // namespace
} // namespace entangle::simulation

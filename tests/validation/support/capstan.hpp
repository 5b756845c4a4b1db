#pragma once
// The capstan case (VALIDATION.md C1): a thin fibre over a thick fixed one, one end held at
// tension T1 by a dead load, the other pulled until the whole wrap slides; T2 is the reaction
// at the pulled end.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <vector>

#include <gtest/gtest.h>

#include "contact_run.hpp"

namespace entangle::validation {

struct CapstanCase {
  double wrap = std::numbers::pi; ///< wrap angle theta
  double friction = 0.2;          ///< mu
  double big = 0.05;              ///< radius R of the fixed fibre (axis along z)
  double thin = 5e-4;             ///< radius r of the pulled fibre
  double young = 1e6;
  double tension = 0.025; ///< T1
  double tail = 0.03;     ///< length of the straight parts before and after the wrap
  double pull = 0.012;    ///< displacement of the pulled end, after the tension is on
  double element_length = 2e-3;
  int increments = 100;
};

struct CapstanResult {
  /// T2 / T1 at each converged increment from load factor 0.85 on (the whole wrap slides).
  std::vector<double> ratios;
  double max_penetration = 0.0; ///< of the contact elements, fraction of r
  double min_axis_gap =
      0.0;              ///< smallest (distance of the thin axis to the thick one) - R - r, over r
  double bending = 0.0; ///< E I / (T1 R^2), must be small
};

/// The thin fibre lies in the plane z = 0 at 1.001 r from the thick one: a straight tail, an arc
/// of angle `wrap` centred on +y, a straight tail, each tail along the arc's tangent. The start
/// is loaded by T1 along its tail (ramped over load factor [0, 0.3]), the end is clamped and
/// pulled along its tail over [0.3, 1].
inline CapstanResult run_capstan(const CapstanCase& c) {
  const double rho = c.big + 1.001 * c.thin;
  const double start = std::numbers::pi / 2 + c.wrap / 2, end = std::numbers::pi / 2 - c.wrap / 2;
  const auto point = [&](double phi) { return Vec3(rho * std::cos(phi), rho * std::sin(phi), 0); };
  // Direction of travel along the wrap (clockwise, from `start` to `end`).
  const auto along = [](double phi) { return Vec3(std::sin(phi), -std::cos(phi), 0); };
  std::vector<Vec3> line{point(start) - c.tail * along(start)};
  const int arc_points = 400;
  for (int k = 0; k <= arc_points; ++k)
    line.push_back(point(start + (end - start) * k / arc_points));
  line.push_back(point(end) + c.tail * along(end));
  const double length = 2 * c.tail + c.wrap * rho;
  const int elements = static_cast<int>(std::ceil(length / c.element_length));
  const model::FibreModel model(
      {{{Vec3(0, 0, -0.05), Vec3(0, 0, 0.05)}, 10, c.big}, {line, elements, c.thin}},
      beam::Material{c.young, 0.3});
  contact::ContactParameters parameters;
  parameters.enabled = true;
  parameters.friction = c.friction;
  std::vector<model::NodeCondition> conditions;
  for (int k = 0; k < model.fibres()[0].n_nodes; ++k) conditions.push_back(clamp(k));
  const int first = model.fibres()[1].first_node;
  const int last = first + model.fibres()[1].n_nodes - 1;
  model::NodeCondition held = load(first, -c.tension * along(start));
  held.ramp_end = 0.3;
  model::NodeCondition pulled = clamp(last, c.pull * along(end));
  pulled.ramp_start = 0.3;
  conditions.push_back(held);
  conditions.push_back(pulled);
  const model::BoundaryConditions boundary(model, conditions);
  const int pulled_index = static_cast<int>(conditions.size()) - 1;
  CapstanResult result;
  result.bending = c.young * second_moment(c.thin) / (c.tension * c.big * c.big);
  result.min_axis_gap = INFINITY;
  const auto run = run_with_contact(
      model, conditions, settings_with(c.increments), parameters,
      [&](const model::FibreProblem& p) {
        for (int k = first; k <= last; ++k) {
          const Vec3 x = node_position(p.state(), k);
          result.min_axis_gap =
              std::min(result.min_axis_gap, (std::hypot(x.x(), x.y()) - c.big - c.thin) / c.thin);
        }
        if (p.load_factor() < 0.85) return;
        const auto r =
            boundary.reaction(pulled_index, p.internal_force(), p.external_force(), p.state());
        result.ratios.push_back(Vec3(r[0], r[1], r[2]).dot(along(end)) / c.tension);
      });
  result.max_penetration = run.max_penetration;
  return result;
}

/// Checks a capstan run: T2 / T1 = exp(mu theta) within 2% (VALIDATION.md C1) at every increment
/// of the sliding phase. Beyond that, a belt of finite thickness whose friction acts on its inner
/// face, at R from the axis of the fixed fibre, while its tension acts on its axis at R + r, has
/// d(T (R + r)) / dphi = mu q R (moments about the axis) and q = T / (R + r), hence
/// T2 / T1 = exp(mu theta R / (R + r)) (derived here): at r = R / 100, 1% of mu theta below
/// exp(mu theta). The mean ratio over the sliding phase must be within 1% of that (the ratio
/// scatters by about 0.5% from one increment to the next: the crossing normal follows the chords
/// of the thin fibre, which turn by h / R from element to element round the thick one). The thin
/// fibre never passes into the fixed one and the penetrations stay under the limit.
/// `against_ideal`: false where the thickness effect alone exceeds the 2% (thick thin fibres).
inline void expect_capstan(const CapstanCase& c, bool against_ideal = true) {
  const CapstanResult result = run_capstan(c);
  ASSERT_LT(result.bending, 1e-3); // E I / (T1 R^2): bending would change the ratio
  ASSERT_GE(result.ratios.size(), 10u);
  const double ideal = std::exp(c.friction * c.wrap);
  const double belt = std::exp(c.friction * c.wrap * c.big / (c.big + c.thin));
  double mean = 0.0;
  for (double ratio : result.ratios) {
    if (against_ideal) {
      EXPECT_NEAR(ratio / ideal, 1.0, 0.02) << "mu " << c.friction << ", theta " << c.wrap;
    }
    mean += ratio / static_cast<double>(result.ratios.size());
  }
  EXPECT_NEAR(mean / belt, 1.0, 0.01) << "mu " << c.friction << ", theta " << c.wrap;
  std::printf("capstan mu %.2f theta %.4f R/r %.0f: T2/T1 mean %.4f (%zu increments, %.4f to "
              "%.4f), exp(mu theta) %.4f, thick belt %.4f\n",
              c.friction, c.wrap, c.big / c.thin, mean, result.ratios.size(),
              *std::min_element(result.ratios.begin(), result.ratios.end()),
              *std::max_element(result.ratios.begin(), result.ratios.end()), ideal, belt);
  EXPECT_LE(result.max_penetration, 0.05 * 1.0001);
  // The thin axis at R + r, less the penetration and the section's lateral contraction.
  EXPECT_GT(result.min_axis_gap, -0.1);
}

} // namespace entangle::validation

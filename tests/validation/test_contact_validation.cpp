// Validation of contact-friction between fibres (VALIDATION.md C1-C4).
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "support/contact_run.hpp"

namespace entangle::validation {
namespace {

solver::SolverSettings steps(int n) {
  solver::SolverSettings s;
  s.increments = n;
  s.max_iterations = 40;
  return s;
}

// C3: two clamped-clamped fibres crossing at 90 degrees, the upper one pushed down onto the
// lower by moving its clamps. The contact force balances the clamps' reactions, matches the
// two beams in series (192 E I / L^3 each) while the deflections are small, and the
// penetration stays under the limit of the adaptive penalty whatever the load (three orders
// of magnitude of the imposed motion).
TEST(CrossedFibres, ForceBalanceAndPenetrationUnderTheLimit) {
  const double length = 1.0, r = 0.01, young = 1e4, gap0 = 0.01 * r;
  const beam::Material material{young, 0.3};
  const double ei = young * second_moment(r);
  const double k_beam = 192.0 * ei / std::pow(length, 3);
  for (double delta : {3e-4, 3e-3, 3e-2, 3e-1}) {
    const model::FibreModel model(
        {{{Vec3(-0.5, 0, 0), Vec3(0.5, 0, 0)}, 40, r},
         {{Vec3(0, -0.5, 2 * r + gap0), Vec3(0, 0.5, 2 * r + gap0)}, 40, r}},
        material);
    const int a_end = model.fibres()[0].n_nodes - 1;
    const int b0 = model.fibres()[1].first_node;
    const int b_end = b0 + model.fibres()[1].n_nodes - 1;
    const std::vector<model::NodeCondition> conditions{
        clamp(0), clamp(a_end), clamp(b0, Vec3(0, 0, -delta)), clamp(b_end, Vec3(0, 0, -delta))};
    contact::ContactParameters parameters;
    parameters.enabled = true;
    parameters.friction = 0.0;
    const auto run = run_with_contact(model, conditions, steps(10), parameters);
    // Total contact force on A (the normals point from B to A).
    Vec3 on_a = Vec3::Zero();
    double pressure = 0.0;
    for (const auto& c : run.contacts) {
      on_a += c.pressure * c.normal;
      pressure += c.pressure;
    }
    ASSERT_GT(pressure, 0.0) << "delta " << delta;
    const Vec3 clamps_a(run.reactions[0][0] + run.reactions[1][0],
                        run.reactions[0][1] + run.reactions[1][1],
                        run.reactions[0][2] + run.reactions[1][2]);
    const Vec3 clamps_b(run.reactions[2][0] + run.reactions[3][0],
                        run.reactions[2][1] + run.reactions[3][1],
                        run.reactions[2][2] + run.reactions[3][2]);
    // Each fibre is in equilibrium between its clamps and the contact.
    EXPECT_LT((clamps_a + on_a).norm(), 1e-6 * on_a.norm()) << "delta " << delta;
    EXPECT_LT((clamps_b - on_a).norm(), 1e-6 * on_a.norm()) << "delta " << delta;
    EXPECT_LE(run.max_penetration, parameters.max_penetration * 1.0001) << "delta " << delta;
    if (delta <= 3e-3) {
      // Two beams in series, less the initial gap and the penetration.
      const double penetration = run.max_penetration * r;
      const double expected = (delta - gap0 + penetration) * k_beam / 2.0;
      EXPECT_NEAR(pressure / expected, 1.0, 0.02) << "delta " << delta;
    }
  }
}

} // namespace
} // namespace entangle::validation

// Validation of contact-friction between fibres (VALIDATION.md C1-C4).
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "support/capstan.hpp"
#include "support/contact_run.hpp"

namespace entangle::validation {
namespace {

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
    const auto run = run_with_contact(model, conditions, settings_with(10), parameters);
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

namespace entangle::validation {
namespace {

/// Holds every node of fibre `f` fully (a rigid, fixed fibre).
void hold_fibre(const model::FibreModel& model, int f, std::vector<model::NodeCondition>& out) {
  const auto& fibre = model.fibres()[static_cast<std::size_t>(f)];
  for (int k = 0; k < fibre.n_nodes; ++k) out.push_back(clamp(fibre.first_node + k));
}

model::NodeCondition hold(int node, std::initializer_list<int> components,
                          const Vec3& displacement = Vec3::Zero()) {
  model::NodeCondition c;
  c.node = node;
  for (int k : components) c.prescribed[static_cast<std::size_t>(k)] = true;
  c.displacement = displacement;
  return c;
}

// C2: Coulomb plateau. A short fibre crossing a fixed one, pressed on it by a dead load that
// grows with the load factor while its ends are pulled along the fixed fibre: the tangential
// force over the normal force follows the regularization (mu u / u_rev) while the slip is below
// the reversible slip, then plateaus at mu.
TEST(Friction, CoulombPlateau) {
  const double r = 0.01, mu = 0.2;
  const double penetration0 = 0.005 * r; // start just in contact: the normal has stiffness
  const model::FibreModel model(
      {{{Vec3(-0.3, 0, 0), Vec3(0.3, 0, 0)}, 24, r},
       {{Vec3(0, -0.05, 2 * r - penetration0), Vec3(0, 0.05, 2 * r - penetration0)}, 8, r}},
      beam::Material{1e4, 0.3});
  contact::ContactParameters parameters;
  parameters.enabled = true;
  parameters.friction = mu;
  parameters.reversible_slip = 0.01; // radii: u_rev = 1e-4
  const double u_rev = parameters.reversible_slip * r;
  const double pull = 10 * u_rev;
  std::vector<model::NodeCondition> conditions;
  hold_fibre(model, 0, conditions);
  const int b0 = model.fibres()[1].first_node;
  const int b_end = b0 + model.fibres()[1].n_nodes - 1;
  // B's ends: pulled along x, held in y and in their sections, free in z.
  for (int node : {b0, b_end})
    conditions.push_back(hold(node, {0, 1, 3, 4, 5, 6, 7, 8}, Vec3(pull, 0, 0)));
  conditions.push_back(load(b0 + 4, Vec3(0, 0, -1e-3)));
  std::vector<std::pair<double, double>> ratio_by_slip;
  double t = 0.0;
  const auto run = run_with_contact(
      model, conditions, settings_with(40), parameters, [&](const model::FibreProblem& p) {
        double normal = 0.0;
        Vec3 tangential = Vec3::Zero();
        for (const auto& out : p.contact_outputs()) {
          normal += out.pressure;
          tangential += out.tangential_force;
        }
        t = p.load_factor();
        if (normal > 0.0) ratio_by_slip.emplace_back(t * pull, tangential.norm() / normal);
      });
  ASSERT_GT(ratio_by_slip.size(), 10u);
  for (const auto& [slip, ratio] : ratio_by_slip) {
    if (slip < 0.7 * u_rev) {
      EXPECT_NEAR(ratio / (mu * slip / u_rev), 1.0, 0.05) << "slip " << slip;
    }
    if (slip > 2.0 * u_rev) {
      EXPECT_NEAR(ratio / mu, 1.0, 1e-3) << "slip " << slip;
    }
  }
  EXPECT_GT(run.dissipation, 0.0);
}

// C4: a fibre pushed hard onto a fixed one (its clamps moved by five diameters) wraps over
// it and never passes through: at every increment its axis stays above the fixed one by at
// least two radii less the allowed penetration.
TEST(NoCrossing, FibrePushedHardStaysOnItsSide) {
  const double r = 0.01;
  const model::FibreModel model({{{Vec3(-0.3, 0, 0), Vec3(0.3, 0, 0)}, 24, r},
                                 {{Vec3(0, -0.4, 2.01 * r), Vec3(0, 0.4, 2.01 * r)}, 64, r}},
                                beam::Material{1e4, 0.3});
  contact::ContactParameters parameters;
  parameters.enabled = true;
  parameters.friction = 0.2;
  std::vector<model::NodeCondition> conditions;
  hold_fibre(model, 0, conditions);
  const int b0 = model.fibres()[1].first_node;
  const int b_end = b0 + model.fibres()[1].n_nodes - 1;
  conditions.push_back(clamp(b0, Vec3(0, 0, -10 * r)));
  conditions.push_back(clamp(b_end, Vec3(0, 0, -10 * r)));
  int checked = 0;
  run_with_contact(
      model, conditions, settings_with(40), parameters, [&](const model::FibreProblem& p) {
        const VecX& x = p.state();
        // Every node of B stays out of A (its axis is the line y = z = 0) by 2 r less the allowed
        // penetration, and the part of B over A stays on top (z > 0 where |y| < r).
        for (int k = 0; k < model.fibres()[1].n_nodes; ++k) {
          const Vec3 xb = x.segment<3>(model::dof_index(b0 + k, 0));
          EXPECT_GT(std::hypot(xb.y(), xb.z()), 2 * r * (1.0 - parameters.max_penetration) - 1e-9)
              << "node " << k;
          if (std::abs(xb.y()) < r) {
            EXPECT_GT(xb.z(), 0.0) << "node " << k;
            ++checked;
          }
        }
        EXPECT_LE(p.contact()->max_penetration(), parameters.max_penetration * 1.0001);
      });
  EXPECT_GT(checked, 20);
}

// Contact across a face of the periodic box gives the same result as the same pair inside.
TEST(PeriodicContact, AcrossAFaceAsInside) {
  const double r = 0.01;
  const geometry::PeriodicBox box{Vec3(1, 1, 1)};
  // A along y near the face x = 1; B along z near the face x = 0, its image at x + 1 touching A.
  const double xa = 1.0 - 0.005, xb = 0.005 + 2.01 * r - 0.01;
  auto build = [&](double b_x) {
    return model::FibreModel({{{Vec3(xa, 0.3, 0.5), Vec3(xa, 0.7, 0.5)}, 16, r},
                              {{Vec3(b_x, 0.5, 0.3), Vec3(b_x, 0.5, 0.7)}, 16, r}},
                             beam::Material{1e4, 0.3});
  };
  contact::ContactParameters parameters;
  parameters.enabled = true;
  parameters.friction = 0.2;
  auto solve = [&](const model::FibreModel& model, std::optional<geometry::PeriodicBox> b) {
    std::vector<model::NodeCondition> conditions;
    const int a_end = model.fibres()[0].n_nodes - 1;
    const int b0 = model.fibres()[1].first_node;
    const int b_end = b0 + model.fibres()[1].n_nodes - 1;
    conditions = {clamp(0), clamp(a_end), clamp(b0, Vec3(-0.01, 0.002, 0)),
                  clamp(b_end, Vec3(-0.01, 0.002, 0))};
    return run_with_contact(model, conditions, settings_with(8), parameters, {}, b);
  };
  const auto periodic = solve(build(xb), box);
  const auto inside = solve(build(xb + 1.0), std::nullopt);
  ASSERT_GT(periodic.contacts.size(), 0u);
  double pressure = 0.0;
  for (const auto& c : periodic.contacts) pressure += c.pressure;
  ASSERT_GT(pressure, 0.0);
  for (std::size_t i = 0; i < periodic.reactions.size(); ++i)
    for (int k = 0; k < 6; ++k)
      EXPECT_NEAR(periodic.reactions[i][static_cast<std::size_t>(k)],
                  inside.reactions[i][static_cast<std::size_t>(k)], 1e-9 * pressure)
          << "reaction " << i << "," << k;
}

// Two parallel fibres pressed together along their length by a load spread over the upper
// one: the contact takes the whole load, spread along the zone, under the penetration limit.
TEST(ParallelFibres, PressedAlongTheirLength) {
  const double r = 0.01, penetration0 = 0.005 * r;
  const model::FibreModel model(
      {{{Vec3(0, 0, 0), Vec3(0.4, 0, 0)}, 32, r},
       {{Vec3(0.05, 0, 2 * r - penetration0), Vec3(0.35, 0, 2 * r - penetration0)}, 24, r}},
      beam::Material{1e4, 0.3});
  contact::ContactParameters parameters;
  parameters.enabled = true;
  parameters.friction = 0.0;
  std::vector<model::NodeCondition> conditions;
  hold_fibre(model, 0, conditions);
  const int b0 = model.fibres()[1].first_node;
  const int nb = model.fibres()[1].n_nodes;
  conditions.push_back(hold(b0, {0, 1, 3, 4, 5, 6, 7, 8}));
  conditions.push_back(hold(b0 + nb - 1, {1}));
  const double per_node = 1e-3;
  for (int k = 1; k + 1 < nb; ++k) conditions.push_back(load(b0 + k, Vec3(0, 0, -per_node)));
  const auto run = run_with_contact(model, conditions, settings_with(5), parameters);
  double pressure = 0.0;
  int active = 0;
  for (const auto& c : run.contacts) {
    pressure += c.pressure * c.normal.z(); // vertical part; its sign depends on which is fibre i
    if (c.gap < 0) ++active;
  }
  EXPECT_NEAR(std::abs(pressure) / (per_node * (nb - 2)), 1.0, 1e-6);
  EXPECT_GT(active, 20);
  EXPECT_LE(run.max_penetration, parameters.max_penetration * 1.0001);
}

} // namespace
} // namespace entangle::validation

namespace entangle::validation {
namespace {

// A thin fibre (radius ratio 100) pressed over a thick fixed one by moving its clamps, so that
// it wraps over it: the wrapped part is a point of the thick fibre's axis (a degenerate zone).
// Runs to the end; the thin fibre is in equilibrium between its clamps and the contact; the
// penetration stays under the limit.
TEST(WrapOverAThickFibre, RadiusRatios10And100) {
  for (const auto& [big, thin, down, elements] :
       {std::tuple{0.05, 0.0005, 0.05, 130}, std::tuple{0.02, 0.002, 0.03, 100}}) {
    const model::FibreModel model(
        {{{Vec3(0, 0, -0.05), Vec3(0, 0, 0.05)}, 10, big},
         {{Vec3(-0.1, big + thin * 1.01, 0), Vec3(0.1, big + thin * 1.01, 0)}, elements, thin}},
        beam::Material{1e6, 0.3});
    contact::ContactParameters parameters;
    parameters.enabled = true;
    parameters.friction = 0.0;
    std::vector<model::NodeCondition> conditions;
    hold_fibre(model, 0, conditions);
    const int b0 = model.fibres()[1].first_node;
    const int b_end = b0 + model.fibres()[1].n_nodes - 1;
    conditions.push_back(clamp(b0, Vec3(0, -down, 0)));
    conditions.push_back(clamp(b_end, Vec3(0, -down, 0)));
    const std::size_t first_b = conditions.size() - 2;
    const auto run = run_with_contact(model, conditions, settings_with(20), parameters);
    Vec3 on_a = Vec3::Zero();
    for (const auto& c : run.contacts) on_a += c.pressure * c.normal;
    ASSERT_GT(on_a.norm(), 0.0);
    Vec3 clamps_b = Vec3::Zero();
    for (std::size_t i = first_b; i < conditions.size(); ++i)
      clamps_b += Vec3(run.reactions[i][0], run.reactions[i][1], run.reactions[i][2]);
    EXPECT_LT((clamps_b - on_a).norm(), 1e-6 * on_a.norm()) << "radius ratio " << big / thin;
    EXPECT_LE(run.max_penetration, parameters.max_penetration * 1.0001);
  }
}

} // namespace
} // namespace entangle::validation

namespace entangle::validation {
namespace {

// C1: the capstan. A thin fibre (r = 5e-4) over a thick fixed one (R = 100 r), held at T1 by a
// dead load at one end and pulled at the other until the whole wrap slides: T2 / T1 =
// exp(mu theta) within 2% (VALIDATION.md C1) at every increment of the sliding phase.
// expect_capstan (support/capstan.hpp) also checks the mean ratio against the thick-belt value.
// Quarter turns: test_capstan_slow.cpp (label slow).
TEST(Capstan, HalfTurnFrictionless) {
  CapstanCase c;
  c.friction = 0.0;
  expect_capstan(c);
}

TEST(Capstan, HalfTurnMu01) {
  CapstanCase c;
  c.friction = 0.1;
  expect_capstan(c);
}

TEST(Capstan, HalfTurnMu03) {
  CapstanCase c;
  c.friction = 0.3;
  expect_capstan(c);
}

} // namespace
} // namespace entangle::validation

#pragma once
// Harness for the contact validation cases: a fibre problem with contact, run to load factor 1,
// with a callback after each increment.
#include <functional>

#include "fibre_run.hpp"

#include "entangle/contact/contact_set.hpp"

namespace entangle::validation {

struct ContactRun {
  VecX state;
  std::vector<std::array<double, 6>> reactions;
  struct Contact {
    double pressure, gap;
    Vec3 normal, tangential_force;
  };
  std::vector<Contact> contacts;
  double max_penetration = 0.0; ///< largest over all increments, fraction of the radius
  double dissipation = 0.0;
  int increments = 0;
};

inline ContactRun run_with_contact(const model::FibreModel& model,
                                   const std::vector<model::NodeCondition>& conditions,
                                   const solver::SolverSettings& settings,
                                   const contact::ContactParameters& parameters,
                                   const std::function<void(const model::FibreProblem&)>& each = {},
                                   std::optional<geometry::PeriodicBox> box = std::nullopt) {
  const model::BoundaryConditions boundary(model, conditions);
  model::FibreProblem problem(model, boundary, parameters, box);
  // The run's default (loading.linear_solver: symmetric_part).
  auto linear = solver::make_direct_solver(solver::UnsymmetricMethod::symmetric_part);
  VecX u = problem.initial_unknowns();
  ContactRun run;
  solver::solve_incrementally(problem, u, settings, *linear, [&](const solver::IncrementReport& r) {
    run.increments = r.increment;
    run.max_penetration = std::max(run.max_penetration, problem.contact()->max_penetration());
    if (each) each(problem);
  });
  run.state = problem.state();
  for (std::size_t k = 0; k < problem.contact_outputs().size(); ++k) {
    const auto& out = problem.contact_outputs()[k];
    run.contacts.push_back({out.pressure, out.gap, problem.contact()->contacts()[k].geometry.normal,
                            out.tangential_force});
  }
  run.dissipation = problem.contact()->dissipation();
  for (int i = 0; i < static_cast<int>(conditions.size()); ++i)
    run.reactions.push_back(
        boundary.reaction(i, problem.internal_force(), problem.external_force(), problem.state()));
  return run;
}

/// Sum of the normal contact forces (pressure times normal) acting on fibre i's side.
inline Vec3 total_normal_force(const model::FibreProblem& problem) {
  Vec3 total = Vec3::Zero();
  const auto& contacts = problem.contact()->contacts();
  for (std::size_t k = 0; k < contacts.size(); ++k)
    total += problem.contact_outputs()[k].pressure * contacts[k].geometry.normal;
  return total;
}

} // namespace entangle::validation

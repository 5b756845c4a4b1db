#pragma once
// A small harness for the validation cases: builds a fibre problem from geometry and node
// conditions and runs the incremental solver, through the library's public API.
#include <cmath>
#include <numbers>
#include <vector>

#include "entangle/beam/material.hpp"
#include "entangle/model/boundary.hpp"
#include "entangle/model/fibre_model.hpp"
#include "entangle/model/fibre_problem.hpp"
#include "entangle/solver/incremental_solver.hpp"
#include "entangle/solver/linear_solver.hpp"

namespace entangle::validation {

/// The converged final state of a run and the reactions of each condition.
struct FibreRunResult {
  VecX state;
  std::vector<std::array<double, 6>> reactions;
  double energy = 0.0;
  int increments = 0;
  int total_iterations = 0;
};

/// Solver settings of the validation cases: `increments` steps, up to 40 Newton iterations.
inline solver::SolverSettings settings_with(int increments) {
  solver::SolverSettings s;
  s.increments = increments;
  s.max_iterations = 40;
  return s;
}

/// Conditions with every unknown of `node` prescribed ("fix: all"), plus optional values.
inline model::NodeCondition clamp(int node, const Vec3& displacement = Vec3::Zero(),
                                  const Vec3& rotation = Vec3::Zero()) {
  model::NodeCondition c;
  c.node = node;
  c.prescribed.fill(true);
  c.displacement = displacement;
  c.rotation = rotation;
  return c;
}

inline model::NodeCondition load(int node, const Vec3& force) {
  model::NodeCondition c;
  c.node = node;
  c.force = force;
  return c;
}

/// Runs to load factor 1 (throws SolverError if it cannot).
inline FibreRunResult run_fibres(const model::FibreModel& model,
                                 const std::vector<model::NodeCondition>& conditions,
                                 const solver::SolverSettings& settings) {
  const model::BoundaryConditions boundary(model, conditions);
  model::FibreProblem problem(model, boundary);
  auto linear = solver::make_direct_solver();
  VecX u = problem.initial_unknowns();
  FibreRunResult result;
  solver::solve_incrementally(problem, u, settings, *linear, [&](const solver::IncrementReport& r) {
    result.increments = r.increment;
    result.total_iterations += r.iterations;
  });
  result.state = problem.state();
  result.energy = problem.elastic_energy();
  for (int i = 0; i < static_cast<int>(conditions.size()); ++i)
    result.reactions.push_back(
        boundary.reaction(i, problem.internal_force(), problem.external_force(), problem.state()));
  return result;
}

/// A straight fibre from the origin along `direction` (unit).
inline model::FibreGeometry straight_fibre(double length, double radius, int elements,
                                           const Vec3& direction = Vec3::UnitX()) {
  return {{Vec3::Zero(), length * direction}, elements, radius};
}

inline double second_moment(double radius) {
  return std::numbers::pi * std::pow(radius, 4) / 4.0;
}
inline double area(double radius) {
  return std::numbers::pi * radius * radius;
}

inline Vec3 node_position(const VecX& state, int node) {
  return state.segment<3>(model::dof_index(node, 0));
}
inline Vec3 director(const VecX& state, int node, int which) {
  return state.segment<3>(model::dof_index(node, which == 1 ? 3 : 6));
}

} // namespace entangle::validation

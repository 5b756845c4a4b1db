#pragma once
// Harness for the compression validation cases: a periodic sample compressed along z through
// the library's API, with the measures of every converged increment.
#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <memory>
#include <numbers>
#include <string>
#include <vector>

#include "entangle/model/fibre_problem.hpp"
#include "entangle/sample/sample.hpp"
#include "entangle/solver/incremental_solver.hpp"
#include "entangle/solver/iterative_solver.hpp"
#include "entangle/solver/linear_solver.hpp"

namespace entangle::validation {

struct CompressionRow {
  double t, height, force, elastic, friction, stabilization, work, max_penetration;
  double rebuild = 0.0; ///< FibreProblem::contact_rebuild_energy
  Vec3 virial;
  Vec3 box_force;
  Vec3 lengths; ///< the box
  int active_contacts;
};

struct CompressionRun {
  std::vector<CompressionRow> rows;
  VecX state;
  double height0 = 0.0;
  int tie_violations = 0;  ///< increments where a tie did not hold to round-off
  int lateral_updates = 0; ///< lateral Newton steps (free lateral sides)
  int cutbacks = 0;
  solver::LinearSolverStats linear; ///< the linear solver's calls
};

/// Compresses `sample` along z by `strain` in `increments`, with contact (friction `mu`) and
/// the stabilization factor `stabilization` (in E I / H0^4, as the case key); the lateral
/// sides held, or free with `lateral_free`; `linear_solver` as the case key
/// loading.linear_solver ("direct", the default for these sizes, "symmetric_part" or "iterative").
/// The external work counts the lateral box forces'. `at_end`, if given, is handed the problem and
/// the free unknowns of the last converged increment; `predict_elements` is the case key
/// contact.predict_elements; `configure`, if given, is handed the problem and the solver's
/// settings before the run (the work done is handed to the problem at every increment, for
/// FibreProblem::set_energy_check); `contact_options`, if given, the contact parameters.
inline CompressionRun
compress(const sample::Sample& sample, const beam::Material& material, double strain,
         int increments, double mu, double stabilization, bool contact = true,
         bool lateral_free = false, const std::string& linear_solver = "direct",
         const std::function<void(model::FibreProblem&, const VecX&)>& at_end = {},
         bool predict_elements = false,
         const std::function<void(model::FibreProblem&, solver::SolverSettings&)>& configure = {},
         const std::function<void(contact::ContactParameters&)>& contact_options = {}) {
  const model::FibreModel model(sample::fibre_geometries(sample), material,
                                sample::fibre_links(sample));
  model::Periodicity periodicity = sample::periodic_conditions(sample, model, 2, strain);
  periodicity.box.lateral_free = lateral_free;
  const model::BoundaryConditions boundary(model, {}, periodicity);
  contact::ContactParameters parameters;
  parameters.enabled = contact;
  parameters.friction = mu;
  // Elements rebuilt after sliding (ContactParameters::follow_slip) multiply the run time of
  // a random sample by about 20 here: off in these checks of the load's bookkeeping.
  parameters.follow_slip = 0.0;
  parameters.predict_elements = predict_elements;
  if (contact_options) contact_options(parameters);
  model::FibreProblem problem(model, boundary, parameters);
  double r = std::numeric_limits<double>::infinity(); // the thinnest, as the run does
  for (const auto& f : model.fibres()) r = std::min(r, f.radius);
  const double h0 = sample.box.lengths.z();
  problem.set_stabilization(stabilization * material.young_modulus * std::numbers::pi *
                            std::pow(r, 4) / (4.0 * std::pow(h0, 4)));
  solver::SolverSettings settings;
  settings.increments = increments;
  settings.max_iterations = 30;
  if (configure) configure(problem, settings);
  // As the run makes them (simulation/run.cpp).
  std::unique_ptr<solver::LinearSolver> linear = solver::make_direct_solver(
      linear_solver == "direct" ? solver::UnsymmetricMethod::lu
                                : solver::UnsymmetricMethod::symmetric_part);
  if (linear_solver == "iterative")
    linear = solver::make_iterative_solver(solver::SparseMatrix(), problem.coarse_basis(),
                                           std::move(linear));
  VecX u = problem.initial_unknowns();
  CompressionRun run;
  run.height0 = h0;
  double previous_force = 0.0, previous_height = h0, work = 0.0;
  Vec3 previous_lengths = sample.box.lengths, previous_box_force = Vec3::Zero();
  solver::solve_incrementally(
      problem, u, settings, *linear, [&](const solver::IncrementReport& report) {
        const double t = problem.load_factor();
        const Vec3 l = problem.box(t)->lengths;
        CompressionRow row{};
        row.t = t;
        row.height = l.z();
        row.lengths = l;
        row.force = -problem.box_force().z();
        work += 0.5 * (previous_force + row.force) * (previous_height - row.height);
        for (int k = 0; k < 2; ++k) // the lateral box forces' work, F_k dL_k
          work +=
              0.5 * (previous_box_force(k) + problem.box_force()(k)) * (l(k) - previous_lengths(k));
        previous_force = row.force;
        previous_height = row.height;
        previous_lengths = l;
        previous_box_force = problem.box_force();
        run.cutbacks = report.total_cutbacks;
        problem.set_work_done(work);
        row.work = work;
        row.elastic = problem.elastic_energy();
        row.stabilization = problem.stabilization_work();
        row.rebuild = problem.contact_rebuild_energy();
        row.virial = problem.virial();
        row.box_force = problem.box_force();
        if (const auto* c = problem.contact()) {
          row.friction = c->dissipation();
          row.max_penetration = c->max_penetration();
          row.active_contacts = c->active_contacts();
        }
        // The ties: paired ends one box length apart along their axis, directors equal.
        const VecX& x = problem.state();
        for (const auto& tie : boundary.periodicity()->ties) {
          Vec3 d = x.segment<3>(model::dof_index(tie.node, 0)) -
                   x.segment<3>(model::dof_index(tie.partner, 0));
          d(tie.axis) -= l(tie.axis);
          const double g = (x.segment<6>(model::dof_index(tie.node, 3)) -
                            x.segment<6>(model::dof_index(tie.partner, 3)))
                               .norm();
          if (d.norm() > 1e-12 * l.maxCoeff() || g != 0.0) ++run.tie_violations;
        }
        run.rows.push_back(row);
      });
  run.state = problem.state();
  if (at_end) at_end(problem, u);
  run.lateral_updates = problem.lateral_updates();
  run.linear = linear->stats();
  return run;
}

} // namespace entangle::validation

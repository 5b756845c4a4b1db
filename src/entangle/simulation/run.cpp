#include "entangle/simulation/run.hpp"

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <chrono>
#include <cmath>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <limits>
#include <numbers>

#include "entangle/core/error.hpp"
#include "entangle/core/version.hpp"
#include "entangle/io/fibre_output.hpp"
#include "entangle/io/sample_file.hpp"
#include "entangle/io/vtk_writer.hpp"
#include "entangle/model/fibre_problem.hpp"
#include "entangle/sample/sample.hpp"

namespace entangle::simulation {

namespace fs = std::filesystem;

namespace {

std::string now_utc() {
  const std::time_t t = std::time(nullptr);
  char buffer[32];
  std::strftime(buffer, sizeof buffer, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&t));
  return buffer;
}

/// The compression test's measures (seed section 6), row by row of the history.
class Compression {
public:
  Compression(const model::FibreModel& model, const model::BoxLoading& box)
      : model_(model), box_(box), height0_(box.initial.lengths(box.axis)),
        previous_height_(height0_) {
    volume_fraction0_ = fibre_volume(model.reference()) / box.initial.volume();
  }
  struct Row {
    double strain, height, volume_fraction, volume_fraction_actual, force, stress;
  };
  /// The measures at the problem's committed state; accumulates the external work.
  Row update(const model::FibreProblem& problem) {
    const double t = problem.load_factor();
    const Vec3 l = box_.lengths(t);
    Row row{};
    row.height = l(box_.axis);
    row.strain = 1.0 - row.height / height0_;
    row.volume_fraction = volume_fraction0_ * height0_ / row.height;
    row.volume_fraction_actual = fibre_volume(problem.state()) / l.prod();
    // The compressive load: minus the force conjugate to the box height.
    row.force = -problem.box_force()(box_.axis);
    row.stress = row.force * row.height / l.prod();
    work_ += 0.5 * (previous_force_ + row.force) * (previous_height_ - row.height);
    previous_force_ = row.force;
    previous_height_ = row.height;
    return row;
  }
  double external_work() const { return work_; }

private:
  /// Volume of the fibres as cylinders on the element chords of state x.
  double fibre_volume(const VecX& x) const {
    double v = 0.0;
    for (const auto& e : model_.elements()) {
      const double r = model_.fibres()[static_cast<std::size_t>(e.fibre)].radius;
      v += std::numbers::pi * r * r *
           (x.segment<3>(model::dof_index(e.node_b, 0)) -
            x.segment<3>(model::dof_index(e.node_a, 0)))
               .norm();
    }
    return v;
  }
  const model::FibreModel& model_;
  model::BoxLoading box_;
  double height0_;
  double volume_fraction0_ = 0.0;
  double previous_height_;
  double previous_force_ = 0.0;
  double work_ = 0.0;
};

} // namespace

RunSummary run_case(const io::CaseSpec& spec, const RunOptions& options,
                    const ProgressCallback& progress) {
  const auto clock_start = std::chrono::steady_clock::now();
  const std::string started = now_utc();
  auto elapsed = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - clock_start).count();
  };

  // A sample's fibres continue one another across the box faces: tied there.
  const sample::Sample* sample = spec.sample ? &spec.sample->sample : nullptr;
  const model::FibreModel model(spec.fibres, spec.material,
                                sample ? sample::fibre_links(*sample)
                                       : std::vector<model::FibreLink>{});
  std::optional<model::Periodicity> periodicity;
  if (sample)
    periodicity =
        sample::periodic_conditions(*sample, model, spec.compression ? spec.compression->axis : 2,
                                    spec.compression ? spec.compression->strain : 0.0);
  const model::BoundaryConditions boundary(model, io::node_conditions(spec), periodicity);
  model::FibreProblem problem(model, boundary, spec.contact);
  std::optional<Compression> compression;
  if (spec.compression) {
    compression.emplace(model, periodicity->box);
    double r_min = std::numeric_limits<double>::infinity();
    for (const auto& f : model.fibres()) r_min = std::min(r_min, f.radius);
    const double h0 = periodicity->box.initial.lengths(periodicity->box.axis);
    // In units of E I / H0^4: the bending stiffness (per length) of a fibre span of the box's
    // height, so that the dissipated fraction of the work is about twice the factor early on.
    problem.set_stabilization(spec.compression->stabilization * spec.material.young_modulus *
                              std::numbers::pi * std::pow(r_min, 4) / (4.0 * std::pow(h0, 4)));
  }

  const fs::path out_dir(options.output_directory);
  fs::create_directories(out_dir / "vtk");
  {
    YAML::Emitter emitter;
    emitter << io::to_yaml(spec);
    io::write_text_atomically((out_dir / "case.resolved.yaml").string(),
                              std::string("# entangle ") + version() +
                                  ": the case as run, every default filled in\n" + emitter.c_str() +
                                  "\n");
  }

  // history.csv: written and flushed row by row, so a run stopped at any time keeps its rows.
  std::vector<int> reaction_entries;
  for (std::size_t i = 0; i < spec.boundary.size(); ++i)
    if (spec.boundary[i].condition.constrains()) reaction_entries.push_back(static_cast<int>(i));
  std::ofstream history(out_dir / "history.csv", std::ios::trunc);
  if (!history) throw std::runtime_error("cannot write " + (out_dir / "history.csv").string());
  history << "increment,load_factor";
  if (compression)
    history << ",strain,box_height,volume_fraction,volume_fraction_actual,force,stress";
  history << ",newton_iterations,residual";
  for (int i : reaction_entries)
    for (const char* c : {"fx", "fy", "fz", "mx", "my", "mz"})
      history << ",reaction_" << i << "_" << c;
  if (spec.contact.enabled)
    history << ",active_contacts,contact_zones,max_penetration,friction_dissipation";
  if (compression) history << ",stabilization_energy";
  history << ",elastic_energy";
  if (compression) history << ",external_work";
  history << ",cutbacks,wall_time\n";

  if (spec.sample)
    io::write_sample_outputs(out_dir.string(), spec.sample->sample,
                             spec.sample->parameters.near_distance);

  io::PvdCollection pvd((out_dir / "fibres.pvd").string());
  io::PvdCollection contacts_pvd((out_dir / "contacts.pvd").string());
  io::PvdCollection box_pvd((out_dir / "box.pvd").string());
  auto write_vtk = [&](int increment, double t) {
    const std::string name = fmt::format("vtk/fibres_{:06d}.vtp", increment);
    io::write_vtp((out_dir / name).string(), io::fibre_poly_data(model, problem.state()));
    pvd.add(t, name);
    pvd.write();
    if (problem.contact()) {
      const std::string contact_name = fmt::format("vtk/contacts_{:06d}.vtp", increment);
      io::write_vtp(
          (out_dir / contact_name).string(),
          io::contact_poly_data(
              model, problem.state(), *problem.contact(), problem.contact_outputs(),
              problem.box(problem.load_factor()).value_or(geometry::PeriodicBox{}).lengths));
      contacts_pvd.add(t, contact_name);
      contacts_pvd.write();
    }
    if (const auto b = problem.box(t)) {
      const std::string box_name = fmt::format("vtk/box_{:06d}.vtp", increment);
      io::write_vtp((out_dir / box_name).string(), io::box_poly_data(*b));
      io::write_vtp((out_dir / "box.vtp").string(), io::box_poly_data(*b));
      box_pvd.add(t, box_name);
      box_pvd.write();
    }
  };
  write_vtk(0, 0.0);

  RunSummary summary;
  int last_written = 0;
  const auto on_increment = [&](const solver::IncrementReport& r) {
    summary.increments = r.increment;
    summary.load_factor = r.load_factor;
    history << fmt::format("{},{:.17g}", r.increment, r.load_factor);
    if (compression) {
      const Compression::Row row = compression->update(problem);
      history << fmt::format(",{:.17g},{:.17g},{:.17g},{:.17g},{:.17g},{:.17g}", row.strain,
                             row.height, row.volume_fraction, row.volume_fraction_actual, row.force,
                             row.stress);
    }
    history << fmt::format(",{},{:.6e}", r.iterations, r.residual);
    for (int i : reaction_entries) {
      const auto reaction =
          boundary.reaction(i, problem.internal_force(), problem.external_force(), problem.state());
      for (double v : reaction) history << fmt::format(",{:.17g}", v);
    }
    if (const auto* c = problem.contact())
      history << fmt::format(",{},{},{:.6g},{:.17g}", c->active_contacts(), c->active_zones(),
                             c->max_penetration(), c->dissipation());
    if (compression) history << fmt::format(",{:.17g}", problem.stabilization_work());
    history << fmt::format(",{:.17g}", problem.elastic_energy());
    if (compression) history << fmt::format(",{:.17g}", compression->external_work());
    history << fmt::format(",{},{:.3f}\n", r.cutbacks, elapsed());
    history.flush();
    if (r.increment % spec.output.every == 0 || r.load_factor >= 1.0) {
      write_vtk(r.increment, r.load_factor);
      last_written = r.increment;
    }
    if (progress) progress(r, elapsed());
  };

  auto linear = solver::make_direct_solver();
  VecX u = problem.initial_unknowns();
  bool loaded = compression.has_value();
  for (const auto& c : boundary.conditions())
    loaded =
        loaded || c.displacement.norm() > 0.0 || c.rotation.norm() > 0.0 || c.force.norm() > 0.0;
  try {
    if (loaded) {
      solver::solve_incrementally(problem, u, spec.loading, *linear, on_increment);
      summary.exit_status = 0;
      summary.message =
          compression ? fmt::format("reached the compression strain {}", spec.compression->strain)
                      : "reached load factor 1";
    } else {
      // The reference is stress-free: with no load and no prescribed motion it is the solution.
      summary.message = "nothing to solve: no load and no prescribed motion (the reference state "
                        "is the solution)";
    }
  } catch (const SolverError& e) {
    summary.exit_status = 3;
    summary.message = e.what();
    if (last_written != summary.increments) write_vtk(summary.increments, summary.load_factor);
  }
  io::write_nodes_csv((out_dir / "nodes.csv").string(), model, problem.state());
  summary.wall_time = elapsed();

  nlohmann::json meta;
  meta["program"] = "entangle";
  meta["version"] = version();
  meta["git_commit"] = git_commit();
  meta["command_line"] = options.command_line;
  meta["case_file"] = spec.file;
  meta["threads"] = options.threads;
  meta["started_utc"] = started;
  meta["wall_time_s"] = summary.wall_time;
  meta["exit_status"] = summary.exit_status;
  meta["message"] = summary.message;
  meta["increments"] = summary.increments;
  meta["load_factor"] = summary.load_factor;
  meta["fibres"] = model.fibres().size();
  meta["nodes"] = model.n_nodes();
  meta["elements"] = model.elements().size();
  meta["unknowns"] = model.n_dofs();
  meta["free_unknowns"] = boundary.n_free();
  io::write_text_atomically((out_dir / "metadata.json").string(), meta.dump(2) + "\n");
  return summary;
}

} // namespace entangle::simulation

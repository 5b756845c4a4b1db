#include "entangle/simulation/run.hpp"

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <chrono>
#include <ctime>
#include <filesystem>
#include <fstream>

#include "entangle/core/error.hpp"
#include "entangle/core/version.hpp"
#include "entangle/io/fibre_output.hpp"
#include "entangle/io/sample_file.hpp"
#include "entangle/io/vtk_writer.hpp"
#include "entangle/model/fibre_problem.hpp"

namespace entangle::simulation {

namespace fs = std::filesystem;

namespace {

std::string now_utc() {
  const std::time_t t = std::time(nullptr);
  char buffer[32];
  std::strftime(buffer, sizeof buffer, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&t));
  return buffer;
}

} // namespace

RunSummary run_case(const io::CaseSpec& spec, const RunOptions& options,
                    const ProgressCallback& progress) {
  const auto clock_start = std::chrono::steady_clock::now();
  const std::string started = now_utc();
  auto elapsed = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - clock_start).count();
  };

  const model::FibreModel model(spec.fibres, spec.material);
  const model::BoundaryConditions boundary(model, io::node_conditions(spec));
  std::optional<geometry::PeriodicBox> box;
  if (spec.sample) box = spec.sample->sample.box;
  model::FibreProblem problem(model, boundary, spec.contact, box);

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
  history << "increment,load_factor,newton_iterations,residual";
  for (int i : reaction_entries)
    for (const char* c : {"fx", "fy", "fz", "mx", "my", "mz"})
      history << ",reaction_" << i << "_" << c;
  if (spec.contact.enabled)
    history << ",active_contacts,contact_zones,max_penetration,friction_dissipation";
  history << ",elastic_energy,cutbacks,wall_time\n";

  if (spec.sample)
    io::write_sample_outputs(out_dir.string(), spec.sample->sample,
                             spec.sample->parameters.near_distance);

  io::PvdCollection pvd((out_dir / "fibres.pvd").string());
  io::PvdCollection contacts_pvd((out_dir / "contacts.pvd").string());
  auto write_vtk = [&](int increment, double t) {
    const std::string name = fmt::format("vtk/fibres_{:06d}.vtp", increment);
    io::write_vtp((out_dir / name).string(), io::fibre_poly_data(model, problem.state()));
    pvd.add(t, name);
    pvd.write();
    if (problem.contact()) {
      const std::string contact_name = fmt::format("vtk/contacts_{:06d}.vtp", increment);
      io::write_vtp((out_dir / contact_name).string(),
                    io::contact_poly_data(model, problem.state(), *problem.contact(),
                                          problem.contact_outputs()));
      contacts_pvd.add(t, contact_name);
      contacts_pvd.write();
    }
  };
  write_vtk(0, 0.0);

  RunSummary summary;
  int last_written = 0;
  const auto on_increment = [&](const solver::IncrementReport& r) {
    summary.increments = r.increment;
    summary.load_factor = r.load_factor;
    history << fmt::format("{},{:.17g},{},{:.6e}", r.increment, r.load_factor, r.iterations,
                           r.residual);
    for (int i : reaction_entries) {
      const auto reaction =
          boundary.reaction(i, problem.internal_force(), problem.external_force(), problem.state());
      for (double v : reaction) history << fmt::format(",{:.17g}", v);
    }
    if (const auto* c = problem.contact())
      history << fmt::format(",{},{},{:.6g},{:.17g}", c->active_contacts(), c->active_zones(),
                             c->max_penetration(), c->dissipation());
    history << fmt::format(",{:.17g},{},{:.3f}\n", problem.elastic_energy(), r.cutbacks, elapsed());
    history.flush();
    if (r.increment % spec.output.every == 0 || r.load_factor >= 1.0) {
      write_vtk(r.increment, r.load_factor);
      last_written = r.increment;
    }
    if (progress) progress(r, elapsed());
  };

  auto linear = solver::make_direct_solver();
  VecX u = problem.initial_unknowns();
  bool loaded = false;
  for (const auto& c : boundary.conditions())
    loaded =
        loaded || c.displacement.norm() > 0.0 || c.rotation.norm() > 0.0 || c.force.norm() > 0.0;
  try {
    if (loaded) {
      solver::solve_incrementally(problem, u, spec.loading, *linear, on_increment);
      summary.exit_status = 0;
      summary.message = "reached load factor 1";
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

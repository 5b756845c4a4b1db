#include "entangle/simulation/run.hpp"

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include <array>
#include <chrono>
#include <cmath>
#include <csignal>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <limits>
#include <new>
#include <numbers>

#include <sys/resource.h>

#include "entangle/core/error.hpp"
#include "entangle/core/version.hpp"
#include "entangle/io/checkpoint.hpp"
#include "entangle/io/fibre_output.hpp"
#include "entangle/io/sample_file.hpp"
#include "entangle/io/vtk_writer.hpp"
#include "entangle/model/fibre_problem.hpp"
#include "entangle/sample/sample.hpp"
#include "entangle/simulation/restart.hpp"
#include "entangle/solver/iterative_solver.hpp"
#include "entangle/solver/runtime.hpp"

namespace entangle::simulation {

namespace fs = std::filesystem;

namespace {

std::string signal_name(int signal) {
  switch (signal) {
  case SIGINT:
    return "SIGINT";
  case SIGTERM:
    return "SIGTERM";
  default:
    return "signal " + std::to_string(signal);
  }
}

/// Removes the ParaView files vtk/{fibres,contacts,box}_NNNNNN.vtp numbered above `increment`
/// (written by the run after the checkpoint it restarts from).
void remove_vtk_after(const fs::path& vtk, int increment) {
  std::error_code ec;
  if (!fs::is_directory(vtk, ec)) return;
  std::vector<fs::path> stale;
  for (const auto& entry : fs::directory_iterator(vtk, ec)) {
    const std::string name = entry.path().filename().string();
    for (const std::string prefix : {"fibres_", "contacts_", "box_"}) {
      if (name.rfind(prefix, 0) != 0 || name.size() <= prefix.size() + 4 ||
          name.substr(name.size() - 4) != ".vtp")
        continue;
      const std::string digits = name.substr(prefix.size(), name.size() - prefix.size() - 4);
      if (digits.find_first_not_of("0123456789") != std::string::npos || digits.size() > 9)
        continue;
      if (std::stoll(digits) > increment) stale.push_back(entry.path());
    }
  }
  for (const auto& path : stale) fs::remove(path, ec);
}

/// Peak resident memory of this process so far, in MiB.
double peak_memory_mib() {
  rusage usage{};
  if (getrusage(RUSAGE_SELF, &usage) != 0) return 0.0;
  return static_cast<double>(usage.ru_maxrss) / 1024.0; // KiB on Linux
}

constexpr const char* kTimingsHeader =
    "increment,newton_iterations,detection,pattern,beam_assembly,contact_assembly,analysis,"
    "factorization,solve,krylov,other,total,peak_memory_mib\n";

/// Where the time went, accumulated: the problem's and the linear solver's shares.
struct TimeSplit {
  double detection = 0.0, pattern = 0.0, beam = 0.0, contact = 0.0;
  double analysis = 0.0, factorization = 0.0, solve = 0.0, krylov = 0.0;
  double measured() const {
    return detection + pattern + beam + contact + analysis + factorization + solve + krylov;
  }
  static TimeSplit of(const model::ProblemTimings& p, const solver::LinearSolverStats& l) {
    return {p.detection,        p.pattern,          p.beam_assembly,
            p.contact_assembly, l.analysis_seconds, l.factorization_seconds,
            l.solve_seconds,    l.krylov_seconds};
  }
};

/// The rows of an earlier timings.csv up to `increment` (a restart goes on after them), or
/// just the header when there is none.
std::string timings_before(const fs::path& file, int increment) {
  std::ifstream in(file);
  std::string text = kTimingsHeader;
  if (!in) return text;
  std::string line;
  std::getline(in, line); // its header
  while (std::getline(in, line)) {
    const auto comma = line.find(',');
    if (comma == std::string::npos || comma == 0 || comma > 9 ||
        line.find_first_not_of("0123456789") != comma)
      continue;
    if (std::stoi(line.substr(0, comma)) <= increment) text += line + "\n";
  }
  return text;
}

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
    std::array<double, 2> lateral_length, lateral_force; ///< along lateral_axes()
  };
  /// The two lateral axes, in the order of their columns.
  std::array<int, 2> lateral_axes() const { return {(box_.axis + 1) % 3, (box_.axis + 2) % 3}; }
  /// The measures at the problem's committed state; accumulates the external work (of the
  /// load along the axis and of the lateral box forces, zero when the sides are held).
  Row update(const model::FibreProblem& problem) {
    const double t = problem.load_factor();
    const Vec3 l = problem.box(t)->lengths;
    Row row{};
    row.height = l(box_.axis);
    row.strain = 1.0 - row.height / height0_;
    row.volume_fraction = box_.lateral_free ? volume_fraction0_ * box_.initial.volume() / l.prod()
                                            : volume_fraction0_ * height0_ / row.height;
    row.volume_fraction_actual = fibre_volume(problem.state()) / l.prod();
    // The compressive load: minus the force conjugate to the box height.
    row.force = -problem.box_force()(box_.axis);
    row.stress = row.force * row.height / l.prod();
    work_ += 0.5 * (previous_force_ + row.force) * (previous_height_ - row.height);
    previous_force_ = row.force;
    previous_height_ = row.height;
    const auto axes = lateral_axes();
    for (std::size_t i = 0; i < 2; ++i) {
      row.lateral_length[i] = l(axes[i]);
      row.lateral_force[i] = problem.box_force()(axes[i]);
      if (box_.lateral_free) // F_k = dW / dL_k: the work done on the sample is F_k dL_k
        work_ += 0.5 * (previous_lateral_force_[i] + row.lateral_force[i]) *
                 (row.lateral_length[i] - previous_lateral_length_[i]);
      previous_lateral_force_[i] = row.lateral_force[i];
      previous_lateral_length_[i] = row.lateral_length[i];
    }
    return row;
  }
  double external_work() const { return work_; }
  /// The accumulators (previous height, previous force, external work, then the previous
  /// lateral lengths and forces), for a checkpoint.
  std::vector<double> accumulators() const {
    return {previous_height_,
            previous_force_,
            work_,
            previous_lateral_length_[0],
            previous_lateral_length_[1],
            previous_lateral_force_[0],
            previous_lateral_force_[1]};
  }
  /// From a checkpoint's accumulators (3 from a version without the lateral ones).
  void restore(const std::vector<double>& a) {
    previous_height_ = a[0];
    previous_force_ = a[1];
    work_ = a[2];
    if (a.size() >= 7) {
      previous_lateral_length_ = {a[3], a[4]};
      previous_lateral_force_ = {a[5], a[6]};
    }
  }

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
  std::array<double, 2> previous_lateral_length_{box_.initial.lengths((box_.axis + 1) % 3),
                                                 box_.initial.lengths((box_.axis + 2) % 3)};
  std::array<double, 2> previous_lateral_force_{};
};

} // namespace

namespace {

/// The first line of history.csv for `spec`, with its newline.
std::string history_header(const io::CaseSpec& spec) {
  std::string header = "increment,load_factor";
  if (spec.compression) {
    header += ",strain,box_height,volume_fraction,volume_fraction_actual,force,stress";
    const char* const names[] = {"x", "y", "z"};
    const int axis = spec.compression->axis;
    for (const char* what : {"box_length", "lateral_force"})
      for (int k : {(axis + 1) % 3, (axis + 2) % 3})
        header += fmt::format(",{}_{}", what, names[k]);
  }
  header += ",newton_iterations,residual";
  for (std::size_t i = 0; i < spec.boundary.size(); ++i)
    if (spec.boundary[i].condition.constrains())
      for (const char* c : {"fx", "fy", "fz", "mx", "my", "mz"})
        header += fmt::format(",reaction_{}_{}", i, c);
  if (spec.contact.enabled)
    header += ",active_contacts,contact_zones,max_penetration,friction_dissipation,"
              "contact_rebuild_energy";
  if (spec.compression) header += ",stabilization_energy";
  header += ",elastic_energy";
  if (spec.compression) header += ",external_work";
  header += ",cutbacks,wall_time\n";
  return header;
}

/// The energy account of a compression run at its committed state: history.csv's last row.
EnergyAccount energy_account(const model::FibreProblem& problem, const Compression& compression) {
  EnergyAccount e;
  e.external_work = compression.external_work();
  e.elastic_energy = problem.elastic_energy();
  e.stabilization_energy = problem.stabilization_work();
  if (const auto* c = problem.contact()) {
    e.friction_dissipation = c->dissipation();
    e.contact_rebuild_energy = problem.contact_rebuild_energy();
  }
  return e;
}

/// The linear solver a run used: `loading.linear_solver`, `auto` as `direct` or (once it
/// switched) `iterative`.
std::string linear_used(const std::string& choice, const solver::LinearSolver& linear) {
  if (choice != "auto") return choice;
  return linear.stats().switched != 0 ? "iterative" : "direct";
}

/// The linear solver of `loading.linear_solver` (solver::SolverSettings::linear_solver): for
/// `auto`, the direct one within the limits `loading.direct_memory_limit` and
/// `loading.direct_operations_limit`, the iterative one once the direct one declined a
/// factorization beyond them (its fallback held to the memory limit).
std::unique_ptr<solver::LinearSolver> make_linear_solver(const solver::SolverSettings& loading,
                                                         const model::FibreProblem& problem) {
  using solver::UnsymmetricMethod;
  const auto lu = loading.lu == "mumps" ? solver::LuPackage::mumps : solver::LuPackage::umfpack;
  const std::string& choice = loading.linear_solver;
  if (choice == "direct") return solver::make_direct_solver(UnsymmetricMethod::lu, lu);
  if (choice == "symmetric_part")
    return solver::make_direct_solver(UnsymmetricMethod::symmetric_part, lu);
  if (choice == "reuse")
    return solver::make_reusing_solver(solver::make_direct_solver(UnsymmetricMethod::lu, lu));
  // The iterative solver's first level is the ILUT: no strong pattern.
  if (choice == "iterative")
    return solver::make_iterative_solver(
        solver::SparseMatrix(), problem.coarse_basis(),
        solver::make_direct_solver(UnsymmetricMethod::symmetric_part, lu));
  const double memory = loading.direct_memory_limit * solver::kBytesPerGiB;
  return solver::make_auto_solver(
      solver::make_direct_solver(UnsymmetricMethod::lu, lu,
                                 {memory, loading.direct_operations_limit}),
      [&problem, lu, memory] {
        return solver::make_iterative_solver(
            solver::SparseMatrix(), problem.coarse_basis(),
            solver::make_direct_solver(UnsymmetricMethod::symmetric_part, lu,
                                       {memory, std::numeric_limits<double>::infinity()}));
      });
}

} // namespace

RestartPlan check_restart(const io::CaseSpec& spec, const RunOptions& options) {
  const fs::path out_dir(options.output_directory);
  const io::CheckpointSeries checkpoints((out_dir / "checkpoints").string(), spec.checkpoint.keep);
  std::string resolved_yaml;
  {
    YAML::Emitter emitter;
    emitter << io::to_yaml(spec);
    resolved_yaml = emitter.c_str();
  }
  RestartPlan plan;
  if (!fs::is_directory(out_dir))
    throw InputError(fmt::format("--restart {}: no such folder", out_dir.string()));
  plan.file = checkpoints.latest();
  if (plan.file.empty())
    throw InputError(
        fmt::format("--restart {}: no checkpoint in {} to restart from (a run writes one every "
                    "checkpoint.every increments, at the end and when stopped)",
                    out_dir.string(), checkpoints.directory()));
  plan.checkpoint = from_checkpoint(io::read_checkpoint(plan.file));
  YAML::Node before;
  try {
    before = YAML::Load(plan.checkpoint.case_yaml);
  } catch (const YAML::Exception& e) {
    throw InputError(plan.file + ": texts/case_yaml: not a YAML case (" + e.what() + ")");
  }
  // The checkpoint's case resolved again by this version: a key that a later version added
  // (absent from an older checkpoint) takes its default there, as here, and is no change.
  // A case this version cannot read (a key it no longer knows) is compared as written.
  try {
    auto source = std::make_shared<io::YamlSource>();
    source->file = spec.file;
    YAML::Emitter emitter;
    emitter << io::to_yaml(io::parse_case(before, source));
    before = YAML::Load(emitter.c_str());
  } catch (const std::exception&) {
    // compared as written
  }
  if (const auto d = case_difference(before, YAML::Load(resolved_yaml)))
    throw InputError(fmt::format(
        "{}: cannot restart from {}: the model differs, {} (a restart may change loading, "
        "output, checkpoint, compression.strain and contact.max_slide only)",
        spec.file, plan.file, *d));
  const double t = plan.checkpoint.solver.load_factor;
  if (spec.compression) {
    try {
      plan.strain_before = before["compression"]["strain"].as<double>();
    } catch (const YAML::Exception&) {
      throw InputError(plan.file + ": texts/case_yaml: no compression.strain");
    }
    const double reached = plan.strain_before * t;
    if (plan.strain_before != spec.compression->strain) {
      for (const auto& b : spec.boundary)
        if (b.has_displacement || b.has_rotation || b.has_force)
          throw InputError(fmt::format(
              "{}: compression.strain: a restart that changes the strain rescales the load "
              "factor, which the boundary entries' loads follow too: not with loaded "
              "boundary entries (keep compression.strain = {})",
              spec.file, plan.strain_before));
      plan.scale = plan.strain_before / spec.compression->strain;
    }
    if (!(spec.compression->strain > reached) || t * plan.scale >= 1.0 - 1e-12)
      throw InputError(fmt::format(
          "{}: compression.strain: the checkpoint {} has reached strain {}; a restart may "
          "raise compression.strain (here {}) above it to go further",
          spec.file, plan.file, reached, spec.compression->strain));
  } else if (t >= 1.0 - 1e-12) {
    throw InputError(fmt::format("{}: the checkpoint {} is at load factor 1: nothing left to do",
                                 spec.file, plan.file));
  }
  if (options.stop_after > 0 && options.stop_after <= plan.checkpoint.solver.increment)
    throw InputError(fmt::format(
        "--stop-after {}: the checkpoint {} is at increment {} already; give a later increment "
        "(at least {}), or none",
        options.stop_after, plan.file, plan.checkpoint.solver.increment,
        plan.checkpoint.solver.increment + 1));
  // Its rows go on under this version's column names.
  const std::string header = history_header(spec);
  if (plan.checkpoint.history_csv.compare(0, header.size(), header) != 0)
    throw InputError(fmt::format(
        "{}: the history in {} has other columns than this version writes (a checkpoint of "
        "an earlier version): restart it with that version, or run the case afresh",
        spec.file, plan.file));
  return plan;
}

RunSummary run_case(const io::CaseSpec& spec, const RunOptions& options,
                    const ProgressCallback& progress) {
  const auto clock_start = std::chrono::steady_clock::now();
  const std::string started = now_utc();
  double wall_time_before = 0.0; // of the runs before a restart
  auto elapsed = [&] {
    return wall_time_before +
           std::chrono::duration<double>(std::chrono::steady_clock::now() - clock_start).count();
  };
  const fs::path out_dir(options.output_directory);
  const io::CheckpointSeries checkpoints((out_dir / "checkpoints").string(), spec.checkpoint.keep);
  std::string resolved_yaml;
  {
    YAML::Emitter emitter;
    emitter << io::to_yaml(spec);
    resolved_yaml = emitter.c_str();
  }

  // A restart: the checkpoint read and checked against the case before anything is written.
  std::optional<RunCheckpoint> restart;
  std::string restart_file;
  double scale = 1.0; // old load factor -> new one (a raised compression strain)
  double strain_before = 0.0;
  if (options.restart) {
    RestartPlan plan = check_restart(spec, options);
    restart = std::move(plan.checkpoint);
    restart_file = plan.file;
    scale = plan.scale;
    strain_before = plan.strain_before;
    if (restart->version != version())
      spdlog::warn("warning: {} was written by entangle {}, this is {}: the continuation may "
                   "differ in round-off from a run that did not stop",
                   restart_file, restart->version, version());
  }

  // A compression without contact presses fibres through one another: allowed (a test of the
  // beams and ties alone), but rarely meant.
  if (spec.compression && !spec.contact.enabled)
    spdlog::warn(
        "warning: {}: a compression test without contact (no contact: block, or "
        "contact.enabled false): the fibres pass through one another; give `contact: {{}}` "
        "for contact with its defaults",
        spec.file.empty() ? std::string("the case") : spec.file);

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
  if (periodicity && spec.compression)
    periodicity->box.lateral_free = spec.compression->lateral == "free";
  const model::BoundaryConditions boundary(model, io::node_conditions(spec), periodicity);
  model::FibreProblem problem(model, boundary, spec.contact);
  // contact.max_slide cuts back no step that a cut-back would take below
  // loading.line_search_step, where the driver would try the line search instead.
  problem.set_slide_check(2.0 * spec.loading.line_search_step);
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
    problem.set_energy_check(spec.compression->max_energy_loss,
                             spec.compression->energy_check_min_step);
  }

  solver::SolverState solver_state = solver::SolverState::start(problem.initial_unknowns());
  if (restart) {
    solver_state = restart->solver;
    if (scale != 1.0) {
      // The same box heights at the new target strain: t' = t s_old / s_new.
      solver_state.origin *= scale;
      solver_state.load_factor *= scale;
      if (solver_state.previous_load_factor >= 0.0) solver_state.previous_load_factor *= scale;
      solver_state.step *= scale;
      for (auto* entries : {&restart->fibres_pvd, &restart->contacts_pvd, &restart->box_pvd})
        for (auto& entry : *entries) entry.first *= scale;
    }
    try {
      if (solver_state.unknowns.size() != boundary.n_free())
        throw std::invalid_argument(fmt::format("{} free unknowns for a case of {}",
                                                solver_state.unknowns.size(), boundary.n_free()));
      problem.restore(restart->problem, solver_state.load_factor);
    } catch (const std::invalid_argument& e) {
      throw InputError(
          fmt::format("{}: {} does not fit the case: {}", spec.file, restart_file, e.what()));
    }
    if (compression.has_value() != restart->compression.has_value())
      throw InputError(fmt::format("{}: {} does not fit the case: compression accumulators {}",
                                   spec.file, restart_file,
                                   compression ? "missing" : "for a case without compression"));
    if (compression) {
      compression->restore(*restart->compression);
      problem.set_work_done(compression->external_work());
    }
    wall_time_before = restart->wall_time;
  }

  // history.csv: written and flushed row by row, so a run stopped at any time keeps its rows;
  // also kept in memory for the checkpoints. A restart takes it from its checkpoint.
  std::vector<int> reaction_entries;
  for (std::size_t i = 0; i < spec.boundary.size(); ++i)
    if (spec.boundary[i].condition.constrains()) reaction_entries.push_back(static_cast<int>(i));
  std::string history_text = restart ? restart->history_csv : history_header(spec);

  fs::create_directories(out_dir / "vtk");
  // A run that starts afresh in a folder of an earlier run: its checkpoints go (a restart
  // would take the highest-numbered one).
  if (!restart)
    for (const std::string& old : checkpoints.list()) fs::remove(old);
  io::write_text_atomically((out_dir / "case.resolved.yaml").string(),
                            std::string("# entangle ") + version() +
                                ": the case as run, every default filled in\n" + resolved_yaml +
                                "\n");
  io::write_text_atomically((out_dir / "history.csv").string(), history_text);
  std::ofstream history(out_dir / "history.csv", std::ios::app);
  if (!history) throw std::runtime_error("cannot write " + (out_dir / "history.csv").string());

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
  RunSummary summary;
  int last_written = 0;
  int last_checkpoint = 0;
  if (restart) {
    // The collections as they were at the checkpoint; files written after it go.
    remove_vtk_after(out_dir / "vtk", solver_state.increment);
    for (auto [entries, collection] :
         {std::pair{&restart->fibres_pvd, &pvd}, std::pair{&restart->contacts_pvd, &contacts_pvd},
          std::pair{&restart->box_pvd, &box_pvd}}) {
      for (const auto& [time, file] : *entries) collection->add(time, file);
      if (!entries->empty()) collection->write();
    }
    summary.increments = last_written = last_checkpoint = solver_state.increment;
    summary.load_factor = solver_state.load_factor;
    // The account at the checkpoint, until an increment of this session converges.
    if (compression) summary.energy = energy_account(problem, *compression);
  } else {
    write_vtk(0, 0.0);
  }

  std::unique_ptr<solver::LinearSolver> linear = make_linear_solver(spec.loading, problem);
  if (restart) linear->restore_adaptive_state(restart->linear_solver);

  const int restarts = restart ? restart->restarts + 1 : 0;
  auto save_checkpoint = [&] {
    RunCheckpoint c;
    c.case_yaml = resolved_yaml;
    c.version = version();
    c.git_commit = git_commit();
    c.solver = solver_state;
    c.problem = problem.committed_state();
    c.linear_solver = linear->adaptive_state();
    if (compression) c.compression = compression->accumulators();
    c.history_csv = history_text;
    c.wall_time = elapsed();
    c.restarts = restarts;
    c.fibres_pvd = pvd.entries();
    c.contacts_pvd = contacts_pvd.entries();
    c.box_pvd = box_pvd.entries();
    last_checkpoint = solver_state.increment;
    try {
      summary.checkpoint = checkpoints.save(solver_state.increment, to_checkpoint(c));
    } catch (const std::runtime_error& e) {
      // The run goes on without it (a full disk): the previous checkpoints are still there.
      spdlog::warn("warning: no checkpoint at increment {}: {}", solver_state.increment, e.what());
    }
  };

  // timings.csv: where each increment's wall time went (a measurement: not reproducible, and
  // not in the checkpoints; a restart keeps the rows up to its checkpoint).
  io::write_text_atomically((out_dir / "timings.csv").string(),
                            restart
                                ? timings_before(out_dir / "timings.csv", solver_state.increment)
                                : std::string(kTimingsHeader));
  std::ofstream timings(out_dir / "timings.csv", std::ios::app);
  if (!timings) throw std::runtime_error("cannot write " + (out_dir / "timings.csv").string());
  TimeSplit split_before = TimeSplit::of(problem.timings(), linear->stats());
  double elapsed_before = elapsed();
  const auto on_increment = [&](const solver::IncrementReport& r) {
    const TimeSplit split = TimeSplit::of(problem.timings(), linear->stats());
    const double now = elapsed();
    {
      const TimeSplit& b = split_before;
      const double total = now - elapsed_before;
      const double measured = split.measured() - b.measured();
      timings << fmt::format(
          "{},{},{:.6f},{:.6f},{:.6f},{:.6f},{:.6f},{:.6f},{:.6f},{:.6f},{:.6f},"
          "{:.6f},{:.1f}\n",
          r.increment, r.iterations, split.detection - b.detection, split.pattern - b.pattern,
          split.beam - b.beam, split.contact - b.contact, split.analysis - b.analysis,
          split.factorization - b.factorization, split.solve - b.solve, split.krylov - b.krylov,
          std::max(0.0, total - measured), total, peak_memory_mib());
      timings.flush();
    }
    summary.increments = r.increment;
    summary.load_factor = r.load_factor;
    std::string row = fmt::format("{},{:.17g}", r.increment, r.load_factor);
    if (compression) {
      const Compression::Row c = compression->update(problem);
      problem.set_work_done(compression->external_work());
      row += fmt::format(",{:.17g},{:.17g},{:.17g},{:.17g},{:.17g},{:.17g}", c.strain, c.height,
                         c.volume_fraction, c.volume_fraction_actual, c.force, c.stress);
      row += fmt::format(",{:.17g},{:.17g},{:.17g},{:.17g}", c.lateral_length[0],
                         c.lateral_length[1], c.lateral_force[0], c.lateral_force[1]);
    }
    row += fmt::format(",{},{:.6e}", r.iterations, r.residual);
    for (int i : reaction_entries) {
      const auto reaction =
          boundary.reaction(i, problem.internal_force(), problem.external_force(), problem.state());
      for (double v : reaction) row += fmt::format(",{:.17g}", v);
    }
    if (const auto* c = problem.contact())
      row += fmt::format(",{},{},{:.6g},{:.17g},{:.17g}", c->active_contacts(), c->active_zones(),
                         c->max_penetration(), c->dissipation(), problem.contact_rebuild_energy());
    if (compression) row += fmt::format(",{:.17g}", problem.stabilization_work());
    row += fmt::format(",{:.17g}", problem.elastic_energy());
    if (compression) row += fmt::format(",{:.17g}", compression->external_work());
    row += fmt::format(",{},{:.3f}\n", r.cutbacks, elapsed());
    if (compression) summary.energy = energy_account(problem, *compression);
    history << row;
    history.flush();
    history_text += row;
    if (r.increment % spec.output.every == 0 || r.load_factor >= 1.0) {
      write_vtk(r.increment, r.load_factor);
      last_written = r.increment;
    }
    if (spec.checkpoint.every > 0 && r.increment % spec.checkpoint.every == 0) save_checkpoint();
    if (progress) progress(r, elapsed());
    // The outputs of this increment count in the next one's "other".
    split_before = TimeSplit::of(problem.timings(), linear->stats());
    elapsed_before = now;
  };
  int stopped_by = 0; // the signal that stopped the run
  const auto stop = [&] {
    if (options.interrupt && *options.interrupt != 0) stopped_by = *options.interrupt;
    return stopped_by != 0 || (options.stop_after > 0 && summary.increments >= options.stop_after);
  };

  bool loaded = compression.has_value();
  for (const auto& c : boundary.conditions())
    loaded =
        loaded || c.displacement.norm() > 0.0 || c.rotation.norm() > 0.0 || c.force.norm() > 0.0;
  const std::string to_go_on =
      fmt::format("to go on: entangle run {} --restart {}", spec.file, out_dir.string());
  try {
    if (loaded) {
      summary.completed = solver::solve_incrementally(problem, solver_state, spec.loading, *linear,
                                                      on_increment, stop);
      if (summary.completed) {
        summary.exit_status = 0;
        summary.message =
            compression ? fmt::format("reached the compression strain {}", spec.compression->strain)
                        : "reached load factor 1";
      } else if (stopped_by != 0) {
        summary.exit_status = kExitSignal + stopped_by;
        summary.message =
            fmt::format("interrupted by {} after increment {} (load factor {:.6g}); {}",
                        signal_name(stopped_by), summary.increments, summary.load_factor, to_go_on);
      } else {
        summary.exit_status = 0;
        summary.message = fmt::format("stopped after increment {} (load factor {:.6g}) as asked "
                                      "(--stop-after); {}",
                                      summary.increments, summary.load_factor, to_go_on);
      }
    } else {
      // The reference is stress-free: with no load and no prescribed motion it is the solution.
      summary.completed = true;
      summary.message = "nothing to solve: no load and no prescribed motion (the reference state "
                        "is the solution)";
    }
  } catch (const SolverError& e) {
    summary.exit_status = kExitSolver;
    summary.message = e.what();
  } catch (const std::bad_alloc&) {
    // A large sample's tangent or its factorization (the iterative solver's incomplete LU
    // reserves its fill at once) may not fit: the committed state is whole, as after a solver
    // error (what the failed allocation would have held is freed by now).
    summary.exit_status = kExitSolver;
    summary.message = fmt::format(
        "out of memory in the increment after {} (load factor {:.6g}): {} free unknowns with "
        "the {} linear solver need more memory than this process may use (peak so far {:.0f} "
        "MiB; docs/performance.md, section \"Scale\", gives the memory of large samples)",
        summary.increments, summary.load_factor, boundary.n_free(),
        linear_used(spec.loading.linear_solver, *linear), peak_memory_mib());
  }
  if (loaded) {
    if (last_written != summary.increments) write_vtk(summary.increments, summary.load_factor);
    // The last converged increment, for a restart (after its ParaView files: in the
    // collections it restores).
    if (summary.increments > last_checkpoint) save_checkpoint();
  }
  io::write_nodes_csv((out_dir / "nodes.csv").string(), model, problem.state());
  summary.wall_time = elapsed();

  nlohmann::json meta;
  meta["program"] = "entangle";
  meta["version"] = version();
  meta["git_commit"] = git_commit();
  meta["blas"] = solver::blas_library();
  meta["blas_kernels"] = solver::blas_kernels();
  meta["command_line"] = options.command_line;
  meta["case_file"] = spec.file;
  meta["threads"] = options.threads;
  meta["started_utc"] = started;
  meta["wall_time_s"] = summary.wall_time;
  meta["exit_status"] = summary.exit_status;
  meta["completed"] = summary.completed;
  meta["message"] = summary.message;
  if (stopped_by != 0) meta["signal"] = signal_name(stopped_by);
  meta["increments"] = summary.increments;
  meta["load_factor"] = summary.load_factor;
  meta["checkpoint"] = summary.checkpoint.empty()
                           ? nlohmann::json()
                           : nlohmann::json(fs::relative(summary.checkpoint, out_dir).string());
  meta["restarts"] = restarts;
  if (summary.energy) {
    const EnergyAccount& e = *summary.energy;
    const bool worked = e.external_work > 0.0;
    meta["energy"] = {{"external_work", e.external_work},
                      {"elastic_energy", e.elastic_energy},
                      {"friction_dissipation", e.friction_dissipation},
                      {"stabilization_energy", e.stabilization_energy},
                      {"contact_rebuild_energy", e.contact_rebuild_energy},
                      {"work_balance", worked ? nlohmann::json(e.balance()) : nlohmann::json()},
                      {"stabilization_share",
                       worked ? nlohmann::json(e.stabilization_share()) : nlohmann::json()}};
  }
  if (restart) {
    nlohmann::json from;
    from["checkpoint"] = fs::relative(restart_file, out_dir).string();
    from["increment"] = restart->solver.increment;
    from["load_factor"] = restart->solver.load_factor;
    if (compression) {
      from["strain"] = strain_before * restart->solver.load_factor;
      from["target_strain"] = strain_before;
    }
    from["version"] = restart->version;
    from["git_commit"] = restart->git_commit;
    meta["restarted_from"] = from;
  }
  {
    // This session's time (not the runs' before a restart), where it went.
    const TimeSplit t = TimeSplit::of(problem.timings(), linear->stats());
    const double session = elapsed() - wall_time_before;
    const solver::LinearSolverStats l = linear->stats();
    meta["time_split_s"] = {{"detection", t.detection},
                            {"pattern", t.pattern},
                            {"beam_assembly", t.beam},
                            {"contact_assembly", t.contact},
                            {"analysis", t.analysis},
                            {"factorization", t.factorization},
                            {"solve", t.solve},
                            {"krylov", t.krylov},
                            {"other", std::max(0.0, session - t.measured())},
                            {"total", session}};
    meta["linear_solver"] = linear_used(spec.loading.linear_solver, *linear);
    meta["linear_solver_calls"] = {{"analyses", l.analyses},
                                   {"factorizations", l.factorizations},
                                   {"padded_factorizations", l.padded},
                                   {"delayed_pivots", l.delayed_pivots},
                                   {"solves", l.solves},
                                   {"reuses", l.reuses},
                                   {"krylov_iterations", l.krylov_iterations},
                                   {"krylov_failures", l.krylov_failures},
                                   {"krylov_inexact", l.krylov_inexact},
                                   {"diagonal_shifts", l.shifts},
                                   {"switched", l.switched}};
    meta["peak_memory_mib"] = peak_memory_mib();
    // This session's increments cut back by compression.max_energy_loss.
    meta["energy_rejections"] = problem.energy_rejections();
  }
  meta["fibres"] = model.fibres().size();
  meta["nodes"] = model.n_nodes();
  meta["elements"] = model.elements().size();
  meta["unknowns"] = model.n_dofs();
  meta["free_unknowns"] = boundary.n_free();
  io::write_text_atomically((out_dir / "metadata.json").string(), meta.dump(2) + "\n");
  return summary;
}

} // namespace entangle::simulation

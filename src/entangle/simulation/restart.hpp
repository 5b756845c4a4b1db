#pragma once
/// @file
/// What a run writes into its checkpoints and reads back to restart (docs/outputs.md,
/// "Checkpoints"): the solver's state, the fibre problem's committed state (contacts
/// included), the run's accumulators and outputs so far, and the resolved case. The file
/// format itself is io/checkpoint's (generic); the names in it are chosen here.

#include <yaml-cpp/yaml.h>

#include <array>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "entangle/io/checkpoint.hpp"
#include "entangle/model/fibre_problem.hpp"
#include "entangle/solver/incremental_solver.hpp"

namespace entangle::simulation {

/// The steps of a ParaView collection: (time, file).
using PvdEntries = std::vector<std::pair<double, std::string>>;

/// Everything a run needs to continue from a converged increment as if it had not stopped.
struct RunCheckpoint {
  std::string case_yaml; ///< the resolved case of the run that wrote it
  std::string version;   ///< entangle's version and commit that wrote it
  std::string git_commit;
  solver::SolverState solver;
  model::FibreProblemState problem;
  /// The compression test's accumulators: previous height, previous force, external work,
  /// then the previous lateral lengths and forces (absent in earlier versions: 3 values).
  std::optional<std::vector<double>> compression;
  std::string history_csv; ///< history.csv as written up to this increment (header included)
  /// The linear solver's adaptive state (LinearSolver::adaptive_state; empty in checkpoints
  /// of versions without one).
  std::vector<double> linear_solver;
  double wall_time = 0.0;  ///< seconds of computation up to this increment, restarts included
  int restarts = 0;        ///< restarts before this run (0: the run that wrote it started afresh)
  PvdEntries fibres_pvd, contacts_pvd, box_pvd;
};

/// The checkpoint file's contents for `run`.
io::Checkpoint to_checkpoint(const RunCheckpoint& run);

/// Reads back what to_checkpoint wrote. Throws InputError naming the file (`checkpoint.source`)
/// and the entry when something is missing or does not fit (array sizes).
RunCheckpoint from_checkpoint(const io::Checkpoint& checkpoint);

/// Where a case differs from the case of a checkpoint in what a restart may not change: the
/// model (material, fibres or sample, boundary, contact, compression except its strain).
/// `loading`, `output`, `checkpoint` and `compression.strain` may differ. Both are resolved
/// cases (io::to_yaml, or case.resolved.yaml read back). Returns the first difference as
/// "key.path: A in the checkpoint, B here", or nothing.
std::optional<std::string> case_difference(const YAML::Node& checkpoint_case,
                                           const YAML::Node& case_now);

} // namespace entangle::simulation

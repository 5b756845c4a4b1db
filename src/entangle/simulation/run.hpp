#pragma once
/// @file
/// One run of a case: builds the fibre problem, steps the load, writes the outputs
/// (docs/outputs.md). No command-line concerns here.

#include <csignal>
#include <functional>
#include <optional>
#include <string>

#include "entangle/io/case_file.hpp"
#include "entangle/simulation/restart.hpp"
#include "entangle/solver/incremental_solver.hpp"

namespace entangle::simulation {

/// Exit status of a run the solver could not take further.
constexpr int kExitSolver = 3;
/// Exit status of a run stopped by a signal: this plus the signal number (130 for SIGINT,
/// 143 for SIGTERM), as a shell reports a process killed by it.
constexpr int kExitSignal = 128;

/// How the run is started (recorded in metadata.json).
struct RunOptions {
  std::string output_directory; ///< where the outputs go (created if needed)
  int threads = 1;
  std::string command_line;
  /// Continue from the latest checkpoint in output_directory/checkpoints (docs/outputs.md).
  bool restart = false;
  /// Stop once this increment (counted from the start, restarts included) has converged, with
  /// a checkpoint, as a signal would stop the run but with exit status 0; 0: never.
  int stop_after = 0;
  /// Set (by a signal handler) to the number of a signal that asks the run to stop: it stops
  /// once the increment in progress has converged (or failed), writes a checkpoint and the end
  /// outputs, and returns exit status kExitSignal + the number. Null: no such flag.
  const volatile std::sig_atomic_t* interrupt = nullptr;
};

/// The energy account of a compression run at its last converged increment (the last row of
/// history.csv): the work on the box against what the sample stored and dissipated.
struct EnergyAccount {
  double external_work = 0.0;
  double elastic_energy = 0.0;
  double friction_dissipation = 0.0;
  double stabilization_energy = 0.0;
  double contact_rebuild_energy = 0.0;
  /// (elastic + friction + stabilization) / external work; 0 without work done.
  double balance() const {
    return external_work > 0.0
               ? (elastic_energy + friction_dissipation + stabilization_energy) / external_work
               : 0.0;
  }
  /// stabilization / external work; 0 without work done.
  double stabilization_share() const {
    return external_work > 0.0 ? stabilization_energy / external_work : 0.0;
  }
};

/// The goals of the compression test's energy account (issue text, docs/theory.md §6): the
/// balance within this of 1, the stabilization under this share of the work.
inline constexpr double kBalanceGoal = 0.01;
inline constexpr double kStabilizationGoal = 0.01;

/// How the run ended.
struct RunSummary {
  /// 0: reached load factor 1, or stopped by stop_after; 3 (kExitSolver): the solver could not
  /// go on; 128 + N (kExitSignal): stopped by signal N.
  int exit_status = 0;
  bool completed = false; ///< whether load factor 1 was reached
  std::string message;
  int increments = 0;
  double load_factor = 0.0;
  double wall_time = 0.0; ///< seconds, restarts included
  std::string checkpoint; ///< the last checkpoint written (empty: none)
  /// A compression run's account at its last converged increment, this session's or the
  /// checkpoint's it restarted from (none: not a compression test).
  std::optional<EnergyAccount> energy;
};

/// The checkpoint a restart continues from, read and checked against the case.
struct RestartPlan {
  RunCheckpoint checkpoint;
  std::string file;           ///< its path
  double scale = 1.0;         ///< load factor of the checkpoint -> of the case (a new strain)
  double strain_before = 0.0; ///< the checkpoint's target compression strain
};

/// The checks of a restart (`options.restart`) that need no model: the output folder, its
/// latest checkpoint (read), the case against the checkpoint's (same model; a changed
/// compression strain above the strain reached and without loaded boundary entries; something
/// left to do). Throws InputError naming what is wrong; writes nothing. run_case makes them
/// too; a caller may make them first to report a bad restart before anything else.
RestartPlan check_restart(const io::CaseSpec& spec, const RunOptions& options);

/// Progress after every converged increment: the solver's report and the seconds elapsed.
using ProgressCallback = std::function<void(const solver::IncrementReport&, double elapsed)>;

/// Runs `spec`. The case must have been validated (load_case). Writes case.resolved.yaml
/// first, history.csv row by row, the ParaView series every `output.every` increments and at
/// the end, a checkpoint every `checkpoint.every` increments and at the end, nodes.csv and
/// metadata.json at the end, also when the solver stops early (then they hold the last
/// converged state and exit_status is 3) or the run is stopped.
///
/// With `options.restart`, continues the run in `options.output_directory` from its latest
/// checkpoint: the history up to it is kept and the rest written as the run would have; the
/// case must have the same model (only `loading`, `output`, `checkpoint` and a raised
/// `compression.strain` may differ). Throws InputError, having written nothing, when there is
/// no checkpoint, it cannot be read, or the case does not fit it.
RunSummary run_case(const io::CaseSpec& spec, const RunOptions& options,
                    const ProgressCallback& progress);

} // namespace entangle::simulation

#pragma once
/// @file
/// One run of a case: builds the fibre problem, steps the load, writes the outputs
/// (docs/outputs.md). No command-line concerns here.

#include <functional>
#include <string>

#include "entangle/io/case_file.hpp"
#include "entangle/solver/incremental_solver.hpp"

namespace entangle::simulation {

/// How the run is started (recorded in metadata.json).
struct RunOptions {
  std::string output_directory; ///< where the outputs go (created if needed)
  int threads = 1;
  std::string command_line;
};

/// How the run ended.
struct RunSummary {
  int exit_status = 0; ///< 0: reached load factor 1; 3: the solver could not go on
  std::string message;
  int increments = 0;
  double load_factor = 0.0;
  double wall_time = 0.0;
};

/// Progress after every converged increment: the solver's report and the seconds elapsed.
using ProgressCallback = std::function<void(const solver::IncrementReport&, double elapsed)>;

/// Runs `spec`. The case must have been validated (load_case). Writes case.resolved.yaml
/// first, history.csv row by row, the ParaView series every `output.every` increments and at
/// the end, nodes.csv and metadata.json at the end, also when the solver stops early (then
/// they hold the last converged state and exit_status is 3).
RunSummary run_case(const io::CaseSpec& spec, const RunOptions& options,
                    const ProgressCallback& progress);

} // namespace entangle::simulation

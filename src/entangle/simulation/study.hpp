#pragma once
/// @file
/// A study: its samples run as child processes of the entangle program (`entangle run` in
/// each sample's folder), at most `jobs` at once, resumable (docs/outputs.md, "Study
/// folders"). Orchestration only: the physics is in each run.

#include <csignal>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "entangle/io/study_file.hpp"

namespace entangle::simulation {

/// How a study is run.
struct StudyOptions {
  std::string output_directory; ///< the study folder (created if needed)
  std::string executable;       ///< the entangle program that runs each sample
  int jobs = 1;                 ///< samples at once
  int threads = 1;              ///< threads of each sample's run
  bool retry_failed = false;    ///< run again samples whose earlier run failed (exit status 3)
  bool status_line = false;     ///< a status line on stderr, rewritten in place (a terminal)
  std::string command_line;
  /// Set (by a signal handler) to a signal's number: the running samples get the signal (they
  /// checkpoint and stop), no other sample starts, and run_study returns 128 + the number.
  const volatile std::sig_atomic_t* interrupt = nullptr;
};

/// How one sample ended (or why it did not run).
struct SampleOutcome {
  enum class State {
    completed,     ///< ran now to its end
    done_before,   ///< already complete: not run again
    failed,        ///< ran now and did not complete (solver stopped, crash, bad restart)
    failed_before, ///< an earlier run failed (exit status 3); not run again
    interrupted,   ///< stopped by the study's signal (a checkpoint written)
    not_started,   ///< the study was stopped before it started
  };
  std::string name;
  State state = State::not_started;
  int exit_status = -1; ///< of the run (now or before); -1 when it did not run
  std::string message;  ///< the run's message (metadata.json), or why it failed
  double wall_time = 0.0;
  bool restarted = false; ///< continued from a checkpoint
};

/// A group of samples analysed together: the whole study, or one value of its sweep.
struct AnalysisGroup {
  std::string label;        ///< empty for the whole study, else the sweep value's label
  std::string folder;       ///< holds its study.json; the analysis goes to FOLDER/analysis
  std::vector<int> samples; ///< its samples (indices into the study's)
};

struct StudySummary {
  /// 0: every sample complete; 3: some failed; 128 + N: stopped by signal N.
  int exit_status = 0;
  std::vector<SampleOutcome> samples;
  std::vector<AnalysisGroup> groups;
  double wall_time = 0.0;
};

/// The checks that need no run: the study folder's existing samples must have been made by the
/// same cases (a sample's case.yaml that differs is an InputError naming it). Writes nothing.
void check_study_folder(const io::StudySpec& study, const StudyOptions& options);

/// Writes study.json, study.resolved.yaml (and, with a sweep, sweep/LABEL/study.json), then
/// runs the samples that are not complete (a sample with a checkpoint continues from it) and
/// reports each start and end on the log (spdlog info). Calls check_study_folder first.
StudySummary run_study(const io::StudySpec& study, const StudyOptions& options);

/// The manifest study.json of `samples` (paths relative to the folder it is written to, via
/// `prefix`: "" for the study folder, "../../" for sweep/LABEL/).
nlohmann::json study_manifest(const io::StudySpec& study, const std::vector<int>& samples,
                              const std::string& prefix, const std::string& label);

/// The table of the fitted exponents of an analysis (fits.json): per crimp and for the
/// ensemble, the mean over seeds +- its standard error, against the seed's values.
std::string exponent_table(const nlohmann::json& fits);

/// Seconds as `42s`, `3m07s`, `2h05m`; `--` for a negative or unknown time.
std::string format_duration(double seconds);

} // namespace entangle::simulation

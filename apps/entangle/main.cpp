// The entangle command-line program: parses the command line, loads and checks the case,
// runs it and reports. No physics here.
#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <omp.h>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <nlohmann/json.hpp>
#include <sys/wait.h>

#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include "entangle/core/error.hpp"
#include "entangle/core/version.hpp"
#include "entangle/io/case_file.hpp"
#include "entangle/io/fibre_output.hpp"
#include "entangle/io/sample_file.hpp"
#include "entangle/io/study_file.hpp"
#include "entangle/simulation/remaining_time.hpp"
#include "entangle/simulation/run.hpp"
#include "entangle/simulation/study.hpp"
#include "entangle/solver/runtime.hpp"

namespace {

constexpr int kExitInput = 2;

/// The signal that asked the run to stop (0: none); set by on_stop_signal.
volatile std::sig_atomic_t g_stop_signal = 0;

extern "C" void on_stop_signal(int signal) {
  g_stop_signal = signal;
}

/// SIGINT and SIGTERM ask the run to stop after the increment in progress (with a checkpoint).
/// SIGINT's handler is reset by the first one, so that a second Ctrl-C stops the program at
/// once. SIGTERM's stays: the senders of SIGTERM send it more than once for one stop (GNU
/// `timeout` signals the program and then its whole process group, a batch system may signal
/// every process of a job), and a second one arriving after the first was handled would
/// otherwise kill the run with nothing written; SIGKILL stops it at once. A signal ignored when
/// the program started (SIGINT in a shell's background job) stays ignored.
void install_stop_handlers() {
  for (const int signal : {SIGINT, SIGTERM}) {
    struct sigaction previous {};
    if (sigaction(signal, nullptr, &previous) == 0 && previous.sa_handler == SIG_IGN) continue;
    struct sigaction action {};
    action.sa_handler = on_stop_signal;
    sigemptyset(&action.sa_mask);
    action.sa_flags = SA_RESTART | (signal == SIGINT ? SA_RESETHAND : 0);
    sigaction(signal, &action, nullptr);
  }
}

/// What an error that ends the program says: its text, or for an exhausted memory what that
/// means and where the memory of large samples is measured.
std::string error_text(const std::exception& e) {
  if (dynamic_cast<const std::bad_alloc*>(&e) != nullptr)
    return "out of memory (std::bad_alloc): the case needs more memory than this process may "
           "use (the machine's, or a limit such as `ulimit -v`); smaller samples need less "
           "(docs/performance.md, section \"Scale\", gives the memory of large ones)";
  return e.what();
}

std::string join_command_line(int argc, char** argv) {
  std::string s;
  for (int i = 0; i < argc; ++i) {
    if (i) s += ' ';
    s += argv[i];
  }
  return s;
}

/// scripts/NAME next to the sources this program was built from, or relative to the
/// program; empty if neither exists.
std::filesystem::path find_script(const char* argv0, const std::string& name) {
  namespace fs = std::filesystem;
  std::vector<fs::path> candidates{fs::path(ENTANGLE_SOURCE_DIR) / "scripts" / name};
  std::error_code ec;
  const fs::path self = fs::canonical(fs::path(argv0), ec);
  if (!ec) candidates.push_back(self.parent_path() / "../../../scripts" / name);
  fs::path script;
  for (const auto& c : candidates)
    if (fs::is_regular_file(c)) script = c;
  return script;
}

/// `text` quoted for the shell.
std::string shell_quote(const std::string& text) {
  std::string q = "'";
  for (char c : text) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

/// Debian's interpreter has matplotlib (python3-matplotlib); another python3 on PATH may not.
std::string python_interpreter() {
  return std::filesystem::exists("/usr/bin/python3") ? "/usr/bin/python3" : "python3";
}

/// The exit status of a std::system() call.
int exit_code_of(int status) {
  return WIFEXITED(status) ? WEXITSTATUS(status) : 1;
}

/// Renders OUTDIR/sample.json with scripts/plot_sample.py (matplotlib).
int plot_sample(const char* argv0, const std::string& folder, std::string png, int size) {
  namespace fs = std::filesystem;
  const fs::path json = fs::path(folder) / "sample.json";
  if (!fs::is_regular_file(json)) {
    std::fprintf(stderr, "error: %s: no such file (run entangle generate or entangle run first)\n",
                 json.c_str());
    return kExitInput;
  }
  const fs::path script = find_script(argv0, "plot_sample.py");
  if (script.empty()) {
    std::fprintf(stderr, "error: scripts/plot_sample.py not found\n");
    return 1;
  }
  if (png.empty()) png = (fs::path(folder) / "sample.png").string();
  const std::string command = python_interpreter() + " " + shell_quote(script.string()) + " " +
                              shell_quote(json.string()) + " -o " + shell_quote(png) + " --size " +
                              std::to_string(size);
  const int status = std::system(command.c_str());
  if (status != 0) return exit_code_of(status);
  std::fprintf(stderr, "written: %s\n", png.c_str());
  return 0;
}

/// Fits the seed's power laws to a run or a study folder with scripts/analyze.py (numpy,
/// scipy, matplotlib): fits.json, figures and a report in REPORTDIR (default FOLDER/analysis).
/// A folder that is not a run or a study: the script's one-line error, exit code 2.
int analyze(const char* argv0, const std::string& folder, const std::string& report_dir,
            bool quiet) {
  namespace fs = std::filesystem;
  if (!fs::is_directory(folder)) {
    std::fprintf(stderr, "error: %s: no such folder\n", folder.c_str());
    return kExitInput;
  }
  const fs::path script = find_script(argv0, "analyze.py");
  if (script.empty()) {
    std::fprintf(stderr, "error: scripts/analyze.py not found\n");
    return 1;
  }
  std::string command =
      python_interpreter() + " " + shell_quote(script.string()) + " " + shell_quote(folder);
  if (!report_dir.empty()) command += " -o " + shell_quote(report_dir);
  if (quiet) command += " -q";
  const int status = std::system(command.c_str());
  return status == 0 ? 0 : exit_code_of(status);
}

/// Options of `entangle study`.
struct StudyArgs {
  std::string file;
  std::string output_dir;
  std::vector<std::string> overrides;
  int jobs = 0;
  int threads = 1;
  bool retry_failed = false;
  bool print_default = false;
  bool check_only = false;
  bool no_analysis = false;
};

/// `entangle study`: runs the samples (simulation::run_study), then the analysis of each group
/// (the study, or each sweep value) and prints its table of exponents.
int study(const char* argv0, const StudyArgs& a, bool quiet, const std::string& command_line) {
  namespace fs = std::filesystem;
  if (a.print_default) {
    std::fputs(entangle::io::default_study_text().c_str(), stdout);
    return 0;
  }
  entangle::io::StudySpec spec;
  entangle::simulation::StudyOptions options;
  try {
    spec = entangle::io::load_study(a.file, a.overrides);
    options.output_directory =
        a.output_dir.empty() ? "out/" + entangle::io::safe_name(spec.name) : a.output_dir;
    entangle::simulation::check_study_folder(spec, options);
  } catch (const entangle::InputError& e) {
    spdlog::error("error: {}", e.what());
    return kExitInput;
  } catch (const std::exception& e) {
    spdlog::error("error: {}", error_text(e));
    return 1;
  }
  if (a.check_only) {
    spdlog::info("{}: ok ({} sample{})", a.file.empty() ? "the default study" : a.file,
                 spec.samples.size(), spec.samples.size() == 1 ? "" : "s");
    return 0;
  }
  std::error_code ec;
  const fs::path self = fs::read_symlink("/proc/self/exe", ec);
  options.executable = ec ? fs::absolute(argv0).string() : self.string();
  const unsigned cores = std::thread::hardware_concurrency();
  options.jobs = a.jobs > 0 ? a.jobs : static_cast<int>(cores > 0 ? cores : 1);
  options.threads = a.threads;
  options.retry_failed = a.retry_failed;
  options.status_line = isatty(fileno(stderr)) != 0 && !quiet;
  options.command_line = command_line;
  options.interrupt = &g_stop_signal;
  install_stop_handlers();
  entangle::simulation::StudySummary summary;
  try {
    summary = entangle::simulation::run_study(spec, options);
  } catch (const entangle::InputError& e) {
    spdlog::error("error: {}", e.what());
    return kExitInput;
  } catch (const std::exception& e) {
    spdlog::error("error: {}", error_text(e));
    return 1;
  }
  if (summary.exit_status > entangle::simulation::kExitSignal || a.no_analysis)
    return summary.exit_status;
  int status = summary.exit_status;
  using State = entangle::simulation::SampleOutcome::State;
  for (const auto& group : summary.groups) {
    bool any = false;
    for (const int i : group.samples) {
      const State state = summary.samples[static_cast<std::size_t>(i)].state;
      any = any || state == State::completed || state == State::done_before;
    }
    if (!any) {
      spdlog::warn("{}: no sample complete, no analysis", group.folder);
      continue;
    }
    const fs::path report = fs::path(group.folder) / "analysis";
    const int code = analyze(argv0, group.folder, report.string(), true);
    if (code != 0) {
      spdlog::error("error: the analysis of {} failed (exit status {})", group.folder, code);
      if (status == 0) status = 1;
      continue;
    }
    try {
      std::ifstream stream(report / "fits.json");
      const auto fits = nlohmann::json::parse(stream);
      std::printf("study %s%s: fitted exponents\n%s", spec.name.c_str(),
                  group.label.empty() ? "" : (", " + group.label).c_str(),
                  entangle::simulation::exponent_table(fits).c_str());
      std::fflush(stdout);
    } catch (const std::exception& e) {
      spdlog::error("error: {}: {}", (report / "fits.json").string(), e.what());
      if (status == 0) status = 1;
      continue;
    }
    spdlog::info("analysis: {}", (report / "report.html").string());
  }
  return status;
}

/// A compression run's energy account at its last increment (metadata.json "energy"), and a
/// warning where a finished run's balance misses its goal.
void report_energy(const entangle::simulation::RunSummary& summary) {
  namespace sim = entangle::simulation;
  if (!summary.energy || !(summary.energy->external_work > 0.0)) return;
  const sim::EnergyAccount& e = *summary.energy;
  spdlog::info("energy at load factor {:.6g}: work balance {:.4f} ((elastic + friction + "
               "stabilization) / external work), stabilization {:.2f}% of the work (the goals at "
               "the end of a run: the balance within {:g}% of 1, the stabilization under {:g}%)",
               summary.load_factor, e.balance(), 100.0 * e.stabilization_share(),
               100.0 * sim::kBalanceGoal, 100.0 * sim::kStabilizationGoal);
  if (summary.completed && std::abs(e.balance() - 1.0) > sim::kBalanceGoal)
    spdlog::warn("warning: the work balance is {:.4f}, outside its goal: the stored and "
                 "dissipated energies hold {:.2f}% {} than the work done on the box{} "
                 "(docs/theory.md section 6, \"Work balance, measured\", says where it goes)",
                 e.balance(), 100.0 * std::abs(e.balance() - 1.0),
                 e.balance() < 1.0 ? "less" : "more",
                 e.contact_rebuild_energy != 0.0
                     ? fmt::format("; the contact elements' rebuilds changed the contact energy "
                                   "by {:.3g} times that work (contact_rebuild_energy)",
                                   e.contact_rebuild_energy / e.external_work)
                     : std::string());
}

} // namespace

int main(int argc, char** argv) {
  // The same BLAS kernels on every machine (OpenBLAS chooses them for the CPU otherwise): may
  // start the program again, so before anything else.
  entangle::solver::pin_blas_kernels(argv);
  CLI::App app{"entangle: mechanics of entangled fibre materials (3D beams with contact-friction)"};
  app.set_version_flag(
      "--version", fmt::format("entangle {} ({})", entangle::version(), entangle::git_commit()));
  app.require_subcommand(1);
  app.fallthrough(); // -q / -v also after the subcommand
  bool quiet = false;
  bool verbose = false;
  app.add_flag("-q,--quiet", quiet, "Only errors");
  app.add_flag("-v,--verbose", verbose, "More detail");

  std::string case_file;
  std::string output_dir;
  std::vector<std::string> overrides;
  int threads = 0;
  CLI::App* run = app.add_subcommand("run", "Run a case: entangle run CASE.yaml [-o OUTDIR]");
  run->add_option("case", case_file, "Case file (YAML)")->required();
  run->add_option("-o,--output", output_dir,
                  "Output folder (default: the case's output.directory)");
  run->add_option("--set", overrides, "Override a case key: --set key.path=value (repeatable)");
  run->add_option("--threads", threads, "Threads for assembly (default: all cores)")
      ->check(CLI::Range(1, 1024));
  std::string restart_dir;
  int stop_after = 0;
  run->add_option("--restart", restart_dir,
                  "Continue the run in this output folder from its latest checkpoint");
  run->add_option("--stop-after", stop_after,
                  "Stop (with a checkpoint) once this increment has converged")
      ->check(CLI::Range(1, 2147483647));
  CLI::App* check = app.add_subcommand("check", "Validate a case file without running it");
  check->add_option("case", case_file, "Case file (YAML)")->required();
  check->add_option("--set", overrides, "Override a case key: --set key.path=value (repeatable)");
  CLI::App* generate =
      app.add_subcommand("generate", "Generate the sample of a case without simulating it");
  generate->add_option("case", case_file, "Case file (YAML) with a sample: block")->required();
  generate->add_option("-o,--output", output_dir, "Output folder (default: output.directory)");
  generate->add_option("--set", overrides, "Override a case key: --set key.path=value");
  CLI::App* plot = app.add_subcommand("plot", "Pictures: entangle plot sample OUTDIR");
  std::string plot_what;
  std::string plot_dir;
  std::string plot_png;
  int plot_size = 1200;
  plot->add_option("what", plot_what, "What to draw: sample")
      ->required()
      ->check(CLI::IsMember({"sample"}));
  plot->add_option("folder", plot_dir, "An output folder holding sample.json")->required();
  plot->add_option("-o,--output", plot_png, "PNG file (default: FOLDER/sample.png)");
  plot->add_option("--size", plot_size, "Image size in pixels")->check(CLI::Range(64, 10000));
  CLI::App* analyze_cmd = app.add_subcommand(
      "analyze", "Fit the seed's power laws to a run or a study: entangle analyze OUTDIR");
  std::string analyze_dir;
  std::string analyze_out;
  analyze_cmd->add_option("folder", analyze_dir, "A run folder or a study folder")->required();
  analyze_cmd->add_option("-o,--output", analyze_out, "Report folder (default: FOLDER/analysis)");

  CLI::App* study_cmd = app.add_subcommand(
      "study", "Run a study (the seed's experiment by default): entangle study [STUDY.yaml]");
  StudyArgs study_args;
  study_cmd->add_option("study", study_args.file, "Study file (YAML; default: the seed's study)");
  study_cmd->add_option("-o,--output", study_args.output_dir,
                        "Study folder (default: out/NAME, NAME the study's name)");
  study_cmd->add_option("--jobs", study_args.jobs, "Samples at once (default: the cores)")
      ->check(CLI::Range(1, 4096));
  study_cmd->add_option("--threads", study_args.threads, "Threads of each sample (default 1)")
      ->check(CLI::Range(1, 1024));
  study_cmd
      ->add_option("--set", study_args.overrides,
                   "Override a key of every sample's case: --set key.path=value (repeatable)")
      ->allow_extra_args(false); // one value per --set: a study file may follow
  study_cmd->add_flag("--retry-failed", study_args.retry_failed,
                      "Run again the samples whose earlier run failed");
  study_cmd->add_flag("--print-default", study_args.print_default,
                      "Print the default study file and exit");
  study_cmd->add_flag("--check", study_args.check_only,
                      "Check the study and its samples' cases, run nothing");
  study_cmd->add_flag("--no-analysis", study_args.no_analysis, "Run the samples only");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e); // --help, --version
    std::fprintf(stderr, "error: %s (see entangle --help)\n", e.what());
    return kExitInput;
  }

  auto logger = spdlog::stderr_color_mt("entangle");
  spdlog::set_default_logger(logger);
  spdlog::set_pattern("%v");
  spdlog::set_level(quiet ? spdlog::level::err
                          : (verbose ? spdlog::level::debug : spdlog::level::info));

  if (plot->parsed()) return plot_sample(argv[0], plot_dir, plot_png, plot_size);
  if (analyze_cmd->parsed()) return analyze(argv[0], analyze_dir, analyze_out, quiet);
  if (study_cmd->parsed()) return study(argv[0], study_args, quiet, join_command_line(argc, argv));

  entangle::io::CaseSpec spec;
  try {
    spec = entangle::io::load_case(case_file, overrides);
  } catch (const entangle::InputError& e) {
    spdlog::error("error: {}", e.what());
    return kExitInput;
  } catch (const std::exception& e) { // the sample's generation runs out of memory
    spdlog::error("error: {}: {}", case_file, error_text(e));
    return 1;
  }
  if (check->parsed()) {
    spdlog::info("{}: ok ({} fibre{}, {} boundary entr{})", case_file, spec.fibres.size(),
                 spec.fibres.size() == 1 ? "" : "s", spec.boundary.size(),
                 spec.boundary.size() == 1 ? "y" : "ies");
    return 0;
  }

  if (generate->parsed()) {
    if (!spec.sample) {
      spdlog::error("error: {}: the case has no sample: block to generate", case_file);
      return kExitInput;
    }
    const std::string dir = output_dir.empty() ? spec.output.directory : output_dir;
    try {
      std::filesystem::create_directories(dir);
      const auto stats = entangle::io::write_sample_outputs(dir, spec.sample->sample,
                                                            spec.sample->parameters.near_distance);
      YAML::Emitter emitter;
      emitter << entangle::io::to_yaml(spec);
      entangle::io::write_text_atomically(dir + "/case.resolved.yaml",
                                          std::string(emitter.c_str()) + "\n");
      nlohmann::json meta = {{"program", "entangle"},
                             {"version", entangle::version()},
                             {"git_commit", entangle::git_commit()},
                             {"command_line", join_command_line(argc, argv)},
                             {"case_file", case_file},
                             {"exit_status", 0}};
      if (spec.sample->sample.parameters) meta["seed"] = spec.sample->sample.parameters->seed;
      entangle::io::write_text_atomically(dir + "/metadata.json", meta.dump(2) + "\n");
      spdlog::info("{}", entangle::io::stats_summary(spec.sample->sample, stats));
      spdlog::info("written: {0}/sample.json, {0}/sample.vtp, {0}/sample_stats.json", dir);
    } catch (const std::exception& e) {
      spdlog::error("error: {}", error_text(e));
      return 1;
    }
    return 0;
  }

  if (!restart_dir.empty() && !output_dir.empty()) {
    spdlog::error("error: --restart {} continues the run in that folder: give no -o", restart_dir);
    return kExitInput;
  }
  if (threads > 0) omp_set_num_threads(threads);
  const int used_threads = omp_get_max_threads();
  entangle::simulation::RunOptions options;
  options.output_directory = !restart_dir.empty()
                                 ? restart_dir
                                 : (output_dir.empty() ? spec.output.directory : output_dir);
  options.threads = used_threads;
  options.command_line = join_command_line(argc, argv);
  options.restart = !restart_dir.empty();
  options.stop_after = stop_after;
  options.interrupt = &g_stop_signal;

  const bool tty = isatty(fileno(stderr)) != 0 && !quiet;
  // The time left at the pace of the last twentieth of the load, growing with the strain in a
  // compression test (a restart's first increment has no pace yet).
  entangle::simulation::RemainingTime remaining(options.restart ? -1.0 : 0.0,
                                                spec.compression ? spec.compression->strain : 0.0);
  const auto progress = [&](const entangle::solver::IncrementReport& r, double elapsed) {
    remaining.add(elapsed, r.load_factor);
    const double eta = remaining.seconds();
    const std::string line = fmt::format(
        "increment {:5d}  load {:7.4f}  newton {:2d}  residual {:9.3e}  ETA {}", r.increment,
        r.load_factor, r.iterations, r.residual, entangle::simulation::format_duration(eta));
    if (tty) {
      std::fprintf(stderr, "\r%s%s", line.c_str(), r.load_factor >= 1.0 ? "\n" : "   ");
      std::fflush(stderr);
    } else {
      spdlog::info("{}", line);
    }
    if (r.cutbacks > 0) spdlog::debug("  after {} cut-back(s)", r.cutbacks);
    spdlog::debug("  linear solver: {}", r.linear_method);
  };

  if (options.restart) {
    try {
      entangle::simulation::check_restart(spec, options);
    } catch (const entangle::InputError& e) {
      spdlog::error("error: {}", e.what());
      return kExitInput;
    }
  }
  spdlog::info("entangle {}: {} -> {} ({} thread{}){}", entangle::version(), case_file,
               options.output_directory, used_threads, used_threads == 1 ? "" : "s",
               options.restart ? ", restarting from its latest checkpoint" : "");
  install_stop_handlers();
  try {
    const auto summary = entangle::simulation::run_case(spec, options, progress);
    if (summary.exit_status != 0 || !summary.completed) {
      if (tty) std::fprintf(stderr, "\n");
      report_energy(summary);
      if (summary.exit_status == entangle::simulation::kExitSolver) {
        spdlog::error("error: {}", summary.message);
      } else {
        spdlog::warn("{}", summary.message);
      }
      spdlog::log(summary.exit_status == 0 ? spdlog::level::info : spdlog::level::err,
                  "the last converged state (load factor {:.6g}) is in {}{}", summary.load_factor,
                  options.output_directory,
                  summary.checkpoint.empty() ? "" : ", its checkpoint " + summary.checkpoint);
      return summary.exit_status;
    }
    report_energy(summary);
    spdlog::info("done: {} increments in {:.2f} s; results in {}", summary.increments,
                 summary.wall_time, options.output_directory);
  } catch (const entangle::InputError& e) {
    spdlog::error("error: {}", e.what());
    return kExitInput;
  } catch (const std::exception& e) {
    spdlog::error("error: {}", error_text(e));
    return 1;
  }
  return 0;
}

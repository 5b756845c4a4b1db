// The entangle command-line program: parses the command line, loads and checks the case,
// runs it and reports. No physics here.
#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <omp.h>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "entangle/core/error.hpp"
#include "entangle/core/version.hpp"
#include "entangle/io/case_file.hpp"
#include "entangle/simulation/run.hpp"

namespace {

constexpr int kExitInput = 2;

std::string join_command_line(int argc, char** argv) {
  std::string s;
  for (int i = 0; i < argc; ++i) {
    if (i) s += ' ';
    s += argv[i];
  }
  return s;
}

std::string format_eta(double seconds) {
  if (!(seconds >= 0.0) || seconds > 1e7) return "--";
  if (seconds < 60) return fmt::format("{:.0f}s", seconds);
  if (seconds < 3600)
    return fmt::format("{:.0f}m{:02.0f}s", std::floor(seconds / 60), std::fmod(seconds, 60));
  return fmt::format("{:.0f}h{:02.0f}m", std::floor(seconds / 3600), std::fmod(seconds / 60, 60));
}

} // namespace

int main(int argc, char** argv) {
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
  CLI::App* check = app.add_subcommand("check", "Validate a case file without running it");
  check->add_option("case", case_file, "Case file (YAML)")->required();
  check->add_option("--set", overrides, "Override a case key: --set key.path=value (repeatable)");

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

  entangle::io::CaseSpec spec;
  try {
    spec = entangle::io::load_case(case_file, overrides);
  } catch (const entangle::InputError& e) {
    spdlog::error("error: {}", e.what());
    return kExitInput;
  }
  if (check->parsed()) {
    spdlog::info("{}: ok ({} fibre{}, {} boundary entr{})", case_file, spec.fibres.size(),
                 spec.fibres.size() == 1 ? "" : "s", spec.boundary.size(),
                 spec.boundary.size() == 1 ? "y" : "ies");
    return 0;
  }

  if (threads > 0) omp_set_num_threads(threads);
  const int used_threads = omp_get_max_threads();
  entangle::simulation::RunOptions options;
  options.output_directory = output_dir.empty() ? spec.output.directory : output_dir;
  options.threads = used_threads;
  options.command_line = join_command_line(argc, argv);

  const bool tty = isatty(fileno(stderr)) != 0 && !quiet;
  const auto progress = [&](const entangle::solver::IncrementReport& r, double elapsed) {
    const double eta = r.load_factor > 0 ? elapsed * (1.0 - r.load_factor) / r.load_factor : -1.0;
    const std::string line =
        fmt::format("increment {:5d}  load {:7.4f}  newton {:2d}  residual {:9.3e}  ETA {}",
                    r.increment, r.load_factor, r.iterations, r.residual, format_eta(eta));
    if (tty) {
      std::fprintf(stderr, "\r%s%s", line.c_str(), r.load_factor >= 1.0 ? "\n" : "   ");
      std::fflush(stderr);
    } else {
      spdlog::info("{}", line);
    }
    if (r.cutbacks > 0) spdlog::debug("  after {} cut-back(s)", r.cutbacks);
    spdlog::debug("  linear solver: {}", r.linear_method);
  };

  spdlog::info("entangle {}: {} -> {} ({} thread{})", entangle::version(), case_file,
               options.output_directory, used_threads, used_threads == 1 ? "" : "s");
  try {
    const auto summary = entangle::simulation::run_case(spec, options, progress);
    if (summary.exit_status != 0) {
      if (tty) std::fprintf(stderr, "\n");
      spdlog::error("error: {}", summary.message);
      spdlog::error("the last converged state (load factor {:.6g}) is in {}", summary.load_factor,
                    options.output_directory);
      return summary.exit_status;
    }
    spdlog::info("done: {} increments in {:.2f} s; results in {}", summary.increments,
                 summary.wall_time, options.output_directory);
  } catch (const std::exception& e) {
    spdlog::error("error: {}", e.what());
    return 1;
  }
  return 0;
}

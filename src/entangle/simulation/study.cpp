#include "entangle/simulation/study.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <sys/file.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <deque>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include "entangle/core/error.hpp"
#include "entangle/core/version.hpp"
#include "entangle/io/fibre_output.hpp"
#include "entangle/simulation/remaining_time.hpp"
#include "entangle/simulation/restart.hpp"
#include "entangle/simulation/run.hpp"

namespace entangle::simulation {

namespace fs = std::filesystem;

namespace {

/// The compression strain of a sample's case; 0 without a compression test.
double compression_strain(const io::StudySample& sample) {
  return sample.spec.compression ? sample.spec.compression->strain : 0.0;
}

using Clock = std::chrono::steady_clock;

std::string read_text(const fs::path& path) {
  std::ifstream stream(path, std::ios::binary);
  std::ostringstream text;
  text << stream.rdbuf();
  return text.str();
}

/// The case file a sample runs: its resolved case (what `entangle run` writes to
/// case.resolved.yaml).
std::string case_text(const io::StudySample& sample) {
  YAML::Emitter emitter;
  emitter << io::to_yaml(sample.spec);
  return std::string(emitter.c_str()) + "\n";
}

/// metadata.json of a run folder, or null when there is none (or it cannot be read).
nlohmann::json read_metadata(const fs::path& folder) {
  const fs::path file = folder / "metadata.json";
  if (!fs::is_regular_file(file)) return nullptr;
  try {
    return nlohmann::json::parse(read_text(file));
  } catch (const nlohmann::json::exception&) {
    return nullptr;
  }
}

bool has_checkpoint(const fs::path& folder) {
  std::error_code ec;
  const fs::path dir = folder / "checkpoints";
  if (!fs::is_directory(dir, ec)) return false;
  for (const auto& entry : fs::directory_iterator(dir, ec)) {
    const std::string name = entry.path().filename().string();
    if (name.starts_with("checkpoint_") && name.ends_with(".h5")) return true;
  }
  return false;
}

/// The load factor of the last row of history.csv (0 when there is none).
double last_load_factor(const fs::path& folder) {
  std::ifstream stream(folder / "history.csv", std::ios::binary | std::ios::ate);
  if (!stream) return 0.0;
  const std::streamoff size = stream.tellg();
  const std::streamoff from = std::max<std::streamoff>(0, size - 4096);
  stream.seekg(from);
  std::string tail(static_cast<std::size_t>(size - from), '\0');
  stream.read(tail.data(), static_cast<std::streamsize>(tail.size()));
  while (!tail.empty() && tail.back() == '\n') tail.pop_back();
  const std::size_t start = tail.rfind('\n');
  const std::string line = tail.substr(start == std::string::npos ? 0 : start + 1);
  const std::size_t comma = line.find(',');
  if (comma == std::string::npos) return 0.0;
  try {
    return std::stod(line.substr(comma + 1));
  } catch (const std::exception&) {
    return 0.0; // the header, or a row being written
  }
}

std::string utc_now() {
  const std::time_t now = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&now, &tm);
  char text[32];
  std::strftime(text, sizeof text, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return text;
}

std::string signal_text(int status) {
  const int signal = WTERMSIG(status);
  const char* name = signal == SIGSEGV   ? "SIGSEGV"
                     : signal == SIGABRT ? "SIGABRT"
                     : signal == SIGKILL ? "SIGKILL"
                     : signal == SIGTERM ? "SIGTERM"
                     : signal == SIGINT  ? "SIGINT"
                                         : nullptr;
  return name ? std::string(name) : fmt::format("signal {}", signal);
}

/// What to do with a sample.
enum class Plan { skip_done, skip_failed, restart, fresh };

/// A running sample.
struct Running {
  int index = 0;
  pid_t pid = 0;
  Clock::time_point started;
  bool restart = false;
};

/// Starts `executable ARGS` in `folder`, stdout and stderr appended to `log`, in its own
/// process group (a terminal's Ctrl-C reaches the study only, which passes it on once), with
/// SIGTERM when the study dies. Returns the pid, or -1 with `error` set.
pid_t start_child(const std::string& executable, const std::vector<std::string>& args,
                  const fs::path& folder, const fs::path& log, std::string& error) {
  const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  if (fd < 0) {
    error = fmt::format("cannot open {}", log.string());
    return -1;
  }
  std::string command = executable;
  for (const auto& a : args) command += " " + a;
  const std::string header = fmt::format("== {} entangle study: {}\n", utc_now(), command);
  if (::write(fd, header.data(), header.size()) < 0) {
    // the log is for reading only: go on without the header
  }
  std::vector<std::string> argv_text{executable};
  argv_text.insert(argv_text.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& a : argv_text) argv.push_back(a.data());
  argv.push_back(nullptr);
  const std::string dir = folder.string();
  const pid_t parent = ::getpid();
  const pid_t pid = ::fork();
  if (pid < 0) {
    ::close(fd);
    error = "fork failed";
    return -1;
  }
  if (pid == 0) {
    // The child: only async-signal-safe calls until exec.
    ::setpgid(0, 0);
    ::prctl(PR_SET_PDEATHSIG, SIGTERM);
    if (::getppid() != parent) ::_exit(127);
    struct sigaction fallback {};
    fallback.sa_handler = SIG_DFL;
    sigemptyset(&fallback.sa_mask);
    ::sigaction(SIGINT, &fallback, nullptr);
    ::sigaction(SIGTERM, &fallback, nullptr);
    const int null_in = ::open("/dev/null", O_RDONLY);
    if (null_in >= 0) ::dup2(null_in, 0);
    ::dup2(fd, 1);
    ::dup2(fd, 2);
    if (::chdir(dir.c_str()) != 0) ::_exit(127);
    ::execv(argv_text[0].c_str(), argv.data());
    ::_exit(127);
  }
  ::close(fd);
  return pid;
}

} // namespace

std::string format_duration(double seconds) {
  if (!(seconds >= 0.0) || seconds > 1e8) return "--";
  if (seconds < 10) return fmt::format("{:.1f}s", seconds);
  if (seconds < 60) return fmt::format("{:.0f}s", seconds);
  if (seconds < 3600)
    return fmt::format("{:.0f}m{:02.0f}s", std::floor(seconds / 60), std::fmod(seconds, 60));
  return fmt::format("{:.0f}h{:02.0f}m", std::floor(seconds / 3600), std::fmod(seconds / 60, 60));
}

nlohmann::json study_manifest(const io::StudySpec& study, const std::vector<int>& samples,
                              const std::string& prefix, const std::string& label) {
  nlohmann::json m;
  m["format"] = "entangle-study";
  m["format_version"] = 1;
  m["name"] = label.empty() ? study.name : study.name + ", " + label;
  m["study_file"] = study.file.empty() ? nlohmann::json() : nlohmann::json(study.file);
  m["generator"] = {{"program", "entangle"}, {"version", version()}, {"git_commit", git_commit()}};
  if (study.sweep) {
    m["sweep"] = {{"key", study.sweep->key}, {"values", study.sweep->values}};
    if (!label.empty()) m["sweep_value"] = label;
  } else {
    m["sweep"] = nullptr;
  }
  nlohmann::json list = nlohmann::json::array();
  for (const int i : samples) {
    const io::StudySample& s = study.samples[static_cast<std::size_t>(i)];
    nlohmann::json e = {{"name", s.name},
                        {"path", prefix + "samples/" + s.name},
                        {"crimp_deg", s.crimp_deg},
                        {"seed", s.seed}};
    if (study.sweep)
      e["sweep_value"] = study.sweep->values[static_cast<std::size_t>(s.sweep_index)];
    list.push_back(e);
  }
  m["samples"] = list;
  return m;
}

void check_study_folder(const io::StudySpec& study, const StudyOptions& options) {
  const fs::path out(options.output_directory);
  std::error_code ec;
  if (fs::exists(out, ec) && !fs::is_directory(out, ec))
    throw InputError(fmt::format("{}: exists and is not a folder", out.string()));
  for (const auto& sample : study.samples) {
    const fs::path file = out / "samples" / sample.name / "case.yaml";
    if (!fs::is_regular_file(file, ec)) continue;
    const std::string was = read_text(file);
    const std::string now = case_text(sample);
    if (was == now) continue;
    // Only in what a restart may change but the strain (loading, output, checkpoint: a later
    // version's solver keys, say): a sample not done goes on from its checkpoint with the case
    // of now (written when it starts).
    try {
      const YAML::Node a = YAML::Load(was), b = YAML::Load(now);
      const auto strain = [](const YAML::Node& c) {
        return c["compression"] && c["compression"]["strain"]
                   ? c["compression"]["strain"].as<std::string>()
                   : std::string();
      };
      if (!case_difference(a, b) && strain(a) == strain(b)) continue;
    } catch (const YAML::Exception&) {
      // not a case: reported below as a difference
    }
    std::istringstream a(was), b(now);
    std::string la, lb;
    int line = 0;
    while (true) {
      ++line;
      const bool ga = static_cast<bool>(std::getline(a, la));
      const bool gb = static_cast<bool>(std::getline(b, lb));
      if (!ga || !gb || la != lb) break;
    }
    throw InputError(fmt::format(
        "{}:{}: the study gives sample {} another case ('{}' here, '{}' now); finish the study "
        "with the file it was started with, or run it into another folder (-o), or delete "
        "{}",
        file.string(), line, sample.name, la, lb, (out / "samples" / sample.name).string()));
  }
}

StudySummary run_study(const io::StudySpec& study, const StudyOptions& options) {
  check_study_folder(study, options);
  const auto t0 = Clock::now();
  const fs::path out(options.output_directory);
  fs::create_directories(out / "samples");
  // One study at a time in a folder (the lock goes with the process, also when it is killed).
  const int lock = ::open((out / "study.lock").c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (lock < 0 || ::flock(lock, LOCK_EX | LOCK_NB) != 0) {
    if (lock >= 0) ::close(lock);
    throw InputError(
        fmt::format("{}: another entangle study is running in this folder", out.string()));
  }
  struct Unlock {
    int fd;
    ~Unlock() { ::close(fd); }
  } unlock{lock};

  // The manifests and the resolved study.
  StudySummary summary;
  std::vector<int> all(study.samples.size());
  for (std::size_t i = 0; i < all.size(); ++i) all[i] = static_cast<int>(i);
  nlohmann::json manifest = study_manifest(study, all, "", "");
  manifest["command_line"] = options.command_line;
  io::write_text_atomically((out / "study.json").string(), manifest.dump(2) + "\n");
  {
    YAML::Emitter emitter;
    emitter << io::to_yaml(study);
    io::write_text_atomically((out / "study.resolved.yaml").string(),
                              std::string(emitter.c_str()) + "\n");
  }
  if (study.sweep) {
    for (std::size_t w = 0; w < study.sweep->values.size(); ++w) {
      std::vector<int> members;
      for (std::size_t i = 0; i < study.samples.size(); ++i)
        if (study.samples[i].sweep_index == static_cast<int>(w))
          members.push_back(static_cast<int>(i));
      const std::string& label = study.sweep->labels[w];
      const fs::path folder = out / "sweep" / label;
      fs::create_directories(folder);
      io::write_text_atomically((folder / "study.json").string(),
                                study_manifest(study, members, "../../", label).dump(2) + "\n");
      summary.groups.push_back({label, folder.string(), members});
    }
  } else {
    summary.groups.push_back({"", out.string(), all});
  }

  // What each sample needs.
  const std::size_t n = study.samples.size();
  summary.samples.resize(n);
  std::deque<int> queue;
  std::vector<Plan> plans(n);
  for (std::size_t i = 0; i < n; ++i) {
    const auto& sample = study.samples[i];
    SampleOutcome& o = summary.samples[i];
    o.name = sample.name;
    const fs::path folder = out / "samples" / sample.name;
    const nlohmann::json meta = read_metadata(folder);
    const int status = meta.is_object() ? meta.value("exit_status", -1) : -1;
    const bool completed = meta.is_object() && meta.value("completed", false) && status == 0;
    if (completed) {
      plans[i] = Plan::skip_done;
      o.state = SampleOutcome::State::done_before;
      o.exit_status = 0;
      o.wall_time = meta.value("wall_time_s", 0.0);
      o.message = meta.value("message", std::string());
    } else if (status == kExitSolver && !options.retry_failed) {
      plans[i] = Plan::skip_failed;
      o.state = SampleOutcome::State::failed_before;
      o.exit_status = status;
      o.message = meta.value("message", std::string());
    } else if (status != kExitSolver && has_checkpoint(folder)) {
      plans[i] = Plan::restart;
      queue.push_back(static_cast<int>(i));
    } else {
      plans[i] = Plan::fresh;
      queue.push_back(static_cast<int>(i));
    }
  }
  int done_before = 0, failed_before = 0;
  for (const auto& o : summary.samples) {
    done_before += o.state == SampleOutcome::State::done_before;
    failed_before += o.state == SampleOutcome::State::failed_before;
  }
  if (done_before + failed_before > 0)
    spdlog::info(
        "study {}: {} sample{}, {} complete before{}, {} to run", study.name, n, n == 1 ? "" : "s",
        done_before,
        failed_before > 0
            ? fmt::format(", {} failed before (not run again: --retry-failed)", failed_before)
            : std::string(),
        queue.size());
  else
    spdlog::info("study {}: {} sample{} to run, {} at once, in {}", study.name, n,
                 n == 1 ? "" : "s",
                 std::min<std::size_t>(n, static_cast<std::size_t>(options.jobs)), out.string());
  for (const auto& o : summary.samples)
    if (o.state == SampleOutcome::State::failed_before)
      spdlog::warn("{}: failed before: {}", o.name, o.message);

  const int total = static_cast<int>(n);
  int finished = done_before + failed_before; // samples with an outcome
  int n_failed = failed_before;
  std::vector<double> times; // wall times of the samples finished in this session
  std::vector<Running> running;
  int stop_signal = 0;
  bool status_shown = false;
  auto last_status = Clock::now() - std::chrono::seconds(10);

  const auto clear_status = [&] {
    if (status_shown) {
      std::fprintf(stderr, "\r\033[K");
      std::fflush(stderr);
      status_shown = false;
    }
  };
  const auto seconds_since = [](Clock::time_point t) {
    return std::chrono::duration<double>(Clock::now() - t).count();
  };
  const auto eta = [&]() -> double {
    // Each running sample: its time so far carried to the end at a pace growing with the strain
    // (remaining_from_start; before its first increment, the mean of the finished ones); the
    // samples to come: that mean.
    double mean = 0.0;
    if (!times.empty()) {
      for (double t : times) mean += t;
      mean /= static_cast<double>(times.size());
    }
    double work = 0.0;
    double estimates = 0.0;
    int n_estimates = 0;
    for (const auto& r : running) {
      const double elapsed = seconds_since(r.started);
      const double lf =
          last_load_factor(out / "samples" / study.samples[static_cast<std::size_t>(r.index)].name);
      if (lf > 0.0 && !r.restart) {
        const double left = remaining_from_start(
            elapsed, lf, compression_strain(study.samples[static_cast<std::size_t>(r.index)]));
        work += left;
        estimates += elapsed + left;
        ++n_estimates;
      } else if (!times.empty()) {
        work += std::max(0.0, mean - elapsed);
      } else {
        return -1.0;
      }
    }
    if (times.empty() && n_estimates > 0) mean = estimates / n_estimates;
    if (!queue.empty()) {
      if (mean <= 0.0) return -1.0;
      work += mean * static_cast<double>(queue.size());
    }
    const double lanes = static_cast<double>(std::min<std::size_t>(
        static_cast<std::size_t>(options.jobs), running.size() + queue.size()));
    return lanes > 0 ? work / lanes : 0.0;
  };
  const auto show_status = [&] {
    if (!options.status_line) return;
    const std::string line =
        fmt::format("study: {}/{} done, {} running, {} failed, {} to start; elapsed {}, ETA {}",
                    finished - n_failed, total, running.size(), n_failed, queue.size(),
                    format_duration(seconds_since(t0)), format_duration(eta()));
    std::fprintf(stderr, "\r\033[K%s", line.c_str());
    std::fflush(stderr);
    status_shown = true;
    last_status = Clock::now();
  };

  while (!queue.empty() || !running.empty()) {
    if (options.interrupt && *options.interrupt != 0 && stop_signal == 0) {
      stop_signal = *options.interrupt;
      clear_status();
      spdlog::warn("study: stopping ({} sample{} running get the signal and checkpoint; {} not "
                   "started)",
                   running.size(), running.size() == 1 ? "" : "s", queue.size());
      for (const auto& r : running) ::kill(r.pid, stop_signal);
      queue.clear();
    }
    while (stop_signal == 0 && !queue.empty() && static_cast<int>(running.size()) < options.jobs) {
      const int i = queue.front();
      queue.pop_front();
      const auto& sample = study.samples[static_cast<std::size_t>(i)];
      SampleOutcome& o = summary.samples[static_cast<std::size_t>(i)];
      const fs::path folder = out / "samples" / sample.name;
      const bool restart = plans[static_cast<std::size_t>(i)] == Plan::restart;
      std::string error;
      pid_t pid = -1;
      try {
        if (!restart) {
          // A fresh run in an empty folder (no files of an earlier run left behind).
          fs::remove_all(folder);
          fs::create_directories(folder);
          io::write_text_atomically((folder / "case.yaml").string(), case_text(sample));
        } else if (read_text(folder / "case.yaml") != case_text(sample)) {
          // Only in what a restart may change (check_study_folder): the case of now.
          spdlog::info("{}: goes on with its case changed in loading, output or checkpoint keys",
                       sample.name);
          io::write_text_atomically((folder / "case.yaml").string(), case_text(sample));
        }
        std::vector<std::string> args{"run", "case.yaml"};
        if (restart) {
          args.insert(args.end(), {"--restart", "."});
        } else {
          args.insert(args.end(), {"-o", "."});
        }
        args.insert(args.end(), {"--threads", std::to_string(options.threads)});
        pid = start_child(options.executable, args, folder, folder / "run.log", error);
      } catch (const std::exception& e) {
        error = e.what();
      }
      clear_status();
      if (pid < 0) {
        o.state = SampleOutcome::State::failed;
        o.message = error;
        ++finished;
        ++n_failed;
        spdlog::error("[{}/{}] {}: could not start: {}", finished, total, sample.name, error);
        continue;
      }
      o.restarted = restart;
      running.push_back({i, pid, Clock::now(), restart});
      spdlog::info("start {}{}", sample.name, restart ? " (from its checkpoint)" : "");
    }

    // Reap.
    for (std::size_t k = 0; k < running.size();) {
      int status = 0;
      const pid_t r = ::waitpid(running[k].pid, &status, WNOHANG);
      if (r == 0 || (r < 0 && errno == EINTR)) {
        ++k;
        continue;
      }
      const Running done = running[k];
      running.erase(running.begin() + static_cast<std::ptrdiff_t>(k));
      const auto& sample = study.samples[static_cast<std::size_t>(done.index)];
      SampleOutcome& o = summary.samples[static_cast<std::size_t>(done.index)];
      const fs::path folder = out / "samples" / sample.name;
      const double elapsed = seconds_since(done.started);
      const nlohmann::json meta = read_metadata(folder);
      const int code = r < 0               ? -1
                       : WIFEXITED(status) ? WEXITSTATUS(status)
                                           : 128 + WTERMSIG(status);
      o.exit_status = code;
      const bool meta_fits = meta.is_object() && meta.value("exit_status", -1) == code;
      o.message = meta_fits ? meta.value("message", std::string())
                  : r >= 0 && WIFSIGNALED(status)
                      ? fmt::format("killed by {} (see {})", signal_text(status),
                                    (folder / "run.log").string())
                      : fmt::format("exit status {} (see {})", code, (folder / "run.log").string());
      o.wall_time = meta_fits ? meta.value("wall_time_s", elapsed) : elapsed;
      const bool completed = code == 0 && meta_fits && meta.value("completed", false);
      clear_status();
      ++finished;
      if (completed) {
        o.state = SampleOutcome::State::completed;
        times.push_back(elapsed);
        // The sample's energy account at its end (metadata.json "energy"), where it has one.
        std::string energy;
        if (meta.contains("energy") && meta["energy"].is_object()) {
          const nlohmann::json& e = meta["energy"];
          if (e.contains("work_balance") && e["work_balance"].is_number())
            energy = fmt::format("; work balance {:.4f}, stabilization {:.2f}% of the work",
                                 e["work_balance"].get<double>(),
                                 100.0 * e.value("stabilization_share", 0.0));
        }
        spdlog::info("[{}/{}] {}: done in {}{}", finished, total, sample.name,
                     format_duration(elapsed), energy);
      } else if (stop_signal != 0 && code == kExitSignal + stop_signal) {
        o.state = SampleOutcome::State::interrupted;
        --finished;
        spdlog::warn("{}: stopped with a checkpoint ({})", sample.name, o.message);
      } else {
        o.state = SampleOutcome::State::failed;
        ++n_failed;
        spdlog::error("[{}/{}] {}: failed (exit status {}): {}", finished, total, sample.name, code,
                      o.message);
      }
    }
    if (queue.empty() && running.empty()) break;
    if (options.status_line && seconds_since(last_status) >= 1.0) show_status();
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  clear_status();

  summary.wall_time = seconds_since(t0);
  if (stop_signal != 0) {
    summary.exit_status = kExitSignal + stop_signal;
  } else {
    summary.exit_status = n_failed > 0 ? kExitSolver : 0;
  }
  int completed_now = 0;
  for (const auto& o : summary.samples) completed_now += o.state == SampleOutcome::State::completed;
  spdlog::info("study {}: {} of {} samples complete ({} now, {} before), {} failed, in {}",
               study.name, completed_now + done_before, total, completed_now, done_before, n_failed,
               format_duration(summary.wall_time));
  return summary;
}

std::string exponent_table(const nlohmann::json& fits) {
  struct Row {
    const char* key;
    const char* quantity; // exponent or eps_star
    const char* text;
  };
  const Row rows[] = {
      {"power_law_low", "exponent", "F ~ x^n, n (to 85%)"},
      {"power_law_high", "exponent", "F ~ x^n, n (beyond 85%)"},
      {"van_wyk", "exponent", "van Wyk F ~ (phi^3 - phi0^3)^n, n"},
      {"baudequin_fixed", "eps_star", "Baudequin eps* (p = 3/2)"},
      {"baudequin_free", "exponent", "Baudequin -p (free)"},
      {"baudequin_free", "eps_star", "Baudequin eps* (p free)"},
      {"contacts_elements", "exponent", "contact elements ~ phi^m, m"},
      {"contacts_zones", "exponent", "contact zones ~ phi^m, m"},
      {"contacts_elements_high", "exponent", "contact elements ~ phi^m, m (from 50%)"},
      {"contacts_zones_high", "exponent", "contact zones ~ phi^m, m (from 50%)"},
  };
  const auto number = [](const nlohmann::json& v) -> std::string {
    return v.is_number() ? fmt::format("{:.3g}", v.get<double>()) : std::string("-");
  };
  const auto cell = [&](const nlohmann::json& summary, const std::string& q) -> std::string {
    if (!summary.is_object()) return "-";
    const nlohmann::json mean = summary.value(q + "_mean", nlohmann::json());
    if (!mean.is_number()) return "-";
    std::string text = number(mean);
    const nlohmann::json sem = summary.value(q + "_sem", nlohmann::json());
    if (sem.is_number()) text += " +- " + number(sem);
    const int fitted = summary.value("fitted", 0), samples = summary.value("samples", 0);
    text += fmt::format(" ({}/{})", fitted, samples);
    return text;
  };

  std::vector<std::vector<std::string>> table;
  std::vector<std::string> header{"quantity", "paper"};
  const nlohmann::json crimps = fits.value("crimps", nlohmann::json::array());
  for (const auto& c : crimps) header.push_back("crimp " + c.value("label", std::string("?")));
  header.push_back("all samples");
  table.push_back(header);
  const nlohmann::json paper = fits.value("paper", nlohmann::json::object());
  for (const Row& row : rows) {
    std::vector<std::string> line{row.text};
    const nlohmann::json p = paper.value(row.key, nlohmann::json::object());
    line.push_back(number(p.value(row.quantity, nlohmann::json())));
    for (const auto& c : crimps)
      line.push_back(
          cell(c.value("fits", nlohmann::json::object()).value(row.key, nlohmann::json()),
               row.quantity));
    const nlohmann::json ensemble = fits.value("ensemble", nlohmann::json::object());
    line.push_back(
        cell(ensemble.value("fits", nlohmann::json::object()).value(row.key, nlohmann::json()),
             row.quantity));
    table.push_back(line);
  }
  std::vector<std::size_t> width(header.size(), 0);
  for (const auto& line : table)
    for (std::size_t k = 0; k < line.size(); ++k) width[k] = std::max(width[k], line[k].size());
  std::string text;
  for (std::size_t r = 0; r < table.size(); ++r) {
    std::string line;
    for (std::size_t k = 0; k < table[r].size(); ++k) {
      if (k) line += "  ";
      line += k == 0 ? fmt::format("{:<{}}", table[r][k], width[k])
                     : fmt::format("{:>{}}", table[r][k], width[k]);
    }
    while (!line.empty() && line.back() == ' ') line.pop_back();
    text += line + "\n";
    if (r == 0) text += std::string(line.size(), '-') + "\n";
  }
  text += "mean over the seeds +- its standard error (fitted/samples); x = (phi - phi0)/phi0\n";
  return text;
}

} // namespace entangle::simulation

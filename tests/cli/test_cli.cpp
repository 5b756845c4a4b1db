/// @file
/// Tests of the `entangle` program as a user runs it (the built binary, ENTANGLE_BINARY, in a
/// fresh temporary folder):
///  - every malformed case exits with code 2 and one line on stderr naming the file, the line
///    and the key, before any computation, and leaves no output folder behind;
///  - `check`, `--version`, `--set`;
///  - a valid run writes its files; case.resolved.yaml runs again to the same history; the
///    thread count does not change the results.

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstddef>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "entangle/core/version.hpp"
#include "entangle/io/checkpoint.hpp"
#include "entangle/solver/runtime.hpp"

namespace {

namespace fs = std::filesystem;

/// `text` quoted for the shell.
std::string shell_quote(const std::string& text) {
  std::string out = "'";
  for (const char c : text) {
    if (c == '\'') {
      out += "'\\''";
    } else {
      out += c;
    }
  }
  return out + "'";
}

std::string read_file(const fs::path& path) {
  std::ifstream stream(path, std::ios::binary);
  std::ostringstream text;
  text << stream.rdbuf();
  return text.str();
}

std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream stream(text);
  for (std::string line; std::getline(stream, line);) lines.push_back(line);
  return lines;
}

/// The cells of a history.csv line.
std::vector<std::string> cells_of(const std::string& line) {
  std::vector<std::string> cells;
  std::stringstream stream(line);
  for (std::string cell; std::getline(stream, cell, ',');) cells.push_back(cell);
  return cells;
}

/// The text with the last comma-separated column of every line removed (history.csv's
/// wall_time, the only column that may differ between two runs).
std::string without_last_column(const std::string& csv) {
  std::string out;
  for (const std::string& line : lines_of(csv)) {
    const std::size_t comma = line.rfind(',');
    out += (comma == std::string::npos ? line : line.substr(0, comma)) + "\n";
  }
  return out;
}

std::string replaced(std::string text, const std::string& from, const std::string& to) {
  const std::size_t at = text.find(from);
  if (at == std::string::npos) {
    ADD_FAILURE() << "'" << from << "' is not in the case text";
    return text;
  }
  return text.replace(at, from.size(), to);
}

struct Result {
  int exit_code = -1;
  std::string out; ///< stdout
  std::string err; ///< stderr
};

/// A fresh temporary folder per test, removed afterwards; runs the program in it.
class CliTest : public ::testing::Test {
protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    std::string name = std::string(info->test_suite_name()) + "_" + info->name();
    for (char& c : name)
      if (c == '/') c = '_';
    dir_ = fs::temp_directory_path() /
           ("entangle_test_cli_" + std::to_string(::getpid()) + "_" + name);
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override {
    std::error_code ignored;
    fs::remove_all(dir_, ignored);
  }

  fs::path path(const std::string& name) const { return dir_ / name; }

  void write(const std::string& name, const std::string& text) const {
    std::ofstream stream(dir_ / name, std::ios::binary);
    stream << text;
  }

  /// Runs `entangle ARGS` in the folder, stdout and stderr to files; with `memory_kib` > 0,
  /// under an address-space limit of that many KiB (`ulimit -v`), on one OpenMP thread.
  Result run(const std::string& args, long memory_kib = 0) const {
    const fs::path out = dir_ / "stdout.txt";
    const fs::path err = dir_ / "stderr.txt";
    const std::string limit =
        memory_kib > 0 ? "ulimit -v " + std::to_string(memory_kib) + " && OMP_NUM_THREADS=1 " : "";
    const std::string command =
        "cd " + shell_quote(dir_.string()) + " && " + limit + shell_quote(ENTANGLE_BINARY) + " " +
        args + " >" + shell_quote(out.string()) + " 2>" + shell_quote(err.string()) + " </dev/null";
    const int status = std::system(command.c_str());
    Result r;
    r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    r.out = read_file(out);
    r.err = read_file(err);
    fs::remove(out);
    fs::remove(err);
    return r;
  }

  fs::path dir_;
};

/// Expects exactly one line (ending with a newline) in `text`.
void expect_one_line(const std::string& text) {
  EXPECT_FALSE(text.empty()) << "expected one line, got nothing";
  EXPECT_EQ(std::count(text.begin(), text.end(), '\n'), 1) << "expected one line, got:\n" << text;
  if (!text.empty()) {
    EXPECT_EQ(text.back(), '\n') << text;
  }
}

// A tiny valid case: one fibre, 4 elements, 2 increments. Lines: 1 material, 2 fibres,
// 3 radius, 4 list, 5 points, 6 elements, 7 boundary, 8 first entry, 9 second entry, 10 loading.
const std::string kTinyCase = R"(material: {young_modulus: 1.0e4, poisson_ratio: 0.3}
fibres:
  radius: 0.01
  list:
    - points: [[0, 0, 0], [1, 0, 0]]
      elements: 4
boundary:
  - {fibre: 0, end: start, fix: all}
  - {fibre: 0, end: end, force: [0, -1e-6, 0]}
loading: {increments: 2}
)";

// ---- Malformed cases ----------------------------------------------------------------------

struct BadCase {
  std::string name;
  std::string text;
  int line;           ///< the line the message must name
  std::string needle; ///< the key path (or the key) the message must name
};

std::ostream& operator<<(std::ostream& os, const BadCase& c) {
  return os << c.name;
}

std::vector<BadCase> bad_cases() {
  const std::string& t = kTinyCase;
  return {
      {"missing_fibres", "material: {young_modulus: 1.0e4}\nloading: {increments: 2}\n", 1,
       "missing required key 'fibres'"},
      {"missing_fibres_list", "material: {young_modulus: 1.0e4}\nfibres:\n  radius: 0.01\n", 2,
       "fibres: missing required key 'list'"},
      {"wrong_type", replaced(t, "young_modulus: 1.0e4", "young_modulus: stiff"), 1,
       "material.young_modulus: expected a number"},
      {"wrong_type_integer", replaced(t, "elements: 4", "elements: 2.5"), 6,
       "fibres.list[0].elements: expected an integer"},
      {"unknown_key", replaced(t, "young_modulus", "youngs_modulus"), 1,
       "material.youngs_modulus: unknown key 'youngs_modulus' (did you mean 'young_modulus'?)"},
      {"unknown_top_level_key", t + "solver: {increments: 2}\n", 11,
       "solver: unknown key 'solver'"},
      {"poisson_ratio_out_of_range", replaced(t, "poisson_ratio: 0.3", "poisson_ratio: 0.5"), 1,
       "material.poisson_ratio: must be in [0, 0.5)"},
      {"increments_out_of_range", replaced(t, "increments: 2", "increments: 0"), 10,
       "loading.increments: must be"},
      {"negative_radius", replaced(t, "radius: 0.01", "radius: -0.01"), 3,
       "fibres.radius: must be >= 0"},
      {"negative_fibre_radius", replaced(t, "      elements: 4", "      radius: -1"), 6,
       "fibres.list[0].radius: must be > 0"},
      {"fibre_does_not_exist", replaced(t, "{fibre: 0, end: end", "{fibre: 1, end: end"), 9,
       "boundary[1].fibre: fibre 1 does not exist"},
      {"node_does_not_exist", replaced(t, "{fibre: 0, end: end", "{fibre: 0, node: 5"), 9,
       "boundary[1].node: node 5 does not exist"},
      {"end_not_start_or_end", replaced(t, "end: end", "end: middle"), 9,
       "boundary[1].end: must be one of: start, end"},
      {"both_end_and_node", replaced(t, "end: end", "end: end, node: 2"), 9,
       "boundary[1]: give exactly one of"},
      {"entry_does_nothing", replaced(t, ", force: [0, -1e-6, 0]", ""), 9,
       "boundary[1]: the entry does nothing"},
      {"displacement_not_fixed",
       replaced(t, "force: [0, -1e-6, 0]", "fix: [x], displacement: [0, 0.1, 0]"), 9,
       "boundary[1].displacement: component y"},
      {"force_on_held_component",
       replaced(t, "force: [0, -1e-6, 0]", "fix: [y], force: [0, -1e-6, 0]"), 9,
       "boundary[1].force: component y"},
      {"component_held_twice",
       replaced(t, "{fibre: 0, end: end, force: [0, -1e-6, 0]}", "{fibre: 0, node: 0, fix: [z]}"),
       9, "boundary[1]: component z of this node is already held by boundary[0]"},
      {"fix_token_not_allowed", replaced(t, "fix: all", "fix: [x, rotate]"), 8,
       "boundary[0].fix[1]: must be one of"},
      {"one_point", replaced(t, "[[0, 0, 0], [1, 0, 0]]", "[[0, 0, 0]]"), 5,
       "fibres.list[0].points: expected a list of at least 2 points"},
      {"repeated_point",
       replaced(t, "    - points: [[0, 0, 0], [1, 0, 0]]\n",
                "    - points:\n        - [0, 0, 0]\n        - [1, 0, 0]\n        - [1, 0, 0]\n"),
       8, "fibres.list[0].points[2]: repeats the previous point"},
      // A fibre that turns back along itself: caught by the reader, not by the run.
      {"fibre_folds_back",
       replaced(t, "[[0, 0, 0], [1, 0, 0]]", "[[0, 0, 0], [1, 0, 0], [0, 0, 0]]"), 5,
       "fibres.list[0].points"},
      // An empty list element is reported at its own line.
      {"empty_boundary_entry",
       replaced(t, "  - {fibre: 0, end: start, fix: all}\n",
                "  -\n\n  - {fibre: 0, end: start, fix: all}\n"),
       8, "boundary[0]: "},
      {"not_yaml", "fibres: [unclosed", 1, "parse error"},
      {"not_yaml_bad_indentation", "fibres:\n  radius: 1\n list: 2\n", 3, "parse error"},
      {"empty_file", "", 1, "the case file is empty"},
  };
}

class BadInput : public CliTest, public ::testing::WithParamInterface<BadCase> {};

TEST_P(BadInput, RunExitsWithTwoAndOneLineAndNoOutputFolder) {
  const BadCase& c = GetParam();
  write("case.yaml", c.text);
  const Result r = run("run case.yaml -o out");
  EXPECT_EQ(r.exit_code, 2) << r.err;
  expect_one_line(r.err);
  EXPECT_NE(r.err.find("case.yaml:" + std::to_string(c.line) + ":"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find(c.needle), std::string::npos)
      << "expected '" << c.needle << "' in: " << r.err;
  EXPECT_FALSE(fs::exists(path("out"))) << "an output folder was left behind";
  EXPECT_TRUE(r.out.empty()) << r.out;
}

TEST_P(BadInput, CheckExitsWithTwoAndTheSameLine) {
  const BadCase& c = GetParam();
  write("case.yaml", c.text);
  const Result r = run("check case.yaml");
  EXPECT_EQ(r.exit_code, 2) << r.err;
  expect_one_line(r.err);
  EXPECT_NE(r.err.find("case.yaml:" + std::to_string(c.line) + ":"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find(c.needle), std::string::npos)
      << "expected '" << c.needle << "' in: " << r.err;
}

INSTANTIATE_TEST_SUITE_P(Cli, BadInput, ::testing::ValuesIn(bad_cases()),
                         [](const ::testing::TestParamInfo<BadCase>& param_info) {
                           return param_info.param.name;
                         });

TEST_F(CliTest, MissingCaseFile) {
  const Result r = run("run missing.yaml -o out");
  EXPECT_EQ(r.exit_code, 2);
  expect_one_line(r.err);
  EXPECT_NE(r.err.find("missing.yaml: cannot open file"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(path("out")));
}

TEST_F(CliTest, CaseFileThatIsAFolder) {
  fs::create_directories(path("case.yaml"));
  const Result r = run("run case.yaml -o out");
  EXPECT_EQ(r.exit_code, 2);
  expect_one_line(r.err);
  EXPECT_NE(r.err.find("case.yaml: cannot open file"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(path("out")));
}

TEST_F(CliTest, BadCaseLeavesNoFolderNamedByTheCase) {
  // Without -o the output folder is the case's output.directory: it must not appear either.
  write("case.yaml", kTinyCase + "output: {directory: results, every: 0}\n");
  const Result r = run("run case.yaml");
  EXPECT_EQ(r.exit_code, 2);
  expect_one_line(r.err);
  EXPECT_NE(r.err.find("case.yaml:11: output.every: must be"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(path("results")));
  EXPECT_FALSE(fs::exists(path("out")));
}

TEST_F(CliTest, SetWithAnUnknownKey) {
  write("case.yaml", kTinyCase);
  const Result r = run("run case.yaml -o out --set material.youngs_modulus=3");
  EXPECT_EQ(r.exit_code, 2);
  expect_one_line(r.err);
  EXPECT_NE(r.err.find("--set: material.youngs_modulus: unknown key 'youngs_modulus'"),
            std::string::npos)
      << r.err;
  EXPECT_FALSE(fs::exists(path("out")));
}

TEST_F(CliTest, SetOutOfRangeAndMalformed) {
  write("case.yaml", kTinyCase);
  Result r = run("run case.yaml -o out --set loading.increments=0");
  EXPECT_EQ(r.exit_code, 2);
  expect_one_line(r.err);
  EXPECT_NE(r.err.find("--set: loading.increments: must be"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(path("out")));

  r = run("run case.yaml -o out --set loading.increments");
  EXPECT_EQ(r.exit_code, 2);
  expect_one_line(r.err);
  EXPECT_NE(r.err.find("--set: malformed override"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(path("out")));
}

TEST_F(CliTest, BadCommandLineExitsWithTwo) {
  write("case.yaml", kTinyCase);
  Result r = run("run case.yaml -o out --threads 0");
  EXPECT_EQ(r.exit_code, 2);
  expect_one_line(r.err);
  EXPECT_NE(r.err.find("--threads"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(path("out")));
  r = run("frobnicate case.yaml");
  EXPECT_EQ(r.exit_code, 2);
  r = run("run");
  EXPECT_EQ(r.exit_code, 2);
}

// ---- check, --version -------------------------------------------------------------------

TEST_F(CliTest, CheckTheCantileverExample) {
  const Result r =
      run("check " + shell_quote(std::string(ENTANGLE_SOURCE_DIR) + "/examples/cantilever.yaml"));
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("ok"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(path("out"))) << "check writes nothing";
}

TEST_F(CliTest, Version) {
  const Result r = run("--version");
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_NE((r.out + r.err).find(std::string("entangle ") + entangle::version()), std::string::npos)
      << r.out << r.err;
}

// ---- A valid run --------------------------------------------------------------------------

TEST_F(CliTest, ValidRunWritesItsFiles) {
  write("case.yaml", kTinyCase);
  // Without the OPENBLAS_CORETYPE that this test executable set for itself (test_main.cpp), so
  // that the program pins its BLAS kernels on its own.
  const char* pinned = std::getenv("OPENBLAS_CORETYPE");
  const std::string saved = pinned != nullptr ? pinned : "";
  unsetenv("OPENBLAS_CORETYPE");
  const Result r = run("run case.yaml -o out --threads 1");
  if (!saved.empty()) setenv("OPENBLAS_CORETYPE", saved.c_str(), 1);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const fs::path out = path("out");

  const std::vector<std::string> history = lines_of(read_file(out / "history.csv"));
  ASSERT_GE(history.size(), 3u) << "a header and at least two increments";
  EXPECT_EQ(history[0].rfind(
                "increment,load_factor,newton_iterations,residual,reaction_0_fx,reaction_0_fy,"
                "reaction_0_fz,reaction_0_mx,reaction_0_my,reaction_0_mz",
                0),
            0u)
      << history[0];
  EXPECT_EQ(history[0].substr(history[0].rfind(',') + 1), "wall_time") << history[0];
  EXPECT_EQ(history.back().rfind(std::to_string(history.size() - 1) + ",1,", 0), 0u)
      << "the last row reaches load factor 1: " << history.back();

  const std::vector<std::string> nodes = lines_of(read_file(out / "nodes.csv"));
  ASSERT_EQ(nodes.size(), 6u) << "a header and 5 nodes";
  EXPECT_EQ(nodes[0], "fibre,node,s,x,y,z");
  EXPECT_EQ(nodes[1].rfind("0,0,0,", 0), 0u) << nodes[1];

  EXPECT_TRUE(fs::is_regular_file(out / "fibres.pvd"));
  EXPECT_NE(read_file(out / "fibres.pvd").find("vtk/fibres_000000.vtp"), std::string::npos);
  ASSERT_TRUE(fs::is_regular_file(out / "vtk" / "fibres_000000.vtp"));
  EXPECT_NE(read_file(out / "vtk" / "fibres_000000.vtp").find("<VTKFile"), std::string::npos);
  EXPECT_TRUE(fs::is_regular_file(out / "case.resolved.yaml"));

  const nlohmann::json meta = nlohmann::json::parse(read_file(out / "metadata.json"));
  ASSERT_TRUE(meta.is_object());
  for (const char* key :
       {"version", "git_commit", "command_line", "threads", "wall_time_s", "exit_status"})
    EXPECT_TRUE(meta.contains(key)) << key;
  EXPECT_EQ(meta.value("version", ""), entangle::version());
  EXPECT_TRUE(meta["git_commit"].is_string());
  // The BLAS the factorizations ran on: a library file of this process.
  const std::string blas = meta.value("blas", "");
  EXPECT_NE(blas.find("blas"), std::string::npos) << blas;
  EXPECT_TRUE(fs::is_regular_file(blas)) << blas;
  // OpenBLAS takes the same kernels on every machine with AVX2 and FMA (the program sets
  // OPENBLAS_CORETYPE and starts again); another BLAS has no kernels to name.
  const std::string kernels = meta.value("blas_kernels", "?");
  if (blas.find("openblas") == std::string::npos) {
    EXPECT_EQ(kernels, "") << blas;
  } else if (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma")) {
    EXPECT_EQ(kernels, entangle::solver::kOpenBlasKernels) << blas;
  }
  EXPECT_NE(meta.value("command_line", "").find("run case.yaml -o out --threads 1"),
            std::string::npos)
      << meta.value("command_line", "");
  EXPECT_EQ(meta.value("threads", -1), 1);
  EXPECT_TRUE(meta["wall_time_s"].is_number());
  EXPECT_GE(meta.value("wall_time_s", -1.0), 0.0);
  EXPECT_EQ(meta.value("exit_status", -1), 0);

  // The resolved case is itself a valid case.
  const Result check = run("check out/case.resolved.yaml");
  EXPECT_EQ(check.exit_code, 0) << check.err;
}

TEST_F(CliTest, ResolvedCaseRunsToTheSameHistory) {
  write("case.yaml", kTinyCase);
  const Result first = run("run case.yaml -o out");
  ASSERT_EQ(first.exit_code, 0) << first.err;
  const Result second = run("run out/case.resolved.yaml -o again");
  ASSERT_EQ(second.exit_code, 0) << second.err;
  const std::string a = read_file(path("out") / "history.csv");
  const std::string b = read_file(path("again") / "history.csv");
  ASSERT_FALSE(a.empty());
  EXPECT_EQ(without_last_column(a), without_last_column(b));
  EXPECT_EQ(read_file(path("out") / "nodes.csv"), read_file(path("again") / "nodes.csv"));
  // Resolving again changes nothing.
  EXPECT_EQ(read_file(path("out") / "case.resolved.yaml"),
            read_file(path("again") / "case.resolved.yaml"));
}

TEST_F(CliTest, ThreadCountDoesNotChangeTheResults) {
  write("case.yaml", kTinyCase);
  const Result one = run("run case.yaml -o t1 --threads 1");
  ASSERT_EQ(one.exit_code, 0) << one.err;
  const Result two = run("run case.yaml -o t2 --threads 2");
  ASSERT_EQ(two.exit_code, 0) << two.err;
  const std::string a = read_file(path("t1") / "history.csv");
  ASSERT_FALSE(a.empty());
  EXPECT_EQ(without_last_column(a), without_last_column(read_file(path("t2") / "history.csv")));
  EXPECT_EQ(read_file(path("t1") / "nodes.csv"), read_file(path("t2") / "nodes.csv"));
  EXPECT_EQ(nlohmann::json::parse(read_file(path("t2") / "metadata.json")).value("threads", -1), 2);
}

TEST_F(CliTest, ThreadCountDoesNotChangeTheCantilever) {
  // A larger case (40 elements, 20 increments), so that the parallel assembly splits work.
  const std::string example =
      shell_quote(std::string(ENTANGLE_SOURCE_DIR) + "/examples/cantilever.yaml");
  const Result one = run("run " + example + " -o t1 --threads 1");
  ASSERT_EQ(one.exit_code, 0) << one.err;
  const Result two = run("run " + example + " -o t2 --threads 2");
  ASSERT_EQ(two.exit_code, 0) << two.err;
  const std::string a = read_file(path("t1") / "history.csv");
  ASSERT_FALSE(a.empty());
  EXPECT_EQ(without_last_column(a), without_last_column(read_file(path("t2") / "history.csv")));
  EXPECT_EQ(read_file(path("t1") / "nodes.csv"), read_file(path("t2") / "nodes.csv"));
}

} // namespace

// A run that cannot go on: exit code 3, the reason on stderr, and the last converged state
// written (history rows so far, nodes.csv, the ParaView step, metadata with the reason).
TEST_F(CliTest, SolverFailureSavesTheLastConvergedState) {
  // Large rotation of a slender fibre in few, capped Newton iterations: the first small
  // increment converges, the rest cannot within loading.max_iterations = 3 (and no longer
  // solve at min_step: loading.last_resort_iterations 0).
  write("case.yaml", R"(material: {young_modulus: 1.0e4, poisson_ratio: 0.0}
fibres:
  radius: 0.001
  list:
    - points: [[0, 0, 0], [1, 0, 0]]
      elements: 20
boundary:
  - {fibre: 0, end: start, fix: all}
  - {fibre: 0, end: end, force: [0, -1.0e-6, 0]}
loading: {increments: 1, max_iterations: 3, min_step: 0.01, last_resort_iterations: 0}
)");
  const Result r = run("run case.yaml -o out");
  EXPECT_EQ(r.exit_code, 3) << r.err;
  EXPECT_NE(r.err.find("cannot go past load factor"), std::string::npos) << r.err;
  const fs::path out = path("out");
  const nlohmann::json meta = nlohmann::json::parse(read_file(out / "metadata.json"));
  EXPECT_EQ(meta.value("exit_status", -1), 3);
  EXPECT_NE(meta.value("message", "").find("cannot go past load factor"), std::string::npos);
  const double reached = meta.value("load_factor", -1.0);
  EXPECT_GE(reached, 0.0);
  EXPECT_LT(reached, 1.0);
  const std::vector<std::string> history = lines_of(read_file(out / "history.csv"));
  EXPECT_EQ(static_cast<int>(history.size()) - 1, meta.value("increments", -1));
  EXPECT_EQ(lines_of(read_file(out / "nodes.csv")).size(), 22u);
  EXPECT_TRUE(fs::is_regular_file(out / "fibres.pvd"));
}

TEST_F(CliTest, OutOfMemoryInTheSolverSavesTheLastConvergedStateAndSaysSo) {
  // About 160 fibres (48 762 free unknowns) with the iterative solver: its incomplete LU
  // reserves about 0.9 GiB at once, past a limit of 600 MB that the set-up (about 190 MiB)
  // stays within.
  write("case.yaml", R"(sample: {box: [2.05, 2.05, 2.05], radius: 0.015, volume_fraction: 0.02,
         bending_angle_deg: [0, 90], seed: 1}
contact: {friction: 0.2}
compression: {strain: 0.9, increments: 200, stabilization: 0.1}
loading: {linear_solver: iterative}
checkpoint: {every: 0}
)");
  const Result r = run("run case.yaml -o out --threads 1", 600000);
  EXPECT_EQ(r.exit_code, 3) << r.err;
  EXPECT_NE(r.err.find("out of memory in the increment after 0"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("48762 free unknowns with the iterative linear solver"), std::string::npos)
      << r.err;
  const fs::path out = path("out");
  const nlohmann::json meta = nlohmann::json::parse(read_file(out / "metadata.json"));
  EXPECT_EQ(meta.value("exit_status", -1), 3);
  EXPECT_FALSE(meta.value("completed", true));
  EXPECT_NE(meta.value("message", "").find("out of memory"), std::string::npos);
  // No increment converged: the reference state, its history's header and ParaView files.
  EXPECT_EQ(meta.value("increments", -1), 0);
  EXPECT_EQ(lines_of(read_file(out / "history.csv")).size(), 1u);
  EXPECT_EQ(lines_of(read_file(out / "nodes.csv")).size(), 1u + meta.value("nodes", 0u));
  EXPECT_TRUE(fs::is_regular_file(out / "fibres.pvd"));
}

TEST_F(CliTest, OutOfMemoryInTheSampleGenerationSaysSoAndWritesNothing) {
  // About 3 000 fibres, 433 000 elements: the generator needs about 1.7 GiB.
  write("case.yaml", R"(sample: {box: [8.4, 8.4, 8.4], radius: 0.015, volume_fraction: 0.02,
         bending_angle_deg: [0, 90], seed: 1}
)");
  const Result r = run("generate case.yaml -o big", 400000);
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_NE(r.err.find("case.yaml: out of memory"), std::string::npos) << r.err;
  EXPECT_EQ(lines_of(r.err).size(), 1u) << r.err;
  EXPECT_FALSE(fs::exists(path("big")));
}

// ---- samples -------------------------------------------------------------------------------

const std::string kSampleCase = R"(sample:
  box: [1, 1, 1]
  radius: 0.015
  volume_fraction: 0.02
  bending_angle_deg: [0, 90]
  seed: 1
)";

TEST_F(CliTest, GenerateWritesTheSampleFilesReproducibly) {
  write("case.yaml", kSampleCase);
  Result r = run("generate case.yaml -o a");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("volume fraction"), std::string::npos) << r.err;
  for (const char* f :
       {"sample.json", "sample.vtp", "sample_stats.json", "case.resolved.yaml", "metadata.json"})
    EXPECT_TRUE(fs::is_regular_file(path("a") / f)) << f;
  const nlohmann::json stats = nlohmann::json::parse(read_file(path("a") / "sample_stats.json"));
  for (const char* key :
       {"fibres", "volume_fraction", "fibre_length", "crimp", "orientation_eigenvalues",
        "min_surface_distance", "near_pairs", "paired_ends", "unpaired_ends"})
    EXPECT_TRUE(stats.contains(key)) << key;
  EXPECT_EQ(stats["unpaired_ends"], 2);
  EXPECT_EQ(nlohmann::json::parse(read_file(path("a") / "metadata.json"))["seed"], 1);
  // Same case, same seed: the same file, byte for byte, also with another thread count.
  r = run("generate case.yaml -o b --threads 1");
  EXPECT_NE(r.exit_code, 0) << "generate takes no --threads";
  r = run("generate case.yaml -o b");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(read_file(path("a") / "sample.json"), read_file(path("b") / "sample.json"));
  // Another seed, another sample.
  r = run("generate case.yaml -o c --set sample.seed=2");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(read_file(path("a") / "sample.json"), read_file(path("c") / "sample.json"));
  // `run` of the same case writes the same sample.
  r = run("run case.yaml -o d");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(read_file(path("a") / "sample.json"), read_file(path("d") / "sample.json"));
}

TEST_F(CliTest, GenerateWithoutASampleBlockIsAnInputError) {
  write("case.yaml", kTinyCase);
  const Result r = run("generate case.yaml -o out");
  EXPECT_EQ(r.exit_code, 2);
  expect_one_line(r.err);
  EXPECT_FALSE(fs::exists(path("out")));
}

TEST_F(CliTest, PlotSampleWritesAPicture) {
  if (std::system("/usr/bin/python3 -c 'import matplotlib' >/dev/null 2>&1") != 0)
    GTEST_SKIP() << "Debian's python3-matplotlib is not installed";
  write("case.yaml", kSampleCase);
  ASSERT_EQ(run("generate case.yaml -o s").exit_code, 0);
  const Result r = run("plot sample s --size 300");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string png = read_file(path("s") / "sample.png");
  ASSERT_GT(png.size(), 1000u);
  EXPECT_EQ(png.substr(1, 3), "PNG");
  EXPECT_EQ(run("plot sample nowhere").exit_code, 2);
}

namespace {

// A small compression case: a periodic sample compressed a little along z.
const std::string kCompressionCase = R"(material: {young_modulus: 1.0e4, poisson_ratio: 0.3}
sample:
  box: [0.5, 0.5, 0.5]
  radius: 0.015
  volume_fraction: 0.02
  bending_angle_deg: [0, 90]
  seed: 3
contact: {friction: 0.2}
compression: {axis: z, strain: 0.05, increments: 5}
)";

TEST_F(CliTest, CompressionRunWritesItsColumnsAndTheBox) {
  write("case.yaml", kCompressionCase);
  const Result r = run("run case.yaml -o out --threads 1");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const fs::path out = path("out");
  const std::vector<std::string> history = lines_of(read_file(out / "history.csv"));
  ASSERT_GE(history.size(), 6u) << "a header and at least 5 increments";
  EXPECT_EQ(history[0],
            "increment,load_factor,strain,box_height,volume_fraction,volume_fraction_actual,"
            "force,stress,box_length_x,box_length_y,lateral_force_x,lateral_force_y,"
            "newton_iterations,residual,active_contacts,contact_zones,"
            "max_penetration,friction_dissipation,contact_rebuild_energy,stabilization_energy,"
            "elastic_energy,external_work,cutbacks,wall_time");
  // The last row: strain 0.05, box height 0.475, nominal volume fraction phi0 / 0.95.
  std::vector<double> last;
  std::stringstream row(history.back());
  for (std::string cell; std::getline(row, cell, ',');) last.push_back(std::stod(cell));
  ASSERT_EQ(last.size(), 24u);
  // Confined: the lateral lengths stay, the held sides carry a load.
  EXPECT_EQ(last[8], 0.5);
  EXPECT_EQ(last[9], 0.5);
  EXPECT_NE(last[10], 0.0);
  EXPECT_DOUBLE_EQ(last[1], 1.0);
  EXPECT_NEAR(last[2], 0.05, 1e-12);
  EXPECT_NEAR(last[3], 0.475, 1e-12);
  std::vector<double> first;
  std::stringstream row1(history[1]);
  for (std::string cell; std::getline(row1, cell, ',');) first.push_back(std::stod(cell));
  EXPECT_NEAR(last[4] / first[4], (1.0 - first[2]) / 0.95, 1e-9) << "phi = phi0 H0 / H";
  EXPECT_NEAR(last[7], last[6] / 0.25, 1e-9 * std::abs(last[6])) << "stress = force / area";
  // The box, as compressed, for ParaView.
  ASSERT_TRUE(fs::is_regular_file(out / "box.vtp"));
  EXPECT_NE(read_file(out / "box.vtp").find("0.475"), std::string::npos);
  EXPECT_NE(read_file(out / "box.pvd").find("vtk/box_000000.vtp"), std::string::npos);
  // The resolved case has the compression block and runs again.
  EXPECT_NE(read_file(out / "case.resolved.yaml").find("compression:"), std::string::npos);
  EXPECT_EQ(run("check out/case.resolved.yaml").exit_code, 0);

  // timings.csv: a row per increment, its Newton iterations those of the history, the parts
  // of the time non-negative and summing to the increment's total.
  const std::vector<std::string> timings = lines_of(read_file(out / "timings.csv"));
  ASSERT_EQ(timings.size(), history.size());
  EXPECT_EQ(timings[0], "increment,newton_iterations,detection,pattern,beam_assembly,"
                        "contact_assembly,analysis,factorization,solve,krylov,other,total,"
                        "peak_memory_mib");
  double factorization = 0.0;
  for (std::size_t k = 1; k < timings.size(); ++k) {
    const std::vector<std::string> t = cells_of(timings[k]);
    const std::vector<std::string> h = cells_of(history[k]);
    ASSERT_EQ(t.size(), 13u);
    EXPECT_EQ(t[0], h[0]);
    EXPECT_EQ(t[1], h[12]) << "newton_iterations";
    double parts = 0.0;
    for (std::size_t c = 2; c <= 10; ++c) {
      EXPECT_GE(std::stod(t[c]), 0.0) << timings[k];
      parts += std::stod(t[c]);
    }
    EXPECT_NEAR(parts, std::stod(t[11]), 1e-5) << timings[k];
    EXPECT_GT(std::stod(t[12]), 1.0) << "peak memory, MiB";
    factorization += std::stod(t[7]);
  }
  EXPECT_GT(factorization, 0.0);
  const nlohmann::json meta = nlohmann::json::parse(read_file(out / "metadata.json"));
  ASSERT_TRUE(meta.contains("time_split_s"));
  for (const char* key : {"detection", "pattern", "beam_assembly", "contact_assembly", "analysis",
                          "factorization", "solve", "krylov", "other", "total"})
    EXPECT_GE(meta["time_split_s"].value(key, -1.0), 0.0) << key;
  EXPECT_GT(meta["linear_solver_calls"].value("factorizations", 0), 0);
  EXPECT_GT(meta.value("peak_memory_mib", 0.0), 1.0);
  EXPECT_GE(meta.value("energy_rejections", -1), 0) << "counted, the energy check on by default";
  // The energy account at the end: the last row's columns, the balance computed from them,
  // and said on the terminal.
  ASSERT_TRUE(meta.contains("energy"));
  const nlohmann::json& energy = meta["energy"];
  EXPECT_EQ(energy.value("external_work", -1.0), last[21]);
  EXPECT_EQ(energy.value("elastic_energy", -1.0), last[20]);
  EXPECT_EQ(energy.value("stabilization_energy", -1.0), last[19]);
  EXPECT_EQ(energy.value("contact_rebuild_energy", -1.0), last[18]);
  EXPECT_EQ(energy.value("friction_dissipation", -1.0), last[17]);
  ASSERT_GT(last[21], 0.0) << "work done on the box";
  EXPECT_NEAR(energy.value("work_balance", -1.0), (last[20] + last[17] + last[19]) / last[21],
              1e-12);
  EXPECT_NEAR(energy.value("stabilization_share", -1.0), last[19] / last[21], 1e-12);
  EXPECT_NE(r.err.find("energy at load factor 1: work balance"), std::string::npos) << r.err;
  const bool off = std::abs(energy.value("work_balance", 1.0) - 1.0) > 0.01;
  EXPECT_EQ(r.err.find("warning: the work balance is") != std::string::npos, off) << r.err;
  EXPECT_NE(read_file(out / "case.resolved.yaml").find("max_energy_loss: 0.01"), std::string::npos);
  EXPECT_NE(read_file(out / "case.resolved.yaml").find("\n  line_search: true\n"),
            std::string::npos)
      << "the compression test's default";
  EXPECT_NE(read_file(out / "case.resolved.yaml").find("energy_check_min_step: 1e-05"),
            std::string::npos);
  EXPECT_NE(read_file(out / "case.resolved.yaml").find("\n  lu: mumps\n"), std::string::npos)
      << "MUMPS's LU by default";
}

// The linear solvers reach the same end, to the Krylov tolerance: `direct` (every tangent
// factorized, LU with friction; what the default `auto` takes at this size),
// `symmetric_part` (the friction tangents solved by GMRES around the Cholesky factorization
// of their symmetric part), `reuse` (GMRES around an earlier factorization, with fewer
// factorizations) and `iterative`.
TEST_F(CliTest, CompressionWithEachLinearSolver) {
  write("case.yaml", kCompressionCase);
  ASSERT_EQ(
      run("run case.yaml -o direct --threads 1 -q --set loading.linear_solver=direct").exit_code,
      0);
  ASSERT_EQ(run("run case.yaml -o default --threads 1 -q").exit_code, 0);
  ASSERT_EQ(run("run case.yaml -o split --threads 1 -q --set loading.linear_solver=symmetric_part")
                .exit_code,
            0);
  const Result r = run("run case.yaml -o reuse --threads 1 -q --set loading.linear_solver=reuse");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const Result i =
      run("run case.yaml -o iterative --threads 1 -q --set loading.linear_solver=iterative");
  ASSERT_EQ(i.exit_code, 0) << i.err;
  // `auto` with a limit that every factorization exceeds: the iterative solver from the first.
  const Result s =
      run("run case.yaml -o switched --threads 1 --set loading.direct_operations_limit=1");
  ASSERT_EQ(s.exit_code, 0) << s.err;
  EXPECT_NE(s.err.find("the direct one declined the "), std::string::npos) << s.err;
  EXPECT_NE(s.err.find("the iterative one from here on"), std::string::npos) << s.err;
  const auto direct = nlohmann::json::parse(read_file(path("direct") / "metadata.json"));
  const auto automatic = nlohmann::json::parse(read_file(path("default") / "metadata.json"));
  const auto split = nlohmann::json::parse(read_file(path("split") / "metadata.json"));
  const auto reuse = nlohmann::json::parse(read_file(path("reuse") / "metadata.json"));
  const auto iterative = nlohmann::json::parse(read_file(path("iterative") / "metadata.json"));
  EXPECT_EQ(direct["linear_solver_calls"].value("krylov_iterations", -1), 0);
  EXPECT_GT(split["linear_solver_calls"].value("reuses", 0), 0) << "GMRES solves";
  EXPECT_GT(split["linear_solver_calls"].value("krylov_iterations", 0),
            split["linear_solver_calls"].value("reuses", 0));
  EXPECT_GT(reuse["linear_solver_calls"].value("reuses", 0), 0);
  EXPECT_LT(reuse["linear_solver_calls"].value("factorizations", 0),
            direct["linear_solver_calls"].value("factorizations", 0));
  EXPECT_GT(iterative["linear_solver_calls"].value("reuses", 0), 0) << "GMRES solves";
  // What each resolved to: `auto` (the default) is the direct solver here.
  EXPECT_EQ(automatic.value("linear_solver", ""), "direct");
  EXPECT_EQ(automatic["linear_solver_calls"].value("krylov_iterations", -1), 0);
  EXPECT_EQ(split.value("linear_solver", ""), "symmetric_part");
  EXPECT_EQ(iterative.value("linear_solver", ""), "iterative");
  EXPECT_EQ(automatic["linear_solver_calls"].value("switched", -1), 0);
  const auto switched = nlohmann::json::parse(read_file(path("switched") / "metadata.json"));
  EXPECT_EQ(switched.value("linear_solver", ""), "iterative");
  EXPECT_EQ(switched["linear_solver_calls"].value("switched", -1), 1);
  EXPECT_GT(switched["linear_solver_calls"].value("reuses", 0), 0) << "GMRES solves";
  EXPECT_NE(read_file(path("default") / "case.resolved.yaml").find("direct_memory_limit: 8"),
            std::string::npos);
  const auto a = cells_of(lines_of(read_file(path("direct") / "history.csv")).back());
  for (const char* other : {"default", "split", "reuse", "iterative", "switched"}) {
    const auto b = cells_of(lines_of(read_file(path(other) / "history.csv")).back());
    EXPECT_EQ(a[2], b[2]) << other << ": the same strain reached";
    EXPECT_NEAR(std::stod(b[6]), std::stod(a[6]), 1e-6 * std::abs(std::stod(a[6])))
        << other << ": force";
  }
  EXPECT_NE(read_file(path("default") / "case.resolved.yaml").find("linear_solver: auto"),
            std::string::npos);
  EXPECT_NE(read_file(path("reuse") / "case.resolved.yaml").find("linear_solver: reuse"),
            std::string::npos);
  const Result bad = run("run case.yaml -o bad --set loading.linear_solver=multigrid");
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.err.find("iterative"), std::string::npos) << "the allowed values: " << bad.err;
  const Result no_memory = run("run case.yaml -o bad --set loading.direct_memory_limit=0");
  EXPECT_EQ(no_memory.exit_code, 2);
  EXPECT_NE(no_memory.err.find("direct_memory_limit"), std::string::npos) << no_memory.err;
  EXPECT_FALSE(fs::exists(path("bad")));
}

// A run whose `auto` solver switched to the iterative one, stopped and restarted, goes on with
// the iterative one without trying the direct one again, bit for bit as the run that did not
// stop (the switch is in the checkpoint).
TEST_F(CliTest, RestartAfterTheSwitchToTheIterativeSolverContinuesBitForBit) {
  write("case.yaml", kCompressionCase + "loading: {direct_operations_limit: 1}\n");
  const Result straight = run("run case.yaml -o straight --threads 1");
  ASSERT_EQ(straight.exit_code, 0) << straight.err;
  const std::string expected = read_file(path("straight") / "history.csv");
  ASSERT_GE(lines_of(expected).size(), 4u) << "the case must go past the stop below";
  const Result stopped = run("run case.yaml -o part --threads 1 --stop-after 2");
  ASSERT_EQ(stopped.exit_code, 0) << stopped.err;
  EXPECT_NE(stopped.err.find("the iterative one from here on"), std::string::npos) << stopped.err;
  const Result restarted = run("run case.yaml --restart part --threads 1");
  ASSERT_EQ(restarted.exit_code, 0) << restarted.err;
  EXPECT_EQ(restarted.err.find("declined"), std::string::npos)
      << "no direct factorization tried after the restart: " << restarted.err;
  const auto meta = nlohmann::json::parse(read_file(path("part") / "metadata.json"));
  EXPECT_EQ(meta.value("linear_solver", ""), "iterative");
  EXPECT_EQ(meta["linear_solver_calls"].value("switched", -1), 1);
  EXPECT_EQ(without_last_column(read_file(path("part") / "history.csv")),
            without_last_column(expected))
      << "the same rows, bit for bit (all but wall_time)";
}

// Zones at the penalty's ceiling pressed beyond the limit keep their contact elements from one
// increment to the next (contact.ceiling_keep_slide): here every zone is at the ceiling (no
// raise allowed) and the limit is 0.005 radius. The kept elements change the path,
// and a run stopped and restarted keeps them as the one that did not stop (their slides are in
// the checkpoint).
TEST_F(CliTest, RestartWithZonesKeptAtTheCeilingContinuesBitForBit) {
  std::string text = kCompressionCase;
  const std::string contact = "contact: {friction: 0.2}";
  text.replace(text.find(contact), contact.size(),
               "contact: {friction: 0.2, max_penalty_raise: 1, max_penetration: 0.005}");
  const std::string held = "compression: {axis: z, strain: 0.05, increments: 5}";
  text.replace(text.find(held), held.size(), "compression: {axis: z, strain: 0.6, increments: 20}");
  write("case.yaml", text);
  const Result straight = run("-v run case.yaml -o straight --threads 1");
  ASSERT_EQ(straight.exit_code, 0) << straight.err;
  EXPECT_NE(straight.err.find("at the penalty's ceiling kept their contact elements"),
            std::string::npos)
      << "the case must keep some zone's elements";
  const std::string expected = read_file(path("straight") / "history.csv");
  const std::size_t rows = lines_of(expected).size();
  ASSERT_GE(rows, 10u);
  const Result off = run("run case.yaml -o off --threads 1 --set contact.ceiling_keep_slide=0");
  ASSERT_EQ(off.exit_code, 0) << off.err;
  EXPECT_NE(without_last_column(read_file(path("off") / "history.csv")),
            without_last_column(expected))
      << "keeping the elements changes the path";
  const auto stop = std::to_string(rows - 9); // 8 increments after the restart
  const Result stopped = run("run case.yaml -o part --threads 1 --stop-after " + stop);
  ASSERT_EQ(stopped.exit_code, 0) << stopped.err;
  const Result restarted = run("run case.yaml --restart part --threads 1");
  ASSERT_EQ(restarted.exit_code, 0) << restarted.err;
  EXPECT_EQ(without_last_column(read_file(path("part") / "history.csv")),
            without_last_column(expected))
      << "the same rows, bit for bit (all but wall_time)";
}

// lateral: free is accepted and written back; the run writes the lateral lengths, which move,
// and lateral forces that vanish next to the load (the tolerance: 1e-5 of the axial one).
TEST_F(CliTest, CompressionWithFreeLateralSides) {
  std::string text = kCompressionCase;
  const std::string held = "compression: {axis: z, strain: 0.05, increments: 5}";
  text.replace(text.find(held), held.size(),
               "compression: {axis: z, strain: 0.05, increments: 5, lateral: free}");
  write("case.yaml", text);
  const Result r = run("run case.yaml -o out --threads 1");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const fs::path out = path("out");
  EXPECT_NE(read_file(out / "case.resolved.yaml").find("lateral: free"), std::string::npos);
  const std::vector<std::string> history = lines_of(read_file(out / "history.csv"));
  ASSERT_GE(history.size(), 6u);
  EXPECT_NE(history[0].find(",stress,box_length_x,box_length_y,lateral_force_x,lateral_force_y,"),
            std::string::npos)
      << history[0];
  std::vector<double> last;
  std::stringstream row(history.back());
  for (std::string cell; std::getline(row, cell, ',');) last.push_back(std::stod(cell));
  ASSERT_EQ(last.size(), 24u);
  EXPECT_GT(last[6], 0.0) << "a compressive load";
  EXPECT_NE(last[8] + last[9], 1.0) << "the lateral lengths moved";
  for (int k : {10, 11}) EXPECT_LE(std::abs(last[k]), 1e-5 * last[6]) << "column " << k;
  // stress = force / lateral area, with the current lateral lengths.
  EXPECT_NEAR(last[7], last[6] / (last[8] * last[9]), 1e-9 * std::abs(last[7]));
  EXPECT_EQ(run("check out/case.resolved.yaml").exit_code, 0);
}

// A compression test without a contact: block runs, but says that the fibres will pass
// through one another; with contact it says nothing of the kind.
TEST_F(CliTest, CompressionWithoutContactWarns) {
  std::string text = kCompressionCase;
  const std::string contact = "contact: {friction: 0.2}\n";
  text.erase(text.find(contact), contact.size());
  write("case.yaml", text);
  const Result r = run("run case.yaml -o out --threads 1");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("a compression test without contact"), std::string::npos) << r.err;
  write("contact.yaml", kCompressionCase);
  const Result with = run("run contact.yaml -o with --threads 1");
  ASSERT_EQ(with.exit_code, 0) << with.err;
  EXPECT_EQ(with.err.find("without contact"), std::string::npos) << with.err;
}

TEST_F(CliTest, CompressionNeedsASample) {
  write("case.yaml", std::string(kTinyCase) + "compression: {strain: 0.5}\n");
  const Result r = run("run case.yaml -o out");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("compression: a compression test needs a periodic sample"),
            std::string::npos)
      << r.err;
  EXPECT_FALSE(fs::exists(path("out")));
}

TEST_F(CliTest, EnergyCheckOutOfRange) {
  write("case.yaml", std::string(kCompressionCase));
  const Result r = run("run case.yaml -o out --set compression.max_energy_loss=1");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("max_energy_loss"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(path("out")));
  const Result step = run("run case.yaml -o out --set compression.energy_check_min_step=-1e-5");
  EXPECT_EQ(step.exit_code, 2);
  EXPECT_NE(step.err.find("energy_check_min_step"), std::string::npos) << step.err;
  EXPECT_FALSE(fs::exists(path("out")));
}

// `entangle analyze` on a short compression run: fits.json, the report and the figures; the
// fits beyond what the run reached are null with their reason. A folder that is not a run or
// a study: one line, exit code 2.
TEST_F(CliTest, AnalyzeACompressionRun) {
  if (std::system("/usr/bin/python3 -c 'import matplotlib, scipy' >/dev/null 2>&1") != 0)
    GTEST_SKIP() << "Debian's python3-matplotlib or python3-scipy is not installed";
  write("case.yaml", kCompressionCase);
  ASSERT_EQ(run("run case.yaml -o out --threads 1 -q").exit_code, 0);
  const Result r = run("analyze out -o report -q");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto fits = nlohmann::json::parse(read_file(path("report") / "fits.json"));
  EXPECT_EQ(fits["format"], "entangle-analysis");
  EXPECT_EQ(fits["kind"], "run");
  ASSERT_EQ(fits["samples"].size(), 1u);
  const auto& sample = fits["samples"][0];
  EXPECT_EQ(sample["seed"], 3);
  EXPECT_EQ(sample["crimp"]["amplitude_deg"], 90.0);
  EXPECT_TRUE(sample["fits"]["power_law_high"]["exponent"].is_null());
  EXPECT_NE(sample["fits"]["power_law_high"]["reason"].get<std::string>().find("not beyond"),
            std::string::npos);
  for (const char* name : {"report.md", "report.html", "loading_curves.png", "power_law.png",
                           "van_wyk.png", "baudequin.png", "contacts.png", "configurations.png"})
    EXPECT_TRUE(fs::is_regular_file(path("report") / name)) << name;

  fs::create_directories(path("empty"));
  const Result e = run("analyze empty");
  EXPECT_EQ(e.exit_code, 2);
  expect_one_line(e.err);
  EXPECT_NE(e.err.find("not a run folder"), std::string::npos) << e.err;
  const Result n = run("analyze nowhere");
  EXPECT_EQ(n.exit_code, 2);
  expect_one_line(n.err);
}

} // namespace

// ---- checkpoints and restart --------------------------------------------------------------

namespace {

// A periodic sample compressed by 10% in 40 increments (contacts with friction): about 3 s.
// Checkpoints every 3 increments, 2 kept.
const std::string kRestartCase = R"(material: {young_modulus: 1.0e4, poisson_ratio: 0.3}
sample:
  box: [0.5, 0.5, 0.5]
  radius: 0.015
  volume_fraction: 0.02
  bending_angle_deg: [0, 90]
  seed: 3
contact: {friction: 0.2}
compression: {axis: z, strain: 0.1, increments: 40}
checkpoint: {every: 3, keep: 2}
)";

/// `NAME_NNNNNN.vtp` (or `.h5` for checkpoints) of increment `n`.
std::string fmt_increment(const std::string& name, int n) {
  char digits[16];
  std::snprintf(digits, sizeof digits, "%06d", n);
  return name + "_" + digits + (name.find("checkpoint") != std::string::npos ? ".h5" : ".vtp");
}

/// Every file under `dir` with its size and contents' hash: what a command that must write
/// nothing may not change.
std::string listing(const fs::path& dir) {
  std::vector<std::string> entries;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    std::string line = fs::relative(e.path(), dir).string();
    if (e.is_regular_file()) {
      line += ' ';
      line += std::to_string(std::hash<std::string>{}(read_file(e.path())));
    }
    entries.push_back(line);
  }
  std::sort(entries.begin(), entries.end());
  std::string out;
  for (const auto& e : entries) out += e + "\n";
  return out;
}

TEST_F(CliTest, RestartContinuesBitForBit) {
  write("case.yaml", kRestartCase);
  const Result straight = run("run case.yaml -o straight --threads 1");
  ASSERT_EQ(straight.exit_code, 0) << straight.err;
  const std::string expected = read_file(path("straight") / "history.csv");
  ASSERT_GE(lines_of(expected).size(), 31u) << "the case must go past the stop below";

  // Stopped after increment 25.
  const Result stopped = run("run case.yaml -o part --threads 1 --stop-after 25");
  ASSERT_EQ(stopped.exit_code, 0) << stopped.err;
  EXPECT_NE(stopped.err.find("--restart part"), std::string::npos) << stopped.err;
  nlohmann::json meta = nlohmann::json::parse(read_file(path("part") / "metadata.json"));
  EXPECT_FALSE(meta.value("completed", true));
  EXPECT_EQ(meta.value("increments", -1), 25);
  EXPECT_EQ(meta.value("checkpoint", ""), "checkpoints/checkpoint_000025.h5");
  EXPECT_EQ(lines_of(read_file(path("part") / "history.csv")).size(), 26u);
  // Every 3 increments and at the stop; the last 2 kept.
  EXPECT_FALSE(fs::exists(path("part") / "checkpoints" / "checkpoint_000021.h5"));
  EXPECT_TRUE(fs::is_regular_file(path("part") / "checkpoints" / "checkpoint_000024.h5"));
  EXPECT_TRUE(fs::is_regular_file(path("part") / "checkpoints" / "checkpoint_000025.h5"));

  // A run killed at once after increment 25 has only its periodic checkpoint of increment 24:
  // the restart goes back there (the history row of increment 25 dropped, then written again),
  // here on 2 threads.
  fs::copy(path("part"), path("killed"), fs::copy_options::recursive);
  fs::remove(path("killed") / "checkpoints" / "checkpoint_000025.h5");
  const Result from_24 = run("run case.yaml --restart killed --threads 2 -q --stop-after 26");
  ASSERT_EQ(from_24.exit_code, 0) << from_24.err;
  EXPECT_EQ(
      nlohmann::json::parse(read_file(path("killed") / "metadata.json"))["restarted_from"].value(
          "increment", -1),
      24);
  const std::vector<std::string> killed = lines_of(read_file(path("killed") / "history.csv"));
  const std::vector<std::string> all = lines_of(expected);
  ASSERT_EQ(killed.size(), 27u);
  for (std::size_t k = 0; k < killed.size(); ++k)
    EXPECT_EQ(without_last_column(killed[k]), without_last_column(all[k])) << "row " << k;
  // Its timings: the rows up to the checkpoint kept, the increments after it written again.
  const std::vector<std::string> killed_timings =
      lines_of(read_file(path("killed") / "timings.csv"));
  ASSERT_EQ(killed_timings.size(), 27u);
  for (std::size_t k = 1; k < killed_timings.size(); ++k)
    EXPECT_EQ(cells_of(killed_timings[k])[0], std::to_string(k));

  // The account at the stop is the last row's.
  const auto row_25 = cells_of(lines_of(read_file(path("part") / "history.csv"))[25]);
  const auto stopped_energy =
      nlohmann::json::parse(read_file(path("part") / "metadata.json"))["energy"];
  EXPECT_EQ(stopped_energy.value("external_work", -1.0), std::stod(row_25[row_25.size() - 3]));
  EXPECT_EQ(stopped_energy.value("elastic_energy", -1.0), std::stod(row_25[row_25.size() - 4]));

  const Result restarted = run("run case.yaml --restart part --threads 1");
  ASSERT_EQ(restarted.exit_code, 0) << restarted.err;
  EXPECT_EQ(nlohmann::json::parse(read_file(path("part") / "metadata.json"))["energy"],
            nlohmann::json::parse(read_file(path("straight") / "metadata.json"))["energy"])
      << "the same account as the run that did not stop";
  const std::string history = read_file(path("part") / "history.csv");
  EXPECT_EQ(without_last_column(history), without_last_column(expected))
      << "the same rows, bit for bit (all but wall_time)";
  EXPECT_EQ(read_file(path("part") / "nodes.csv"), read_file(path("straight") / "nodes.csv"));
  EXPECT_EQ(read_file(path("part") / "fibres.pvd"), read_file(path("straight") / "fibres.pvd"));
  EXPECT_EQ(read_file(path("part") / "contacts.pvd"), read_file(path("straight") / "contacts.pvd"));
  const int last = static_cast<int>(lines_of(expected).size()) - 1;
  EXPECT_EQ(read_file(path("part") / "vtk" / fmt_increment("fibres", last)),
            read_file(path("straight") / "vtk" / fmt_increment("fibres", last)));
  meta = nlohmann::json::parse(read_file(path("part") / "metadata.json"));
  EXPECT_TRUE(meta.value("completed", false));
  EXPECT_EQ(meta.value("exit_status", -1), 0);
  EXPECT_EQ(meta.value("restarts", -1), 1);
  ASSERT_TRUE(meta.contains("restarted_from"));
  EXPECT_EQ(meta["restarted_from"].value("increment", -1), 25);
  EXPECT_EQ(meta["restarted_from"].value("checkpoint", ""), "checkpoints/checkpoint_000025.h5");
  // The end is a checkpoint too (a later restart may raise the strain).
  EXPECT_TRUE(
      fs::is_regular_file(path("part") / "checkpoints" / fmt_increment("checkpoint", last)));
  // wall_time goes on from the checkpoint's.
  const auto rows = lines_of(history);
  EXPECT_GE(std::stod(cells_of(rows.back()).back()), std::stod(cells_of(rows[25]).back()));
}

// A restart whose first increment fails (a step that may not be cut back) converges nothing:
// its account is the checkpoint's, the last row's, in metadata.json and on the terminal.
TEST_F(CliTest, RestartThatConvergesNothingKeepsTheCheckpointsEnergyAccount) {
  write("case.yaml", kRestartCase);
  ASSERT_EQ(run("run case.yaml -o part --threads 1 --stop-after 5 -q").exit_code, 0);
  const Result failed =
      run("run case.yaml --restart part --threads 1 --set "
          "loading.max_iterations=1 --set loading.last_resort_iterations=1 "
          "--set loading.line_search_on_failure=false --set loading.min_step=0.5");
  EXPECT_NE(failed.err.find("cannot go past"), std::string::npos) << failed.err;
  EXPECT_NE(failed.err.find("energy at load factor"), std::string::npos) << failed.err;
  const std::vector<std::string> rows = lines_of(read_file(path("part") / "history.csv"));
  ASSERT_EQ(rows.size(), 6u) << "no increment after the checkpoint's 5";
  const auto last = cells_of(rows.back());
  const auto energy = nlohmann::json::parse(read_file(path("part") / "metadata.json"))["energy"];
  EXPECT_EQ(energy.value("external_work", -1.0), std::stod(last[last.size() - 3]));
  EXPECT_EQ(energy.value("elastic_energy", -1.0), std::stod(last[last.size() - 4]));
  EXPECT_EQ(energy.value("stabilization_energy", -1.0), std::stod(last[last.size() - 5]));
}

// With free lateral sides the lateral lengths and their rate are in the checkpoint: a run
// stopped and restarted writes the same rows (all but the wall time) as one that did not stop.
// With the energy check (compression.max_energy_loss) and the line search from the start, the
// random sample by 60%: the check cuts back increments on both sides of the restart (it reads
// the work done from the restored accumulators), and the restart gives the same rows.
TEST_F(CliTest, RestartWithTheEnergyCheckContinuesBitForBit) {
  write("case.yaml", kRestartCase);
  // (The residual tolerance of before session 29, and the stiff contacts of before session 31:
  // on its path the check cuts back on both sides of increment 200, since session 30 from
  // increment 119 to 263.)
  const std::string options =
      " --threads 1 -q --set loading.line_search=true --set "
      "compression.max_energy_loss=1e-3 --set compression.strain=0.6 "
      "--set compression.increments=60 --set loading.residual_tolerance=1e-8 --set "
      "contact.penalty=0 --set contact.regularization=0.01";
  ASSERT_EQ(run("run case.yaml -o straight" + options).exit_code, 0);
  const nlohmann::json straight =
      nlohmann::json::parse(read_file(path("straight") / "metadata.json"));
  const std::string expected = read_file(path("straight") / "history.csv");
  ASSERT_GE(lines_of(expected).size(), 201u);
  ASSERT_EQ(run("run case.yaml -o part --stop-after 200" + options).exit_code, 0);
  const int before = nlohmann::json::parse(read_file(path("part") / "metadata.json"))
                         .value("energy_rejections", -1);
  ASSERT_EQ(run("run case.yaml --restart part" + options).exit_code, 0);
  const int after = nlohmann::json::parse(read_file(path("part") / "metadata.json"))
                        .value("energy_rejections", -1);
  EXPECT_GT(before, 0);
  EXPECT_GT(after, 0);
  EXPECT_EQ(before + after, straight.value("energy_rejections", -1));
  EXPECT_EQ(without_last_column(read_file(path("part") / "history.csv")),
            without_last_column(expected));
}

TEST_F(CliTest, RestartWithFreeLateralSidesContinuesBitForBit) {
  std::string text = kRestartCase;
  const std::string held = "compression: {axis: z, strain: 0.1, increments: 40}";
  text.replace(text.find(held), held.size(),
               "compression: {axis: z, strain: 0.1, increments: 12, lateral: free}");
  write("case.yaml", text);
  const Result straight = run("run case.yaml -o straight --threads 1");
  ASSERT_EQ(straight.exit_code, 0) << straight.err;
  const std::vector<std::string> expected = lines_of(read_file(path("straight") / "history.csv"));
  ASSERT_GE(expected.size(), 10u);
  ASSERT_EQ(run("run case.yaml -o part --threads 1 --stop-after 7").exit_code, 0);
  const Result rest = run("run case.yaml --restart part --threads 1 -q");
  ASSERT_EQ(rest.exit_code, 0) << rest.err;
  const std::vector<std::string> got = lines_of(read_file(path("part") / "history.csv"));
  ASSERT_EQ(got.size(), expected.size());
  for (std::size_t i = 0; i < got.size(); ++i) {
    std::vector<std::string> a = cells_of(got[i]), b = cells_of(expected[i]);
    ASSERT_EQ(a.size(), b.size());
    a.pop_back(); // wall_time
    b.pop_back();
    EXPECT_EQ(a, b) << "row " << i;
  }
  // The lateral lengths moved.
  const std::vector<std::string> last = cells_of(expected.back());
  EXPECT_NE(last[8], "0.5");
}

/// How many lines of `text` hold `needle`.
int count_lines_with(const std::string& text, const std::string& needle) {
  int n = 0;
  for (const auto& line : lines_of(text))
    if (line.find(needle) != std::string::npos) ++n;
  return n;
}

// loading.rebuild_near (1e-2 by default in a compression test): contact elements the fibres
// slid past are built again within the solve, so that fewer increments are solved again after
// converging with the old ones; at 0 none is (measured: 18 built in the solve, 21 kept there by
// the energy rule, 21 solves again after sliding against 46; 554 Newton iterations against 653).
TEST_F(CliTest, RebuildInSolveReplacesSolvesAgainAfterSliding) {
  write("case.yaml", kRestartCase);
  const std::string options = " --threads 1 -v --set compression.strain=0.5";
  const Result never = run("run case.yaml -o never --set loading.rebuild_near=0" + options);
  ASSERT_EQ(never.exit_code, 0) << never.err;
  const Result near = run("run case.yaml -o near" + options);
  ASSERT_EQ(near.exit_code, 0) << near.err;
  const std::string in_solve = "contact elements built again in the solve";
  const std::string again = "redo: contact elements built again, fibres slid";
  const std::string logs_never = never.out + never.err, logs_near = near.out + near.err;
  EXPECT_EQ(count_lines_with(logs_never, in_solve), 0);
  EXPECT_GT(count_lines_with(logs_near, in_solve), 0);
  // Where elements built at an iterate would add more than 1e-3 of the work done, they wait
  // for the converged state.
  EXPECT_GT(count_lines_with(logs_near, "contact elements kept in the solve"), 0);
  EXPECT_LT(count_lines_with(logs_near, again), count_lines_with(logs_never, again));
  EXPECT_NE(read_file(path("near") / "case.resolved.yaml").find("rebuild_near: 0.01"),
            std::string::npos);
}

TEST_F(CliTest, RestartRaisesTheStrain) {
  write("case.yaml", kRestartCase);
  const Result first = run("run case.yaml -o out --threads 1 --set compression.strain=0.05");
  ASSERT_EQ(first.exit_code, 0) << first.err;
  const std::vector<std::string> before = lines_of(read_file(path("out") / "history.csv"));
  ASSERT_GE(before.size(), 2u);
  EXPECT_NEAR(std::stod(cells_of(before.back())[2]), 0.05, 1e-12);

  const Result second = run("run case.yaml --restart out --threads 1");
  ASSERT_EQ(second.exit_code, 0) << second.err;
  const std::vector<std::string> after = lines_of(read_file(path("out") / "history.csv"));
  ASSERT_GT(after.size(), before.size());
  for (std::size_t k = 0; k < before.size(); ++k) EXPECT_EQ(after[k], before[k]) << "row " << k;
  // On to the new strain; the load factor maps to it (t' = t 0.05 / 0.1 at the restart).
  const auto next = cells_of(after[before.size()]);
  EXPECT_GT(std::stod(next[1]), 0.5);
  EXPECT_LT(std::stod(next[1]), 0.6);
  EXPECT_GT(std::stod(next[2]), 0.05);
  const auto last = cells_of(after.back());
  EXPECT_EQ(std::stod(last[1]), 1.0);
  EXPECT_NEAR(std::stod(last[2]), 0.1, 1e-12);
  EXPECT_NEAR(std::stod(last[3]), 0.45, 1e-12);
  for (std::size_t k = 2; k < after.size(); ++k)
    EXPECT_GT(std::stod(cells_of(after[k])[2]), std::stod(cells_of(after[k - 1])[2])) << k;
  const nlohmann::json meta = nlohmann::json::parse(read_file(path("out") / "metadata.json"));
  EXPECT_EQ(meta["restarted_from"].value("target_strain", -1.0), 0.05);
  EXPECT_NEAR(meta["restarted_from"].value("strain", -1.0), 0.05, 1e-12);
  EXPECT_NE(read_file(path("out") / "case.resolved.yaml").find("strain: 0.1\n"), std::string::npos);
  // The ParaView times keep growing across the restart (the old ones rescaled too).
  double previous = -1.0;
  for (const std::string& line : lines_of(read_file(path("out") / "fibres.pvd"))) {
    const std::size_t at = line.find("timestep=\"");
    if (at == std::string::npos) continue;
    const double time = std::stod(line.substr(at + 10));
    EXPECT_GT(time, previous) << line;
    previous = time;
  }
  EXPECT_EQ(previous, 1.0);
}

TEST_F(CliTest, BadRestartExitsWithTwoAndWritesNothing) {
  write("case.yaml", kTinyCase);
  // No such folder: not created.
  Result r = run("run case.yaml --restart nowhere");
  EXPECT_EQ(r.exit_code, 2);
  expect_one_line(r.err);
  EXPECT_NE(r.err.find("--restart nowhere: no such folder"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(path("nowhere")));
  // A folder without checkpoints.
  fs::create_directories(path("empty"));
  r = run("run case.yaml --restart empty");
  EXPECT_EQ(r.exit_code, 2);
  expect_one_line(r.err);
  EXPECT_NE(r.err.find("no checkpoint in empty/checkpoints"), std::string::npos) << r.err;
  EXPECT_TRUE(fs::is_empty(path("empty")));
  // -o and --restart together.
  r = run("run case.yaml --restart empty -o other");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_FALSE(fs::exists(path("other")));

  ASSERT_EQ(run("run case.yaml -o out --stop-after 1").exit_code, 0);
  const std::string files = listing(path("out"));
  ASSERT_NE(files.find("checkpoints/checkpoint_000001.h5"), std::string::npos) << files;
  // Another model: the first key that differs is named.
  r = run("run case.yaml --restart out --set material.young_modulus=2e4");
  EXPECT_EQ(r.exit_code, 2);
  expect_one_line(r.err);
  EXPECT_NE(r.err.find("material.young_modulus: 10000 in the checkpoint, 20000 here"),
            std::string::npos)
      << r.err;
  r = run("run case.yaml --restart out --set boundary.1.force=[0,-2e-6,0]");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("boundary.1.force"), std::string::npos) << r.err;
  EXPECT_EQ(listing(path("out")), files) << "nothing written";
  // A stop at or before the checkpoint's increment (the run would go one increment past it).
  r = run("run case.yaml --restart out --stop-after 1");
  EXPECT_EQ(r.exit_code, 2);
  expect_one_line(r.err);
  EXPECT_NE(r.err.find("--stop-after 1: the checkpoint"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("(at least 2)"), std::string::npos) << r.err;
  EXPECT_EQ(listing(path("out")), files) << "nothing written";
  // A damaged checkpoint.
  {
    std::ofstream damaged(path("out") / "checkpoints" / "checkpoint_000002.h5", std::ios::binary);
    damaged << "not an HDF5 file";
  }
  r = run("run case.yaml --restart out");
  EXPECT_EQ(r.exit_code, 2);
  expect_one_line(r.err);
  EXPECT_NE(r.err.find("checkpoint_000002.h5"), std::string::npos) << r.err;
  fs::remove(path("out") / "checkpoints" / "checkpoint_000002.h5");
  EXPECT_EQ(listing(path("out")), files) << "nothing written";
  // A checkpoint whose history has other columns (as an earlier version's can): its rows
  // would be continued under the wrong names.
  {
    const std::string file = (path("out") / "checkpoints" / "checkpoint_000001.h5").string();
    fs::copy_file(file, path("checkpoint.bak"));
    entangle::io::Checkpoint older = entangle::io::read_checkpoint(file);
    std::string& history = older.texts.at("history_csv");
    history = "step" + history.substr(history.find(','));
    entangle::io::write_checkpoint(file, older);
    r = run("run case.yaml --restart out");
    EXPECT_EQ(r.exit_code, 2);
    expect_one_line(r.err);
    EXPECT_NE(r.err.find("has other columns than this version writes"), std::string::npos) << r.err;
    // The file as it was, byte for byte (HDF5 writes differ in their metadata).
    fs::copy_file(path("checkpoint.bak"), file, fs::copy_options::overwrite_existing);
    fs::remove(path("checkpoint.bak"));
    EXPECT_EQ(listing(path("out")), files) << "nothing written";
  }
  // A checkpoint of an earlier version, whose case lacks a key that this version added: the
  // key takes its default there (0.3), as in a case that does not give it. Another value
  // here is a change; the default is none (the run below restarts from this checkpoint).
  {
    const std::string file = (path("out") / "checkpoints" / "checkpoint_000001.h5").string();
    entangle::io::Checkpoint older = entangle::io::read_checkpoint(file);
    std::string& text = older.texts.at("case_yaml");
    const std::string line = "  poisson_ratio: 0.3\n";
    const auto at = text.find(line);
    ASSERT_NE(at, std::string::npos) << text;
    text.erase(at, line.size());
    entangle::io::write_checkpoint(file, older);
    r = run("run case.yaml --restart out --set material.poisson_ratio=0.2");
    EXPECT_EQ(r.exit_code, 2);
    expect_one_line(r.err);
    EXPECT_NE(r.err.find("material.poisson_ratio: 0.3 in the checkpoint, 0.2 here"),
              std::string::npos)
        << r.err;
  }
  // Loading, output and checkpoint keys may change; the run then ends, with a checkpoint.
  r = run("run case.yaml --restart out --set loading.max_iterations=30 --set output.every=2");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(lines_of(read_file(path("out") / "history.csv")).size(), 3u);
  // Nothing left to do.
  const std::string done = listing(path("out"));
  r = run("run case.yaml --restart out");
  EXPECT_EQ(r.exit_code, 2);
  expect_one_line(r.err);
  EXPECT_NE(r.err.find("nothing left to do"), std::string::npos) << r.err;
  EXPECT_EQ(listing(path("out")), done) << "nothing written";
}

TEST_F(CliTest, AFreshRunInAnOldFolderDropsItsCheckpoints) {
  write("case.yaml", kTinyCase);
  ASSERT_EQ(run("run case.yaml -o out").exit_code, 0);
  EXPECT_TRUE(fs::is_regular_file(path("out") / "checkpoints" / "checkpoint_000002.h5"));
  ASSERT_EQ(run("run case.yaml -o out --stop-after 1").exit_code, 0);
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(path("out") / "checkpoints"))
    names.push_back(e.path().filename().string());
  EXPECT_EQ(names, std::vector<std::string>{"checkpoint_000001.h5"});
}

TEST_F(CliTest, RestartMayNotLowerTheStrain) {
  write("case.yaml", kRestartCase);
  ASSERT_EQ(run("run case.yaml -o out --threads 1 --set compression.strain=0.05").exit_code, 0);
  const std::string files = listing(path("out"));
  const Result r = run("run case.yaml --restart out --set compression.strain=0.04");
  EXPECT_EQ(r.exit_code, 2);
  expect_one_line(r.err);
  EXPECT_NE(r.err.find("compression.strain: the checkpoint"), std::string::npos) << r.err;
  EXPECT_EQ(listing(path("out")), files) << "nothing written";
}

// SIGTERM while running: the run stops after the increment in progress, writes a checkpoint
// and its end files, exits with 143; a restart gives the history of a run not stopped.
TEST_F(CliTest, SigtermStopsWithACheckpointAndRestartContinues) {
  write("case.yaml", kRestartCase);
  const Result straight = run("run case.yaml -o straight --threads 1 -q");
  ASSERT_EQ(straight.exit_code, 0) << straight.err;
  // In the background; SIGTERM once 3 rows are in history.csv (a few tens of ms of the ~3 s).
  const std::string command =
      "cd " + shell_quote(dir_.string()) + " && (" + shell_quote(ENTANGLE_BINARY) +
      " run case.yaml -o part --threads 1 -q 2>err.txt & pid=$!; i=0; while [ $i -lt 2000 ]; do "
      "if [ -f part/history.csv ] && [ $(wc -l < part/history.csv) -ge 4 ]; then break; fi; "
      "sleep 0.01; i=$((i+1)); done; kill -TERM $pid; wait $pid; echo $? > rc.txt)";
  ASSERT_EQ(std::system(command.c_str()), 0);
  const int rc = std::stoi(read_file(path("rc.txt")));
  const nlohmann::json meta = nlohmann::json::parse(read_file(path("part") / "metadata.json"));
  if (rc == 0 && meta.value("completed", false))
    GTEST_SKIP() << "the run ended before the signal came";
  ASSERT_EQ(rc, 143) << read_file(path("err.txt"));
  EXPECT_EQ(meta.value("exit_status", -1), 143);
  EXPECT_EQ(meta.value("signal", ""), "SIGTERM");
  EXPECT_FALSE(meta.value("completed", true));
  EXPECT_NE(meta.value("message", "").find("interrupted by SIGTERM"), std::string::npos);
  EXPECT_NE(meta.value("message", "").find("--restart part"), std::string::npos);
  const int stopped_at = meta.value("increments", -1);
  EXPECT_GE(stopped_at, 3);
  EXPECT_EQ(meta.value("checkpoint", ""), fmt_increment("checkpoints/checkpoint", stopped_at));
  EXPECT_EQ(lines_of(read_file(path("part") / "nodes.csv")).size(),
            lines_of(read_file(path("straight") / "nodes.csv")).size());
  const Result restarted = run("run case.yaml --restart part --threads 1");
  ASSERT_EQ(restarted.exit_code, 0) << restarted.err;
  EXPECT_EQ(without_last_column(read_file(path("part") / "history.csv")),
            without_last_column(read_file(path("straight") / "history.csv")));
}

// SIGTERM twice, 1 ms apart, as GNU `timeout` sends it (to the program, then to its process
// group): the second asks the same stop, it does not kill the run with nothing written (before
// session 23 SIGTERM's handler was reset by the first one, and a 1000-fibre run under
// `timeout -s TERM` stopped with neither its checkpoint nor metadata.json).
TEST_F(CliTest, SigtermTwiceStopsOnceWithACheckpoint) {
  write("case.yaml", kRestartCase);
  const std::string command =
      "cd " + shell_quote(dir_.string()) + " && (" + shell_quote(ENTANGLE_BINARY) +
      " run case.yaml -o part --threads 1 -q 2>err.txt & pid=$!; i=0; while [ $i -lt 2000 ]; do "
      "if [ -f part/history.csv ] && [ $(wc -l < part/history.csv) -ge 4 ]; then break; fi; "
      "sleep 0.01; i=$((i+1)); done; kill -TERM $pid; sleep 0.001; kill -TERM $pid 2>/dev/null; "
      "wait $pid; echo $? > rc.txt)";
  ASSERT_EQ(std::system(command.c_str()), 0);
  const int rc = std::stoi(read_file(path("rc.txt")));
  ASSERT_TRUE(fs::exists(path("part") / "metadata.json")) << "rc " << rc;
  const nlohmann::json meta = nlohmann::json::parse(read_file(path("part") / "metadata.json"));
  if (rc == 0 && meta.value("completed", false))
    GTEST_SKIP() << "the run ended before the signal came";
  ASSERT_EQ(rc, 143) << read_file(path("err.txt"));
  EXPECT_EQ(meta.value("signal", ""), "SIGTERM");
  EXPECT_NE(meta.value("message", "").find("interrupted by SIGTERM"), std::string::npos);
  const int stopped_at = meta.value("increments", -1);
  EXPECT_GE(stopped_at, 3);
  EXPECT_EQ(meta.value("checkpoint", ""), fmt_increment("checkpoints/checkpoint", stopped_at));
  EXPECT_TRUE(fs::exists(path("part") / fmt_increment("checkpoints/checkpoint", stopped_at)));
}

// ---- entangle study --------------------------------------------------------------------

// A reduced study: two small samples (crimps 60 and 90, seed 3) to 5%.
const std::string kStudy = R"(name: reduced
base:
  material: {young_modulus: 1.0e4, poisson_ratio: 0.3}
  sample: {box: [0.5, 0.5, 0.5], radius: 0.015, volume_fraction: 0.02}
  contact: {friction: 0.2}
  compression: {axis: z, strain: 0.05, increments: 5}
crimps_deg: [60, 90]
seeds: [3]
)";

/// The `increment` column of a history.csv.
std::vector<int> increments_of(const fs::path& history) {
  std::vector<int> out;
  const auto lines = lines_of(read_file(history));
  for (std::size_t i = 1; i < lines.size(); ++i) out.push_back(std::stoi(lines[i]));
  return out;
}

TEST_F(CliTest, StudyRunsItsSamplesAndTheAnalysisAndResumes) {
  write("study.yaml", kStudy);
  const Result r = run("study study.yaml -o out --jobs 2");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const fs::path out = path("out");
  const auto manifest = nlohmann::json::parse(read_file(out / "study.json"));
  EXPECT_EQ(manifest["format"], "entangle-study");
  EXPECT_EQ(manifest["format_version"], 1);
  EXPECT_EQ(manifest["name"], "reduced");
  ASSERT_EQ(manifest["samples"].size(), 2u);
  const std::vector<std::string> names{"crimp60_seed3", "crimp90_seed3"};
  for (std::size_t i = 0; i < 2; ++i) {
    const auto& s = manifest["samples"][i];
    EXPECT_EQ(s["name"], names[i]);
    EXPECT_EQ(s["path"], "samples/" + names[i]);
    EXPECT_EQ(s["crimp_deg"], i == 0 ? 60.0 : 90.0);
    EXPECT_EQ(s["seed"], 3);
    const fs::path folder = out / "samples" / names[i];
    const auto meta = nlohmann::json::parse(read_file(folder / "metadata.json"));
    EXPECT_TRUE(meta.value("completed", false)) << names[i];
    EXPECT_EQ(meta.value("threads", 0), 1);
    const auto rows = increments_of(folder / "history.csv");
    ASSERT_GE(rows.size(), 5u);
    for (std::size_t k = 0; k < rows.size(); ++k) EXPECT_EQ(rows[k], static_cast<int>(k) + 1);
    EXPECT_NE(read_file(folder / "case.resolved.yaml")
                  .find(i == 0 ? "bending_angle_deg: [0, 60]" : "bending_angle_deg: [0, 90]"),
              std::string::npos);
    EXPECT_TRUE(fs::is_regular_file(folder / "nodes.csv"));
    EXPECT_TRUE(fs::is_regular_file(folder / "run.log"));
  }
  EXPECT_TRUE(fs::is_regular_file(out / "study.resolved.yaml"));
  const auto fits = nlohmann::json::parse(read_file(out / "analysis" / "fits.json"));
  EXPECT_EQ(fits["kind"], "study");
  EXPECT_EQ(fits["samples"].size(), 2u);
  EXPECT_EQ(fits["crimps"].size(), 2u);
  EXPECT_TRUE(fits["skipped"].empty());
  for (const char* name : {"report.md", "report.html", "loading_curves.png", "power_law.png",
                           "van_wyk.png", "baudequin.png", "contacts.png", "configurations.png"})
    EXPECT_TRUE(fs::is_regular_file(out / "analysis" / name)) << name;
  // The table of exponents on stdout, the mean of the two samples' low-strain exponents.
  EXPECT_NE(r.out.find("study reduced: fitted exponents"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("crimp 60 deg"), std::string::npos) << r.out;
  const double n_mean = fits["ensemble"]["fits"]["power_law_low"]["exponent_mean"].get<double>();
  char mean_text[32];
  std::snprintf(mean_text, sizeof mean_text, "%.3g +- ", n_mean);
  EXPECT_NE(r.out.find(mean_text), std::string::npos) << mean_text << "\n" << r.out;
  EXPECT_NE(r.err.find("start crimp60_seed3"), std::string::npos) << r.err;
  // Each sample's end says its energy account, as its metadata.json has it.
  for (const std::string& name : names) {
    const auto meta = nlohmann::json::parse(read_file(out / "samples" / name / "metadata.json"));
    const std::string said = name + ": done in ";
    const auto at = r.err.find(said);
    ASSERT_NE(at, std::string::npos) << r.err;
    const std::string line = r.err.substr(at, r.err.find('\n', at) - at);
    char account[96];
    std::snprintf(account, sizeof account, "work balance %.4f, stabilization %.2f%% of the work",
                  meta["energy"]["work_balance"].get<double>(),
                  100.0 * meta["energy"]["stabilization_share"].get<double>());
    EXPECT_NE(line.find(account), std::string::npos) << line;
  }

  // Again: nothing is run.
  const std::string meta60 = read_file(out / "samples" / names[0] / "metadata.json");
  const std::string meta90 = read_file(out / "samples" / names[1] / "metadata.json");
  const Result again = run("study study.yaml -o out --jobs 2 --no-analysis");
  ASSERT_EQ(again.exit_code, 0) << again.err;
  EXPECT_EQ(again.err.find("start "), std::string::npos) << again.err;
  EXPECT_NE(again.err.find("2 complete before"), std::string::npos) << again.err;
  EXPECT_EQ(read_file(out / "samples" / names[0] / "metadata.json"), meta60);
  EXPECT_EQ(read_file(out / "samples" / names[1] / "metadata.json"), meta90);

  // One sample's folder deleted: only it runs again, to the same history.
  const std::string history90 = read_file(out / "samples" / names[1] / "history.csv");
  fs::remove_all(out / "samples" / names[1]);
  const Result third = run("study study.yaml -o out --jobs 2 -q");
  ASSERT_EQ(third.exit_code, 0) << third.err;
  EXPECT_EQ(read_file(out / "samples" / names[0] / "metadata.json"), meta60);
  EXPECT_EQ(without_last_column(read_file(out / "samples" / names[1] / "history.csv")),
            without_last_column(history90));
  EXPECT_TRUE(third.err.empty()) << third.err;
}

TEST_F(CliTest, StudyReportsAFailedSampleAndGoesOn) {
  // The second sweep value allows one Newton iteration and no cut-back (nor a longer solve
  // at min_step): its solver stops. The first must converge without a cut-back at steps of
  // 1% strain from the soft start, where Newton wanders for a dozen iterations: without the
  // compression's stall rule.
  write("study.yaml", kStudy + "set: {loading.min_step: 0.1, loading.stall_iterations: 0, "
                               "loading.last_resort_iterations: 0}\n"
                               "sweep: {key: loading.max_iterations, values: [25, 1]}\n");
  const Result r = run("study study.yaml -o out --jobs 2");
  ASSERT_EQ(r.exit_code, 3) << r.err;
  const fs::path samples = path("out") / "samples";
  for (const char* crimp : {"crimp60_seed3", "crimp90_seed3"}) {
    const auto good = nlohmann::json::parse(
        read_file(samples / (std::string("max_iterations25_") + crimp) / "metadata.json"));
    EXPECT_TRUE(good.value("completed", false));
    const auto bad = nlohmann::json::parse(
        read_file(samples / (std::string("max_iterations1_") + crimp) / "metadata.json"));
    EXPECT_EQ(bad.value("exit_status", -1), 3);
    EXPECT_NE(r.err.find(std::string("max_iterations1_") + crimp + ": failed (exit status 3)"),
              std::string::npos)
        << r.err;
  }
  // Each sweep value is analysed on its own; the one without a complete sample is not.
  const auto fits = nlohmann::json::parse(
      read_file(path("out") / "sweep" / "max_iterations25" / "analysis" / "fits.json"));
  EXPECT_EQ(fits["samples"].size(), 2u);
  EXPECT_FALSE(fs::exists(path("out") / "sweep" / "max_iterations1" / "analysis"));
  EXPECT_NE(r.out.find("study reduced, max_iterations25: fitted exponents"), std::string::npos);

  // Again: the failed samples are reported, not run again; --retry-failed runs them.
  const Result again = run("study study.yaml -o out --no-analysis");
  EXPECT_EQ(again.exit_code, 3) << again.err;
  EXPECT_EQ(again.err.find("start "), std::string::npos) << again.err;
  EXPECT_NE(again.err.find("max_iterations1_crimp60_seed3: failed before"), std::string::npos)
      << again.err;
  const Result retry = run("study study.yaml -o out --no-analysis --retry-failed");
  EXPECT_EQ(retry.exit_code, 3) << retry.err;
  EXPECT_NE(retry.err.find("start max_iterations1_crimp60_seed3"), std::string::npos);
  EXPECT_EQ(retry.err.find("start max_iterations25"), std::string::npos) << retry.err;
}

TEST_F(CliTest, BadStudyExitsWithTwoAndWritesNothing) {
  write("typo.yaml", kStudy + "seed: [1]\n");
  const Result typo = run("study typo.yaml -o out");
  EXPECT_EQ(typo.exit_code, 2);
  expect_one_line(typo.err);
  EXPECT_NE(typo.err.find("typo.yaml:9: seed: unknown key 'seed' (did you mean 'seeds'?)"),
            std::string::npos)
      << typo.err;
  write("bad.yaml", kStudy + "sweep: {key: contact.friction, values: [0.2, -1]}\n");
  const Result bad = run("study bad.yaml -o out");
  EXPECT_EQ(bad.exit_code, 2);
  expect_one_line(bad.err);
  EXPECT_NE(bad.err.find("bad.yaml: sample friction-1_crimp60_seed3 (contact.friction=-1): "),
            std::string::npos)
      << bad.err;
  EXPECT_EQ(run("study --set contact.frixion=1 -o out").exit_code, 2);
  EXPECT_EQ(run("study no_such.yaml -o out").exit_code, 2);
  EXPECT_FALSE(fs::exists(path("out")));

  // A study folder made by another study: its samples' cases differ.
  write("study.yaml", kStudy);
  ASSERT_EQ(run("study study.yaml -o out -q --no-analysis").exit_code, 0);
  const std::string manifest = read_file(path("out") / "study.json");
  const Result other = run("study study.yaml -o out --set compression.strain=0.06");
  EXPECT_EQ(other.exit_code, 2);
  expect_one_line(other.err);
  EXPECT_NE(other.err.find("samples/crimp60_seed3/case.yaml:"), std::string::npos) << other.err;
  EXPECT_EQ(read_file(path("out") / "study.json"), manifest);
  const Result model = run("study study.yaml -o out --set contact.friction=0.3");
  EXPECT_EQ(model.exit_code, 2);
  EXPECT_NE(model.err.find("samples/crimp60_seed3/case.yaml:"), std::string::npos) << model.err;
  // What a restart may change (not the strain) is no other study: nothing to run here.
  EXPECT_EQ(run("study study.yaml -o out -q --no-analysis --set loading.growth=1.4").exit_code, 0);
}

TEST_F(CliTest, StudyPrintsAndChecksItsDefault) {
  const Result r = run("study --print-default");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("crimps_deg: [60, 90, 120]"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("seeds: [1, 2, 3]"), std::string::npos);
  write("default.yaml", r.out);
  const Result check = run("study default.yaml --check");
  EXPECT_EQ(check.exit_code, 0) << check.err;
  EXPECT_NE(check.err.find("ok (9 samples)"), std::string::npos) << check.err;
  // One value per --set: the study file may follow it.
  write("study.yaml", kStudy);
  const Result set = run("study --set compression.strain=0.06 study.yaml --check");
  EXPECT_EQ(set.exit_code, 0) << set.err;
  EXPECT_NE(set.err.find("study.yaml: ok (2 samples)"), std::string::npos) << set.err;
  EXPECT_FALSE(fs::exists(path("out")));
}

TEST_F(CliTest, SigtermStopsAStudyAndItResumesFromTheCheckpoints) {
  write("study.yaml",
        replaced(kStudy, "strain: 0.05, increments: 5", "strain: 0.1, increments: 20"));
  // In the background; SIGTERM once both samples have 2 rows in history.csv (and a second
  // study has tried the same folder).
  const std::string h1 = "out/samples/crimp60_seed3/history.csv";
  const std::string h2 = "out/samples/crimp90_seed3/history.csv";
  const std::string command =
      "cd " + shell_quote(dir_.string()) + " && (" + shell_quote(ENTANGLE_BINARY) +
      " study study.yaml -o out --jobs 2 --no-analysis 2>err.txt & pid=$!; i=0; "
      "while [ $i -lt 3000 ]; do if [ -f " +
      h1 + " ] && [ -f " + h2 + " ] && [ $(wc -l < " + h1 + ") -ge 3 ] && [ $(wc -l < " + h2 +
      ") -ge 3 ]; then break; fi; sleep 0.01; i=$((i+1)); "
      "done; " +
      shell_quote(ENTANGLE_BINARY) +
      " study study.yaml -o out 2>err2.txt; echo $? > rc2.txt; "
      "kill -TERM $pid; wait $pid; echo $? > rc.txt)";
  ASSERT_EQ(std::system(command.c_str()), 0);
  const int rc = std::stoi(read_file(path("rc.txt")));
  if (rc == 0) GTEST_SKIP() << "the study ended before the signal came";
  // A second study in the same folder while the first runs: refused.
  EXPECT_EQ(std::stoi(read_file(path("rc2.txt"))), 2);
  EXPECT_NE(read_file(path("err2.txt")).find("another entangle study is running"),
            std::string::npos);
  ASSERT_EQ(rc, 143) << read_file(path("err.txt"));
  int stopped = 0;
  for (const char* name : {"crimp60_seed3", "crimp90_seed3"}) {
    const auto meta =
        nlohmann::json::parse(read_file(path("out") / "samples" / name / "metadata.json"));
    if (meta.value("completed", false)) continue; // it ended before the signal
    EXPECT_EQ(meta.value("exit_status", -1), 143) << name;
    EXPECT_FALSE(meta["checkpoint"].is_null()) << name;
    ++stopped;
  }
  EXPECT_GE(stopped, 1);
  // Resumed with a loading key changed (what a restart may change; a later version's new
  // solver keys, say): the stopped samples go on from their checkpoints with the new case.
  const Result resumed =
      run("study study.yaml -o out --jobs 2 --no-analysis --set loading.keep_line_search=false");
  ASSERT_EQ(resumed.exit_code, 0) << resumed.err;
  EXPECT_NE(resumed.err.find("(from its checkpoint)"), std::string::npos) << resumed.err;
  EXPECT_NE(resumed.err.find("goes on with its case changed"), std::string::npos) << resumed.err;
  for (const char* name : {"crimp60_seed3", "crimp90_seed3"}) {
    const fs::path folder = path("out") / "samples" / name;
    const auto meta = nlohmann::json::parse(read_file(folder / "metadata.json"));
    EXPECT_TRUE(meta.value("completed", false)) << name;
    if (meta.value("restarts", 0) > 0) {
      EXPECT_NE(read_file(folder / "case.yaml").find("keep_line_search: false"), std::string::npos)
          << name;
    }
    const auto rows = increments_of(folder / "history.csv");
    for (std::size_t k = 0; k < rows.size(); ++k) EXPECT_EQ(rows[k], static_cast<int>(k) + 1);
  }
}

} // namespace

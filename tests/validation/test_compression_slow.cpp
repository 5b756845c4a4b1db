// The paper's sample (examples/compression.yaml, the study's crimp90_seed1) compressed by 90%
// with the compression test's defaults, as a user runs it (label slow: about 2.5 minutes in
// the release build, more in the developer one). The work of the load against the stored
// energy plus friction and stabilization dissipation, within 1% at 90% (issue 5's check; on
// the study's nine samples 0.9927 to 1.0077 in session 27, seven of the nine within 1% since
// session 28's MUMPS LU on OpenBLAS, docs/performance.md "Session 28", and session 29's residual
// tolerance of 1e-6, "Session 29"; this one: 0.9932 on that path, 0.99699 on session 28's,
// 0.9931 on session 27's, 0.9878 with MUMPS on ATLAS; 1.0048 with the stabilization factor
// 0.05 the example gives since session 38, 0.9993 with 0.1), the stabilization reported and
// small against the work, the load grown with the compression. One path: which instabilities it
// meets follows the round-off of the build (docs/theory.md, "Work balance, measured").
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

namespace entangle::validation {
namespace {

namespace fs = std::filesystem;

std::vector<std::string> cells(const std::string& line) {
  std::vector<std::string> out;
  std::stringstream ss(line);
  std::string cell;
  while (std::getline(ss, cell, ',')) out.push_back(cell);
  return out;
}

TEST(CompressionSlow, PaperSampleBalancesItsWorkAt90) {
  const fs::path out =
      fs::temp_directory_path() / ("entangle_compression_slow_" + std::to_string(::getpid()));
  fs::remove_all(out);
  struct Cleanup {
    fs::path dir;
    ~Cleanup() { fs::remove_all(dir); }
  } cleanup{out}; // on failures too
  const std::string command = std::string(ENTANGLE_BINARY) + " -q run " + ENTANGLE_SOURCE_DIR +
                              "/examples/compression.yaml -o " + out.string() + " --threads 1";
  ASSERT_EQ(std::system(command.c_str()), 0) << command;
  std::ifstream history(out / "history.csv");
  std::string line;
  ASSERT_TRUE(std::getline(history, line));
  std::map<std::string, std::size_t> column;
  const auto header = cells(line);
  for (std::size_t i = 0; i < header.size(); ++i) column[header[i]] = i;
  for (const char* key : {"strain", "force", "elastic_energy", "friction_dissipation",
                          "stabilization_energy", "external_work"})
    ASSERT_TRUE(column.count(key)) << key;
  std::vector<std::vector<double>> rows;
  while (std::getline(history, line)) {
    std::vector<double> row;
    for (const auto& c : cells(line)) row.push_back(std::stod(c));
    rows.push_back(row);
  }
  ASSERT_GT(rows.size(), 10u);
  const auto& end = rows.back();
  const auto at = [&](const std::vector<double>& row, const char* key) {
    return row[column.at(key)];
  };
  EXPECT_NEAR(at(end, "strain"), 0.9, 1e-9);
  const double work = at(end, "external_work");
  ASSERT_GT(work, 0.0);
  const double stored =
      at(end, "elastic_energy") + at(end, "friction_dissipation") + at(end, "stabilization_energy");
  EXPECT_NEAR(stored / work, 1.0, 1e-2);
  EXPECT_GT(at(end, "stabilization_energy"), 0.0);
  EXPECT_LT(at(end, "stabilization_energy"), 0.05 * work);
  EXPECT_GT(at(end, "elastic_energy"), 0.3 * work); // the work goes into the fibres
  EXPECT_GT(at(end, "force"), 10.0 * at(rows[rows.size() / 2], "force"));
  std::printf("[ paper's sample ] %zu increments, balance at 90%% %.5f, stabilization / work "
              "%.4f\n",
              rows.size(), stored / work, at(end, "stabilization_energy") / work);
}

} // namespace
} // namespace entangle::validation

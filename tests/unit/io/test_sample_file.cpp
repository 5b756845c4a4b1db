// Samples on disk and in case files: round trips and bad input.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "entangle/core/error.hpp"
#include "entangle/io/case_file.hpp"
#include "entangle/io/sample_file.hpp"

namespace entangle::io {
namespace {

namespace fs = std::filesystem;

CaseSpec parse_text(const std::string& text, const std::string& file = "case.yaml") {
  auto source = std::make_shared<YamlSource>();
  source->file = file;
  source->text = text;
  return parse_case(load_yaml_string(text, file), source);
}

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "no error";
}

const std::string kSampleCase = R"(sample:
  box: [1, 1, 1]
  radius: 0.015
  volume_fraction: 0.02
  bending_angle_deg: [0, 60]
  seed: 4
boundary:
  - {fibre: 3, node: 1, fix: all}
)";

TEST(SampleCase, GeneratesTheSampleAndResolvesToTheSameSample) {
  const CaseSpec spec = parse_text(kSampleCase);
  ASSERT_TRUE(spec.sample.has_value());
  EXPECT_EQ(spec.fibres.size(), spec.sample->sample.fibres.size());
  EXPECT_EQ(spec.sample->parameters.seed, 4u);
  EXPECT_EQ(spec.sample->parameters.bending_angle_deg.max, 60.0);
  // The boundary entry refers to a generated fibre.
  EXPECT_EQ(spec.boundary[0].condition.node, [&] {
    int first = 0;
    for (int i = 0; i < 3; ++i) first += spec.fibres[static_cast<std::size_t>(i)].elements + 1;
    return first + 1;
  }());
  // Its ends are paired across the box (the line goes on): they cannot be held.
  ASSERT_FALSE(spec.sample->sample.pairs.empty());
  const auto end = spec.sample->sample.pairs[0].a;
  std::string held = kSampleCase;
  held.replace(held.find("node: 1"), 7,
               "fibre: " + std::to_string(end.fibre) + ", end: " + (end.end ? "end" : "start"));
  held.replace(held.find("fibre: 3, "), 10, "");
  EXPECT_EQ(error_of([&] { parse_text(held); }),
            "case.yaml:8: boundary[0]: this fibre end is paired across the periodic box (it "
            "follows its partner): it cannot be held too");
  YAML::Emitter emitter;
  emitter << to_yaml(spec);
  const CaseSpec again = parse_text(emitter.c_str());
  ASSERT_EQ(again.fibres.size(), spec.fibres.size());
  for (std::size_t i = 0; i < spec.fibres.size(); ++i) {
    ASSERT_EQ(again.fibres[i].points.size(), spec.fibres[i].points.size());
    EXPECT_EQ(again.fibres[i].points.back(), spec.fibres[i].points.back());
    EXPECT_EQ(again.fibres[i].elements, spec.fibres[i].elements);
  }
}

// compression.lateral: confined by default; free is accepted and written back (it was
// refused before lateral box lengths could be unknowns); anything else is an error.
TEST(SampleCase, CompressionLateralSides) {
  const std::string base = "sample: {box: [0.5, 0.5, 0.5], seed: 3}\n";
  const CaseSpec held = parse_text(base + "compression: {strain: 0.3}\n");
  ASSERT_TRUE(held.compression.has_value());
  EXPECT_EQ(held.compression->lateral, "confined");
  const CaseSpec spec = parse_text(base + "compression: {strain: 0.3, lateral: free}\n");
  ASSERT_TRUE(spec.compression.has_value());
  EXPECT_EQ(spec.compression->lateral, "free");
  YAML::Emitter emitter;
  emitter << to_yaml(spec);
  const std::string resolved = emitter.c_str();
  EXPECT_NE(resolved.find("lateral: free"), std::string::npos) << resolved;
  EXPECT_EQ(parse_text(resolved).compression->lateral, "free");
  EXPECT_NE(error_of([&] {
              parse_text(base + "compression: {strain: 0.3, lateral: loose}\n");
            }).find("compression.lateral"),
            std::string::npos);
}

/// A `loading` key that a compression test defaults to `in_compression` when it does not give
/// it: what a case gives is kept (0 included), the solver's default (0) holds without
/// compression, and the resolved case runs with the same value again.
void expect_compression_default(const std::string& key, int solver::SolverSettings::*member,
                                int in_compression) {
  const std::string base = "sample: {box: [0.5, 0.5, 0.5], seed: 3}\n";
  const std::string compressed = base + "compression: {strain: 0.3}\n";
  const auto given = [&](int value) {
    return compressed + "loading: {" + key + ": " + std::to_string(value) + "}\n";
  };
  EXPECT_GT(in_compression, 0) << key;
  EXPECT_EQ(parse_text(compressed).loading.*member, in_compression) << key;
  EXPECT_EQ(parse_text(given(0)).loading.*member, 0) << key;
  EXPECT_EQ(parse_text(given(7)).loading.*member, 7) << key;
  EXPECT_EQ(solver::SolverSettings{}.*member, 0) << key;
  EXPECT_EQ(parse_text(base).loading.*member, 0) << key;
  YAML::Emitter emitter;
  emitter << to_yaml(parse_text(given(0)));
  EXPECT_EQ(parse_text(emitter.c_str()).loading.*member, 0) << key;
}

// loading.stall_iterations (kCompressionStallIterations) and loading.step_recovery
// (kCompressionStepRecovery): defaults of the compression test only.
TEST(SampleCase, CompressionStopsStalledSolvesAndRecoversTheStepByDefault) {
  expect_compression_default("stall_iterations", &solver::SolverSettings::stall_iterations,
                             kCompressionStallIterations);
  expect_compression_default("step_recovery", &solver::SolverSettings::step_recovery,
                             kCompressionStepRecovery);
}

// loading.line_search (kCompressionLineSearch): on by default in a compression test only; what
// a case gives is kept, and the resolved case runs with it again.
TEST(SampleCase, CompressionSearchesTheLineByDefault) {
  const std::string base = "sample: {box: [0.5, 0.5, 0.5], seed: 3}\n";
  const std::string compressed = base + "compression: {strain: 0.3}\n";
  EXPECT_TRUE(kCompressionLineSearch);
  EXPECT_EQ(parse_text(compressed).loading.line_search, kCompressionLineSearch);
  EXPECT_FALSE(parse_text(compressed + "loading: {line_search: false}\n").loading.line_search);
  EXPECT_FALSE(solver::SolverSettings{}.line_search);
  EXPECT_FALSE(parse_text(base).loading.line_search);
  YAML::Emitter emitter;
  emitter << to_yaml(parse_text(compressed + "loading: {line_search: false}\n"));
  EXPECT_FALSE(parse_text(emitter.c_str()).loading.line_search);
}

// loading.residual_tolerance (kCompressionResidualTolerance): 1e-6 by default in a compression
// test only (1e-8 elsewhere); what a case gives is kept, and the resolved case runs with it
// again.
TEST(SampleCase, CompressionConvergesAtItsOwnResidualToleranceByDefault) {
  const std::string base = "sample: {box: [0.5, 0.5, 0.5], seed: 3}\n";
  const std::string compressed = base + "compression: {strain: 0.3}\n";
  EXPECT_EQ(kCompressionResidualTolerance, 1e-6);
  EXPECT_EQ(parse_text(compressed).loading.residual_tolerance, kCompressionResidualTolerance);
  EXPECT_EQ(
      parse_text(compressed + "loading: {residual_tolerance: 1e-9}\n").loading.residual_tolerance,
      1e-9);
  EXPECT_EQ(solver::SolverSettings{}.residual_tolerance, 1e-8);
  EXPECT_EQ(parse_text(base).loading.residual_tolerance, 1e-8);
  YAML::Emitter emitter;
  emitter << to_yaml(parse_text(compressed + "loading: {residual_tolerance: 1e-9}\n"));
  EXPECT_EQ(parse_text(emitter.c_str()).loading.residual_tolerance, 1e-9);
}

// loading.rebuild_near (kCompressionRebuildNear): 1e-2 by default in a compression test only
// (0 elsewhere); what a case gives is kept, and the resolved case runs with it again.
TEST(SampleCase, CompressionRebuildsSlidElementsInTheSolveByDefault) {
  const std::string base = "sample: {box: [0.5, 0.5, 0.5], seed: 3}\n";
  const std::string compressed = base + "compression: {strain: 0.3}\n";
  EXPECT_EQ(kCompressionRebuildNear, 1e-2);
  EXPECT_EQ(parse_text(compressed).loading.rebuild_near, kCompressionRebuildNear);
  EXPECT_EQ(parse_text(compressed + "loading: {rebuild_near: 0}\n").loading.rebuild_near, 0.0);
  EXPECT_EQ(solver::SolverSettings{}.rebuild_near, 0.0);
  EXPECT_EQ(parse_text(base).loading.rebuild_near, 0.0);
  YAML::Emitter emitter;
  emitter << to_yaml(parse_text(compressed + "loading: {rebuild_near: 0.5}\n"));
  EXPECT_EQ(parse_text(emitter.c_str()).loading.rebuild_near, 0.5);
}

// contact.penalty and contact.regularization (kCompressionPenalty, kCompressionRegularization):
// a compression test's contacts start soft, 0.01 E r_min, with a quadratic branch of 0.04 radii
// (0.8 max_penetration where that is less); elsewhere the penalty stays automatic (0: E r_min)
// and the branch 0.01; what a case gives is kept, and the resolved case holds the numbers.
TEST(SampleCase, CompressionContactsStartSoftByDefault) {
  const std::string base = "material: {young_modulus: 2.0e4}\n"
                           "sample: {box: [0.5, 0.5, 0.5], radius: 0.02, seed: 3}\n";
  const std::string compressed = base + "compression: {strain: 0.3}\n";
  const CaseSpec soft = parse_text(compressed + "contact: {friction: 0.1}\n");
  EXPECT_DOUBLE_EQ(soft.contact.penalty, kCompressionPenalty * 2.0e4 * 0.02);
  EXPECT_EQ(soft.contact.regularization, kCompressionRegularization);
  EXPECT_DOUBLE_EQ(
      parse_text(compressed + "contact: {max_penetration: 0.03}\n").contact.regularization,
      0.8 * 0.03);
  const CaseSpec given = parse_text(compressed + "contact: {penalty: 0, regularization: 0.02}\n");
  EXPECT_EQ(given.contact.penalty, 0.0);
  EXPECT_EQ(given.contact.regularization, 0.02);
  const CaseSpec elsewhere = parse_text(base + "contact: {friction: 0.1}\n");
  EXPECT_EQ(elsewhere.contact.penalty, 0.0);
  EXPECT_EQ(elsewhere.contact.regularization, contact::ContactParameters{}.regularization);
  YAML::Emitter emitter;
  emitter << to_yaml(soft);
  const CaseSpec again = parse_text(emitter.c_str());
  EXPECT_EQ(again.contact.penalty, soft.contact.penalty);
  EXPECT_EQ(again.contact.regularization, soft.contact.regularization);
}

// compression.max_energy_loss: 1e-2 by default, 0 by default without a stabilization (no
// viscous term for shorter steps to give the energy to), what a case gives kept either way.
TEST(SampleCase, EnergyCheckOnByDefaultWhereThereIsAViscousTerm) {
  const std::string base = "sample: {box: [0.5, 0.5, 0.5], seed: 3}\n";
  EXPECT_EQ(parse_text(base + "compression: {strain: 0.3}\n").compression->max_energy_loss, 1e-2);
  EXPECT_EQ(parse_text(base + "compression: {stabilization: 0}\n").compression->max_energy_loss,
            0.0);
  EXPECT_EQ(parse_text(base + "compression: {stabilization: 0, max_energy_loss: 3e-3}\n")
                .compression->max_energy_loss,
            3e-3);
  EXPECT_EQ(parse_text(base + "compression: {max_energy_loss: 0}\n").compression->max_energy_loss,
            0.0);
}

TEST(CaseRamps, ParsedCheckedAndResolved) {
  const std::string text = R"(fibres:
  radius: 0.01
  list:
    - points: [[0, 0, 0], [1, 0, 0]]
      elements: 4
boundary:
  - {end: start, fix: all}
  - {end: end, force: [0, 0, -1], ramp: [0, 0.3]}
)";
  const CaseSpec spec = parse_text(text);
  EXPECT_EQ(spec.boundary[1].condition.ramp_start, 0.0);
  EXPECT_EQ(spec.boundary[1].condition.ramp_end, 0.3);
  YAML::Emitter emitter;
  emitter << to_yaml(spec);
  EXPECT_EQ(parse_text(emitter.c_str()).boundary[1].condition.ramp_end, 0.3);
  std::string bad = text;
  bad.replace(bad.find("ramp: [0, 0.3]"), 14, "ramp: [0.5, 0.2]");
  EXPECT_EQ(error_of([&] { parse_text(bad); }),
            "case.yaml:8: boundary[1].ramp: expected [start, end] with 0 <= start < end <= 1, got "
            "[0.5, 0.2]");
}

TEST(SampleCase, BadSampleBlocks) {
  EXPECT_EQ(error_of([] { parse_text("sample: {seed: 1, volume_fractoin: 0.02}\n"); }),
            "case.yaml:1: sample.volume_fractoin: unknown key 'volume_fractoin' (did you mean "
            "'volume_fraction'?); allowed: box, radius, volume_fraction, segment_length, "
            "torsion_angle_deg, bending_angle_deg, seed, element_length, clearance, "
            "min_curvature_radius, min_fibre_length, max_attempts, near_distance");
  EXPECT_EQ(error_of([] { parse_text("sample:\n  bending_angle_deg: [0, 200]\n"); }),
            "case.yaml:2: sample.bending_angle_deg[1]: must be in [0, 180], got 200");
  EXPECT_EQ(
      error_of([] { parse_text("sample:\n  segment_length: [0.2, 0.1]\n"); }),
      "case.yaml:2: sample.segment_length: expected [min, max] with min <= max, got [0.2, 0.1]");
  EXPECT_EQ(error_of([] { parse_text("sample:\n  volume_fraction: 0\n"); }),
            "case.yaml:2: sample.volume_fraction: must be in (0, 0.3], got 0");
  EXPECT_EQ(error_of([] {
              parse_text("sample:\n  box: [1, 1, 0.01]\n");
            }).rfind("case.yaml:2: sample.box: the box must be wider", 0),
            0u);
  EXPECT_EQ(
      error_of([] {
        parse_text("sample: {seed: 1}\nfibres:\n  list:\n    - points: [[0,0,0],[1,0,0]]\n      "
                   "radius: 0.1\n");
      }),
      "case.yaml:2: fibres: give either fibres (explicit fibres) or sample (a sample), not both");
  const std::string jam =
      error_of([] { parse_text("sample:\n  box: [0.4, 0.4, 0.4]\n  volume_fraction: 0.3\n"); });
  EXPECT_EQ(jam.rfind("case.yaml:1: sample: could not grow the random line", 0), 0u) << jam;
  EXPECT_EQ(error_of([] { parse_text("sample:\n  box: [0.2, 0.2, 0.2]\n"); }),
            "case.yaml:1: sample: segments (up to 0.15) must be shorter than half the box "
            "(sample.segment_length)");
}

class SampleFileTest : public ::testing::Test {
protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("entangle_sample_file_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string write(const std::string& name, const std::string& text) {
    std::ofstream(dir_ / name) << text;
    return (dir_ / name).string();
  }
  fs::path dir_;
};

TEST_F(SampleFileTest, JsonRoundTripKeepsEveryFibreAndPairing) {
  const CaseSpec spec = parse_text(kSampleCase);
  const auto& original = spec.sample->sample;
  const std::string path = write("s.json", sample_to_json(original).dump());
  const sample::Sample read = read_sample_file(path, 3.0);
  ASSERT_EQ(read.fibres.size(), original.fibres.size());
  for (std::size_t i = 0; i < read.fibres.size(); ++i) {
    ASSERT_EQ(read.fibres[i].points, original.fibres[i].points); // bit for bit
    EXPECT_EQ(read.fibres[i].elements, original.fibres[i].elements);
    EXPECT_EQ(read.fibres[i].radius, original.fibres[i].radius);
  }
  ASSERT_EQ(read.pairs.size(), original.pairs.size());
  for (std::size_t i = 0; i < read.pairs.size(); ++i) {
    EXPECT_EQ(read.pairs[i].axis, original.pairs[i].axis);
    EXPECT_EQ(read.pairs[i].a.fibre, original.pairs[i].a.fibre);
    EXPECT_EQ(read.pairs[i].b.end, original.pairs[i].b.end);
  }
  // The same statistics (line coordinates recorded in the file).
  const auto a = sample::compute_stats(original, 0.015);
  const auto b = sample::compute_stats(read, 0.015);
  EXPECT_EQ(a.min_surface_distance, b.min_surface_distance);
  EXPECT_EQ(a.near_pairs, b.near_pairs);
  // And a case can use the file.
  const std::string case_file = write("case.yaml", "sample: {file: s.json}\n");
  const CaseSpec from_file = load_case(case_file, {});
  EXPECT_EQ(from_file.fibres.size(), original.fibres.size());
}

TEST_F(SampleFileTest, BadSampleFilesNameTheEntry) {
  const std::string box = R"("box": [1, 1, 1], )";
  auto err = [&](const std::string& body) {
    const std::string path = write("bad.json", "{" + body + "}");
    return error_of([&] { read_sample_file(path, 3.0); }).substr(path.size() + 2);
  };
  EXPECT_EQ(err(box + R"("fibres": [{"radius": 0.01, "points": [[0,0,0], [0.5, 2, 0]]}])"),
            "fibres[0].points[1]: y = 2 is outside the box [0, 1]");
  EXPECT_EQ(err(box + R"("fibres": [{"points": [[0,0,0], [0.5, 0.5, 0]]}])"),
            "fibres[0].radius: must be > 0 (give it here or as the top-level radius)");
  const std::string two =
      R"("radius": 0.01, "fibres": [{"points": [[0,0,0], [0.5, 0.5, 0]]}, {"points": [[0,0.5,0], [0.5, 0.5, 0]]}], )";
  EXPECT_EQ(
      err(box + two +
          R"("pairs": [{"axis": "x", "a": {"fibre": 0, "end": "end"}, "b": {"fibre": 1, "end": "start"}}])"),
      "pairs[0]: end a must lie on the face x = 1 and end b on x = 0");
  EXPECT_EQ(
      err(box + two +
          R"("pairs": [{"axis": "x", "a": {"fibre": 0, "end": "end"}, "b": {"fibre": 1, "end": "end"}}])"),
      "pairs[0]: a pair joins the end of one fibre to the start of another (the line goes on "
      "through the face); here both are ends");

  EXPECT_EQ(
      err(box +
          R"("radius": 0.01, "fibres": [{"points": [[0,0,0], [0.5, 0.5, 0]]}], "pairs": [{"axis": "x", "a": {"fibre": 2, "end": "end"}, "b": {"fibre": 0, "end": "start"}}])"),
      "pairs[0].a.fibre: fibre 2 does not exist (0..0)");
  EXPECT_EQ(err(box + R"("fibers": [])"),
            "fibers: unknown key (allowed: box, fibres, pairs, radius, seed, parameters, format, "
            "format_version, generator)");
  const std::string path = write("broken.json", "{\"box\": [1, 1,");
  EXPECT_NE(error_of([&] { read_sample_file(path, 3.0); }).find("not valid JSON"),
            std::string::npos);
}

} // namespace
} // namespace entangle::io

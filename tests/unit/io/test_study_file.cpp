/// @file
/// Tests of the study reader (entangle::io::parse_study / load_study): the embedded default
/// (the seed's nine samples), the samples of a study file (names, the crimp, seed, sweep and
/// `set` overrides on each case), every kind of malformed study with its one-line message, and
/// the round trip through to_yaml (study.resolved.yaml gives the same samples).

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "entangle/core/error.hpp"
#include "entangle/io/case_file.hpp"
#include "entangle/io/checked_yaml.hpp"
#include "entangle/io/study_file.hpp"

namespace entangle::io {
namespace {

/// Parses an in-memory study named "study.yaml".
StudySpec parse(const std::string& text, const std::vector<std::string>& overrides = {}) {
  auto source = std::make_shared<YamlSource>();
  source->file = "study.yaml";
  source->text = text;
  return parse_study(load_yaml_string(text, source->file), source, overrides);
}

std::string input_error_of(const std::function<void()>& action) {
  try {
    action();
  } catch (const InputError& e) {
    return e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "threw something else: " << e.what();
    return {};
  }
  ADD_FAILURE() << "no InputError";
  return {};
}

std::string case_text(const CaseSpec& spec) {
  YAML::Emitter emitter;
  emitter << to_yaml(spec);
  return emitter.c_str();
}

// A small study: lines 1 name, 2 base, 3 material, 4 sample, 5 contact, 6 compression,
// 7 set, 8 crimps, 9 seeds, 10 sweep.
const std::string kSmall = R"(name: small
base:
  material: {young_modulus: 1.0e4, poisson_ratio: 0.3}
  sample: {box: [0.5, 0.5, 0.5], radius: 0.015, volume_fraction: 0.02}
  contact: {friction: 0.2}
  compression: {axis: z, strain: 0.05, increments: 5}
set: {compression.stabilization: 0.5, loading.min_step: 1.0e-3}
crimps_deg: [60, 90]
seeds: [3, 4]
sweep: {key: contact.friction, values: [0.1, 0.3]}
)";

TEST(StudyFile, DefaultIsTheSeedsNineSamples) {
  const StudySpec study = load_study("", {});
  EXPECT_EQ(study.name, "seed section 6");
  EXPECT_TRUE(study.file.empty());
  EXPECT_FALSE(study.sweep);
  ASSERT_EQ(study.samples.size(), 9u);
  const std::vector<std::string> names{"crimp60_seed1",  "crimp60_seed2",  "crimp60_seed3",
                                       "crimp90_seed1",  "crimp90_seed2",  "crimp90_seed3",
                                       "crimp120_seed1", "crimp120_seed2", "crimp120_seed3"};
  for (std::size_t i = 0; i < 9; ++i) {
    const StudySample& s = study.samples[i];
    EXPECT_EQ(s.name, names[i]);
    EXPECT_EQ(s.crimp_deg, 60.0 + 30.0 * static_cast<double>(i / 3));
    EXPECT_EQ(s.seed, static_cast<long long>(i % 3 + 1));
    const CaseSpec& c = s.spec;
    ASSERT_TRUE(c.sample);
    EXPECT_EQ(c.sample->parameters.bending_angle_deg.min, 0.0);
    EXPECT_EQ(c.sample->parameters.bending_angle_deg.max, s.crimp_deg);
    EXPECT_EQ(c.sample->parameters.seed, static_cast<std::uint64_t>(s.seed));
    EXPECT_EQ(c.sample->parameters.box, Vec3(1, 1, 1));
    EXPECT_EQ(c.sample->parameters.radius, 0.015);
    EXPECT_EQ(c.sample->parameters.volume_fraction, 0.02);
    EXPECT_GE(c.sample->sample.fibres.size(), 30u);
    EXPECT_LE(c.sample->sample.fibres.size(), 80u);
    EXPECT_EQ(c.contact.friction, 0.2);
    EXPECT_EQ(c.contact.penalty, 1.5);
    EXPECT_EQ(c.contact.regularization, 0.04);
    EXPECT_EQ(c.contact.detection.point_spacing, 0.5);
    ASSERT_TRUE(c.compression);
    EXPECT_EQ(c.compression->axis, 2);
    EXPECT_EQ(c.compression->strain, 0.9);
    EXPECT_EQ(c.compression->stabilization, 0.05);
    EXPECT_EQ(c.loading.increments, 200);
    EXPECT_EQ(c.output.directory, ".");
  }
  // --print-default prints a study file that reads back to the same study.
  EXPECT_EQ(case_text(parse(default_study_text()).samples[4].spec),
            case_text(study.samples[4].spec));
}

// examples/compression.yaml says it is the default study's sample crimp90_seed1 (the run
// figures it quotes are that sample's): the same case but for where and how often it writes.
TEST(StudyFile, TheCompressionExampleIsTheDefaultStudysCrimp90Seed1) {
  const StudySpec study = parse(default_study_text());
  ASSERT_EQ(study.samples[3].name, "crimp90_seed1");
  const CaseSpec& sample = study.samples[3].spec;
  CaseSpec example = load_case(std::string(ENTANGLE_SOURCE_DIR) + "/examples/compression.yaml", {});
  example.file = sample.file;
  example.output = sample.output;
  example.checkpoint = sample.checkpoint;
  EXPECT_EQ(case_text(example), case_text(sample));
}

TEST(StudyFile, SamplesOfAStudyFile) {
  const StudySpec study = parse(kSmall, {"loading.max_iterations=30"});
  ASSERT_TRUE(study.sweep);
  EXPECT_EQ(study.sweep->key, "contact.friction");
  ASSERT_EQ(study.samples.size(), 8u);
  EXPECT_EQ(study.samples[0].name, "friction0.1_crimp60_seed3");
  EXPECT_EQ(study.samples[1].name, "friction0.1_crimp60_seed4");
  EXPECT_EQ(study.samples[2].name, "friction0.1_crimp90_seed3");
  EXPECT_EQ(study.samples[7].name, "friction0.3_crimp90_seed4");
  for (const StudySample& s : study.samples) {
    const CaseSpec& c = s.spec;
    EXPECT_EQ(c.contact.friction, s.sweep_index == 0 ? 0.1 : 0.3) << s.name;
    EXPECT_EQ(c.sample->parameters.bending_angle_deg.max, s.crimp_deg);
    EXPECT_EQ(c.sample->parameters.seed, static_cast<std::uint64_t>(s.seed));
    EXPECT_EQ(c.compression->stabilization, 0.5) << "the study's set";
    EXPECT_EQ(c.loading.min_step, 1e-3) << "the study's set";
    EXPECT_EQ(c.loading.max_iterations, 30) << "the command line's --set";
    EXPECT_EQ(c.compression->strain, 0.05);
  }
  // Two seeds give two samples; the same seed and crimp in two sweep values the same sample.
  EXPECT_NE(study.samples[0].spec.sample->sample.fibres[0].points,
            study.samples[1].spec.sample->sample.fibres[0].points);
  EXPECT_EQ(study.samples[0].spec.sample->sample.fibres[0].points,
            study.samples[4].spec.sample->sample.fibres[0].points);
}

TEST(StudyFile, ResolvedStudyGivesTheSameSamples) {
  const StudySpec study = parse(kSmall, {"loading.max_iterations=30"});
  YAML::Emitter emitter;
  emitter << to_yaml(study);
  const StudySpec again = parse(emitter.c_str());
  ASSERT_EQ(again.samples.size(), study.samples.size());
  for (std::size_t i = 0; i < study.samples.size(); ++i) {
    EXPECT_EQ(again.samples[i].name, study.samples[i].name);
    EXPECT_EQ(case_text(again.samples[i].spec), case_text(study.samples[i].spec));
  }
}

TEST(StudyFile, DefaultsComeFromTheDefaultStudy) {
  const StudySpec study = parse("seeds: [7]\n");
  EXPECT_EQ(study.name, "study");
  ASSERT_EQ(study.samples.size(), 3u);
  EXPECT_EQ(study.samples[2].name, "crimp120_seed7");
  EXPECT_EQ(study.samples[2].spec.compression->strain, 0.9);
}

TEST(StudyFile, BaseCaseFromAFile) {
  const auto dir = std::filesystem::temp_directory_path() /
                   ("entangle_study_file_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  {
    std::ofstream f(dir / "base.yaml");
    f << "material: {young_modulus: 1.0e4, poisson_ratio: 0.3}\n"
         "sample: {box: [0.5, 0.5, 0.5], radius: 0.015, volume_fraction: 0.02}\n"
         "compression: {strain: 0.05, increments: 5}\n"
         "contact: {friction: -1}\n";
    std::ofstream s(dir / "study.yaml");
    s << "base_case: base.yaml\ncrimps_deg: [45]\nseeds: [2]\nset: {contact.friction: 0.25}\n";
    std::ofstream t(dir / "bad.yaml");
    t << "base_case: base.yaml\ncrimps_deg: [45]\nseeds: [2]\n";
  }
  const StudySpec study = load_study((dir / "study.yaml").string(), {});
  ASSERT_EQ(study.samples.size(), 1u);
  EXPECT_EQ(study.samples[0].name, "crimp45_seed2");
  EXPECT_EQ(study.samples[0].spec.contact.friction, 0.25);
  // An error in the base file names the sample, the base file and its line.
  const std::string e = input_error_of([&] { load_study((dir / "bad.yaml").string(), {}); });
  EXPECT_NE(e.find("bad.yaml: sample crimp45_seed2: "), std::string::npos) << e;
  EXPECT_NE(e.find("base.yaml:4: contact.friction: must be >= 0"), std::string::npos) << e;
  std::filesystem::remove_all(dir);
}

TEST(StudyFile, MalformedStudies) {
  const auto error = [](const std::string& text, const std::vector<std::string>& o = {}) {
    return input_error_of([&] { parse(text, o); });
  };
  EXPECT_EQ(error("seed: [1]\n"),
            "study.yaml:1: seed: unknown key 'seed' (did you mean 'seeds'?); allowed: name, base, "
            "base_case, set, crimps_deg, seeds, sweep");
  EXPECT_EQ(error("seeds: [1, 2, 1]\n"), "study.yaml:1: seeds[2]: seed 1 is listed twice");
  EXPECT_EQ(error("seeds: []\n"), "study.yaml:1: seeds: expected a non-empty list");
  EXPECT_EQ(error("seeds: [1.5]\n").substr(0, 24), "study.yaml:1: seeds[0]: ");
  EXPECT_EQ(error("crimps_deg: [60,\n  200]\n"),
            "study.yaml:2: crimps_deg[1]: must be in [0, 180], got 200");
  EXPECT_EQ(error("seeds: [1]\nsweep: {key: sample.seed, values: [1, 2]}\n").substr(0, 29),
            "study.yaml:2: sweep.key: 'sam");
  EXPECT_EQ(error("sweep: {key: contact.friction, values: [0.1, 0.1]}\n").substr(0, 35),
            "study.yaml:1: sweep.values[1]: valu");
  EXPECT_EQ(error("sweep: {key: contact.friction, valus: [0.1]}\n").substr(0, 46),
            "study.yaml:1: sweep.valus: unknown key 'valus'");
  EXPECT_EQ(error("base: {material: {young_modulus: 1}}\nbase_case: x.yaml\n").substr(0, 25),
            "study.yaml:2: base_case: ");
  EXPECT_NE(error("base_case: no_such_file.yaml\n").find("no_such_file.yaml: cannot open file"),
            std::string::npos);
  EXPECT_NE(error("base: {material: {young_modulus: 1}, compression: {}}\n")
                .find("needs a generated sample"),
            std::string::npos);
  // A sample whose case is bad: the sample's name, the swept value and the key.
  const std::string e = error("crimps_deg: [60]\nseeds: [1]\n"
                              "sweep: {key: contact.friction, values: [0.2, -1]}\n");
  EXPECT_EQ(e, "study.yaml: sample friction-1_crimp60_seed1 (contact.friction=-1): --set: "
               "contact.friction: must be >= 0, got -1");
  // An unknown case key in the base: the base's line and key.
  const std::string k = error("crimps_deg: [60]\nseeds: [1]\nbase:\n"
                              "  sample: {box: [0.5, 0.5, 0.5]}\n  compression: {}\n"
                              "  contakt: {}\n");
  EXPECT_NE(k.find("study.yaml:6: contakt: unknown key 'contakt' (did you mean 'contact'?)"),
            std::string::npos)
      << k;
  EXPECT_EQ(error("set: [compression.strain=0.5]\n"),
            "study.yaml:1: set: expected a map of case key paths to values");
  EXPECT_EQ(error("set: {[a]: 1}\n"),
            "study.yaml:1: set: expected case key paths as keys (`compression.strain: 0.5`)");
  EXPECT_NE(error("seeds: [1]\n", {"contact.frixion=0.3"}).find("unknown key 'frixion'"),
            std::string::npos);
}

} // namespace
} // namespace entangle::io

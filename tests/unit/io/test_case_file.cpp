/// @file
/// Tests of the case reader (entangle::io::parse_case / load_case): resolved values and
/// defaults of a valid case, boundary resolution, every kind of malformed case with its exact
/// one-line message `case.yaml:LINE: key.path: message`, and the round trip through to_yaml
/// (case.resolved.yaml is itself a valid case that reads back the same).

#include <gtest/gtest.h>
#include <unistd.h>

#include <array>
#include <cstddef>
#include <filesystem>
#include <fstream>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "entangle/core/error.hpp"
#include "entangle/io/case_file.hpp"
#include "entangle/io/checked_yaml.hpp"

namespace entangle::io {
namespace {

constexpr const char* kFile = "case.yaml";

/// Parses an in-memory case named "case.yaml", with `--set` overrides applied first.
CaseSpec parse(const std::string& text, const std::vector<std::string>& overrides = {}) {
  auto source = std::make_shared<YamlSource>();
  source->file = kFile;
  source->text = text;
  YAML::Node root = load_yaml_string(text, source->file);
  for (const std::string& assignment : overrides) apply_override(root, assignment, *source);
  return parse_case(root, source);
}

/// The message of the InputError that `action` throws; fails the test if it throws nothing
/// (or throws something else).
std::string input_error_of(const std::function<void()>& action) {
  try {
    action();
  } catch (const InputError& error) {
    return error.what();
  } catch (const std::exception& error) {
    ADD_FAILURE() << "expected an InputError, got another exception: " << error.what();
    return "";
  }
  ADD_FAILURE() << "expected an InputError, nothing was thrown";
  return "";
}

std::string error_of(const std::string& text) {
  return input_error_of([&] { parse(text); });
}

using Prescribed = std::array<bool, kDofsPerNode>;

Prescribed components(std::initializer_list<int> held) {
  Prescribed p{};
  for (int k : held) p[static_cast<std::size_t>(k)] = true;
  return p;
}

// Two fibres; fibre 0 has the default mesh (length 1, radius 0.01: round(1 / 0.03) = 33
// elements, nodes 0..33), fibre 1 has 5 elements (global nodes 34..39).
const std::string kValidCase = R"(fibres:
  radius: 0.01
  list:
    - points: [[0, 0, 0], [1, 0, 0]]
    - points: [[0, 1, 0], [0.5, 1, 0], [1, 1, 0]]
      elements: 5
boundary:
  - {fibre: 0, end: start, fix: all}
  - {fibre: 1, end: end, fix: [y, z]}
  - {fibre: 1, node: 2, displacement: [0, 0, 0.2]}
  - {fibre: 0, end: end, rotation: [0, 0, 0.3]}
  - {fibre: 1, end: start, fix: [x], displacement: [0.1, 0, 0]}
  - {fibre: 0, node: 10, force: [0, -1, 0]}
)";

// A valid one-fibre case that the error tests below break one key at a time.
// Line 1: material, 2: fibres, 3: radius, 4: list, 5: first fibre, 6: its elements,
// 7: boundary, 8: first entry, 9: second entry, 10: loading.
const std::string kSmallCase = R"(material: {young_modulus: 1.0e4, poisson_ratio: 0.3}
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

// ---- A valid case -------------------------------------------------------------------------

TEST(CaseFile, SmallCaseIsValid) {
  const CaseSpec spec = parse(kSmallCase);
  EXPECT_EQ(spec.file, "case.yaml");
  ASSERT_EQ(spec.fibres.size(), 1u);
  EXPECT_EQ(spec.fibres[0].elements, 4);
  EXPECT_EQ(spec.boundary.size(), 2u);
  EXPECT_EQ(spec.loading.increments, 2);
}

TEST(CaseFile, ValidCaseResolvesDefaults) {
  const CaseSpec spec = parse(kValidCase);
  // material: absent, so the defaults.
  EXPECT_DOUBLE_EQ(spec.material.young_modulus, 1.0e4);
  EXPECT_DOUBLE_EQ(spec.material.poisson_ratio, 0.3);
  // fibres
  EXPECT_DOUBLE_EQ(spec.default_radius, 0.01);
  ASSERT_EQ(spec.fibres.size(), 2u);
  ASSERT_EQ(spec.fibres[0].points.size(), 2u);
  EXPECT_DOUBLE_EQ(spec.fibres[0].points[1].x(), 1.0);
  EXPECT_DOUBLE_EQ(spec.fibres[0].radius, 0.01);
  EXPECT_EQ(spec.fibres[0].elements, 33) << "default: elements about 3 radii long";
  ASSERT_EQ(spec.fibres[1].points.size(), 3u);
  EXPECT_DOUBLE_EQ(spec.fibres[1].points[1].x(), 0.5);
  EXPECT_DOUBLE_EQ(spec.fibres[1].points[1].y(), 1.0);
  EXPECT_EQ(spec.fibres[1].elements, 5);
  EXPECT_DOUBLE_EQ(spec.fibres[1].radius, 0.01);
  // loading: absent, so the solver's defaults.
  const solver::SolverSettings defaults;
  EXPECT_EQ(spec.loading.increments, defaults.increments);
  EXPECT_EQ(spec.loading.min_step, defaults.min_step);
  EXPECT_EQ(spec.loading.max_iterations, defaults.max_iterations);
  EXPECT_EQ(spec.loading.stall_iterations, defaults.stall_iterations);
  EXPECT_EQ(spec.loading.residual_tolerance, defaults.residual_tolerance);
  EXPECT_EQ(spec.loading.energy_tolerance, defaults.energy_tolerance);
  EXPECT_EQ(spec.loading.line_search, defaults.line_search);
  EXPECT_EQ(spec.loading.easy_iterations, defaults.easy_iterations);
  EXPECT_EQ(spec.loading.steady_iterations, defaults.steady_iterations);
  EXPECT_EQ(spec.loading.steady_rule, defaults.steady_rule);
  EXPECT_EQ(spec.loading.growth, defaults.growth);
  // output: absent.
  EXPECT_EQ(spec.output.directory, "out");
  EXPECT_EQ(spec.output.every, 1);
  // checkpoint: absent.
  EXPECT_EQ(spec.checkpoint.every, 50);
  EXPECT_EQ(spec.checkpoint.keep, 2);
}

TEST(CaseFile, PerFibreRadiusOverridesTheDefault) {
  const CaseSpec spec = parse(R"(fibres:
  list:
    - points: [[0, 0, 0], [0, 0, 2]]
      radius: 0.1
)");
  ASSERT_EQ(spec.fibres.size(), 1u);
  EXPECT_DOUBLE_EQ(spec.default_radius, 0.0);
  EXPECT_DOUBLE_EQ(spec.fibres[0].radius, 0.1);
  EXPECT_EQ(spec.fibres[0].elements, 7); // round(2 / 0.3)
  EXPECT_TRUE(spec.boundary.empty());
}

TEST(CaseFile, ExplicitMaterialLoadingAndOutput) {
  const CaseSpec spec = parse(R"(material: {young_modulus: 2.5e5, poisson_ratio: 0}
fibres: {radius: 0.1, list: [{points: [[0, 0, 0], [1, 0, 0]], elements: 3}]}
loading:
  increments: 7
  min_step: 1e-3
  max_iterations: 12
  stall_iterations: 5
  residual_tolerance: 1e-10
  energy_tolerance: 0
  line_search: true
  easy_iterations: 3
  steady_iterations: 11
  steady_rule: mean
  step_recovery: 3
  growth: 2
output: {directory: results/here, every: 5}
checkpoint: {every: 7, keep: 3}
)");
  EXPECT_DOUBLE_EQ(spec.material.young_modulus, 2.5e5);
  EXPECT_DOUBLE_EQ(spec.material.poisson_ratio, 0.0);
  EXPECT_EQ(spec.loading.increments, 7);
  EXPECT_DOUBLE_EQ(spec.loading.min_step, 1e-3);
  EXPECT_EQ(spec.loading.max_iterations, 12);
  EXPECT_EQ(spec.loading.stall_iterations, 5);
  EXPECT_DOUBLE_EQ(spec.loading.residual_tolerance, 1e-10);
  EXPECT_DOUBLE_EQ(spec.loading.energy_tolerance, 0.0);
  EXPECT_TRUE(spec.loading.line_search);
  EXPECT_EQ(spec.loading.easy_iterations, 3);
  EXPECT_EQ(spec.loading.steady_iterations, 11);
  EXPECT_EQ(spec.loading.steady_rule, solver::SolverSettings::SteadyRule::mean);
  EXPECT_EQ(spec.loading.step_recovery, 3);
  EXPECT_DOUBLE_EQ(spec.loading.growth, 2.0);
  EXPECT_EQ(spec.output.directory, "results/here");
  EXPECT_EQ(spec.output.every, 5);
  EXPECT_EQ(spec.checkpoint.every, 7);
  EXPECT_EQ(spec.checkpoint.keep, 3);
}

TEST(CaseFile, BoundaryEntriesResolveToGlobalNodes) {
  const CaseSpec spec = parse(kValidCase);
  ASSERT_EQ(spec.boundary.size(), 6u);
  const auto& b = spec.boundary;
  // fibre 0: nodes 0..33; fibre 1: nodes 34..39.
  EXPECT_EQ(b[0].fibre, 0);
  EXPECT_EQ(b[0].end, "start");
  EXPECT_EQ(b[0].node_in_fibre, 0);
  EXPECT_EQ(b[0].condition.node, 0);

  EXPECT_EQ(b[1].fibre, 1);
  EXPECT_EQ(b[1].end, "end");
  EXPECT_EQ(b[1].node_in_fibre, 5);
  EXPECT_EQ(b[1].condition.node, 39) << "`end: end` on the second fibre is its last node";

  EXPECT_EQ(b[2].end, "");
  EXPECT_EQ(b[2].node_in_fibre, 2);
  EXPECT_EQ(b[2].condition.node, 36);

  EXPECT_EQ(b[3].node_in_fibre, 33);
  EXPECT_EQ(b[3].condition.node, 33);

  EXPECT_EQ(b[4].condition.node, 34);
  EXPECT_EQ(b[5].condition.node, 10);

  const std::vector<model::NodeCondition> conditions = node_conditions(spec);
  ASSERT_EQ(conditions.size(), 6u);
  for (std::size_t i = 0; i < conditions.size(); ++i)
    EXPECT_EQ(conditions[i].node, b[i].condition.node);
}

TEST(CaseFile, PrescribedComponents) {
  const CaseSpec spec = parse(kValidCase);
  ASSERT_EQ(spec.boundary.size(), 6u);
  const auto& b = spec.boundary;

  // fix: all
  EXPECT_EQ(b[0].fix, (std::vector<std::string>{"all"}));
  EXPECT_EQ(b[0].condition.prescribed, components({0, 1, 2, 3, 4, 5, 6, 7, 8}));
  EXPECT_FALSE(b[0].has_displacement || b[0].has_rotation || b[0].has_force);

  // fix: [y, z]
  EXPECT_EQ(b[1].fix, (std::vector<std::string>{"y", "z"}));
  EXPECT_EQ(b[1].condition.prescribed, components({1, 2}));

  // a displacement without fix prescribes the three position components.
  EXPECT_TRUE(b[2].fix.empty());
  EXPECT_TRUE(b[2].has_displacement);
  EXPECT_EQ(b[2].condition.prescribed, components({0, 1, 2}));
  EXPECT_DOUBLE_EQ(b[2].condition.displacement.z(), 0.2);

  // a rotation without fix prescribes the six director components.
  EXPECT_TRUE(b[3].fix.empty());
  EXPECT_TRUE(b[3].has_rotation);
  EXPECT_EQ(b[3].condition.prescribed, components({3, 4, 5, 6, 7, 8}));
  EXPECT_DOUBLE_EQ(b[3].condition.rotation.z(), 0.3);

  // fix: [x] with displacement [0.1, 0, 0]: only x.
  EXPECT_EQ(b[4].fix, (std::vector<std::string>{"x"}));
  EXPECT_TRUE(b[4].has_displacement);
  EXPECT_EQ(b[4].condition.prescribed, components({0}));
  EXPECT_DOUBLE_EQ(b[4].condition.displacement.x(), 0.1);

  // a force alone holds nothing.
  EXPECT_TRUE(b[5].has_force);
  EXPECT_EQ(b[5].condition.prescribed, components({}));
  EXPECT_DOUBLE_EQ(b[5].condition.force.y(), -1.0);
}

TEST(CaseFile, FixTokensPositionAndSection) {
  const CaseSpec spec =
      parse(R"(fibres: {radius: 0.1, list: [{points: [[0, 0, 0], [1, 0, 0]], elements: 2}]}
boundary:
  - {end: start, fix: position}
  - {end: end, fix: section}
  - {node: 1, fix: [g1x, g2z]}
)");
  ASSERT_EQ(spec.boundary.size(), 3u);
  EXPECT_EQ(spec.boundary[0].fibre, 0) << "fibre may be left out when there is one";
  EXPECT_EQ(spec.boundary[0].condition.prescribed, components({0, 1, 2}));
  EXPECT_EQ(spec.boundary[1].condition.prescribed, components({3, 4, 5, 6, 7, 8}));
  EXPECT_EQ(spec.boundary[2].condition.prescribed, components({3, 8}));
}

TEST(CaseFile, OverridesApply) {
  const CaseSpec spec = parse(kSmallCase, {"loading.increments=9", "fibres.list.0.elements=6"});
  EXPECT_EQ(spec.loading.increments, 9);
  EXPECT_EQ(spec.fibres[0].elements, 6);
  EXPECT_EQ(spec.boundary[1].condition.node, 6);
}

TEST(CaseFile, ContactElementsAtThePredictedStateIsAnOption) {
  EXPECT_FALSE(parse(kSmallCase).contact.predict_elements);
  const CaseSpec spec = parse(kSmallCase, {"contact.predict_elements=true"});
  EXPECT_TRUE(spec.contact.enabled);
  EXPECT_TRUE(spec.contact.predict_elements);
  // The resolved case records it, and reads back the same.
  const YAML::Node resolved = to_yaml(spec);
  ASSERT_TRUE(resolved["contact"]["predict_elements"]);
  EXPECT_TRUE(resolved["contact"]["predict_elements"].as<bool>());
  EXPECT_EQ(error_of(kSmallCase + "contact: {predict_elements: sometimes}\n"),
            "case.yaml:11: contact.predict_elements: expected true or false, got 'sometimes'");
}

TEST(CaseFile, PenaltyCeilingDefaultsToAHundredTimesTheStart) {
  EXPECT_EQ(parse(kSmallCase).contact.max_penalty_raise, 100.0);
  const CaseSpec spec = parse(kSmallCase, {"contact.max_penalty_raise=1e4"});
  EXPECT_EQ(spec.contact.max_penalty_raise, 1e4);
  const YAML::Node resolved = to_yaml(spec);
  ASSERT_TRUE(resolved["contact"]["max_penalty_raise"]);
  EXPECT_EQ(resolved["contact"]["max_penalty_raise"].as<double>(), 1e4);
  EXPECT_EQ(error_of(kSmallCase + "contact: {max_penalty_raise: 0.5}\n"),
            "case.yaml:11: contact.max_penalty_raise: must be in [1, 1e+12], got 0.5");
}

TEST(CaseFile, ZonesAtTheCeilingKeepTheirElementsBelowASlideOfATwentiethOfARadius) {
  EXPECT_EQ(parse(kSmallCase).contact.ceiling_keep_slide, 0.05);
  const CaseSpec spec = parse(kSmallCase, {"contact.ceiling_keep_slide=0"});
  EXPECT_EQ(spec.contact.ceiling_keep_slide, 0.0);
  const YAML::Node resolved = to_yaml(spec);
  ASSERT_TRUE(resolved["contact"]["ceiling_keep_slide"]);
  EXPECT_EQ(resolved["contact"]["ceiling_keep_slide"].as<double>(), 0.0);
  EXPECT_EQ(error_of(kSmallCase + "contact: {ceiling_keep_slide: -0.1}\n"),
            "case.yaml:11: contact.ceiling_keep_slide: must be in [0, 10], got -0.1");
}

TEST(CaseFile, FollowedNormalsAreAnOption) {
  EXPECT_FALSE(parse(kSmallCase).contact.detection.follow_normal);
  const CaseSpec spec = parse(kSmallCase, {"contact.follow_normal=true"});
  EXPECT_TRUE(spec.contact.detection.follow_normal);
  const YAML::Node resolved = to_yaml(spec);
  ASSERT_TRUE(resolved["contact"]["follow_normal"]);
  EXPECT_TRUE(resolved["contact"]["follow_normal"].as<bool>());
  EXPECT_EQ(error_of(kSmallCase + "contact: {follow_normal: 1.5}\n"),
            "case.yaml:11: contact.follow_normal: expected true or false, got '1.5'");
}

// ---- Errors: one line `case.yaml:LINE: key.path: message` ---------------------------------

TEST(CaseFileErrors, MissingFibres) {
  EXPECT_EQ(error_of("material: {young_modulus: 1.0e4}\nloading: {increments: 2}\n"),
            "case.yaml:1: missing required key 'fibres'");
}

TEST(CaseFileErrors, MissingFibresList) {
  EXPECT_EQ(error_of("material: {young_modulus: 1.0e4}\nfibres:\n  radius: 0.01\n"),
            "case.yaml:2: fibres: missing required key 'list'");
  EXPECT_EQ(error_of("fibres:\n"), "case.yaml:1: fibres: missing required key 'list'");
}

TEST(CaseFileErrors, EmptyFibreList) {
  EXPECT_EQ(error_of("fibres:\n  radius: 0.01\n  list: []\n"),
            "case.yaml:3: fibres.list: expected a non-empty list of fibres");
}

TEST(CaseFileErrors, WrongType) {
  EXPECT_EQ(error_of("material:\n  young_modulus: stiff\nfibres: {radius: 0.1, list: [{points: "
                     "[[0,0,0],[1,0,0]]}]}\n"),
            "case.yaml:2: material.young_modulus: expected a number, got 'stiff'");
  EXPECT_EQ(error_of("material:\n  young_modulus: [1, 2]\n"),
            "case.yaml:2: material.young_modulus: expected a number, got a list");
  EXPECT_EQ(error_of("fibres: {radius: 0.1, list: [{points: [[0,0,0],[1,0,0]], elements: 2.5}]}\n"),
            "case.yaml:1: fibres.list[0].elements: expected an integer, got '2.5'");
  EXPECT_EQ(error_of("fibres: {radius: 0.1, list: [{points: [[0,0,0],[1,0]]}]}\n"),
            "case.yaml:1: fibres.list[0].points[1]: expected a list of 3 numbers");
  EXPECT_EQ(error_of("fibres: {radius: 0.1, list: [{points: [[0,0,0],[1,0,0]]}]}\nloading: "
                     "{line_search: maybe}\n"),
            "case.yaml:2: loading.line_search: expected true or false, got 'maybe'");
  EXPECT_EQ(
      error_of(
          "fibres: {radius: 0.1, list: [{points: [[0,0,0],[1,0,0]]}]}\nboundary: {fibre: 0}\n"),
      "case.yaml:2: boundary: expected a list of boundary entries");
}

TEST(CaseFileErrors, UnknownKeyWithHint) {
  std::string text = kSmallCase;
  text.replace(text.find("young_modulus"), 13, "youngs_modulus");
  EXPECT_EQ(error_of(text),
            "case.yaml:1: material.youngs_modulus: unknown key 'youngs_modulus' (did you mean "
            "'young_modulus'?); allowed: young_modulus, poisson_ratio");
}

TEST(CaseFileErrors, UnknownKeyAtEachLevel) {
  EXPECT_EQ(error_of(kSmallCase + "solver: {increments: 2}\n"),
            "case.yaml:11: solver: unknown key 'solver'; allowed: material, fibres, sample, "
            "boundary, contact, "
            "compression, loading, output, checkpoint");
  std::string text = kSmallCase;
  text.replace(text.find("      elements: 4"), 17, "      element: 4");
  EXPECT_EQ(
      error_of(text),
      "case.yaml:6: fibres.list[0].element: unknown key 'element' (did you mean 'elements'?); "
      "allowed: points, elements, radius");
  text = kSmallCase;
  text.replace(text.find("force:"), 6, "load:");
  EXPECT_EQ(error_of(text),
            "case.yaml:9: boundary[1].load: unknown key 'load'; allowed: fibre, end, node, fix, "
            "displacement, rotation, force, ramp");
}

TEST(CaseFileErrors, DuplicateKey) {
  EXPECT_EQ(error_of(kSmallCase + "loading: {increments: 3}\n"),
            "case.yaml:11: loading: duplicate key 'loading'");
}

TEST(CaseFileErrors, OutOfRange) {
  std::string text = kSmallCase;
  text.replace(text.find("poisson_ratio: 0.3"), 18, "poisson_ratio: 0.5");
  EXPECT_EQ(error_of(text), "case.yaml:1: material.poisson_ratio: must be in [0, 0.5), got 0.5");

  text = kSmallCase;
  text.replace(text.find("young_modulus: 1.0e4"), 20, "young_modulus: 0");
  EXPECT_EQ(error_of(text), "case.yaml:1: material.young_modulus: must be > 0, got 0");

  text = kSmallCase;
  text.replace(text.find("increments: 2"), 13, "increments: 0");
  EXPECT_EQ(error_of(text), "case.yaml:10: loading.increments: must be in [1, 1e+08], got 0");

  text = kSmallCase;
  text.replace(text.find("radius: 0.01"), 12, "radius: -0.01");
  EXPECT_EQ(error_of(text), "case.yaml:3: fibres.radius: must be >= 0, got -0.01");

  text = kSmallCase;
  text.replace(text.find("      elements: 4"), 17, "      radius: -1");
  EXPECT_EQ(error_of(text), "case.yaml:6: fibres.list[0].radius: must be > 0, got -1");

  text = kSmallCase;
  text.replace(text.find("elements: 4"), 11, "elements: 0");
  EXPECT_EQ(error_of(text), "case.yaml:6: fibres.list[0].elements: must be in [1, 1e+07], got 0");

  EXPECT_EQ(error_of(kSmallCase + "contact: {lateral_reach: -1}\n"),
            "case.yaml:11: contact.lateral_reach: must be in [0, 100], got -1");
  EXPECT_EQ(error_of(kSmallCase + "output: {every: 0}\n"),
            "case.yaml:11: output.every: must be in [1, 1e+09], got 0");
  EXPECT_EQ(error_of(kSmallCase + "output: {directory: ''}\n"),
            "case.yaml:11: output.directory: must not be empty");
  EXPECT_EQ(error_of(kSmallCase + "checkpoint: {every: -1}\n"),
            "case.yaml:11: checkpoint.every: must be in [0, 1e+09], got -1");
  EXPECT_EQ(error_of(kSmallCase + "checkpoint: {keep: 0}\n"),
            "case.yaml:11: checkpoint.keep: must be in [1, 1000], got 0");
  EXPECT_NE(error_of(kSmallCase + "checkpoint: {each: 3}\n")
                .find("case.yaml:11: checkpoint.each: unknown key 'each'"),
            std::string::npos);
}

TEST(CaseFileErrors, NoRadius) {
  EXPECT_EQ(error_of("fibres:\n  list:\n    - points: [[0, 0, 0], [1, 0, 0]]\n"),
            "case.yaml:3: fibres.list[0]: no radius: give fibres.radius (the default for every "
            "fibre) or a "
            "radius here");
}

TEST(CaseFileErrors, FibreDoesNotExist) {
  std::string text = kSmallCase;
  text.replace(text.find("{fibre: 0, end: end"), 19, "{fibre: 1, end: end");
  EXPECT_EQ(error_of(text),
            "case.yaml:9: boundary[1].fibre: fibre 1 does not exist (the case has 1 fibre: 0..0)");
  text = kSmallCase;
  text.replace(text.find("{fibre: 0, end: end"), 19, "{fibre: -1, end: end");
  EXPECT_EQ(error_of(text),
            "case.yaml:9: boundary[1].fibre: fibre -1 does not exist (the case has 1 fibre: 0..0)");
}

TEST(CaseFileErrors, HugeFibreIndexIsReportedAsWritten) {
  // The index is checked before it is narrowed to int.
  std::string text = kSmallCase;
  text.replace(text.find("{fibre: 0, end: end"), 19, "{fibre: 3000000000, end: end");
  EXPECT_EQ(error_of(text), "case.yaml:9: boundary[1].fibre: fibre 3000000000 does not exist (the "
                            "case has 1 fibre: 0..0)");
}

TEST(CaseFileErrors, MissingFibreWithSeveralFibres) {
  EXPECT_EQ(error_of(R"(fibres:
  radius: 0.1
  list:
    - points: [[0, 0, 0], [1, 0, 0]]
    - points: [[0, 1, 0], [1, 1, 0]]
boundary:
  - end: start
    fix: all
)"),
            "case.yaml:7: boundary[0]: missing required key 'fibre' (the case has several fibres)");
}

TEST(CaseFileErrors, NodeDoesNotExist) {
  std::string text = kSmallCase;
  text.replace(text.find("{fibre: 0, end: end"), 19, "{fibre: 0, node: 5");
  EXPECT_EQ(error_of(text),
            "case.yaml:9: boundary[1].node: node 5 does not exist: fibre 0 has nodes 0..4");
  text = kSmallCase;
  text.replace(text.find("{fibre: 0, end: end"), 19, "{fibre: 0, node: -1");
  EXPECT_EQ(error_of(text),
            "case.yaml:9: boundary[1].node: node -1 does not exist: fibre 0 has nodes 0..4");
}

TEST(CaseFileErrors, EndIsNotStartOrEnd) {
  std::string text = kSmallCase;
  text.replace(text.find("end: end"), 8, "end: middle");
  EXPECT_EQ(error_of(text),
            "case.yaml:9: boundary[1].end: must be one of: start, end; got 'middle'");
  text = kSmallCase;
  text.replace(text.find("end: end"), 8, "end: ends");
  EXPECT_EQ(
      error_of(text),
      "case.yaml:9: boundary[1].end: must be one of: start, end; got 'ends' (did you mean 'end'?)");
}

TEST(CaseFileErrors, BothEndAndNode) {
  std::string text = kSmallCase;
  text.replace(text.find("end: end"), 8, "end: end, node: 2");
  EXPECT_EQ(error_of(text),
            "case.yaml:9: boundary[1]: give exactly one of 'end' (start|end) or 'node' (an index)");
}

TEST(CaseFileErrors, NeitherEndNorNode) {
  std::string text = kSmallCase;
  text.replace(text.find("end: end, "), 10, "");
  EXPECT_EQ(error_of(text),
            "case.yaml:9: boundary[1]: give exactly one of 'end' (start|end) or 'node' (an index)");
}

TEST(CaseFileErrors, EntryThatDoesNothing) {
  std::string text = kSmallCase;
  text.replace(text.find(", force: [0, -1e-6, 0]"), 22, "");
  EXPECT_EQ(error_of(text), "case.yaml:9: boundary[1]: the entry does nothing: give fix, "
                            "displacement, rotation or force");
}

TEST(CaseFileErrors, DisplacementOnAComponentNotFixed) {
  std::string text = kSmallCase;
  text.replace(text.find("force: [0, -1e-6, 0]"), 20, "fix: [x], displacement: [0, 0.1, 0]");
  EXPECT_EQ(error_of(text), "case.yaml:9: boundary[1].displacement: component y is 0.1 but 'y' is "
                            "not in fix (a prescribed "
                            "displacement applies to fixed components only)");
}

TEST(CaseFileErrors, RotationWithoutADirectorInFix) {
  std::string text = kSmallCase;
  text.replace(text.find("force: [0, -1e-6, 0]"), 20, "fix: [x], rotation: [0, 0, 0.1]");
  EXPECT_EQ(error_of(text), "case.yaml:9: boundary[1].rotation: a rotation prescribes the section "
                            "directors, but fix holds none of "
                            "them");
}

TEST(CaseFileErrors, ForceOnAHeldComponent) {
  std::string text = kSmallCase;
  text.replace(text.find("force: [0, -1e-6, 0]"), 20, "fix: [y], force: [0, -1e-6, 0]");
  EXPECT_EQ(error_of(text),
            "case.yaml:9: boundary[1].force: component y of the force acts on a held component");
}

TEST(CaseFileErrors, ComponentHeldTwice) {
  std::string text = kSmallCase;
  text.replace(text.find("{fibre: 0, end: end, force: [0, -1e-6, 0]}"), 42,
               "{fibre: 0, node: 0, fix: [z]}");
  EXPECT_EQ(error_of(text),
            "case.yaml:9: boundary[1]: component z of this node is already held by boundary[0]");
}

TEST(CaseFileErrors, ComponentHeldTwiceInBlockStyle) {
  EXPECT_EQ(error_of(R"(fibres:
  radius: 0.1
  list:
    - points: [[0, 0, 0], [1, 0, 0]]
      elements: 2
boundary:
  - fibre: 0
    end: end
    fix: [x]
  - fibre: 0
    node: 2
    displacement: [0.5, 0, 0]
)"),
            "case.yaml:10: boundary[1]: component x of this node is already held by boundary[0]");
}

TEST(CaseFileErrors, FixTokenNotAllowed) {
  std::string text = kSmallCase;
  text.replace(text.find("fix: all"), 8, "fix: [x, rotate]");
  EXPECT_EQ(error_of(text), "case.yaml:8: boundary[0].fix[1]: must be one of: all, position, "
                            "section, x, y, z, g1x, g1y, g1z, g2x, "
                            "g2y, g2z; got 'rotate'");
  text = kSmallCase;
  text.replace(text.find("fix: all"), 8, "fix: al");
  EXPECT_EQ(error_of(text), "case.yaml:8: boundary[0].fix: must be one of: all, position, section, "
                            "x, y, z, g1x, g1y, g1z, g2x, "
                            "g2y, g2z; got 'al' (did you mean 'all'?)");
  text = kSmallCase;
  text.replace(text.find("fix: all"), 8, "fix: []");
  EXPECT_EQ(error_of(text),
            "case.yaml:8: boundary[0].fix: expected 'all' or a non-empty list of components");
}

TEST(CaseFileErrors, PointListWithOnePoint) {
  std::string text = kSmallCase;
  text.replace(text.find("[[0, 0, 0], [1, 0, 0]]"), 22, "[[0, 0, 0]]");
  EXPECT_EQ(error_of(text),
            "case.yaml:5: fibres.list[0].points: expected a list of at least 2 points [x, y, z]");
}

TEST(CaseFileErrors, RepeatedPoint) {
  EXPECT_EQ(error_of(R"(fibres:
  radius: 0.1
  list:
    - points:
        - [0, 0, 0]
        - [1, 0, 0]
        - [1, 0, 0]
)"),
            "case.yaml:7: fibres.list[0].points[2]: repeats the previous point (a fibre segment "
            "must have a length)");
}

TEST(CaseFileErrors, FibreThatFoldsBackOnItself) {
  // A polyline that turns back along itself has no tangent there: an input error.
  const std::string message = error_of(R"(fibres:
  radius: 0.01
  list:
    - points: [[0, 0, 0], [1, 0, 0], [0, 0, 0]]
      elements: 2
)");
  EXPECT_EQ(message.rfind("case.yaml:4: fibres.list[0].points", 0), 0u) << message;
  EXPECT_EQ(message.find('\n'), std::string::npos) << message;
}

TEST(CaseFileErrors, EmptyListElementIsReportedAtItsOwnLine) {
  // yaml-cpp places an empty element (a bare `-`) at the next token; it is reported at
  // its own line.
  EXPECT_EQ(error_of(R"(fibres:
  radius: 0.1
  list:
    -
    - points: [[0, 0, 0], [1, 0, 0]]
)"),
            "case.yaml:4: fibres.list[0]: missing required key 'points'");
  EXPECT_EQ(error_of(R"(fibres:
  radius: 0.1
  list:
    - points: [[0, 0, 0], [1, 0, 0]]
boundary:
  -

  - {end: start, fix: all}
)"),
            "case.yaml:6: boundary[0]: give exactly one of 'end' (start|end) or 'node' (an index)");
  EXPECT_EQ(error_of(R"(fibres:
  radius: 0.1
  list:
    - points:
        -
        - [1, 0, 0]
)"),
            "case.yaml:5: fibres.list[0].points[0]: expected a list of 3 numbers");
  EXPECT_EQ(error_of("fibres:\n  radius: 0.1\n  list:\n    - points: [[0, 0, 0], [1, 0, "
                     "0]]\nboundary:\n  -\n"),
            "case.yaml:6: boundary[0]: give exactly one of 'end' (start|end) or 'node' (an index)");
}

TEST(CaseFileErrors, NotYaml) {
  EXPECT_EQ(error_of("fibres: [unclosed"),
            "case.yaml:1: parse error: end of sequence flow not found");
  EXPECT_EQ(error_of("fibres:\n  list: [\n"),
            "case.yaml:2: parse error: end of sequence flow not found");
  EXPECT_EQ(error_of("fibres:\n  radius: 1\n list: 2\n"),
            "case.yaml:3: parse error: end of map not found");
  EXPECT_EQ(error_of("fibres:\n\tlist: 1\n"), "case.yaml:2: parse error: illegal map value");
}

TEST(CaseFileErrors, EmptyOrNotAMap) {
  EXPECT_EQ(error_of(""), "case.yaml:1: the case file is empty");
  EXPECT_EQ(error_of("# only a comment\n"), "case.yaml:1: the case file is empty");
  EXPECT_EQ(error_of("hello world\n"), "case.yaml:1: expected a map");
  EXPECT_EQ(error_of("- 1\n- 2\n"), "case.yaml:1: expected a map");
}

TEST(CaseFileErrors, OverriddenValuesReportSet) {
  EXPECT_EQ(input_error_of([&] { parse(kSmallCase, {"material.youngs_modulus=3"}); }),
            "--set: material.youngs_modulus: unknown key 'youngs_modulus' (did you mean "
            "'young_modulus'?); allowed: "
            "young_modulus, poisson_ratio");
  EXPECT_EQ(input_error_of([&] { parse(kSmallCase, {"loading.increments=0"}); }),
            "--set: loading.increments: must be in [1, 1e+08], got 0");
}

TEST(CaseFileErrors, EveryMessageIsOneLine) {
  const std::vector<std::string> bad = {
      "fibres: [unclosed",
      "fibres:\n  radius: \"a\nb\"\n  list: []\n",
      "material: {young_modulus: \"1\\n2\"}\nfibres: {radius: 0.1, list: [{points: "
      "[[0,0,0],[1,0,0]]}]}\n",
      "\"bad\\nkey\": 1\n",
  };
  for (const std::string& text : bad) {
    const std::string message = error_of(text);
    EXPECT_FALSE(message.empty()) << text;
    EXPECT_EQ(message.find('\n'), std::string::npos) << message;
    EXPECT_EQ(message.rfind("case.yaml:", 0), 0u) << message;
  }
}

// ---- load_case ----------------------------------------------------------------------------

class TemporaryFolder {
public:
  TemporaryFolder()
      : path_(std::filesystem::temp_directory_path() /
              ("entangle_test_case_file_" + std::to_string(::getpid()) + "_" +
               ::testing::UnitTest::GetInstance()->current_test_info()->name())) {
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~TemporaryFolder() {
    std::error_code ignored;
    std::filesystem::remove_all(path_, ignored);
  }
  TemporaryFolder(const TemporaryFolder&) = delete;
  TemporaryFolder& operator=(const TemporaryFolder&) = delete;
  std::string write(const std::string& name, const std::string& text) const {
    const auto file = path_ / name;
    std::ofstream(file) << text;
    return file.string();
  }
  std::string file(const std::string& name) const { return (path_ / name).string(); }

private:
  std::filesystem::path path_;
};

TEST(LoadCase, ReadsAFileAndAppliesOverrides) {
  const TemporaryFolder folder;
  const std::string file = folder.write("case.yaml", kSmallCase);
  const CaseSpec spec = load_case(file, {"loading.increments=5", "boundary.0.fix=[y,z]"});
  EXPECT_EQ(spec.file, file);
  EXPECT_EQ(spec.loading.increments, 5);
  EXPECT_EQ(spec.boundary[0].condition.prescribed, components({1, 2}));
}

TEST(LoadCase, ErrorsNameTheFile) {
  const TemporaryFolder folder;
  const std::string file = folder.write("case.yaml", "fibres: [unclosed\n");
  EXPECT_EQ(input_error_of([&] { load_case(file, {}); }),
            file + ":1: parse error: end of sequence flow not found");
  const std::string missing = folder.file("missing.yaml");
  EXPECT_EQ(input_error_of([&] { load_case(missing, {}); }), missing + ": cannot open file");
  const std::string good = folder.write("good.yaml", kSmallCase);
  EXPECT_EQ(input_error_of([&] { load_case(good, {"fibres.list.0.elements=0"}); }),
            "--set: fibres.list[0].elements: must be in [1, 1e+07], got 0");
  EXPECT_EQ(input_error_of([&] { load_case(good, {"material.young_modulus"}); }),
            "--set: malformed override 'material.young_modulus' (expected key.path=value)");
}

// ---- to_yaml: case.resolved.yaml is a valid case that reads back the same -----------------

void expect_same_spec(const CaseSpec& a, const CaseSpec& b) {
  EXPECT_EQ(a.material.young_modulus, b.material.young_modulus);
  EXPECT_EQ(a.material.poisson_ratio, b.material.poisson_ratio);
  EXPECT_EQ(a.default_radius, b.default_radius);
  ASSERT_EQ(a.fibres.size(), b.fibres.size());
  for (std::size_t i = 0; i < a.fibres.size(); ++i) {
    SCOPED_TRACE("fibre " + std::to_string(i));
    EXPECT_EQ(a.fibres[i].elements, b.fibres[i].elements);
    EXPECT_EQ(a.fibres[i].radius, b.fibres[i].radius);
    ASSERT_EQ(a.fibres[i].points.size(), b.fibres[i].points.size());
    for (std::size_t k = 0; k < a.fibres[i].points.size(); ++k)
      EXPECT_EQ(a.fibres[i].points[k], b.fibres[i].points[k]);
  }
  ASSERT_EQ(a.boundary.size(), b.boundary.size());
  for (std::size_t i = 0; i < a.boundary.size(); ++i) {
    SCOPED_TRACE("boundary entry " + std::to_string(i));
    const BoundaryEntry& x = a.boundary[i];
    const BoundaryEntry& y = b.boundary[i];
    EXPECT_EQ(x.fibre, y.fibre);
    EXPECT_EQ(x.end, y.end);
    EXPECT_EQ(x.node_in_fibre, y.node_in_fibre);
    EXPECT_EQ(x.fix, y.fix);
    EXPECT_EQ(x.has_displacement, y.has_displacement);
    EXPECT_EQ(x.has_rotation, y.has_rotation);
    EXPECT_EQ(x.has_force, y.has_force);
    EXPECT_EQ(x.condition.node, y.condition.node);
    EXPECT_EQ(x.condition.prescribed, y.condition.prescribed);
    EXPECT_EQ(x.condition.displacement, y.condition.displacement);
    EXPECT_EQ(x.condition.rotation, y.condition.rotation);
    EXPECT_EQ(x.condition.force, y.condition.force);
  }
  EXPECT_EQ(a.loading.increments, b.loading.increments);
  EXPECT_EQ(a.loading.min_step, b.loading.min_step);
  EXPECT_EQ(a.loading.max_iterations, b.loading.max_iterations);
  EXPECT_EQ(a.loading.stall_iterations, b.loading.stall_iterations);
  EXPECT_EQ(a.loading.step_recovery, b.loading.step_recovery);
  EXPECT_EQ(a.loading.residual_tolerance, b.loading.residual_tolerance);
  EXPECT_EQ(a.loading.energy_tolerance, b.loading.energy_tolerance);
  EXPECT_EQ(a.loading.line_search, b.loading.line_search);
  EXPECT_EQ(a.loading.easy_iterations, b.loading.easy_iterations);
  EXPECT_EQ(a.loading.growth, b.loading.growth);
  EXPECT_EQ(a.output.directory, b.output.directory);
  EXPECT_EQ(a.output.every, b.output.every);
  EXPECT_EQ(a.checkpoint.every, b.checkpoint.every);
  EXPECT_EQ(a.checkpoint.keep, b.checkpoint.keep);
}

/// to_yaml(spec) written out as text (as in case.resolved.yaml) and read back.
CaseSpec round_trip(const CaseSpec& spec) {
  YAML::Emitter emitter;
  emitter << to_yaml(spec);
  EXPECT_TRUE(emitter.good()) << emitter.GetLastError();
  return parse(std::string("# resolved\n") + emitter.c_str() + "\n");
}

TEST(CaseFileRoundTrip, ValidCase) {
  const CaseSpec spec = parse(kValidCase);
  expect_same_spec(spec, round_trip(spec));
}

TEST(CaseFileRoundTrip, SmallCaseAndExplicitValues) {
  const CaseSpec small = parse(kSmallCase);
  expect_same_spec(small, round_trip(small));
  const CaseSpec spec = parse(R"(material: {young_modulus: 3.3e3, poisson_ratio: 0.1234567890123}
fibres:
  list:
    - points: [[0, 0, 0], [0.1, 0.2, 0.3], [1e-3, 1, 0.7]]
      radius: 0.0123
boundary:
  - {end: start, fix: [position, g1x]}
  - {node: 3, fix: section, rotation: [0.1, 0.2, 0.3]}
  - {end: end, fix: [y], displacement: [0, -0.3333333333333333, 0], force: [1e-9, 0, 2]}
loading: {increments: 3, min_step: 1e-4, line_search: true, growth: 1.25}
output: {directory: "a dir/with: colon", every: 2}
)");
  expect_same_spec(spec, round_trip(spec));
}

TEST(CaseFileRoundTrip, NoBoundary) {
  const CaseSpec spec = parse("fibres: {radius: 0.5, list: [{points: [[0, 0, 0], [3, 0, 0]]}]}\n");
  const CaseSpec again = round_trip(spec);
  expect_same_spec(spec, again);
  EXPECT_TRUE(again.boundary.empty());
}

TEST(CaseFileRoundTrip, ResolvedYamlIsStable) {
  // Resolving a resolved case changes nothing: the text is the same.
  const CaseSpec spec = parse(kValidCase);
  YAML::Emitter first;
  first << to_yaml(spec);
  YAML::Emitter second;
  second << to_yaml(round_trip(spec));
  EXPECT_EQ(std::string(first.c_str()), std::string(second.c_str()));
}

} // namespace
} // namespace entangle::io

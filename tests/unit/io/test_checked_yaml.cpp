/// @file
/// Tests of the strict case-file reader: messages (text and line numbers), `--set` overrides,
/// the "did you mean" hints, and the happy paths.

#include <gtest/gtest.h>
#include <unistd.h>

#include <array>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "entangle/core/error.hpp"
#include "entangle/io/checked_yaml.hpp"

namespace entangle::io {
namespace {

/// The root of an in-memory document named "case.yaml", with the overrides already applied.
CheckedNode parse(const std::string& text, const std::vector<std::string>& overrides = {}) {
  auto source = std::make_shared<YamlSource>();
  source->file = "case.yaml";
  YAML::Node root = load_yaml_string(text, source->file);
  for (const std::string& assignment : overrides) apply_override(root, assignment, *source);
  return CheckedNode(root, source, "");
}

/// The message of the InputError that `action` throws; fails the test if it throws nothing.
std::string input_error_of(const std::function<void()>& action) {
  try {
    action();
  } catch (const InputError& error) {
    return error.what();
  }
  ADD_FAILURE() << "expected an InputError";
  return "";
}

/// A file under the temporary folder that is removed when the test ends.
class TemporaryFile {
public:
  TemporaryFile(const std::string& name, const std::string& contents)
      : path_(std::filesystem::temp_directory_path() /
              ("entangle_test_checked_yaml_" + std::to_string(::getpid()) + "_" + name)) {
    std::ofstream stream(path_);
    stream << contents;
  }
  ~TemporaryFile() {
    std::error_code ignored;
    std::filesystem::remove(path_, ignored);
  }
  TemporaryFile(const TemporaryFile&) = delete;
  TemporaryFile& operator=(const TemporaryFile&) = delete;

  std::string path() const { return path_.string(); }

private:
  std::filesystem::path path_;
};

const std::string kMaterial = "material:\n"               // line 1
                              "  young_modulus: 2.1e11\n" // line 2
                              "  poisson_ratio: 0.3\n";   // line 3

// ---- Range --------------------------------------------------------------------------------

TEST(Range, DescribesEachKindOfInterval) {
  EXPECT_EQ(Range::positive().describe(), "> 0");
  EXPECT_EQ(Range::non_negative().describe(), ">= 0");
  EXPECT_EQ(Range::at_least(1).describe(), ">= 1");
  EXPECT_EQ(Range::closed(0, 1).describe(), "in [0, 1]");
  EXPECT_EQ(Range::half_open(0, 0.5).describe(), "in [0, 0.5)");
  EXPECT_EQ(Range::open(0, 0.5).describe(), "in (0, 0.5)");
  EXPECT_EQ(Range{}.describe(), "any number");
  Range at_most{};
  at_most.max = 2.5;
  EXPECT_EQ(at_most.describe(), "<= 2.5");
  at_most.max_inclusive = false;
  EXPECT_EQ(at_most.describe(), "< 2.5");
}

TEST(Range, ContainsRespectsInclusiveAndExclusiveEnds) {
  EXPECT_FALSE(Range::positive().contains(0.0));
  EXPECT_TRUE(Range::positive().contains(1e-300));
  EXPECT_TRUE(Range::non_negative().contains(0.0));
  EXPECT_TRUE(Range::half_open(0, 0.5).contains(0.0));
  EXPECT_FALSE(Range::half_open(0, 0.5).contains(0.5));
  EXPECT_FALSE(Range::open(0, 0.5).contains(0.0));
  EXPECT_TRUE(Range::closed(0, 1).contains(1.0));
  EXPECT_TRUE(Range{}.contains(-1e300));
  EXPECT_FALSE(Range{}.contains(std::nan("")));
}

// ---- Hints --------------------------------------------------------------------------------

TEST(EditDistance, CountsInsertionsDeletionsAndSubstitutions) {
  EXPECT_EQ(edit_distance("", ""), 0u);
  EXPECT_EQ(edit_distance("abc", ""), 3u);
  EXPECT_EQ(edit_distance("", "abc"), 3u);
  EXPECT_EQ(edit_distance("direct", "direct"), 0u);
  EXPECT_EQ(edit_distance("youngs_modulus", "young_modulus"), 1u);
  EXPECT_EQ(edit_distance("kitten", "sitting"), 3u);
  EXPECT_EQ(edit_distance("sitting", "kitten"), 3u);
  EXPECT_EQ(edit_distance("ab", "ba"), 2u);
}

TEST(ClosestMatch, FindsTyposAndPrefixesOnly) {
  const std::vector<std::string> keys = {"young_modulus", "poisson_ratio", "density"};
  EXPECT_EQ(closest_match("youngs_modulus", keys), "young_modulus");
  EXPECT_EQ(closest_match("poison_ration", keys), "poisson_ratio");
  EXPECT_EQ(closest_match("young", keys), "young_modulus");   // a prefix
  EXPECT_EQ(closest_match("density_kg_m3", keys), "density"); // starts with a key
  EXPECT_EQ(closest_match("temperature", keys), std::nullopt);
  EXPECT_EQ(closest_match("", keys), std::nullopt);
  EXPECT_EQ(closest_match("anything", {}), std::nullopt);
}

TEST(ClosestMatch, PrefersTheNearestCandidate) {
  EXPECT_EQ(closest_match("directt", {"iterative", "direct", "auto"}), "direct");
  EXPECT_EQ(closest_match("ab", {"abcd", "abc"}), "abc");
}

// ---- Loading ------------------------------------------------------------------------------

TEST(LoadYaml, ParseErrorNamesTheSourceAndLine) {
  EXPECT_EQ(input_error_of([] { load_yaml_string("a: 1\nb: [1, 2\nc: 3\n", "case.yaml"); }),
            "case.yaml:3: parse error: end of sequence flow not found");
  EXPECT_EQ(input_error_of([] { load_yaml_string("a: 1\n b: 2\n", "defaults"); }),
            "defaults:2: parse error: illegal map value");
}

TEST(LoadYaml, EmptyDocumentIsNull) {
  EXPECT_TRUE(load_yaml_string("", "case.yaml").IsNull());
  EXPECT_TRUE(load_yaml_string("# only a comment\n\n", "case.yaml").IsNull());
}

TEST(LoadYaml, MissingFileCannotBeOpened) {
  const std::string missing = "/nonexistent/entangle/case.yaml";
  EXPECT_EQ(input_error_of([&] { load_yaml_file(missing); }), missing + ": cannot open file");
  const std::string folder = std::filesystem::temp_directory_path().string();
  EXPECT_EQ(input_error_of([&] { load_yaml_file(folder); }), folder + ": cannot open file");
}

TEST(LoadYaml, ReadsAFile) {
  const TemporaryFile file("good.yaml", kMaterial);
  const YAML::Node root = load_yaml_file(file.path());
  EXPECT_EQ(root["material"]["poisson_ratio"].Scalar(), "0.3");
}

TEST(LoadYaml, FileParseErrorNamesTheFileAndLine) {
  const TemporaryFile file("bad.yaml", "a: 1\n\nb: [1, 2\n");
  EXPECT_EQ(input_error_of([&] { load_yaml_file(file.path()); }),
            file.path() + ":3: parse error: end of sequence flow not found");
}

TEST(LoadYaml, ErrorsInAFileNameTheFile) {
  const TemporaryFile file("errors.yaml", "material:\n  young_modulus: abc\n");
  auto source = std::make_shared<YamlSource>();
  source->file = file.path();
  const CheckedNode root(load_yaml_file(file.path()), source, "");
  EXPECT_EQ(input_error_of([&] { root.at("material").at("young_modulus").as_double(); }),
            file.path() + ":2: material.young_modulus: expected a number, got 'abc'");
}

// ---- Happy paths --------------------------------------------------------------------------

TEST(CheckedNode, ReadsNestedValues) {
  const CheckedNode root = parse(kMaterial + "solver:\n"
                                             "  type: iterative\n"
                                             "  max_iterations: 200\n"
                                             "  verbose: true\n"
                                             "  name: run 1\n"
                                             "gravity: [0, 0, -9.81]\n"
                                             "loads: []\n");
  root.expect_keys({"material", "solver", "gravity", "loads"});
  const CheckedNode material = root.at("material");
  material.expect_keys({"young_modulus", "poisson_ratio"});
  EXPECT_EQ(material.path(), "material");
  EXPECT_DOUBLE_EQ(material.get_double("young_modulus", Range::positive()), 2.1e11);
  EXPECT_DOUBLE_EQ(material.at("poisson_ratio").as_double(Range::half_open(0, 0.5)), 0.3);

  const CheckedNode solver = root.at("solver");
  EXPECT_EQ(solver.get_choice("type", "auto", {"direct", "iterative", "auto"}), "iterative");
  EXPECT_EQ(solver.get_int("max_iterations", 50, Range::at_least(1)), 200);
  EXPECT_TRUE(solver.get_bool("verbose", false));
  EXPECT_EQ(solver.get_string("name", ""), "run 1");

  const std::array<double, 3> gravity = root.at("gravity").as_array<3>();
  EXPECT_DOUBLE_EQ(gravity[2], -9.81);
  EXPECT_EQ(root.at("gravity").as_double_list(), (std::vector<double>{0, 0, -9.81}));
  EXPECT_EQ(root.at("gravity")[1].path(), "gravity[1]");
  EXPECT_TRUE(root.at("loads").as_double_list().empty());
  EXPECT_EQ(root.at("loads").size(), 0u);
}

TEST(CheckedNode, OptionalKeysFallBackToDefaults) {
  const CheckedNode root = parse("solver:\n  type: direct\noutput:\n");
  const CheckedNode solver = root.at("solver");
  EXPECT_FALSE(solver.has("tolerance"));
  EXPECT_TRUE(solver.has("type"));
  EXPECT_FALSE(solver.find("tolerance").has_value());
  EXPECT_DOUBLE_EQ(solver.get_double("tolerance", 1e-8, Range::positive()), 1e-8);
  EXPECT_EQ(solver.get_int("max_iterations", 50), 50);
  EXPECT_FALSE(solver.get_bool("verbose", false));
  EXPECT_EQ(solver.get_string("name", "unnamed"), "unnamed");
  EXPECT_EQ(solver.get_choice("preconditioner", "ilu", {"ilu", "none"}), "ilu");
  // An empty section (`output:` with nothing below it) reads as an empty map.
  const CheckedNode output = root.at("output");
  EXPECT_TRUE(output.is_null());
  output.expect_keys({"folder"});
  EXPECT_EQ(output.get_string("folder", "out"), "out");
}

TEST(CheckedNode, AcceptsYamlNumberSpellings) {
  const CheckedNode root = parse("values: [1e4, 1.0e-3, -2, +3, .5, 7., 0, 1E+2, 2.5e-400]\n"
                                 "counts: [12, -4, +5, 1e4, 3.0]\n");
  EXPECT_EQ(root.at("values").as_double_list(),
            (std::vector<double>{1e4, 1e-3, -2, 3, 0.5, 7, 0, 100, 0}));
  const CheckedNode counts = root.at("counts");
  EXPECT_EQ(counts[0].as_int(), 12);
  EXPECT_EQ(counts[1].as_int(), -4);
  EXPECT_EQ(counts[2].as_int(), 5);
  EXPECT_EQ(counts[3].as_int(), 10000); // integral values written as floats are integers
  EXPECT_EQ(counts[4].as_int(Range::positive()), 3);
}

TEST(CheckedNode, ReadsBooleansAndStrings) {
  const CheckedNode root =
      parse("flags: [true, false, True, FALSE]\nname: 'quoted text'\nid: 42\n");
  const CheckedNode flags = root.at("flags");
  EXPECT_TRUE(flags[0].as_bool());
  EXPECT_FALSE(flags[1].as_bool());
  EXPECT_TRUE(flags[2].as_bool());
  EXPECT_FALSE(flags[3].as_bool());
  EXPECT_EQ(root.at("name").as_string(), "quoted text");
  EXPECT_EQ(root.at("id").as_string(), "42");
}

TEST(CheckedNode, KindsOfNode) {
  const CheckedNode root = parse("map: {a: 1}\nlist: [1]\nscalar: x\nnothing:\n");
  EXPECT_TRUE(root.is_map());
  EXPECT_TRUE(root.at("map").is_map());
  EXPECT_TRUE(root.at("list").is_sequence());
  EXPECT_TRUE(root.at("scalar").is_scalar());
  EXPECT_TRUE(root.at("nothing").is_null());
  EXPECT_TRUE(root.at("map").raw().IsMap());
}

TEST(CheckedNode, LocationIsTheLineOfTheKey) {
  const CheckedNode root = parse(kMaterial);
  EXPECT_EQ(root.location(), "case.yaml:1");
  EXPECT_EQ(root.at("material").location(), "case.yaml:1");
  EXPECT_EQ(root.at("material").at("poisson_ratio").location(), "case.yaml:3");
}

TEST(CheckedNode, AssigningAViewLeavesTheDocumentAlone) {
  const CheckedNode root = parse("a: 1\nb: 2\n");
  CheckedNode view = root.at("a");
  view = root.at("b");
  EXPECT_EQ(view.path(), "b");
  EXPECT_EQ(view.as_int(), 2);
  EXPECT_EQ(root.at("a").as_int(), 1);
  EXPECT_EQ(root.at("b").as_int(), 2);
}

// ---- Key errors ---------------------------------------------------------------------------

TEST(CheckedNodeErrors, UnknownKeyWithHint) {
  const CheckedNode root = parse("material:\n"
                                 "  poisson_ratio: 0.3\n"
                                 "  youngs_modulus: 2e11\n");
  EXPECT_EQ(input_error_of([&] {
              root.at("material").expect_keys({"young_modulus", "poisson_ratio"});
            }),
            "case.yaml:3: material.youngs_modulus: unknown key 'youngs_modulus' "
            "(did you mean 'young_modulus'?); allowed: young_modulus, poisson_ratio");
}

TEST(CheckedNodeErrors, UnknownKeyWithoutHint) {
  const CheckedNode root = parse("material: {}\ntemperature: 300\n");
  EXPECT_EQ(input_error_of([&] {
              root.expect_keys({"material", "solver"});
            }),
            "case.yaml:2: temperature: unknown key 'temperature'; allowed: material, solver");
  EXPECT_EQ(input_error_of([&] { root.expect_keys(std::vector<std::string>{}); }),
            "case.yaml:1: material: unknown key 'material'; no keys are allowed here");
}

TEST(CheckedNodeErrors, MissingKeyReportsTheParentLine) {
  const CheckedNode root = parse("solver: {}\n" + kMaterial);
  EXPECT_EQ(input_error_of([&] { root.at("material").get_double("density", Range::positive()); }),
            "case.yaml:2: material: missing required key 'density'");
}

TEST(CheckedNodeErrors, MissingKeyAtTheRootHasNoPath) {
  const CheckedNode root = parse("\n\nsolver: {}\n");
  EXPECT_EQ(input_error_of([&] { root.at("material"); }),
            "case.yaml:3: missing required key 'material'");
  EXPECT_EQ(input_error_of([&] { parse("").at("material"); }),
            "case.yaml:1: missing required key 'material'");
}

TEST(CheckedNodeErrors, DuplicateKey) {
  const CheckedNode root = parse("material:\n"
                                 "  young_modulus: 1\n"
                                 "  poisson_ratio: 0.3\n"
                                 "  young_modulus: 2\n");
  const CheckedNode material = root.at("material");
  const std::string expected = "case.yaml:4: material.young_modulus: duplicate key 'young_modulus'";
  EXPECT_EQ(input_error_of([&] {
              material.expect_keys({"young_modulus", "poisson_ratio"});
            }),
            expected);
  EXPECT_EQ(input_error_of([&] { material.at("young_modulus"); }), expected);
  EXPECT_DOUBLE_EQ(material.get_double("poisson_ratio", 0.0), 0.3);
}

TEST(CheckedNodeErrors, NonScalarKey) {
  const CheckedNode root = parse("material:\n  [a, b]: 1\n");
  EXPECT_EQ(input_error_of([&] { root.at("material").expect_keys({"a"}); }),
            "case.yaml:2: material: map keys must be plain names, got a list");
}

// ---- Type errors --------------------------------------------------------------------------

TEST(CheckedNodeErrors, ExpectedANumber) {
  const CheckedNode root = parse(kMaterial + "  density: abc\n  list: [1, 2]\n");
  const CheckedNode material = root.at("material");
  EXPECT_EQ(input_error_of([&] { material.get_double("density", 1.0); }),
            "case.yaml:4: material.density: expected a number, got 'abc'");
  EXPECT_EQ(input_error_of([&] { material.at("list").as_double(); }),
            "case.yaml:5: material.list: expected a number, got a list");
  EXPECT_EQ(input_error_of([&] { material.as_double(); }),
            "case.yaml:1: material: expected a number, got a map");
}

TEST(CheckedNodeErrors, NullWhereANumberIsRequired) {
  const CheckedNode root = parse("material:\n"
                                 "  young_modulus:\n"
                                 "\n"
                                 "  poisson_ratio: ~\n"
                                 "  nested: {density: }\n");
  const CheckedNode material = root.at("material");
  EXPECT_EQ(input_error_of([&] { material.get_double("young_modulus", Range::positive()); }),
            "case.yaml:2: material.young_modulus: expected a number, got null");
  EXPECT_EQ(input_error_of([&] { material.get_double("poisson_ratio", 0.3); }),
            "case.yaml:4: material.poisson_ratio: expected a number, got null");
  EXPECT_EQ(input_error_of([&] { material.at("nested").get_int("density", 1); }),
            "case.yaml:5: material.nested.density: expected an integer, got null");
}

TEST(CheckedNodeErrors, ExpectedAnInteger) {
  const CheckedNode root = parse("steps: 2.5\nlimit: 1e400\nword: ten\n");
  EXPECT_EQ(input_error_of([&] { root.get_int("steps", 1); }),
            "case.yaml:1: steps: expected an integer, got '2.5'");
  EXPECT_EQ(input_error_of([&] { root.at("limit").as_int(); }),
            "case.yaml:2: limit: expected an integer, got '1e400'");
  EXPECT_EQ(input_error_of([&] { root.at("word").as_int(); }),
            "case.yaml:3: word: expected an integer, got 'ten'");
}

TEST(CheckedNodeErrors, ExpectedTrueOrFalse) {
  const CheckedNode root = parse("verbose: yes please\nquiet: [true]\n");
  EXPECT_EQ(input_error_of([&] { root.get_bool("verbose", false); }),
            "case.yaml:1: verbose: expected true or false, got 'yes please'");
  EXPECT_EQ(input_error_of([&] { root.at("quiet").as_bool(); }),
            "case.yaml:2: quiet: expected true or false, got a list");
}

TEST(CheckedNodeErrors, ExpectedAString) {
  const CheckedNode root = parse("name: {first: a}\n");
  EXPECT_EQ(input_error_of([&] { root.get_string("name", ""); }),
            "case.yaml:1: name: expected a string, got a map");
}

TEST(CheckedNodeErrors, ExpectedAMap) {
  const CheckedNode root = parse("material: steel\nsolver: [a]\n");
  EXPECT_EQ(input_error_of([&] { root.at("material").expect_keys({"young_modulus"}); }),
            "case.yaml:1: material: expected a map");
  EXPECT_EQ(input_error_of([&] { root.at("material").at("young_modulus"); }),
            "case.yaml:1: material: expected a map");
  EXPECT_EQ(input_error_of([&] { root.at("solver").has("type"); }),
            "case.yaml:2: solver: expected a map");
}

TEST(CheckedNodeErrors, ExpectedAList) {
  const CheckedNode root = parse("loads: 3\ngravity: [0, -9.81]\nnames: [a, b]\n");
  EXPECT_EQ(input_error_of([&] { root.at("loads").size(); }),
            "case.yaml:1: loads: expected a list");
  EXPECT_EQ(input_error_of([&] { root.at("loads")[0]; }), "case.yaml:1: loads: expected a list");
  EXPECT_EQ(input_error_of([&] { root.at("gravity")[2]; }),
            "case.yaml:2: gravity: expected a list of at least 3 elements, got 2");
  EXPECT_EQ(input_error_of([&] { root.at("gravity").as_array<3>(); }),
            "case.yaml:2: gravity: expected a list of 3 numbers");
  EXPECT_EQ(input_error_of([&] { root.at("loads").as_array<3>(); }),
            "case.yaml:1: loads: expected a list of 3 numbers");
  EXPECT_EQ(input_error_of([&] { root.at("loads").as_double_list(); }),
            "case.yaml:1: loads: expected a list of numbers, got '3'");
  EXPECT_EQ(input_error_of([&] { root.at("names").as_double_list(); }),
            "case.yaml:3: names[0]: expected a number, got 'a'");
}

TEST(CheckedNodeErrors, SequenceElementPaths) {
  const CheckedNode root = parse("boundary:\n"
                                 "  - fix: [x]\n"
                                 "    node: 0\n"
                                 "  - fix: [y]\n"
                                 "    node: two\n");
  const CheckedNode boundary = root.at("boundary");
  ASSERT_EQ(boundary.size(), 2u);
  EXPECT_EQ(boundary[1].at("fix").path(), "boundary[1].fix");
  EXPECT_EQ(input_error_of([&] { boundary[1].get_int("node", 0); }),
            "case.yaml:5: boundary[1].node: expected an integer, got 'two'");
  EXPECT_EQ(input_error_of([&] {
              boundary[0].expect_keys({"fix", "nodes"});
            }),
            "case.yaml:3: boundary[0].node: unknown key 'node' (did you mean 'nodes'?); "
            "allowed: fix, nodes");
}

// ---- Value errors -------------------------------------------------------------------------

TEST(CheckedNodeErrors, OutOfRange) {
  const CheckedNode root = parse("contact:\n"
                                 "  penalty: -3\n"
                                 "  friction: 1.0e-3\n"
                                 "  poisson_ratio: 0.5\n"
                                 "  layers: 0\n");
  const CheckedNode contact = root.at("contact");
  EXPECT_EQ(input_error_of([&] { contact.get_double("penalty", Range::positive()); }),
            "case.yaml:2: contact.penalty: must be > 0, got -3");
  EXPECT_EQ(input_error_of([&] { contact.get_double("friction", 1.0, Range::at_least(0.1)); }),
            "case.yaml:3: contact.friction: must be >= 0.1, got 1.0e-3");
  EXPECT_EQ(
      input_error_of([&] { contact.at("poisson_ratio").as_double(Range::half_open(0, 0.5)); }),
      "case.yaml:4: contact.poisson_ratio: must be in [0, 0.5), got 0.5");
  EXPECT_EQ(input_error_of([&] { contact.get_int("layers", 1, Range::at_least(1)); }),
            "case.yaml:5: contact.layers: must be >= 1, got 0");
  EXPECT_EQ(input_error_of([&] { contact.at("layers").as_int(Range::positive()); }),
            "case.yaml:5: contact.layers: must be > 0, got 0");
}

TEST(CheckedNodeErrors, NonFiniteNumbers) {
  const CheckedNode root = parse("values: [inf, -.inf, .NaN, nan, 1e999, Infinity]\n");
  const CheckedNode values = root.at("values");
  EXPECT_EQ(input_error_of([&] { values[0].as_double(); }),
            "case.yaml:1: values[0]: expected a finite number, got 'inf'");
  EXPECT_EQ(input_error_of([&] { values[1].as_double(); }),
            "case.yaml:1: values[1]: expected a finite number, got '-.inf'");
  EXPECT_EQ(input_error_of([&] { values[2].as_double(); }),
            "case.yaml:1: values[2]: expected a finite number, got '.NaN'");
  EXPECT_EQ(input_error_of([&] { values[3].as_double(); }),
            "case.yaml:1: values[3]: expected a finite number, got 'nan'");
  EXPECT_EQ(input_error_of([&] { values[4].as_double(); }),
            "case.yaml:1: values[4]: expected a finite number, got '1e999'");
  EXPECT_EQ(input_error_of([&] { values[5].as_double(Range{}); }),
            "case.yaml:1: values[5]: expected a finite number, got 'Infinity'");
}

TEST(CheckedNodeErrors, NotOneOfTheChoices) {
  const CheckedNode root = parse("solver:\n  type: directt\n  order: cubic\n  mode: [a]\n");
  const CheckedNode solver = root.at("solver");
  EXPECT_EQ(input_error_of([&] {
              solver.get_choice("type", "auto", {"direct", "iterative", "auto"});
            }),
            "case.yaml:2: solver.type: must be one of: direct, iterative, auto; got 'directt' "
            "(did you mean 'direct'?)");
  EXPECT_EQ(input_error_of([&] {
              solver.at("order").as_choice({"linear", "quadratic"});
            }),
            "case.yaml:3: solver.order: must be one of: linear, quadratic; got 'cubic'");
  EXPECT_EQ(input_error_of([&] {
              solver.at("mode").as_choice({"a", "b"});
            }),
            "case.yaml:4: solver.mode: must be one of: a, b; got a list");
}

TEST(CheckedNodeErrors, MessagesStayOnOneLine) {
  const CheckedNode root = parse("note: |\n  first\n  second\n");
  EXPECT_EQ(input_error_of([&] { root.at("note").as_double(); }),
            "case.yaml:1: note: expected a number, got 'first\\nsecond\\n'");
  const CheckedNode long_value = parse("name: " + std::string(100, 'x') + "\n");
  EXPECT_EQ(input_error_of([&] { long_value.at("name").as_int(); }),
            "case.yaml:1: name: expected an integer, got '" + std::string(57, 'x') + "...'");
}

TEST(CheckedNodeErrors, FailUsesLocationAndPath) {
  const CheckedNode root = parse(kMaterial);
  EXPECT_EQ(input_error_of([&] { root.at("material").at("poisson_ratio").fail("too soft"); }),
            "case.yaml:3: material.poisson_ratio: too soft");
  EXPECT_EQ(input_error_of([&] { root.fail("no fibres"); }), "case.yaml:1: no fibres");
}

// ---- Overrides ----------------------------------------------------------------------------

TEST(ApplyOverride, ReplacesScalars) {
  const CheckedNode root = parse(kMaterial, {"material.poisson_ratio=0.25"});
  EXPECT_DOUBLE_EQ(root.at("material").get_double("poisson_ratio", 0.0), 0.25);
  EXPECT_DOUBLE_EQ(root.at("material").get_double("young_modulus", 0.0), 2.1e11);
}

TEST(ApplyOverride, ParsesTheValueAsYaml) {
  const CheckedNode root =
      parse(kMaterial, {"solver.tolerance=1e-3", "solver.verbose=true", "solver.type=direct",
                        "gravity=[0, 0, -9.81]", "output={folder: out, every: 10}"});
  const CheckedNode solver = root.at("solver");
  EXPECT_DOUBLE_EQ(solver.get_double("tolerance", Range::positive()), 1e-3);
  EXPECT_TRUE(solver.get_bool("verbose", false));
  EXPECT_EQ(solver.get_choice("type", "auto", {"direct", "auto"}), "direct");
  EXPECT_EQ(root.at("gravity").as_double_list(), (std::vector<double>{0, 0, -9.81}));
  EXPECT_EQ(root.at("output").get_int("every", 1), 10);
}

TEST(ApplyOverride, CreatesMissingMaps) {
  const CheckedNode root = parse(kMaterial, {"output.vtk.every=5"});
  EXPECT_EQ(root.at("output").at("vtk").get_int("every", 1), 5);
  const CheckedNode from_empty = parse("", {"a.b.c=1"});
  EXPECT_EQ(from_empty.at("a").at("b").get_int("c", 0), 1);
  const CheckedNode through_null = parse("output:\n", {"output.folder=results"});
  EXPECT_EQ(through_null.at("output").get_string("folder", ""), "results");
}

TEST(ApplyOverride, IndexesIntoSequences) {
  auto source = std::make_shared<YamlSource>();
  source->file = "case.yaml";
  YAML::Node root = load_yaml_string("boundary:\n  - fix: [x]\n  - fix: [x, z]\n", "case.yaml");
  apply_override(root, "boundary.1.fix=[y]", *source);
  apply_override(root, "boundary.0=free", *source);
  EXPECT_EQ(source->overridden_paths, (std::set<std::string>{"boundary[1].fix", "boundary[0]"}));
  const CheckedNode boundary = CheckedNode(root, source, "").at("boundary");
  EXPECT_EQ(boundary[0].as_string(), "free");
  EXPECT_EQ(boundary[1].at("fix").size(), 1u);
  EXPECT_EQ(boundary[1].at("fix")[0].as_string(), "y");
}

TEST(ApplyOverride, RecordsPathsAndReportsSetAsTheLocation) {
  auto source = std::make_shared<YamlSource>();
  source->file = "case.yaml";
  YAML::Node root = load_yaml_string(kMaterial + "solver:\n  type: direct\n", "case.yaml");
  apply_override(root, "material.young_modulus=-3", *source);
  apply_override(root, "solver={type: directt, extra: 1}", *source);
  apply_override(root, "output.vtk.every=0", *source);
  EXPECT_EQ(source->overridden_paths,
            (std::set<std::string>{"material.young_modulus", "solver", "output.vtk.every"}));
  const CheckedNode checked(root, source, "");
  const CheckedNode material = checked.at("material");
  EXPECT_EQ(input_error_of([&] { material.get_double("young_modulus", Range::positive()); }),
            "--set: material.young_modulus: must be > 0, got -3");
  // A sibling that was not overridden keeps its line.
  EXPECT_EQ(input_error_of([&] { material.at("poisson_ratio").as_int(); }),
            "case.yaml:3: material.poisson_ratio: expected an integer, got '0.3'");
  // Errors below an overridden path are reported at --set too.
  EXPECT_EQ(input_error_of([&] { checked.at("solver").expect_keys({"type"}); }),
            "--set: solver.extra: unknown key 'extra'; allowed: type");
  EXPECT_EQ(input_error_of([&] { checked.at("solver").get_choice("type", "", {"direct"}); }),
            "--set: solver.type: must be one of: direct; got 'directt' (did you mean 'direct'?)");
  // Maps created on the way to an override have no line in the file.
  EXPECT_EQ(input_error_of([&] { checked.at("output").at("folder"); }),
            "--set: output: missing required key 'folder'");
  EXPECT_EQ(input_error_of(
                [&] { checked.at("output").at("vtk").get_int("every", 1, Range::positive()); }),
            "--set: output.vtk.every: must be > 0, got 0");
}

TEST(ApplyOverride, EmptyValueIsNull) {
  const CheckedNode root = parse(kMaterial, {"material.poisson_ratio="});
  EXPECT_TRUE(root.at("material").at("poisson_ratio").is_null());
  EXPECT_EQ(input_error_of([&] { root.at("material").get_double("poisson_ratio", 0.3); }),
            "--set: material.poisson_ratio: expected a number, got null");
}

TEST(ApplyOverride, MalformedAssignments) {
  EXPECT_EQ(input_error_of([] { parse(kMaterial, {"novalue"}); }),
            "--set: malformed override 'novalue' (expected key.path=value)");
  EXPECT_EQ(input_error_of([] { parse(kMaterial, {"=3"}); }),
            "--set: malformed override '=3' (expected key.path=value)");
  EXPECT_EQ(input_error_of([] { parse(kMaterial, {"material..young_modulus=3"}); }),
            "--set: malformed override 'material..young_modulus=3' (empty key in the path)");
  EXPECT_EQ(input_error_of([] { parse(kMaterial, {"material.=3"}); }),
            "--set: malformed override 'material.=3' (empty key in the path)");
}

TEST(ApplyOverride, ValueThatIsNotYaml) {
  EXPECT_EQ(input_error_of([] { parse(kMaterial, {"gravity=[0, 0"}); }),
            "--set: gravity: cannot parse value '[0, 0': end of sequence flow not found");
}

TEST(ApplyOverride, PathThroughAScalar) {
  EXPECT_EQ(input_error_of([] { parse(kMaterial, {"material.young_modulus.value=3"}); }),
            "--set: material.young_modulus: cannot set 'value' inside a value (not a map or list)");
  EXPECT_EQ(input_error_of([] { parse("just text\n", {"a=1"}); }),
            "--set: cannot set 'a' inside a value (not a map or list)");
}

TEST(ApplyOverride, BadSequenceIndex) {
  const std::string boundary = "boundary:\n  - fix: [x]\n  - fix: [y]\n";
  EXPECT_EQ(input_error_of([&] { parse(boundary, {"boundary.2.fix=[z]"}); }),
            "--set: boundary: index 2 is out of range (the list has 2 elements)");
  EXPECT_EQ(input_error_of([&] { parse(boundary, {"boundary.fix=[z]"}); }),
            "--set: boundary: 'fix' is not a list index (the list has 2 elements)");
}

TEST(ApplyOverride, FailedOverrideLeavesTheDocumentUnchanged) {
  auto source = std::make_shared<YamlSource>();
  YAML::Node root = load_yaml_string(kMaterial, "case.yaml");
  EXPECT_THROW(apply_override(root, "output.vtk=[1,", *source), InputError);
  EXPECT_FALSE(std::as_const(root)["output"].IsDefined());
  EXPECT_TRUE(source->overridden_paths.empty());
}

} // namespace
} // namespace entangle::io

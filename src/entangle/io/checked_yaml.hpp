#pragma once
/// @file
/// A strict reader over yaml-cpp for case files.
///
/// Every error is an InputError whose message is one line:
/// `FILE:LINE: key.path: message` (LINE is 1-based; `--set` overrides report `--set` as the
/// location). Maps must declare their allowed keys (`expect_keys`); an unknown key is an error
/// with a "did you mean" hint when a known key is close (edit distance <= 2 or a prefix).

#include <yaml-cpp/yaml.h>

#include <array>
#include <cstddef>
#include <limits>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <string_view>
#include <vector>

namespace entangle::io {

/// A closed or open numeric interval used to check values; printed in messages as
/// e.g. "in (0, 0.5)" or ">= 1".
struct Range {
  double min = -std::numeric_limits<double>::infinity();
  double max = std::numeric_limits<double>::infinity();
  bool min_inclusive = true;
  bool max_inclusive = true;

  static Range positive() { return {0.0, std::numeric_limits<double>::infinity(), false, true}; }
  static Range non_negative() { return {0.0, std::numeric_limits<double>::infinity(), true, true}; }
  static Range at_least(double v) {
    return {v, std::numeric_limits<double>::infinity(), true, true};
  }
  static Range closed(double a, double b) { return {a, b, true, true}; }
  static Range half_open(double a, double b) { return {a, b, true, false}; } ///< [a, b)
  static Range open(double a, double b) { return {a, b, false, false}; }

  bool contains(double v) const;
  /// Human text, e.g. "> 0", "in [0, 0.5)", ">= 1".
  std::string describe() const;
};

/// Where a document came from: the file name and which key paths were overridden on the
/// command line (errors inside those report `--set` instead of a line).
struct YamlSource {
  std::string file;
  std::set<std::string> overridden_paths;
  /// The document's text, when known: lets an empty list element (a bare `-`, whose node
  /// yaml-cpp places at the next token) be reported at its own line.
  std::string text;
};

/// Loads a YAML file; a missing file or a syntax error becomes an InputError
/// `FILE:LINE: parse error: ...` (or `FILE: cannot open file`).
YAML::Node load_yaml_file(const std::string& file);
/// The same, also keeping the text in `source` (source.file is set to `file`).
YAML::Node load_yaml_file(const std::string& file, YamlSource& source);

/// Parses a YAML document from text (used for embedded defaults and tests); errors name
/// `source_name`.
YAML::Node load_yaml_string(const std::string& text, const std::string& source_name);

/// Applies `key.path=value` to a document: the path's segments are map keys, or indices into
/// sequences (`boundary.1.fix=[y,z]`); missing maps are created; the value is parsed as YAML
/// (so `3`, `1e-3`, `[1,2]`, `true`, `text` all work). A malformed assignment or a path that
/// walks through a scalar is an InputError naming `--set`. Records the path in `source`.
void apply_override(YAML::Node& root, const std::string& assignment, YamlSource& source);

/// A read-only view of one node of a case file, with its key path for messages.
class CheckedNode {
public:
  CheckedNode(YAML::Node node, std::shared_ptr<const YamlSource> source, std::string path);
  CheckedNode(const CheckedNode& other) = default;
  /// Makes this a view of `other`'s node. (Assigning a YAML::Node would instead overwrite
  /// the node it refers to, changing the document.)
  CheckedNode& operator=(const CheckedNode& other);

  const std::string& path() const { return path_; }
  /// "FILE:LINE" of this node, or "--set" when the node (or a parent) was overridden.
  std::string location() const;
  /// Throws InputError `LOCATION: PATH: message`.
  [[noreturn]] void fail(const std::string& message) const;

  bool is_map() const;
  bool is_sequence() const;
  bool is_scalar() const;
  bool is_null() const;

  /// Checks that this node is a map (or fails) and that it only has keys from `allowed`;
  /// an unknown key fails at that key's line with "unknown key 'X'" + " (did you mean 'Y'?)"
  /// + the list of allowed keys.
  void expect_keys(std::initializer_list<std::string_view> allowed) const;
  void expect_keys(const std::vector<std::string>& allowed) const;

  bool has(std::string_view key) const;
  /// The child of a map; fails with "missing required key 'KEY'" if absent.
  CheckedNode at(std::string_view key) const;
  std::optional<CheckedNode> find(std::string_view key) const;

  /// Sequence access: the element path is `PATH[i]`.
  std::size_t size() const; ///< fails if not a sequence
  CheckedNode operator[](std::size_t i) const;

  /// Scalar conversions of this node; each fails with "expected a number, got 'abc'" etc.
  double as_double() const;
  double as_double(const Range& range) const; ///< also checks the range ("must be > 0, got -3")
  long long as_int() const;                   ///< rejects non-integers such as 2.5
  long long as_int(const Range& range) const;
  bool as_bool() const;
  std::string as_string() const;
  /// A string that must be one of `choices`; fails with the allowed list and a hint.
  std::string as_choice(std::initializer_list<std::string_view> choices) const;
  /// A sequence of exactly N numbers.
  template <std::size_t N> std::array<double, N> as_array() const {
    std::array<double, N> out{};
    if (!is_sequence() || size() != N) fail("expected a list of " + std::to_string(N) + " numbers");
    for (std::size_t i = 0; i < N; ++i) out[i] = (*this)[i].as_double();
    return out;
  }
  /// A sequence of numbers of any length.
  std::vector<double> as_double_list() const;

  /// Convenience: optional keys with defaults, and required keys with ranges.
  double get_double(std::string_view key, double fallback, const Range& range = {}) const;
  double get_double(std::string_view key, const Range& range) const; ///< required
  long long get_int(std::string_view key, long long fallback, const Range& range = {}) const;
  bool get_bool(std::string_view key, bool fallback) const;
  std::string get_string(std::string_view key, const std::string& fallback) const;
  std::string get_choice(std::string_view key, const std::string& fallback,
                         std::initializer_list<std::string_view> choices) const;

  const YAML::Node& raw() const { return node_; }

private:
  /// A map child is located at its key's line: yaml-cpp gives an empty value (`key:`) the
  /// line of the next token, which would point messages at the wrong line.
  CheckedNode(YAML::Node node, std::shared_ptr<const YamlSource> source, std::string path,
              YAML::Mark mark);
  CheckedNode child_of_map(const YAML::Node& key, const YAML::Node& value) const;

  YAML::Node node_;
  std::shared_ptr<const YamlSource> source_;
  std::string path_;
  YAML::Mark mark_;
};

/// Edit distance used for the "did you mean" hint (exposed for tests).
std::size_t edit_distance(std::string_view a, std::string_view b);

/// The closest candidate to `word` (edit distance <= 2, or a prefix match), if any.
std::optional<std::string> closest_match(std::string_view word,
                                         const std::vector<std::string>& candidates);

} // namespace entangle::io

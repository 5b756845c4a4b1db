/// @file
/// The strict case-file reader: checked conversions, key checks and `--set` overrides over
/// yaml-cpp, with one-line `FILE:LINE: key.path: message` errors.

#include "entangle/io/checked_yaml.hpp"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <system_error>
#include <utility>

#include "entangle/core/error.hpp"

namespace entangle::io {
namespace {

constexpr std::string_view kOverrideLocation = "--set";
/// Longest user text quoted in a message before it is cut with "...".
constexpr std::size_t kMaxExcerptLength = 60;
/// Largest magnitude up to which every integer is exactly representable as a double.
constexpr double kMaxExactInteger = 9007199254740992.0; // 2^53

/// `text` with line breaks and other control characters escaped, so a message stays one line.
std::string one_line(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  for (const char c : text) {
    if (c == '\n') {
      out += "\\n";
    } else if (c == '\r') {
      out += "\\r";
    } else if (c == '\t') {
      out += "\\t";
    } else if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) {
      out += '?';
    } else {
      out += c;
    }
  }
  return out;
}

/// User text as quoted in a message: one line, cut when long.
std::string excerpt(std::string_view text) {
  std::string printable = one_line(text);
  if (printable.size() > kMaxExcerptLength) {
    printable.resize(kMaxExcerptLength - 3);
    printable += "...";
  }
  return printable;
}

std::string in_quotes(std::string_view text) {
  return "'" + excerpt(text) + "'";
}

/// What a node is, for "expected X, got Y" messages.
std::string describe_value(const YAML::Node& node) {
  if (node.IsScalar()) return in_quotes(node.Scalar());
  if (node.IsSequence()) return "a list";
  if (node.IsMap()) return "a map";
  return "null";
}

/// The shortest text that reads back as `value` ("0", "0.5", "1e-05").
std::string format_number(double value) {
  std::array<char, 32> buffer{};
  const auto result = std::to_chars(buffer.data(), buffer.data() + buffer.size(), value);
  return std::string(buffer.data(), result.ptr);
}

std::string join(const std::vector<std::string>& items, std::string_view separator) {
  std::string out;
  for (std::size_t i = 0; i < items.size(); ++i) {
    if (i > 0) out += separator;
    out += items[i];
  }
  return out;
}

std::string map_child_path(const std::string& parent, std::string_view key) {
  return parent.empty() ? std::string(key) : parent + "." + std::string(key);
}

std::string sequence_child_path(const std::string& parent, std::size_t index) {
  return parent + "[" + std::to_string(index) + "]";
}

/// Whether `path` is `ancestor` or lies below it (`ancestor.x`, `ancestor[2]`).
bool is_at_or_below(std::string_view path, std::string_view ancestor) {
  if (!path.starts_with(ancestor)) return false;
  if (path.size() == ancestor.size() || ancestor.empty()) return true;
  const char next = path[ancestor.size()];
  return next == '.' || next == '[';
}

YAML::Mark mark_of(const YAML::Node& node) {
  try {
    return node.Mark();
  } catch (const YAML::Exception&) {
    return YAML::Mark::null_mark();
  }
}

/// Drops a leading '+' that YAML allows but std::from_chars does not.
std::string_view without_plus_sign(std::string_view text) {
  if (text.size() > 1 && text.front() == '+' && text[1] != '-' && text[1] != '+') {
    text.remove_prefix(1);
  }
  return text;
}

bool equals_ignoring_case(std::string_view a, std::string_view b) {
  return std::equal(a.begin(), a.end(), b.begin(), b.end(), [](char x, char y) {
    return std::tolower(static_cast<unsigned char>(x)) ==
           std::tolower(static_cast<unsigned char>(y));
  });
}

/// YAML's `.inf`, `-.inf`, `.nan` (any case), which std::from_chars does not know.
std::optional<double> parse_yaml_special_number(std::string_view text) {
  bool negative = false;
  if (!text.empty() && (text.front() == '+' || text.front() == '-')) {
    negative = text.front() == '-';
    text.remove_prefix(1);
  }
  if (equals_ignoring_case(text, ".inf")) {
    return negative ? -std::numeric_limits<double>::infinity()
                    : std::numeric_limits<double>::infinity();
  }
  if (equals_ignoring_case(text, ".nan")) return std::numeric_limits<double>::quiet_NaN();
  return std::nullopt;
}

/// The number `text` spells, possibly infinite or NaN; nullopt when it is not a number.
std::optional<double> parse_number(std::string_view text) {
  if (const auto special = parse_yaml_special_number(text)) return special;
  const std::string_view digits = without_plus_sign(text);
  if (digits.empty()) return std::nullopt;
  double value = 0.0;
  const auto result = std::from_chars(digits.data(), digits.data() + digits.size(), value,
                                      std::chars_format::general);
  if (result.ptr != digits.data() + digits.size()) return std::nullopt;
  if (result.ec == std::errc::result_out_of_range) {
    // Overflow reads as +-HUGE_VAL (not finite); underflow reads as a tiny or zero value.
    return std::strtod(std::string(digits).c_str(), nullptr);
  }
  if (result.ec != std::errc()) return std::nullopt;
  return value;
}

std::optional<long long> parse_integer(std::string_view text) {
  const std::string_view digits = without_plus_sign(text);
  long long value = 0;
  const auto result = std::from_chars(digits.data(), digits.data() + digits.size(), value);
  if (digits.empty() || result.ec != std::errc() || result.ptr != digits.data() + digits.size()) {
    return std::nullopt;
  }
  return value;
}

std::optional<bool> parse_bool(std::string_view text) {
  if (text == "true" || text == "True" || text == "TRUE") return true;
  if (text == "false" || text == "False" || text == "FALSE") return false;
  return std::nullopt;
}

/// Points `cursor` at `node` (or at nothing). Assigning the optional would assign the
/// yaml-cpp node inside it, which overwrites the document node it refers to.
void rebind(std::optional<YAML::Node>& cursor, const std::optional<YAML::Node>& node) {
  cursor.reset();
  if (node) cursor.emplace(*node);
}

/// The 1-based line of a parse error. An error found at the end of the text (an unclosed
/// list) is marked after the last line break; it is reported on the last line instead.
int error_line(const YAML::Mark& mark, std::string_view text) {
  const auto breaks = std::count(text.begin(), text.end(), '\n');
  const auto line_count = breaks + (text.empty() || text.back() == '\n' ? 0 : 1);
  return static_cast<int>(
      std::clamp<std::ptrdiff_t>(mark.line + 1, 1, std::max<std::ptrdiff_t>(line_count, 1)));
}

/// " (did you mean 'X'?)" when a candidate is close to `word`, else nothing.
std::string did_you_mean(std::string_view word, const std::vector<std::string>& candidates) {
  const std::optional<std::string> hint = closest_match(word, candidates);
  return hint ? " (did you mean '" + *hint + "'?)" : "";
}

std::vector<std::string> to_strings(std::initializer_list<std::string_view> items) {
  return {items.begin(), items.end()};
}

// ---- --set overrides ----------------------------------------------------------------------

[[noreturn]] void fail_override(const std::string& path, const std::string& message) {
  std::string text(kOverrideLocation);
  text += ": ";
  if (!path.empty()) text += path + ": ";
  throw InputError(text + message);
}

/// The value of `key` in `map` (the first one if repeated).
std::optional<YAML::Node> find_map_value(const YAML::Node& map, std::string_view key) {
  for (auto it = map.begin(); it != map.end(); ++it) {
    if (it->first.IsScalar() && it->first.Scalar() == key) return it->second;
  }
  return std::nullopt;
}

std::optional<std::size_t> parse_index(std::string_view segment) {
  if (segment.empty() ||
      !std::all_of(segment.begin(), segment.end(), [](char c) { return c >= '0' && c <= '9'; })) {
    return std::nullopt;
  }
  std::size_t index = 0;
  const auto result = std::from_chars(segment.data(), segment.data() + segment.size(), index);
  if (result.ec != std::errc()) return std::nullopt;
  return index;
}

/// One step of an override path: a map key (created when missing) or a sequence index.
struct OverrideStep {
  std::string key;
  std::optional<std::size_t> index;
};

std::vector<std::string> split_key_path(const std::string& key_path,
                                        const std::string& assignment) {
  std::vector<std::string> segments;
  std::size_t start = 0;
  while (true) {
    const std::size_t dot = key_path.find('.', start);
    const std::size_t end = dot == std::string::npos ? key_path.size() : dot;
    if (end == start) {
      fail_override("", "malformed override " + in_quotes(assignment) + " (empty key in the path)");
    }
    segments.push_back(key_path.substr(start, end - start));
    if (dot == std::string::npos) break;
    start = dot + 1;
  }
  return segments;
}

std::string_view trim(std::string_view text) {
  const auto first = text.find_first_not_of(" \t");
  if (first == std::string_view::npos) return {};
  const auto last = text.find_last_not_of(" \t");
  return text.substr(first, last - first + 1);
}

/// Walks `root` along `segments` without changing it: decides which segments are sequence
/// indices, checks them, and builds the path as messages print it (`boundary[1].fix`).
std::vector<OverrideStep> plan_override(const YAML::Node& root,
                                        const std::vector<std::string>& segments,
                                        std::string& display_path) {
  std::vector<OverrideStep> steps;
  std::optional<YAML::Node> cursor = root;
  for (const std::string& segment : segments) {
    if (cursor && (cursor->IsNull() || !cursor->IsDefined())) cursor.reset();
    if (cursor && cursor->IsScalar()) {
      fail_override(display_path,
                    "cannot set " + in_quotes(segment) + " inside a value (not a map or list)");
    }
    if (cursor && cursor->IsSequence()) {
      const std::optional<std::size_t> index = parse_index(segment);
      const std::size_t length = cursor->size();
      if (!index) {
        fail_override(display_path, in_quotes(segment) + " is not a list index (the list has " +
                                        std::to_string(length) + " elements)");
      }
      if (*index >= length) {
        fail_override(display_path, "index " + std::to_string(*index) +
                                        " is out of range (the list has " + std::to_string(length) +
                                        " elements)");
      }
      steps.push_back({segment, index});
      display_path = sequence_child_path(display_path, *index);
      rebind(cursor, std::as_const(*cursor)[*index]);
      continue;
    }
    steps.push_back({segment, std::nullopt});
    display_path = map_child_path(display_path, segment);
    if (cursor) rebind(cursor, find_map_value(*cursor, segment));
  }
  return steps;
}

} // namespace

// ---- Range --------------------------------------------------------------------------------

bool Range::contains(double v) const {
  if (std::isnan(v)) return false;
  const bool above_min = min_inclusive ? v >= min : v > min;
  const bool below_max = max_inclusive ? v <= max : v < max;
  return above_min && below_max;
}

std::string Range::describe() const {
  const bool has_min = min > -std::numeric_limits<double>::infinity();
  const bool has_max = max < std::numeric_limits<double>::infinity();
  if (has_min && has_max) {
    return std::string("in ") + (min_inclusive ? "[" : "(") + format_number(min) + ", " +
           format_number(max) + (max_inclusive ? "]" : ")");
  }
  if (has_min) return (min_inclusive ? ">= " : "> ") + format_number(min);
  if (has_max) return (max_inclusive ? "<= " : "< ") + format_number(max);
  return "any number";
}

// ---- Loading ------------------------------------------------------------------------------

YAML::Node load_yaml_file(const std::string& file) {
  YamlSource source;
  return load_yaml_file(file, source);
}

YAML::Node load_yaml_file(const std::string& file, YamlSource& source) {
  std::error_code error;
  if (std::filesystem::is_directory(file, error)) throw InputError(file + ": cannot open file");
  std::ifstream stream(file, std::ios::binary);
  if (!stream) throw InputError(file + ": cannot open file");
  std::ostringstream text;
  text << stream.rdbuf();
  if (stream.bad()) throw InputError(file + ": cannot read file");
  source.file = file;
  source.text = text.str();
  return load_yaml_string(source.text, file);
}

YAML::Node load_yaml_string(const std::string& text, const std::string& source_name) {
  try {
    return YAML::Load(text);
  } catch (const YAML::Exception& e) {
    std::string location = source_name;
    if (!e.mark.is_null()) location += ":" + std::to_string(error_line(e.mark, text));
    throw InputError(location + ": parse error: " + one_line(e.msg));
  }
}

void apply_override(YAML::Node& root, const std::string& assignment, YamlSource& source) {
  const std::size_t equals = assignment.find('=');
  const std::string key_path(equals == std::string::npos
                                 ? std::string_view{}
                                 : trim(std::string_view(assignment).substr(0, equals)));
  if (key_path.empty()) {
    fail_override("", "malformed override " + in_quotes(assignment) + " (expected key.path=value)");
  }
  const std::vector<std::string> segments = split_key_path(key_path, assignment);
  std::string display_path;
  const std::vector<OverrideStep> steps = plan_override(root, segments, display_path);

  const std::string value_text = assignment.substr(equals + 1);
  YAML::Node value;
  try {
    value.reset(YAML::Load(value_text));
  } catch (const YAML::Exception& e) {
    fail_override(display_path,
                  "cannot parse value " + in_quotes(value_text) + ": " + one_line(e.msg));
  }
  // An empty value loads as a node-less null, which yaml-cpp cannot assign into a tree.
  if (value.IsNull()) value.reset(YAML::Node(YAML::NodeType::Null));

  if (root.IsNull() || !root.IsDefined()) root = YAML::Node(YAML::NodeType::Map);
  // `reset` rebinds the cursor; `operator=` would overwrite the node it refers to.
  YAML::Node cursor;
  cursor.reset(root);
  for (std::size_t i = 0; i < steps.size(); ++i) {
    const OverrideStep& step = steps[i];
    const bool is_last = i + 1 == steps.size();
    if (is_last) {
      if (step.index) {
        cursor[*step.index] = value;
      } else {
        cursor[step.key] = value;
      }
      break;
    }
    YAML::Node child = step.index ? cursor[*step.index] : cursor[step.key];
    if (!child.IsDefined() || child.IsNull()) {
      if (step.index) {
        cursor[*step.index] = YAML::Node(YAML::NodeType::Map);
        child.reset(cursor[*step.index]);
      } else {
        cursor[step.key] = YAML::Node(YAML::NodeType::Map);
        child.reset(cursor[step.key]);
      }
    }
    cursor.reset(child);
  }
  source.overridden_paths.insert(display_path);
}

// ---- CheckedNode --------------------------------------------------------------------------

CheckedNode::CheckedNode(YAML::Node node, std::shared_ptr<const YamlSource> source,
                         std::string path)
    : CheckedNode(node, std::move(source), std::move(path), mark_of(node)) {}

CheckedNode::CheckedNode(YAML::Node node, std::shared_ptr<const YamlSource> source,
                         std::string path, YAML::Mark mark)
    : node_(std::move(node)),
      source_(source ? std::move(source) : std::make_shared<const YamlSource>()),
      path_(std::move(path)), mark_(mark) {}

CheckedNode& CheckedNode::operator=(const CheckedNode& other) {
  node_.reset(other.node_);
  source_ = other.source_;
  path_ = other.path_;
  mark_ = other.mark_;
  return *this;
}

CheckedNode CheckedNode::child_of_map(const YAML::Node& key, const YAML::Node& value) const {
  if (!key.IsScalar()) {
    CheckedNode(key, source_, path_, mark_of(key))
        .fail("map keys must be plain names, got " + describe_value(key));
  }
  return CheckedNode(value, source_, map_child_path(path_, key.Scalar()), mark_of(key));
}

std::string CheckedNode::location() const {
  const std::set<std::string>& overridden = source_->overridden_paths;
  for (const std::string& override_path : overridden) {
    if (is_at_or_below(path_, override_path)) return std::string(kOverrideLocation);
  }
  if (mark_.is_null()) {
    // No position: the node was made by an override (a map created on its way), or the
    // document is empty.
    for (const std::string& override_path : overridden) {
      if (is_at_or_below(override_path, path_)) return std::string(kOverrideLocation);
    }
    return source_->file + ":1";
  }
  return source_->file + ":" + std::to_string(mark_.line + 1);
}

void CheckedNode::fail(const std::string& message) const {
  std::string text = location() + ": ";
  if (!path_.empty()) text += one_line(path_) + ": ";
  throw InputError(text + message);
}

bool CheckedNode::is_map() const {
  return node_.IsMap();
}
bool CheckedNode::is_sequence() const {
  return node_.IsSequence();
}
bool CheckedNode::is_scalar() const {
  return node_.IsScalar();
}
bool CheckedNode::is_null() const {
  return node_.IsNull();
}

void CheckedNode::expect_keys(std::initializer_list<std::string_view> allowed) const {
  expect_keys(to_strings(allowed));
}

void CheckedNode::expect_keys(const std::vector<std::string>& allowed) const {
  if (is_null()) return; // an empty section, e.g. `output:` with nothing below it
  if (!is_map()) fail("expected a map");
  std::set<std::string> seen;
  for (auto it = node_.begin(); it != node_.end(); ++it) {
    const CheckedNode child = child_of_map(it->first, it->second);
    const std::string& key = it->first.Scalar();
    if (std::find(allowed.begin(), allowed.end(), key) == allowed.end()) {
      std::string message = "unknown key " + in_quotes(key);
      message += did_you_mean(key, allowed);
      message +=
          allowed.empty() ? "; no keys are allowed here" : "; allowed: " + join(allowed, ", ");
      child.fail(message);
    }
    if (!seen.insert(key).second) child.fail("duplicate key " + in_quotes(key));
  }
}

bool CheckedNode::has(std::string_view key) const {
  return find(key).has_value();
}

CheckedNode CheckedNode::at(std::string_view key) const {
  std::optional<CheckedNode> child = find(key);
  if (!child) fail("missing required key " + in_quotes(key));
  return *std::move(child);
}

std::optional<CheckedNode> CheckedNode::find(std::string_view key) const {
  if (is_null()) return std::nullopt;
  if (!is_map()) fail("expected a map");
  std::optional<CheckedNode> found;
  for (auto it = node_.begin(); it != node_.end(); ++it) {
    CheckedNode child = child_of_map(it->first, it->second);
    if (it->first.Scalar() != key) continue;
    if (found) child.fail("duplicate key " + in_quotes(key));
    found.emplace(std::move(child));
  }
  return found;
}

std::size_t CheckedNode::size() const {
  if (!is_sequence()) fail("expected a list");
  return node_.size();
}

CheckedNode CheckedNode::operator[](std::size_t i) const {
  const std::size_t length = size();
  if (i >= length) {
    fail("expected a list of at least " + std::to_string(i + 1) + " elements, got " +
         std::to_string(length));
  }
  const YAML::Node element = node_[i];
  YAML::Mark mark = mark_of(element);
  if (element.IsNull() && !mark.is_null() && !mark_.is_null() && !source_->text.empty()) {
    // yaml-cpp marks an empty element at the next token: walk back to the bare `-`.
    std::vector<std::string_view> lines;
    std::string_view text(source_->text);
    for (std::size_t start = 0; start <= text.size();) {
      const std::size_t end = std::min(text.find('\n', start), text.size());
      lines.push_back(text.substr(start, end - start));
      start = end + 1;
    }
    for (int line = std::min(mark.line, static_cast<int>(lines.size()) - 1); line >= mark_.line;
         --line) {
      std::string_view content = lines[static_cast<std::size_t>(line)];
      content = content.substr(0, content.find('#'));
      while (!content.empty() &&
             (content.back() == ' ' || content.back() == '\t' || content.back() == '\r'))
        content.remove_suffix(1);
      while (!content.empty() && (content.front() == ' ' || content.front() == '\t'))
        content.remove_prefix(1);
      if (content == "-") {
        mark.line = line;
        mark.column = 0;
        break;
      }
    }
  }
  return CheckedNode(element, source_, sequence_child_path(path_, i), mark);
}

double CheckedNode::as_double() const {
  if (!is_scalar()) fail("expected a number, got " + describe_value(node_));
  const std::optional<double> value = parse_number(node_.Scalar());
  if (!value) fail("expected a number, got " + in_quotes(node_.Scalar()));
  if (!std::isfinite(*value)) fail("expected a finite number, got " + in_quotes(node_.Scalar()));
  return *value;
}

double CheckedNode::as_double(const Range& range) const {
  const double value = as_double();
  if (!range.contains(value)) {
    fail("must be " + range.describe() + ", got " + excerpt(node_.Scalar()));
  }
  return value;
}

long long CheckedNode::as_int() const {
  if (!is_scalar()) fail("expected an integer, got " + describe_value(node_));
  const std::string& text = node_.Scalar();
  if (const std::optional<long long> value = parse_integer(text)) return *value;
  // Integral values written as floats (`1e4`, `3.0`) are accepted.
  const std::optional<double> number = parse_number(text);
  if (!number || !std::isfinite(*number) || std::trunc(*number) != *number ||
      std::abs(*number) > kMaxExactInteger) {
    fail("expected an integer, got " + in_quotes(text));
  }
  return static_cast<long long>(*number);
}

long long CheckedNode::as_int(const Range& range) const {
  const long long value = as_int();
  if (!range.contains(static_cast<double>(value))) {
    fail("must be " + range.describe() + ", got " + excerpt(node_.Scalar()));
  }
  return value;
}

bool CheckedNode::as_bool() const {
  if (!is_scalar()) fail("expected true or false, got " + describe_value(node_));
  const std::optional<bool> value = parse_bool(node_.Scalar());
  if (!value) fail("expected true or false, got " + in_quotes(node_.Scalar()));
  return *value;
}

std::string CheckedNode::as_string() const {
  if (!is_scalar()) fail("expected a string, got " + describe_value(node_));
  return node_.Scalar();
}

std::string CheckedNode::as_choice(std::initializer_list<std::string_view> choices) const {
  const std::vector<std::string> allowed = to_strings(choices);
  const std::string allowed_text = "must be one of: " + join(allowed, ", ");
  if (!is_scalar()) fail(allowed_text + "; got " + describe_value(node_));
  const std::string& value = node_.Scalar();
  if (std::find(allowed.begin(), allowed.end(), value) != allowed.end()) return value;
  std::string message = allowed_text + "; got " + in_quotes(value);
  message += did_you_mean(value, allowed);
  fail(message);
}

std::vector<double> CheckedNode::as_double_list() const {
  if (!is_sequence()) fail("expected a list of numbers, got " + describe_value(node_));
  std::vector<double> values;
  values.reserve(size());
  for (std::size_t i = 0; i < size(); ++i) values.push_back((*this)[i].as_double());
  return values;
}

double CheckedNode::get_double(std::string_view key, double fallback, const Range& range) const {
  const std::optional<CheckedNode> child = find(key);
  return child ? child->as_double(range) : fallback;
}

double CheckedNode::get_double(std::string_view key, const Range& range) const {
  return at(key).as_double(range);
}

long long CheckedNode::get_int(std::string_view key, long long fallback, const Range& range) const {
  const std::optional<CheckedNode> child = find(key);
  return child ? child->as_int(range) : fallback;
}

bool CheckedNode::get_bool(std::string_view key, bool fallback) const {
  const std::optional<CheckedNode> child = find(key);
  return child ? child->as_bool() : fallback;
}

std::string CheckedNode::get_string(std::string_view key, const std::string& fallback) const {
  const std::optional<CheckedNode> child = find(key);
  return child ? child->as_string() : fallback;
}

std::string CheckedNode::get_choice(std::string_view key, const std::string& fallback,
                                    std::initializer_list<std::string_view> choices) const {
  const std::optional<CheckedNode> child = find(key);
  return child ? child->as_choice(choices) : fallback;
}

// ---- Hints --------------------------------------------------------------------------------

std::size_t edit_distance(std::string_view a, std::string_view b) {
  // Levenshtein distance, one row at a time.
  std::vector<std::size_t> previous(b.size() + 1);
  std::vector<std::size_t> current(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) previous[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    current[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t substitution = previous[j - 1] + (a[i - 1] == b[j - 1] ? 0 : 1);
      current[j] = std::min({previous[j] + 1, current[j - 1] + 1, substitution});
    }
    std::swap(previous, current);
  }
  return previous[b.size()];
}

std::optional<std::string> closest_match(std::string_view word,
                                         const std::vector<std::string>& candidates) {
  constexpr std::size_t kMaxHintDistance = 2;
  std::optional<std::string> best;
  std::size_t best_distance = std::numeric_limits<std::size_t>::max();
  for (const std::string& candidate : candidates) {
    const std::size_t distance = edit_distance(word, candidate);
    const bool is_prefix = !word.empty() && !candidate.empty() &&
                           (candidate.starts_with(word) || word.starts_with(candidate));
    if ((distance <= kMaxHintDistance || is_prefix) && distance < best_distance) {
      best = candidate;
      best_distance = distance;
    }
  }
  return best;
}

} // namespace entangle::io

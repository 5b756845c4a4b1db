#include "entangle/io/study_file.hpp"

#include <fmt/format.h>

#include <filesystem>
#include <functional>
#include <set>

#include "entangle/core/error.hpp"

namespace entangle::io {

namespace {

const std::string kDefaultStudy =
    R"(# The seed's experiment (section 6): random periodic samples of about 50 fibres (box 1 x 1 x 1,
# radius 0.015, volume fraction 2%), friction 0.2, bending amplitudes 60, 90 and 120 degrees,
# three seeds each, compressed along z by 90% with the lateral sides confined.
# Print it with `entangle study --print-default`; a study file changes any of it
# (docs/case-format.md, "Study files").
name: seed section 6
# The base case (the schema of a case file; examples/compression.yaml). Each sample sets
# sample.bending_angle_deg = [0, crimp] and sample.seed on it.
base:
  material: {young_modulus: 1.0e4, poisson_ratio: 0.3}
  sample:
    box: [1, 1, 1]
    radius: 0.015
    volume_fraction: 0.02
    segment_length: [0.05, 0.15]
    torsion_angle_deg: [0, 360]
    bending_angle_deg: [0, 90]
    seed: 1
    element_length: 3
  contact: {friction: 0.2, penalty: 1.5, regularization: 0.04, point_spacing: 0.5}
  compression: {axis: z, strain: 0.9, lateral: confined, increments: 200, stabilization: 0.05}
  output: {every: 10}
  checkpoint: {every: 20}
crimps_deg: [60, 90, 120]
seeds: [1, 2, 3]
)";

/// A node as one line of YAML (flow style).
std::string flow_text(const YAML::Node& node) {
  YAML::Emitter emitter;
  emitter.SetMapFormat(YAML::Flow);
  emitter.SetSeqFormat(YAML::Flow);
  emitter << node;
  return emitter.c_str();
}

/// A number as the shortest text that reads back to it (60, 62.5).
std::string number_text(double v) {
  return fmt::format("{}", v);
}

/// The last segment of a key path (`contact.friction` -> `friction`).
std::string last_segment(const std::string& key) {
  const std::size_t dot = key.rfind('.');
  return dot == std::string::npos ? key : key.substr(dot + 1);
}

} // namespace

const std::string& default_study_text() {
  return kDefaultStudy;
}

std::string safe_name(const std::string& text) {
  std::string out;
  for (const char c : text) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                    c == '.' || c == '_' || c == '+' || c == '-';
    out += ok ? c : '_';
  }
  return out;
}

StudySpec parse_study(const YAML::Node& root_node, std::shared_ptr<const YamlSource> source,
                      const std::vector<std::string>& case_overrides) {
  const CheckedNode root(root_node, source, "");
  if (root.is_null()) root.fail("the study file is empty");
  root.expect_keys({"name", "base", "base_case", "set", "crimps_deg", "seeds", "sweep"});
  if (root.has("base") && root.has("base_case"))
    root.at("base_case").fail("give the base case once: `base` (inline) or `base_case` (a file)");

  StudySpec study;
  study.file = source->file;
  const bool is_default = source->text == kDefaultStudy;
  const std::string study_label = is_default ? "the default study" : source->file;
  study.name = root.get_string("name", std::filesystem::path(source->file).stem().string());
  if (study.name.empty()) root.at("name").fail("must not be empty");

  // The base document, loaded afresh for each sample (a clone would lose the line marks).
  std::string base_text;
  std::string base_source_name;
  bool base_inline = false;
  if (auto b = root.find("base_case")) {
    study.base_case = b->as_string();
    std::filesystem::path path(study.base_case);
    if (path.is_relative()) path = std::filesystem::path(source->file).parent_path() / path;
    YamlSource base_source;
    try {
      load_yaml_file(path.string(), base_source);
    } catch (const InputError& e) {
      b->fail(e.what());
    }
    base_text = base_source.text;
    base_source_name = path.string();
  } else if (root.has("base")) {
    if (!root.at("base").is_map()) root.at("base").fail("expected a case (a map)");
    base_text = source->text;
    base_source_name = source->file;
    base_inline = true;
  } else {
    base_text = kDefaultStudy;
    base_source_name = "(default study)";
    base_inline = true;
  }
  study.base_file = base_source_name;
  const auto fresh_base = [&]() -> YAML::Node {
    YAML::Node doc = load_yaml_string(base_text, base_source_name);
    if (!base_inline) return doc;
    YAML::Node base;
    base.reset(doc["base"]);
    return base;
  };

  // `set`: case keys common to all samples, then the command line's `--set`.
  if (auto s = root.find("set")) {
    if (!s->is_map()) s->fail("expected a map of case key paths to values");
    for (const auto& item : s->raw()) {
      if (!item.first.IsScalar() || item.first.Scalar().empty())
        s->fail("expected case key paths as keys (`compression.strain: 0.5`)");
      const std::string key = item.first.Scalar();
      study.set.push_back(key + "=" + flow_text(item.second));
    }
  }
  for (const auto& o : case_overrides) study.set.push_back(o);

  const auto positive_list = [&](std::string_view key) -> std::optional<CheckedNode> {
    auto node = root.find(key);
    if (node && (!node->is_sequence() || node->size() == 0))
      node->fail("expected a non-empty list");
    return node;
  };
  if (auto c = positive_list("crimps_deg")) {
    for (std::size_t i = 0; i < c->size(); ++i)
      study.crimps_deg.push_back((*c)[i].as_double(Range::closed(0, 180)));
  } else {
    study.crimps_deg = {60, 90, 120};
  }
  if (auto s = positive_list("seeds")) {
    for (std::size_t i = 0; i < s->size(); ++i)
      study.seeds.push_back((*s)[i].as_int(Range::closed(0, 9007199254740992.0)));
  } else {
    study.seeds = {1, 2, 3};
  }
  for (std::size_t i = 0; i < study.crimps_deg.size(); ++i)
    for (std::size_t j = 0; j < i; ++j)
      if (number_text(study.crimps_deg[i]) == number_text(study.crimps_deg[j]))
        root.at("crimps_deg")[i].fail(fmt::format("crimp {} is listed twice", study.crimps_deg[i]));
  for (std::size_t i = 0; i < study.seeds.size(); ++i)
    for (std::size_t j = 0; j < i; ++j)
      if (study.seeds[i] == study.seeds[j])
        root.at("seeds")[i].fail(fmt::format("seed {} is listed twice", study.seeds[i]));

  if (auto w = root.find("sweep")) {
    w->expect_keys({"key", "values"});
    StudySweep sweep;
    sweep.key = w->at("key").as_string();
    if (sweep.key.empty()) w->at("key").fail("must not be empty");
    for (const char* reserved :
         {"sample.seed", "sample.bending_angle_deg", "output.directory", "output", "sample"})
      if (sweep.key == reserved)
        w->at("key").fail(fmt::format("'{}' is set by the study (use `seeds` and `crimps_deg`; "
                                      "the samples' folders are the study's)",
                                      reserved));
    const CheckedNode values = w->at("values");
    if (!values.is_sequence() || values.size() == 0) values.fail("expected a non-empty list");
    std::set<std::string> labels;
    for (std::size_t i = 0; i < values.size(); ++i) {
      if (values[i].is_map()) values[i].fail("expected a value or a list, not a map");
      const std::string text = flow_text(values[i].raw());
      const std::string label = safe_name(last_segment(sweep.key) + text);
      if (!labels.insert(label).second)
        values[i].fail(
            fmt::format("value {} repeats an earlier one (sample name '{}')", text, label));
      sweep.values.push_back(text);
      sweep.labels.push_back(label);
    }
    study.sweep = sweep;
  }

  // The base with `set` applied: the study's resolved base.
  auto base_source = std::make_shared<YamlSource>();
  base_source->file = base_source_name;
  base_source->text = base_text;
  {
    YAML::Node base = fresh_base();
    if (!base.IsMap()) throw InputError(study_label + ": base: expected a case (a map)");
    for (const auto& o : study.set) apply_override(base, o, *base_source);
    study.base.reset(base);
    const CheckedNode checked(base, base_source, "");
    const auto s = checked.find("sample");
    if (!s || !s->is_map() || s->has("file"))
      throw InputError(study_label + ": base: the base case needs a generated sample "
                                     "(a `sample:` block without `file`)");
    if (!checked.find("compression"))
      throw InputError(study_label + ": base: the base case needs a `compression:` block");
  }

  // The samples: sweep value x crimp x seed.
  const std::size_t n_sweep = study.sweep ? study.sweep->values.size() : 1;
  std::set<std::string> names;
  for (std::size_t w = 0; w < n_sweep; ++w) {
    for (const double crimp : study.crimps_deg) {
      for (const long long seed : study.seeds) {
        StudySample sample;
        sample.crimp_deg = crimp;
        sample.seed = seed;
        sample.name = fmt::format("crimp{}_seed{}", number_text(crimp), seed);
        if (study.sweep) {
          sample.sweep_index = static_cast<int>(w);
          sample.name = study.sweep->labels[w] + "_" + sample.name;
          sample.overrides.push_back(study.sweep->key + "=" + study.sweep->values[w]);
        }
        sample.name = safe_name(sample.name);
        if (!names.insert(sample.name).second)
          throw InputError(fmt::format("{}: two samples are named '{}'", study_label, sample.name));
        sample.overrides.push_back(
            fmt::format("sample.bending_angle_deg=[0, {}]", number_text(crimp)));
        sample.overrides.push_back(fmt::format("sample.seed={}", seed));
        sample.overrides.push_back("output.directory=.");
        auto sample_source = std::make_shared<YamlSource>(*base_source);
        YAML::Node doc = fresh_base();
        std::vector<std::string> all = study.set;
        all.insert(all.end(), sample.overrides.begin(), sample.overrides.end());
        try {
          for (const auto& o : all) apply_override(doc, o, *sample_source);
          sample.spec = parse_case(doc, sample_source);
        } catch (const InputError& e) {
          std::string what = study.sweep
                                 ? fmt::format(" ({}={})", study.sweep->key, study.sweep->values[w])
                                 : std::string();
          throw InputError(
              fmt::format("{}: sample {}{}: {}", study_label, sample.name, what, e.what()));
        }
        study.samples.push_back(std::move(sample));
      }
    }
  }
  return study;
}

StudySpec load_study(const std::string& file, const std::vector<std::string>& case_overrides) {
  auto source = std::make_shared<YamlSource>();
  YAML::Node root;
  if (file.empty()) {
    source->file = "(default study)";
    source->text = kDefaultStudy;
    root = load_yaml_string(kDefaultStudy, source->file);
  } else {
    root = load_yaml_file(file, *source);
  }
  StudySpec study = parse_study(root, source, case_overrides);
  if (file.empty()) study.file.clear();
  return study;
}

YAML::Node to_yaml(const StudySpec& study) {
  YAML::Node root;
  root["name"] = study.name;
  root["base"] = YAML::Clone(study.base);
  YAML::Node crimps;
  crimps.SetStyle(YAML::EmitterStyle::Flow);
  for (const double c : study.crimps_deg) crimps.push_back(YAML::Node(number_text(c)));
  root["crimps_deg"] = crimps;
  YAML::Node seeds;
  seeds.SetStyle(YAML::EmitterStyle::Flow);
  for (const long long s : study.seeds) seeds.push_back(s);
  root["seeds"] = seeds;
  if (study.sweep) {
    root["sweep"]["key"] = study.sweep->key;
    YAML::Node values;
    values.SetStyle(YAML::EmitterStyle::Flow);
    for (const auto& v : study.sweep->values) values.push_back(YAML::Load(v));
    root["sweep"]["values"] = values;
  }
  return root;
}

} // namespace entangle::io

#pragma once
/// @file
/// The study file: a base case and the samples made from it (crimps x seeds, optionally x the
/// values of one swept case key), read and checked strictly (docs/case-format.md, "Study
/// files"). Every sample's case is built and checked here, so that a bad study fails before
/// anything is written.

#include <yaml-cpp/yaml.h>

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "entangle/io/case_file.hpp"
#include "entangle/io/checked_yaml.hpp"

namespace entangle::io {

/// `sweep:`: one case key and the values it takes.
struct StudySweep {
  std::string key;                 ///< a case key path, as for `--set` (`contact.friction`)
  std::vector<std::string> values; ///< each value as YAML text (flow style)
  /// Each value's label in the sample names: the key's last segment and the value
  /// (`friction0.1`).
  std::vector<std::string> labels;
};

/// One sample of a study: its name, where it sits in the study and its case.
struct StudySample {
  std::string name;       ///< e.g. `crimp60_seed1`, `friction0.1_crimp60_seed1`
  double crimp_deg = 0.0; ///< bending-angle amplitude: sample.bending_angle_deg = [0, crimp]
  long long seed = 0;     ///< sample.seed
  int sweep_index = -1;   ///< index into sweep.values; -1 without a sweep
  /// The `--set` assignments applied to the base case, in order: the study's `set`, the
  /// command line's `--set`, the swept key, the crimp, the seed, output.directory=.
  std::vector<std::string> overrides;
  CaseSpec spec; ///< the sample's case, checked (its sample generated)
};

/// A whole study, resolved (every default filled in).
struct StudySpec {
  std::string file; ///< the study file; empty for the embedded default
  std::string name;
  std::string base_case;        ///< `base_case:` as written (empty: an inline or the default base)
  YAML::Node base;              ///< the base case document, the study's `set` applied
  std::string base_file;        ///< where the base's lines are (the base case file, or the study)
  std::vector<std::string> set; ///< the study's `set` as `key=value` assignments
  std::vector<double> crimps_deg;
  std::vector<long long> seeds;
  std::optional<StudySweep> sweep;
  std::vector<StudySample> samples; ///< sweep value x crimp x seed, in that order
};

/// The embedded default study: the seed's experiment (section 6).
const std::string& default_study_text();

/// Reads and checks a study document; `case_overrides` (`key.path=value`, the command line's
/// `--set`) apply to every sample's case after the study's `set`. Throws InputError
/// (`FILE:LINE: key: message`, or `FILE: sample NAME: ...` for a sample's case).
StudySpec parse_study(const YAML::Node& root, std::shared_ptr<const YamlSource> source,
                      const std::vector<std::string>& case_overrides);

/// Loads a study file (empty `file`: the embedded default) and parses it.
StudySpec load_study(const std::string& file, const std::vector<std::string>& case_overrides);

/// The resolved study as YAML (written to study.resolved.yaml): a valid study file that gives
/// the same samples (the base with its `set` applied, every default filled in).
YAML::Node to_yaml(const StudySpec& study);

/// `text` as a file or folder name: characters other than letters, digits and `._+-` become
/// `_`.
std::string safe_name(const std::string& text);

} // namespace entangle::io

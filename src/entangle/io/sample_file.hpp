#pragma once
/// @file
/// Samples on disk: sample.json (the fibres, the box, the end pairings, how it was made) and
/// sample_stats.json (docs/outputs.md).

#include <nlohmann/json.hpp>

#include <string>

#include "entangle/sample/sample.hpp"

namespace entangle::io {

/// The sample as JSON (format "entangle-sample", version 1).
nlohmann::json sample_to_json(const sample::Sample& sample);

/// Reads a sample file written by entangle or by the user (docs/outputs.md, sample.json).
/// Fibres without `elements` are meshed at `element_length` radii. Everything is
/// checked: an InputError names the file, the entry and what is wrong (a radius <= 0, a
/// point outside the box, a pairing whose ends do not face each other across the box, ...).
sample::Sample read_sample_file(const std::string& path, double element_length_radii);

/// The statistics (and, for a generated sample, the generator's report) as JSON.
nlohmann::json stats_to_json(const sample::Sample& sample, const sample::SampleStats& stats);

/// Writes sample.json, sample.vtp (the meshed fibres as the simulation sees them) and
/// sample_stats.json into `directory` (which must exist), each atomically; returns the stats.
/// `near_distance_radii` is in radii of the thickest fibre.
sample::SampleStats write_sample_outputs(const std::string& directory, const sample::Sample& sample,
                                         double near_distance_radii);

/// One paragraph of text for the terminal.
std::string stats_summary(const sample::Sample& sample, const sample::SampleStats& stats);

} // namespace entangle::io

#pragma once
/// @file
/// Random periodic samples of entangled fibres (seed section 5) and their statistics.

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "entangle/core/types.hpp"
#include "entangle/geometry/periodic_box.hpp"
#include "entangle/model/boundary.hpp"
#include "entangle/model/fibre_model.hpp"

namespace entangle::sample {

/// A closed interval [min, max] for a uniform draw.
struct Interval {
  double min = 0.0;
  double max = 0.0;
};

/// Parameters of the random line (docs/case-format.md, `sample:`). Angles in degrees,
/// lengths in the case's unit, `element_length`, `clearance`, `min_curvature_radius`,
/// `min_fibre_length` and `near_distance` in fibre radii.
struct SampleParameters {
  Vec3 box = Vec3::Ones();
  double radius = 0.015;
  double volume_fraction = 0.02;
  Interval segment_length{0.05, 0.15};
  Interval torsion_angle_deg{0.0, 360.0};
  Interval bending_angle_deg{0.0, 90.0};
  std::uint64_t seed = 1;
  double element_length = 3.0;
  double clearance = 0.1;            ///< axes at least (2 + clearance) r apart
  double min_curvature_radius = 1.0; ///< smallest radius of curvature of the smoothed line
  double min_fibre_length = 3.0;     ///< no piece of the cut line shorter than this
  int max_attempts = 30;             ///< redraws of a segment before backtracking
  double near_distance = 1.0;        ///< statistics: fibre pairs with a gap below this
};

/// One end of a fibre.
struct FibreEnd {
  int fibre = 0;
  int end = 0; ///< 0: start, 1: end
};

/// Two ends that face each other across the box: `a` leaves through the upper face of `axis`
/// and `b` re-enters through the lower one, at the same relative position, with the same
/// tangent (seed Fig. 5).
struct EndPair {
  FibreEnd a;
  FibreEnd b;
  int axis = 0;
};

/// A fibre of a sample: its centreline inside the box (a fine polyline), radius, the number
/// of beam elements to mesh it into, and where it lies along the generating line (arc length
/// of its start; negative when unknown).
struct SampleFibre {
  std::vector<Vec3> points;
  double radius = 0.0;
  int elements = 1;
  double line_start = -1.0;
};

/// How the generator went.
struct GenerationReport {
  int spans = 0;          ///< accepted segments of the random line
  int redraws = 0;        ///< segments drawn again, for any of the three reasons below
  int too_close = 0;      ///< ... because the line came closer than (2 + clearance) r to itself
  int too_curved = 0;     ///< ... because the smoothed line bent tighter than min_curvature_radius
  int too_short = 0;      ///< ... because a cut would leave a fibre shorter than min_fibre_length
  int backtracks = 0;     ///< accepted segments removed to get out of a dead end
  int refined_fibres = 0; ///< fibres meshed finer than element_length to keep the clearance
  double line_length = 0.0;
  double target_length = 0.0;
};

/// A periodic sample: the box, the fibres, the pairing of their ends.
struct Sample {
  geometry::PeriodicBox box;
  std::vector<SampleFibre> fibres;
  std::vector<EndPair> pairs;
  std::optional<SampleParameters> parameters; ///< set when generated
  GenerationReport report;
};

/// Generates a sample (seed section 5): a random line of straight segments (length, torsion
/// and bending angles drawn uniformly in their intervals, seed Fig. 4), smoothed into a C2
/// cubic B-spline, started on the face z = 0 and cut at every face it crosses, the rest
/// re-entering through the opposite face (seed Fig. 5), grown until the fibres fill the
/// volume fraction (total length phi V / (pi r^2)). No two fibre axes, periodic images
/// included, come closer than (2 + clearance) r, by construction: a segment that would is
/// drawn again (docs/theory.md, "Samples"). Throws std::runtime_error with a hint when the
/// parameters cannot be met. Bitwise reproducible for a seed.
Sample generate_sample(const SampleParameters& parameters);

/// The fibres of a sample as beam geometries for the model.
std::vector<model::FibreGeometry> fibre_geometries(const Sample& sample);

/// The links of the sample's fibres along its line: for each pair, the fibre that ends on one
/// face continues into the fibre that starts on the opposite one. Throws std::invalid_argument
/// for a pair that joins two starts or two ends (it does not continue a line).
std::vector<model::FibreLink> fibre_links(const Sample& sample);

/// The periodic conditions of a sample meshed into `model` (built with fibre_links): every
/// pair becomes a tie of the end on the upper face to its partner on the lower face, in the
/// box with the given loading.
model::Periodicity periodic_conditions(const Sample& sample, const model::FibreModel& model,
                                       int axis, double strain);

/// Number of elements for a fibre polyline: about `length / target_element_length`, refined
/// until every element chord stays within `max_deviation` of the polyline it replaces.
int elements_for(const std::vector<Vec3>& points, double target_element_length,
                 double max_deviation);

/// Arc length along a line within which two parts of it are neighbours, not an approach.
double line_exclusion(const Sample& sample);

/// Visits every pair of element chords of the meshed fibres (periodic images included) whose
/// axes are closer than `cutoff`, once, with the two fibres and the axis distance; pairs of
/// chords that are neighbours along the same line (closer than `exclusion` in arc length
/// along it, e.g. across paired ends) are skipped. Returns false (visiting nothing) when the
/// box is too small for the periodic search (narrower than 2 (cutoff + element length)).
bool for_each_close_pair(const Sample& sample, double cutoff, double exclusion,
                         const std::function<void(int, int, double)>& visit);

/// Statistics of a sample (sample_stats.json).
struct SampleStats {
  int fibres = 0;
  double volume_fraction = 0.0;
  double length_mean = 0.0, length_min = 0.0, length_max = 0.0, length_std = 0.0;
  double crimp_mean = 0.0, crimp_std = 0.0, crimp_min = 0.0, crimp_max = 0.0;
  Mat3 orientation = Mat3::Zero();
  Vec3 orientation_eigenvalues = Vec3::Zero(); ///< ascending
  double min_surface_distance = 0.0; ///< smallest gap between fibre surfaces (meshed), any pair
  int near_pairs = 0;                ///< fibre pairs with a gap below near_distance
  double near_distance = 0.0;        ///< in the case's length unit
  int paired_ends = 0;
  int unpaired_ends = 0;
  int elements = 0;
};

/// Computes the statistics on the meshed fibres (what the simulation sees). Parts of fibres
/// that are neighbours along the same line (paired ends) are not counted as close.
SampleStats compute_stats(const Sample& sample, double near_distance);

} // namespace entangle::sample

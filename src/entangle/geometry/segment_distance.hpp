#pragma once
/// @file
/// Closest points between two straight segments.

#include "entangle/core/types.hpp"

namespace entangle::geometry {

/// The closest points of segments [p0, p1] and [q0, q1]: parameters s, t in [0, 1] with
/// points p0 + s (p1 - p0), q0 + t (q1 - q0), and their distance. Robust for parallel and
/// degenerate (zero-length) segments.
struct SegmentClosest {
  double s = 0.0;
  double t = 0.0;
  double distance = 0.0;
};

SegmentClosest closest_points(const Vec3& p0, const Vec3& p1, const Vec3& q0, const Vec3& q1);

} // namespace entangle::geometry

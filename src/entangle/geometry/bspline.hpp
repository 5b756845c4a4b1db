#pragma once
/// @file
/// Uniform cubic B-splines: C2 curves through the averages of their control points.

#include "entangle/core/types.hpp"

namespace entangle::geometry {

/// Position, first and second derivatives (with respect to u) of the span of a uniform cubic
/// B-spline with control points p0..p3 at u in [0, 1]. Consecutive spans (p0..p3, then
/// p1..p4) join with equal position, tangent and second derivative: the curve is C2.
struct SplinePoint {
  Vec3 position;
  Vec3 first;
  Vec3 second;
};

SplinePoint bspline_span(const Vec3& p0, const Vec3& p1, const Vec3& p2, const Vec3& p3, double u);

} // namespace entangle::geometry

#pragma once
/// @file
/// Rotations and frames: rotation vectors (Rodrigues), parallel transport of a frame along a
/// polyline, a deterministic frame perpendicular to a direction.

#include "entangle/core/types.hpp"

namespace entangle::geometry {

/// Rotation matrix of the rotation vector `omega` (axis times angle in radians), by
/// Rodrigues' formula; exact at omega = 0.
Mat3 rotation_matrix(const Vec3& omega);

/// The smallest rotation that takes unit vector `from` onto unit vector `to`, applied to `v`
/// (parallel transport). For `from` = -`to` the axis is any perpendicular of `from`.
Vec3 parallel_transport(const Vec3& v, const Vec3& from, const Vec3& to);

/// A unit vector perpendicular to unit `t`, chosen deterministically: the projection of the
/// global axis least aligned with `t` (ties broken in the order x, y, z).
Vec3 any_perpendicular(const Vec3& t);

} // namespace entangle::geometry

#pragma once
/// @file
/// The periodic box [0, L_x) x [0, L_y) x [0, L_z): wrapping and minimum images.

#include "entangle/core/types.hpp"

namespace entangle::geometry {

/// An axis-aligned periodic box with its lower corner at the origin.
struct PeriodicBox {
  Vec3 lengths = Vec3::Ones();

  /// The image of `x` inside the box (each coordinate in [0, L)).
  Vec3 wrap(const Vec3& x) const;
  /// The shortest periodic image of the vector `d` (each component in [-L/2, L/2]).
  Vec3 minimum_image(const Vec3& d) const;
  double volume() const { return lengths.prod(); }
};

} // namespace entangle::geometry

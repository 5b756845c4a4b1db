#include "entangle/geometry/bspline.hpp"

namespace entangle::geometry {

SplinePoint bspline_span(const Vec3& p0, const Vec3& p1, const Vec3& p2, const Vec3& p3, double u) {
  // Uniform cubic B-spline basis: (1-u)^3/6, (3u^3 - 6u^2 + 4)/6, (-3u^3 + 3u^2 + 3u + 1)/6, u^3/6.
  const double u2 = u * u;
  const double u3 = u2 * u;
  const double v = 1.0 - u;
  SplinePoint out;
  out.position = (v * v * v * p0 + (3 * u3 - 6 * u2 + 4) * p1 +
                  (-3 * u3 + 3 * u2 + 3 * u + 1) * p2 + u3 * p3) /
                 6.0;
  out.first = (-v * v * p0 + (3 * u2 - 4 * u) * p1 + (-3 * u2 + 2 * u + 1) * p2 + u2 * p3) / 2.0;
  out.second = v * p0 + (3 * u - 2) * p1 + (-3 * u + 1) * p2 + u * p3;
  return out;
}

} // namespace entangle::geometry

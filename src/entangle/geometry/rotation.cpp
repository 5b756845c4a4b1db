#include "entangle/geometry/rotation.hpp"

#include <cmath>

namespace entangle::geometry {

Mat3 rotation_matrix(const Vec3& omega) {
  const double angle = omega.norm();
  Mat3 skew;
  skew << 0.0, -omega.z(), omega.y(), omega.z(), 0.0, -omega.x(), -omega.y(), omega.x(), 0.0;
  // Series for small angles keeps the formula exact to round-off near zero.
  double a = 1.0;
  double b = 0.5;
  if (angle > 1e-6) {
    a = std::sin(angle) / angle;
    b = (1.0 - std::cos(angle)) / (angle * angle);
  } else {
    const double a2 = angle * angle;
    a = 1.0 - a2 / 6.0;
    b = 0.5 - a2 / 24.0;
  }
  return Mat3::Identity() + a * skew + b * skew * skew;
}

Vec3 any_perpendicular(const Vec3& t) {
  const Vec3 a = t.cwiseAbs();
  Vec3 axis = Vec3::UnitX();
  if (a.y() < a.x() && a.y() <= a.z()) {
    axis = Vec3::UnitY();
  } else if (a.z() < a.x() && a.z() < a.y()) {
    axis = Vec3::UnitZ();
  }
  return (axis - axis.dot(t) * t).normalized();
}

Vec3 parallel_transport(const Vec3& v, const Vec3& from, const Vec3& to) {
  const Vec3 axis = from.cross(to);
  const double s = axis.norm();
  const double c = from.dot(to);
  if (s < 1e-14) {
    if (c > 0.0) return v;
    // Half turn about a perpendicular of `from`.
    const Vec3 p = any_perpendicular(from);
    return 2.0 * p.dot(v) * p - v;
  }
  return rotation_matrix(axis / s * std::atan2(s, c)) * v;
}

} // namespace entangle::geometry

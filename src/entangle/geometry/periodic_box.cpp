#include "entangle/geometry/periodic_box.hpp"

#include <cmath>

namespace entangle::geometry {

Vec3 PeriodicBox::wrap(const Vec3& x) const {
  Vec3 w;
  for (int k = 0; k < 3; ++k) {
    w(k) = x(k) - std::floor(x(k) / lengths(k)) * lengths(k);
    if (w(k) >= lengths(k)) w(k) -= lengths(k); // round-off at the upper face
  }
  return w;
}

Vec3 PeriodicBox::minimum_image(const Vec3& d) const {
  Vec3 m;
  for (int k = 0; k < 3; ++k) m(k) = d(k) - std::round(d(k) / lengths(k)) * lengths(k);
  return m;
}

} // namespace entangle::geometry

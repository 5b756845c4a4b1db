#pragma once
/// @file
/// Quadrature over the circular cross-section.

#include <vector>

namespace entangle::beam {

/// A point of the unit disk and its weight (the weights sum to pi).
struct SectionPoint {
  double xi1;
  double xi2;
  double weight;
};

/// Polar product rule on the unit disk: Gauss-Legendre in r (with the Jacobian r) times
/// `n_angular` equally spaced angles. Exact for polynomials in (xi1, xi2) of total degree
/// d <= min(2 n_radial - 2, n_angular - 1).
std::vector<SectionPoint> disk_quadrature(int n_radial, int n_angular);

/// Radon's seven-point rule on the unit disk: the centre (weight pi / 4) and six points at
/// radius sqrt(2/3) (weight pi / 8 each). Exact for polynomials of total degree d <= 5, one
/// more than the 3 x 6 polar rule with 7 points instead of 18.
std::vector<SectionPoint> radon_disk_rule();

/// The rule the beam element uses by default: Radon's seven points, exact to degree 5, which
/// covers the Green-Lagrange energy of a section whose strain is quadratic in (xi1, xi2)
/// (degree 4; on a straight reference the energy is that polynomial and the element equals the
/// one integrated by `disk_quadrature(3, 6)` to round-off).
const std::vector<SectionPoint>& default_section_rule();

} // namespace entangle::beam

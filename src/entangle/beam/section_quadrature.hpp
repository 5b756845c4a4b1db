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

/// The rule the beam element uses by default: 3 x 6 points, exact to degree 4, which covers
/// the Green-Lagrange energy of a section whose strain is quadratic in (xi1, xi2).
const std::vector<SectionPoint>& default_section_rule();

} // namespace entangle::beam

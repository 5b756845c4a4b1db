#include "entangle/beam/section_quadrature.hpp"

#include <cmath>
#include <numbers>
#include <stdexcept>

namespace entangle::beam {

namespace {

/// Gauss-Legendre nodes and weights on [-1, 1] by Newton on the Legendre polynomial.
void gauss_legendre(int n, std::vector<double>& nodes, std::vector<double>& weights) {
  nodes.assign(static_cast<std::size_t>(n), 0.0);
  weights.assign(static_cast<std::size_t>(n), 0.0);
  for (int i = 0; i < n; ++i) {
    double x = std::cos(std::numbers::pi * (i + 0.75) / (n + 0.5));
    double dp = 0.0;
    for (int it = 0; it < 100; ++it) {
      double p0 = 1.0;
      double p1 = x;
      for (int k = 2; k <= n; ++k) {
        const double p2 = ((2.0 * k - 1.0) * x * p1 - (k - 1.0) * p0) / k;
        p0 = p1;
        p1 = p2;
      }
      dp = n * (x * p1 - p0) / (x * x - 1.0);
      const double dx = p1 / dp;
      x -= dx;
      if (std::abs(dx) < 1e-16) break;
    }
    nodes[static_cast<std::size_t>(i)] = x;
    weights[static_cast<std::size_t>(i)] = 2.0 / ((1.0 - x * x) * dp * dp);
  }
}

} // namespace

std::vector<SectionPoint> disk_quadrature(int n_radial, int n_angular) {
  if (n_radial < 1 || n_angular < 1)
    throw std::invalid_argument("disk_quadrature: need >= 1 point");
  std::vector<double> nodes;
  std::vector<double> weights;
  gauss_legendre(n_radial, nodes, weights);
  std::vector<SectionPoint> points;
  points.reserve(static_cast<std::size_t>(n_radial * n_angular));
  for (int i = 0; i < n_radial; ++i) {
    // r in [0, 1]: r = (1 + x) / 2, dr = dx / 2; the Jacobian r of polar coordinates.
    const double r = 0.5 * (1.0 + nodes[static_cast<std::size_t>(i)]);
    const double wr = 0.5 * weights[static_cast<std::size_t>(i)] * r;
    for (int j = 0; j < n_angular; ++j) {
      // Offset by half a step so that no point sits on the xi1 axis (symmetric either way).
      const double angle = 2.0 * std::numbers::pi * (j + 0.5) / n_angular;
      points.push_back(
          {r * std::cos(angle), r * std::sin(angle), wr * 2.0 * std::numbers::pi / n_angular});
    }
  }
  return points;
}

std::vector<SectionPoint> radon_disk_rule() {
  std::vector<SectionPoint> points;
  points.reserve(7);
  points.push_back({0.0, 0.0, std::numbers::pi / 4.0});
  const double r = std::sqrt(2.0 / 3.0);
  for (int j = 0; j < 6; ++j) {
    // Off the xi1 axis by half a step, as the polar rule (the rule is exact either way).
    const double angle = std::numbers::pi * (j + 0.5) / 3.0;
    points.push_back({r * std::cos(angle), r * std::sin(angle), std::numbers::pi / 8.0});
  }
  return points;
}

const std::vector<SectionPoint>& default_section_rule() {
  static const std::vector<SectionPoint> rule = radon_disk_rule();
  return rule;
}

} // namespace entangle::beam

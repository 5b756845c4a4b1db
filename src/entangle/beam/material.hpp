#pragma once
/// @file
/// The fibre material: isotropic St Venant-Kirchhoff (second Piola-Kirchhoff stress linear in
/// the Green-Lagrange strain), seed eq. (7).

namespace entangle::beam {

/// Elastic constants of the fibres.
struct Material {
  double young_modulus = 1.0e4; ///< E, > 0
  double poisson_ratio = 0.3;   ///< nu, in [0, 0.5)

  /// Lame's first parameter lambda = E nu / ((1 + nu)(1 - 2 nu)).
  double lame_lambda() const {
    return young_modulus * poisson_ratio / ((1.0 + poisson_ratio) * (1.0 - 2.0 * poisson_ratio));
  }
  /// Shear modulus mu = G = E / (2 (1 + nu)).
  double shear_modulus() const { return young_modulus / (2.0 * (1.0 + poisson_ratio)); }
};

} // namespace entangle::beam

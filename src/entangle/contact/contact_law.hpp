#pragma once
/// @file
/// Contact-friction laws of the seed's section 4: the regularized penalty (eq. 14-16) and the
/// regularized Coulomb friction (eq. 17-18) as a return mapping with a stored elastic slip.
/// Pure functions.

#include "entangle/core/types.hpp"

namespace entangle::contact {

/// Regularized penalty: pressure p(gap) >= 0 with a quadratic branch for small
/// penetrations, so that dp/dgap is continuous at gap = 0 (seed eq. 14-16, with the seed's
/// negative threshold g_r written here as -regularization).
struct NormalLaw {
  double penalty = 1.0;         ///< k_N > 0 (force per length)
  double regularization = 1e-3; ///< length of the quadratic branch, > 0
};

/// The pressure and its stiffness dp/d(penetration) = -dp/dgap (both >= 0).
struct NormalResponse {
  double pressure = 0.0;
  double stiffness = 0.0;
};

/// Seed eq. (14) gap >= 0: p = 0; eq. (15) -g_r <= gap < 0: p = k gap^2 / (2 g_r);
/// eq. (16) gap < -g_r: p = k (-gap - g_r / 2).
NormalResponse normal_response(double gap, const NormalLaw& law);

/// The penalty's stored energy: the integral of the pressure over the penetration.
double normal_energy(double gap, const NormalLaw& law);

/// History of a contact element: the elastic (reversible) part of the tangential relative
/// displacement, and whether the last converged state slid.
struct FrictionState {
  Vec3 elastic_slip = Vec3::Zero();
  bool sliding = false;
};

/// The tangential force for a trial elastic slip, with its derivatives.
struct FrictionResponse {
  Vec3 force = Vec3::Zero();              ///< R_T, opposing the slip (acts on particle i as -force)
  Mat3 d_force_d_slip = Mat3::Zero();     ///< dR_T / d(trial elastic slip)
  Vec3 d_force_d_pressure = Vec3::Zero(); ///< dR_T / dp
  FrictionState state;                    ///< the updated history
};

/// Regularized Coulomb friction (seed eq. 17-18) as a return mapping: with the trial elastic
/// slip u = u_e,n + du_T, stick if |u| <= u_rev: R_T = (mu p / u_rev) u (eq. 17), else slip:
/// R_T = mu p u / |u| (eq. 18) and the elastic slip returns to u_rev u / |u|.
FrictionResponse friction_response(const Vec3& trial_elastic_slip, double pressure, double friction,
                                   double reversible_slip);

} // namespace entangle::contact

#include "entangle/contact/contact_law.hpp"

namespace entangle::contact {

NormalResponse normal_response(double gap, const NormalLaw& law) {
  if (gap >= 0.0) return {0.0, 0.0}; // eq. (14)
  const double penetration = -gap;
  const double k = law.penalty;
  const double g = law.regularization;
  if (penetration <= g)
    return {0.5 * k * penetration * penetration / g, k * penetration / g}; // eq. (15)
  return {k * (penetration - 0.5 * g), k};                                 // eq. (16)
}

double normal_energy(double gap, const NormalLaw& law) {
  if (gap >= 0.0) return 0.0;
  const double d = -gap;
  const double k = law.penalty;
  const double g = law.regularization;
  if (d <= g) return k * d * d * d / (6.0 * g);
  return k * (0.5 * d * d - 0.5 * g * d + g * g / 6.0);
}

FrictionResponse friction_response(const Vec3& u, double pressure, double friction,
                                   double reversible_slip) {
  FrictionResponse out;
  const double norm = u.norm();
  if (norm <= reversible_slip) {
    // Stick, eq. (17): an elastic spring of stiffness mu p / u_rev.
    const double k = friction * pressure / reversible_slip;
    out.force = k * u;
    out.d_force_d_slip = k * Mat3::Identity();
    out.d_force_d_pressure = (friction / reversible_slip) * u;
    out.state = {u, false};
    return out;
  }
  // Slip, eq. (18): the force saturates at mu p along the trial slip.
  const Vec3 t = u / norm;
  out.force = friction * pressure * t;
  out.d_force_d_slip = (friction * pressure / norm) * (Mat3::Identity() - t * t.transpose());
  out.d_force_d_pressure = friction * t;
  out.state = {reversible_slip * t, true};
  return out;
}

} // namespace entangle::contact

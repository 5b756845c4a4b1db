#include "entangle/contact/contact_element.hpp"

namespace entangle::contact {

Eigen::Matrix<double, 3, 18> particle_map(const Particle& p) {
  Eigen::Matrix<double, 3, 18> map = Eigen::Matrix<double, 3, 18>::Zero();
  const double shape[2] = {1.0 - p.s, p.s};
  for (int node = 0; node < 2; ++node) {
    map.block<3, 3>(0, 9 * node) = shape[node] * Mat3::Identity();
    map.block<3, 3>(0, 9 * node + 3) = shape[node] * p.xi1 * Mat3::Identity();
    map.block<3, 3>(0, 9 * node + 6) = shape[node] * p.xi2 * Mat3::Identity();
  }
  return map;
}

ContactOutput contact_element(const ContactInput& in, bool need_tangent) {
  ContactOutput out;
  // Relative placement of the particles: d = x_i - x_j = G q - offset, G = [P_i, -P_j].
  Eigen::Matrix<double, 3, 36> g;
  g.leftCols<18>() = particle_map(in.particle_i);
  g.rightCols<18>() = -particle_map(in.particle_j);
  const Vec3& n = in.normal;
  const Vec3 d = g * in.current - in.offset_j;
  // Seed eq. (11): the gap along the frozen normal.
  out.gap = n.dot(d);
  const NormalResponse normal = normal_response(out.gap, in.normal_law);
  out.pressure = normal.pressure;
  out.energy = normal_energy(out.gap, in.normal_law);
  const ContactVector b = g.transpose() * n; // d gap / dq
  // The normal reaction pushes i along +N: residual contribution -p dgap/dq.
  out.force = -normal.pressure * b;
  if (need_tangent) out.stiffness = normal.stiffness * (b * b.transpose());
  out.history = in.history;
  if (in.friction <= 0.0 || normal.pressure <= 0.0) {
    out.history = FrictionState{}; // out of contact: no memory of slip
    return out;
  }
  // Seed eq. (12): tangential relative displacement in this increment.
  const Mat3 tangent_projector = Mat3::Identity() - n * n.transpose();
  const Vec3 increment = (d - (g * in.start - in.offset_j_start));
  const Vec3 du_t = tangent_projector * increment;
  const Vec3 trial = tangent_projector * in.history.elastic_slip + du_t;
  const FrictionResponse f =
      friction_response(trial, normal.pressure, in.friction, in.reversible_slip);
  out.tangential_force = f.force;
  out.history = f.state;
  out.energy +=
      0.5 * in.friction * normal.pressure / in.reversible_slip * f.state.elastic_slip.squaredNorm();
  // Slip dissipation of the increment: R_T . (du_T - change of the elastic slip).
  out.dissipation =
      f.force.dot(du_t - (f.state.elastic_slip - tangent_projector * in.history.elastic_slip));
  const Eigen::Matrix<double, 3, 36> gt = tangent_projector * g; // d trial / dq
  out.force += gt.transpose() * f.force;
  if (need_tangent) {
    out.stiffness += gt.transpose() * f.d_force_d_slip * gt;
    // dR_T/dp dp/dq with dp/dq = -stiffness_N b^T: couples normal and tangential parts.
    out.stiffness -= normal.stiffness * (gt.transpose() * f.d_force_d_pressure) * b.transpose();
  }
  return out;
}

} // namespace entangle::contact

#include "entangle/contact/contact_element.hpp"

#include <cmath>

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

namespace {

/// The point of a section's border farthest along `direction`, for the normal gap: with the
/// section directors G = [g1 g2] at the particle's abscissa and v = G^T direction, the offset
/// G xi with xi = r v / |v| maximizes the offset's component along `direction` over the disk
/// |xi| <= r, which is then r |v|. Rotating the section in its plane leaves it in place (a
/// material particle on the border would turn away from the contact and relieve the
/// penetration, a spurious negative torsional stiffness of p r per element). Fills `xi` and,
/// for the tangent, the 2 x 18 map J = dv/dq and r / |v|; returns false where the section is
/// (nearly) edge-on to the direction (|v| < 1e-6: the frozen particle is kept).
bool support_particle(const Eigen::Matrix<double, 18, 1>& q, const Particle& frozen,
                      const Vec3& direction, Particle& support, Eigen::Matrix<double, 2, 18>& j,
                      double& r_over_v) {
  const double radius = std::hypot(frozen.xi1, frozen.xi2);
  const double shape[2] = {1.0 - frozen.s, frozen.s};
  j.setZero();
  for (int node = 0; node < 2; ++node) {
    j.block<1, 3>(0, 9 * node + 3) = shape[node] * direction.transpose();
    j.block<1, 3>(1, 9 * node + 6) = shape[node] * direction.transpose();
  }
  const Eigen::Vector2d v(j.row(0) * q, j.row(1) * q);
  const double norm = v.norm();
  if (!(radius > 0.0) || !(norm > 1e-6)) return false;
  support = {frozen.s, radius * v(0) / norm, radius * v(1) / norm};
  r_over_v = radius / norm;
  return true;
}

} // namespace

ContactOutput contact_element(const ContactInput& in, bool need_tangent) {
  ContactOutput out;
  const Vec3& n = in.normal;
  // The normal gap (seed eq. 11) between the support points of the two sections along the
  // frozen normal: i's border facing -N, j's facing +N.
  const Eigen::Matrix<double, 18, 1> qi = in.current.head<18>();
  const Eigen::Matrix<double, 18, 1> qj = in.current.tail<18>();
  Particle support_i = in.particle_i, support_j = in.particle_j;
  Eigen::Matrix<double, 2, 18> ji, jj;
  double ri_over_v = 0.0, rj_over_v = 0.0;
  const bool follow_i = support_particle(qi, in.particle_i, -n, support_i, ji, ri_over_v);
  const bool follow_j = support_particle(qj, in.particle_j, n, support_j, jj, rj_over_v);
  Eigen::Matrix<double, 3, 36> g_normal;
  g_normal.leftCols<18>() = particle_map(support_i);
  g_normal.rightCols<18>() = -particle_map(support_j);
  out.gap = n.dot(g_normal * in.current - in.offset_j);
  const NormalResponse normal = normal_response(out.gap, in.normal_law);
  out.pressure = normal.pressure;
  out.energy = normal_energy(out.gap, in.normal_law);
  const ContactVector b = g_normal.transpose() * n; // d gap / dq
  // The normal reaction pushes i along +N: residual contribution -p dgap/dq.
  out.force = -normal.pressure * b;
  // Out of contact (gap >= 0) the element has no stiffness: the zero it was built with.
  if (need_tangent && normal.stiffness != 0.0) {
    out.stiffness = normal.stiffness * (b * b.transpose());
    // The gap is -r |v| in each section's unknowns: -p d2gap/dq2 = p r / |v| J^T (I - vv^T) J.
    if (normal.pressure > 0.0) {
      const auto add = [&](bool follow, const Eigen::Matrix<double, 2, 18>& j, const Particle& sp,
                           double r_over_v, int offset) {
        if (!follow) return;
        const Eigen::Vector2d unit = Eigen::Vector2d(sp.xi1, sp.xi2).normalized();
        const Eigen::Matrix2d projector = Eigen::Matrix2d::Identity() - unit * unit.transpose();
        out.stiffness.block<18, 18>(offset, offset) +=
            normal.pressure * r_over_v * (j.transpose() * projector * j);
      };
      add(follow_i, ji, support_i, ri_over_v, 0);
      add(follow_j, jj, support_j, rj_over_v, 18);
    }
  }
  // Relative placement of the material particles (frozen): d = x_i - x_j = G q - offset,
  // G = [P_i, -P_j], for the tangential relative displacement.
  Eigen::Matrix<double, 3, 36> g;
  g.leftCols<18>() = particle_map(in.particle_i);
  g.rightCols<18>() = -particle_map(in.particle_j);
  const Vec3 d = g * in.current - in.offset_j;
  out.separation = d;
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

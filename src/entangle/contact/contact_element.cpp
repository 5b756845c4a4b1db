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

/// A particle's placement as the six weights of its element's nodal vectors (x0a, g1a, g2a,
/// x0b, g1b, g2b): x = sum_m c_m q_m, the rows of particle_map without its zeros; negated for
/// element j, whose particle enters the relative placement x_i - x_j with a minus sign.
using Weights = Eigen::Matrix<double, 6, 1>;
Weights weights(const Particle& p, double sign) {
  const double a = sign * (1.0 - p.s);
  const double b = sign * p.s;
  Weights c;
  c << a, a * p.xi1, a * p.xi2, b, b * p.xi1, b * p.xi2;
  return c;
}

/// sum_m c_m q_m over an element's six nodal vectors.
Vec3 placement(const Weights& c, const Eigen::Matrix<double, 18, 1>& q) {
  Vec3 x = Vec3::Zero();
  for (int m = 0; m < 6; ++m) x += c(m) * q.segment<3>(3 * m);
  return x;
}

/// The point of a section's border farthest along `direction`, for the normal gap: with the
/// section directors G = [g1 g2] at the particle's abscissa and v = G^T direction, the offset
/// G xi with xi = r v / |v| maximizes the offset's component along `direction` over the disk
/// |xi| <= r, which is then r |v|. Rotating the section in its plane leaves it in place (a
/// material particle on the border would turn away from the contact and relieve the
/// penetration, a spurious negative torsional stiffness of p r per element). Fills `xi` and,
/// for the tangent, r / |v|; returns false where the section is (nearly) edge-on to the
/// direction (|v| < 1e-6: the frozen particle is kept). v = J q with J = dv/dq the 2 x 18 map
/// whose rows hold N_a direction^T and N_b direction^T on g1 (row 0) and g2 (row 1).
bool support_particle(const Eigen::Matrix<double, 18, 1>& q, const Particle& frozen,
                      const Vec3& direction, Particle& support, double& r_over_v) {
  const double radius = std::hypot(frozen.xi1, frozen.xi2);
  const double shape[2] = {1.0 - frozen.s, frozen.s};
  Eigen::Vector2d v = Eigen::Vector2d::Zero();
  for (int node = 0; node < 2; ++node) {
    v(0) += shape[node] * direction.dot(q.segment<3>(9 * node + 3));
    v(1) += shape[node] * direction.dot(q.segment<3>(9 * node + 6));
  }
  const double norm = v.norm();
  if (!(radius > 0.0) || !(norm > 1e-6)) return false;
  support = {frozen.s, radius * v(0) / norm, radius * v(1) / norm};
  r_over_v = radius / norm;
  return true;
}

/// The support point's part of the tangent, -p d2gap/dq2 = p r / |v| J^T (I - u u^T) J with
/// u the unit offset of the support point in the section plane: I - u u^T = w w^T with w = u
/// turned by 90 degrees, so the block is p r / |v| a a^T with a = J^T w (18, six of them zero).
void add_support_stiffness(ContactMatrix& stiffness, int offset, const Particle& support,
                           const Vec3& direction, double pressure_r_over_v) {
  const Eigen::Vector2d unit = Eigen::Vector2d(support.xi1, support.xi2).normalized();
  const Eigen::Vector2d w(-unit(1), unit(0));
  const double shape[2] = {1.0 - support.s, support.s};
  Eigen::Matrix<double, 18, 1> a = Eigen::Matrix<double, 18, 1>::Zero();
  for (int node = 0; node < 2; ++node) {
    a.segment<3>(9 * node + 3) = (shape[node] * w(0)) * direction;
    a.segment<3>(9 * node + 6) = (shape[node] * w(1)) * direction;
  }
  stiffness.block<18, 18>(offset, offset).noalias() += (pressure_r_over_v * a) * a.transpose();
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
  double ri_over_v = 0.0, rj_over_v = 0.0;
  const bool follow_i = support_particle(qi, in.particle_i, -n, support_i, ri_over_v);
  const bool follow_j = support_particle(qj, in.particle_j, n, support_j, rj_over_v);
  // The relative placement x_i - x_j of the support points is sum_m c_m q_m over the 12 nodal
  // vectors of the two elements (c: the weights of i, then minus those of j).
  const Weights ci = weights(support_i, 1.0);
  const Weights cj = weights(support_j, -1.0);
  out.gap = n.dot(placement(ci, qi) + placement(cj, qj) - in.offset_j);
  const NormalResponse normal = normal_response(out.gap, in.normal_law);
  out.pressure = normal.pressure;
  out.energy = normal_energy(out.gap, in.normal_law);
  ContactVector b; // d gap / dq: c_m N on each nodal vector
  for (int m = 0; m < 6; ++m) {
    b.segment<3>(3 * m) = ci(m) * n;
    b.segment<3>(18 + 3 * m) = cj(m) * n;
  }
  // The normal reaction pushes i along +N: residual contribution -p dgap/dq.
  out.force = -normal.pressure * b;
  // Out of contact (gap >= 0) the element has no stiffness: the zero it was built with.
  if (need_tangent && normal.stiffness != 0.0) {
    out.stiffness.noalias() = (normal.stiffness * b) * b.transpose();
    // The gap is -r |v| in each section's unknowns: -p d2gap/dq2 = p r / |v| J^T (I - vv^T) J.
    if (normal.pressure > 0.0) {
      if (follow_i)
        add_support_stiffness(out.stiffness, 0, support_i, -n, normal.pressure * ri_over_v);
      if (follow_j)
        add_support_stiffness(out.stiffness, 18, support_j, n, normal.pressure * rj_over_v);
    }
  }
  // Relative placement of the material particles (frozen): d = x_i - x_j = G q - offset,
  // G = [P_i, -P_j], for the tangential relative displacement; G's weights fi, fj.
  const Weights fi = weights(in.particle_i, 1.0);
  const Weights fj = weights(in.particle_j, -1.0);
  const Vec3 d = placement(fi, qi) + placement(fj, qj) - in.offset_j;
  out.separation = d;
  out.history = in.history;
  if (in.friction <= 0.0 || normal.pressure <= 0.0) {
    out.history = FrictionState{}; // out of contact: no memory of slip
    return out;
  }
  // Seed eq. (12): tangential relative displacement in this increment.
  const Mat3 tangent_projector = Mat3::Identity() - n * n.transpose();
  const Vec3 d_start =
      placement(fi, in.start.head<18>()) + placement(fj, in.start.tail<18>()) - in.offset_j_start;
  const Vec3 du_t = tangent_projector * (d - d_start);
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
  // d trial / dq = T G: on nodal vector m the 3 x 3 block c_m T (T the tangent projector), so
  // G^T T^T X T G has the blocks c_m c_m' T X T.
  Eigen::Matrix<double, 12, 1> c;
  c << fi, fj;
  const Vec3 t_force = tangent_projector * f.force;
  for (int m = 0; m < 12; ++m) out.force.segment<3>(3 * m) += c(m) * t_force;
  if (need_tangent) {
    const Mat3 slip_block = tangent_projector * f.d_force_d_slip * tangent_projector;
    // dR_T/dp dp/dq with dp/dq = -stiffness_N b^T: couples normal and tangential parts.
    const Vec3 pressure_column = normal.stiffness * (tangent_projector * f.d_force_d_pressure);
    for (int col = 0; col < 12; ++col) {
      const double cb = col < 6 ? ci(col) : cj(col - 6);
      const Mat3 coupling = pressure_column * (cb * n).transpose();
      for (int row = 0; row < 12; ++row)
        out.stiffness.block<3, 3>(3 * row, 3 * col) +=
            (c(row) * c(col)) * slip_block - c(row) * coupling;
    }
  }
  return out;
}

} // namespace entangle::contact

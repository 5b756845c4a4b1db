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

/// The skew matrix of a: [a] b = a x b.
Mat3 skew(const Vec3& a) {
  Mat3 s;
  s << 0.0, -a.z(), a.y(), a.z(), 0.0, -a.x(), -a.y(), a.x(), 0.0;
  return s;
}

/// For a support point that follows the normal (ContactInput::follow_normal), its turn with
/// the section and with the normal: with w the unit in-plane direction square to the support
/// offset, t = G w at the support point's abscissa and a = J^T w (the support stiffness's a),
/// the support offset G xi moves by r / |v| t (a^T dq + t^T d direction).
Vec3 support_turn(const Eigen::Matrix<double, 18, 1>& q, const Particle& support) {
  const Eigen::Vector2d unit = Eigen::Vector2d(support.xi1, support.xi2).normalized();
  const double shape[2] = {1.0 - support.s, support.s};
  Vec3 t = Vec3::Zero();
  for (int node = 0; node < 2; ++node)
    t += shape[node] *
         (-unit(1) * q.segment<3>(9 * node + 3) + unit(0) * q.segment<3>(9 * node + 6));
  return t;
}

/// a = J^T w for a support point: w the unit in-plane direction square to its offset, J the
/// 2 x 18 map from the element's unknowns to v = G^T direction (18 entries, six of them zero).
Eigen::Matrix<double, 18, 1> support_a(const Particle& support, const Vec3& direction) {
  const Eigen::Vector2d unit = Eigen::Vector2d(support.xi1, support.xi2).normalized();
  const double shape[2] = {1.0 - support.s, support.s};
  Eigen::Matrix<double, 18, 1> a = Eigen::Matrix<double, 18, 1>::Zero();
  for (int node = 0; node < 2; ++node) {
    a.segment<3>(9 * node + 3) = (shape[node] * -unit(1)) * direction;
    a.segment<3>(9 * node + 6) = (shape[node] * unit(0)) * direction;
  }
  return a;
}

/// The support point's part of the tangent, -p d2gap/dq2 = p r / |v| J^T (I - u u^T) J with
/// u the unit offset of the support point in the section plane: I - u u^T = w w^T with w = u
/// turned by 90 degrees, so the block is p r / |v| a a^T with a = J^T w (support_a).
void add_support_stiffness(ContactMatrix& stiffness, int offset, const Particle& support,
                           const Vec3& direction, double pressure_r_over_v) {
  const Eigen::Matrix<double, 18, 1> a = support_a(support, direction);
  stiffness.block<18, 18>(offset, offset).noalias() += (pressure_r_over_v * a) * a.transpose();
}

/// A normal that follows the element chords (ContactInput::follow_normal): n = sigma m / |m|,
/// m = e_i x e_j.
struct FollowedNormal {
  Vec3 ei, ej, m;
  double m_norm = 0.0;
  double sigma = 1.0;
};

} // namespace

ContactOutput contact_element(const ContactInput& in, bool need_tangent) {
  ContactOutput out;
  contact_element(in, need_tangent, out);
  return out;
}

void contact_element(const ContactInput& in, bool need_tangent, ContactOutput& out) {
  // Every field but the stiffness, which is written where it is computed (below).
  out.gap = 0.0;
  out.pressure = 0.0;
  out.tangential_force.setZero();
  out.force.setZero();
  out.history = FrictionState{};
  out.dissipation = 0.0;
  out.energy = 0.0;
  const Eigen::Matrix<double, 18, 1> qi = in.current.head<18>();
  const Eigen::Matrix<double, 18, 1> qj = in.current.tail<18>();
  // The normal: frozen, or the common perpendicular of the chords now, on the frozen side.
  Vec3 n = in.normal;
  FollowedNormal fn;
  bool followed = false;
  if (in.follow_normal) {
    fn.ei = qi.segment<3>(9) - qi.head<3>();
    fn.ej = qj.segment<3>(9) - qj.head<3>();
    fn.m = fn.ei.cross(fn.ej);
    fn.m_norm = fn.m.norm();
    if (fn.m_norm > kFollowedSine * fn.ei.norm() * fn.ej.norm()) {
      fn.sigma = fn.m.dot(in.normal) < 0.0 ? -1.0 : 1.0;
      n = (fn.sigma / fn.m_norm) * fn.m;
      followed = true;
    }
  }
  out.normal = n;
  // The normal gap (seed eq. 11) between the support points of the two sections along the
  // normal: i's border facing -N, j's facing +N.
  Particle support_i = in.particle_i, support_j = in.particle_j;
  double ri_over_v = 0.0, rj_over_v = 0.0;
  const bool follow_i = support_particle(qi, in.particle_i, -n, support_i, ri_over_v);
  const bool follow_j = support_particle(qj, in.particle_j, n, support_j, rj_over_v);
  // The relative placement x_i - x_j of the support points is sum_m c_m q_m over the 12 nodal
  // vectors of the two elements (c: the weights of i, then minus those of j).
  const Weights ci = weights(support_i, 1.0);
  const Weights cj = weights(support_j, -1.0);
  const Vec3 separation_s = placement(ci, qi) + placement(cj, qj) - in.offset_j; // D
  out.gap = n.dot(separation_s);
  const NormalResponse normal = normal_response(out.gap, in.normal_law);
  out.pressure = normal.pressure;
  out.energy = normal_energy(out.gap, in.normal_law);
  ContactVector b; // d gap / dq at a fixed normal: c_m N on each nodal vector
  for (int m = 0; m < 6; ++m) {
    b.segment<3>(3 * m) = ci(m) * n;
    b.segment<3>(18 + 3 * m) = cj(m) * n;
  }
  // A followed normal: gap = n(q) . D, with D the support points' separation (their own
  // motion with n drops out of the first derivative: they maximize the borders' reach along
  // n), so d gap / dq = b + Nq^T D with Nq = dn/dq = sigma / |m| P dm/dq on the chords' ends
  // (P = I - n n^T). Only D's part across n counts: the offset of the support points across
  // the normal times its turn.
  // Nq is nonzero on the x0 of the four nodes alone (the chords' ends a_i, b_i, a_j, b_j at
  // kChordEnds): nc holds those 3 x 3 blocks, nc = ne E with e = E (x0 of the ends).
  static constexpr int kChordEnds[4] = {0, 9, 18, 27};
  Eigen::Matrix<double, 3, 6> me;  // dm / d(e_i, e_j)
  Eigen::Matrix<double, 3, 12> nc; // dn / d(x0 of the chords' ends)
  ContactVector grad = b;
  if (followed) {
    me << -skew(fn.ej), skew(fn.ei);
    const Mat3 projector = Mat3::Identity() - n * n.transpose();
    const Eigen::Matrix<double, 3, 6> ne = (fn.sigma / fn.m_norm) * projector * me;
    nc << -ne.leftCols<3>(), ne.leftCols<3>(), -ne.rightCols<3>(), ne.rightCols<3>();
    const Eigen::Matrix<double, 12, 1> turn = nc.transpose() * separation_s;
    for (int e = 0; e < 4; ++e) grad.segment<3>(kChordEnds[e]) += turn.segment<3>(3 * e);
  }
  // The normal reaction pushes i along +N: residual contribution -p dgap/dq.
  out.force = -normal.pressure * grad;
  // Out of contact (gap >= 0) the element has no stiffness: the zero it was built with.
  // Written wherever the element presses (the in-place variant leaves it as it was elsewhere).
  if (need_tangent && (normal.stiffness != 0.0 || normal.pressure > 0.0)) {
    out.stiffness.noalias() = (normal.stiffness * grad) * grad.transpose();
    // The gap is -r |v| in each section's unknowns: -p d2gap/dq2 = p r / |v| J^T (I - vv^T) J.
    if (normal.pressure > 0.0) {
      if (follow_i)
        add_support_stiffness(out.stiffness, 0, support_i, -n, normal.pressure * ri_over_v);
      if (follow_j)
        add_support_stiffness(out.stiffness, 18, support_j, n, normal.pressure * rj_over_v);
    }
    if (normal.pressure > 0.0 && followed) {
      // The rest of -p d2gap/dq2 for a followed normal, gap = phi(q, n(q)) with
      // phi = n . D(q, n): B^T Nq + Nq^T B + Nq^T phi_nn Nq + D . d2n/dq2, B = dD/dq at a
      // fixed n: the support weights' identity blocks, plus the support points' turn with
      // their sections (r / |v| t a^T, signed as each enters D); phi_nn = dD/dn their turn
      // with the normal. In the chord ends' columns: x = B^T nc (36 x 12) and y (12 x 12).
      Eigen::Matrix<double, 36, 12> x;
      for (int m = 0; m < 6; ++m) {
        x.middleRows<3>(3 * m) = ci(m) * nc;
        x.middleRows<3>(18 + 3 * m) = cj(m) * nc;
      }
      Mat3 dd_dn = Mat3::Zero();
      if (follow_i) {
        const Vec3 t = support_turn(qi, support_i);
        x.topRows<18>().noalias() += support_a(support_i, -n) * (ri_over_v * (t.transpose() * nc));
        dd_dn.noalias() -= (ri_over_v * t) * t.transpose();
      }
      if (follow_j) {
        const Vec3 t = support_turn(qj, support_j);
        x.bottomRows<18>().noalias() -=
            support_a(support_j, n) * (rj_over_v * (t.transpose() * nc));
        dd_dn.noalias() -= (rj_over_v * t) * t.transpose();
      }
      Eigen::Matrix<double, 12, 12> y = nc.transpose() * dd_dn * nc;
      // D . d2n/dq2 on the chords' ends: psi(e) = sigma D . m / |m|, with
      // d2psi/dm2 = -(P D n^T + n (P D)^T + (D . n) P) / |m|^2 and dpsi/dm = sigma P D / |m|
      // on m's own second derivative (d2(a . m)/de_i de_j = -[a]).
      const Vec3& d = separation_s;
      const Mat3 projector = Mat3::Identity() - n * n.transpose();
      const Vec3 pd = projector * d;
      const Mat3 hm = -(pd * n.transpose() + n * pd.transpose() + d.dot(n) * projector) /
                      (fn.m_norm * fn.m_norm);
      Eigen::Matrix<double, 6, 6> he = me.transpose() * hm * me;
      const Mat3 am = skew((fn.sigma / fn.m_norm) * pd);
      he.block<3, 3>(0, 3) -= am;
      he.block<3, 3>(3, 0) += am;
      // e = E (ends): e_i = b_i - a_i, e_j = b_j - a_j.
      for (int r = 0; r < 2; ++r)
        for (int c = 0; c < 2; ++c) {
          const Mat3 block = he.block<3, 3>(3 * r, 3 * c);
          y.block<3, 3>(6 * r + 3, 6 * c + 3) += block;
          y.block<3, 3>(6 * r, 6 * c) += block;
          y.block<3, 3>(6 * r + 3, 6 * c) -= block;
          y.block<3, 3>(6 * r, 6 * c + 3) -= block;
        }
      const double p = normal.pressure;
      for (int e = 0; e < 4; ++e) {
        out.stiffness.middleCols<3>(kChordEnds[e]).noalias() -= p * x.middleCols<3>(3 * e);
        out.stiffness.middleRows<3>(kChordEnds[e]).noalias() -=
            p * x.middleCols<3>(3 * e).transpose();
        for (int f = 0; f < 4; ++f)
          out.stiffness.block<3, 3>(kChordEnds[e], kChordEnds[f]) -=
              p * y.block<3, 3>(3 * e, 3 * f);
      }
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
    return;
  }
  // Seed eq. (12): tangential relative displacement in this increment, in the plane of the
  // frozen normal (a followed one only measures the gap).
  const Vec3& n0 = in.normal;
  const Mat3 tangent_projector = Mat3::Identity() - n0 * n0.transpose();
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
    if (followed) {
      // -G^T T dR_T/dp  (dp/dq = -stiffness_N grad^T).
      ContactVector column;
      for (int row = 0; row < 12; ++row) column.segment<3>(3 * row) = c(row) * pressure_column;
      out.stiffness.noalias() -= column * grad.transpose();
      for (int col = 0; col < 12; ++col)
        for (int row = 0; row < 12; ++row)
          out.stiffness.block<3, 3>(3 * row, 3 * col) += (c(row) * c(col)) * slip_block;
    } else {
      for (int col = 0; col < 12; ++col) {
        const double cb = col < 6 ? ci(col) : cj(col - 6);
        const Mat3 coupling = pressure_column * (cb * n).transpose();
        for (int row = 0; row < 12; ++row)
          out.stiffness.block<3, 3>(3 * row, 3 * col) +=
              (c(row) * c(col)) * slip_block - c(row) * coupling;
      }
    }
  }
}

} // namespace entangle::contact

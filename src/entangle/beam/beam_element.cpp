#include "entangle/beam/beam_element.hpp"

#include <Eigen/Dense>

#include <array>
#include <cmath>
#include <stdexcept>

namespace entangle::beam {

namespace {

using Mat36 = Eigen::Matrix<double, 3, 6>;
using Mat6 = Eigen::Matrix<double, 6, 6>;
using Mat6x18 = Eigen::Matrix<double, 6, 18>;
using Row18 = Eigen::Matrix<double, 1, 18>;
using Vec6 = Eigen::Matrix<double, 6, 1>;

constexpr int kMaxSectionPoints = 64;
// Voigt order of the strain: the two section directions 0, 1, then the axis 2, then the
// engineering shears (1,2), (0,2), (0,1).
constexpr int kAxial = 2;
constexpr std::array<std::array<int, 2>, 6> kVoigtPairs{
    {{0, 0}, {1, 1}, {2, 2}, {1, 2}, {0, 2}, {0, 1}}};

/// St Venant-Kirchhoff elasticity in convected components, as a 6 x 6 Voigt matrix acting on
/// engineering strains: C^{ijkl} = lambda G^ij G^kl + mu (G^ik G^jl + G^il G^jk).
Mat6 voigt_elasticity(const Eigen::Matrix3d& ginv, double lambda, double mu) {
  Mat6 d;
  for (int a = 0; a < 6; ++a) {
    const int i = kVoigtPairs[a][0];
    const int j = kVoigtPairs[a][1];
    for (int b = a; b < 6; ++b) {
      const int k = kVoigtPairs[b][0];
      const int l = kVoigtPairs[b][1];
      d(a, b) = lambda * ginv(i, j) * ginv(k, l) +
                mu * (ginv(i, k) * ginv(j, l) + ginv(i, l) * ginv(j, k));
      d(b, a) = d(a, b);
    }
  }
  return d;
}

/// Convected base vectors (columns) of the placement: g_i = sum_A C(i, A) v_A.
Eigen::Matrix3d base_vectors(const Mat36& coeff, const ElementVector& q) {
  Eigen::Matrix3d g = Eigen::Matrix3d::Zero();
  for (int a = 0; a < 6; ++a) {
    const Eigen::Vector3d v = q.segment<3>(3 * a);
    for (int i = 0; i < 3; ++i) g.col(i) += coeff(i, a) * v;
  }
  return g;
}

} // namespace

ElementOutput beam_element(const ElementVector& reference, const ElementVector& current,
                           double radius, const Material& material, Need need,
                           const std::vector<SectionPoint>& rule) {
  const int n_points = static_cast<int>(rule.size());
  if (n_points > kMaxSectionPoints)
    throw std::invalid_argument("beam_element: section rule too large");
  const double length = (reference.segment<3>(9) - reference.segment<3>(0)).norm();
  const double lambda = material.lame_lambda();
  const double mu = material.shear_modulus();
  const double young = material.young_modulus;

  // One Gauss point at the middle of the element (reduced integration along the axis).
  const double shape_a = 0.5;
  const double shape_b = 0.5;
  const double dshape_a = -1.0 / length;
  const double dshape_b = 1.0 / length;

  std::array<Mat36, kMaxSectionPoints> coeff;
  std::array<Vec6, kMaxSectionPoints> strain;
  std::array<double, kMaxSectionPoints> weight;
  std::array<Eigen::Matrix3d, kMaxSectionPoints> ginv;
  std::array<Eigen::Matrix3d, kMaxSectionPoints> base;

  double weight_sum = 0.0;
  double axial_mean = 0.0;
  for (int p = 0; p < n_points; ++p) {
    const double xi1 = radius * rule[p].xi1;
    const double xi2 = radius * rule[p].xi2;
    Mat36& c = coeff[p];
    c.setZero();
    c(0, 1) = shape_a;
    c(0, 4) = shape_b;
    c(1, 2) = shape_a;
    c(1, 5) = shape_b;
    c(2, 0) = dshape_a;
    c(2, 1) = xi1 * dshape_a;
    c(2, 2) = xi2 * dshape_a;
    c(2, 3) = dshape_b;
    c(2, 4) = xi1 * dshape_b;
    c(2, 5) = xi2 * dshape_b;
    const Eigen::Matrix3d big_g = base_vectors(c, reference);
    const Eigen::Matrix3d metric_ref = big_g.transpose() * big_g;
    base[p] = base_vectors(c, current);
    const Eigen::Matrix3d metric = base[p].transpose() * base[p];
    const Eigen::Matrix3d green = 0.5 * (metric - metric_ref);
    for (int a = 0; a < 6; ++a) {
      const int i = kVoigtPairs[a][0];
      const int j = kVoigtPairs[a][1];
      strain[p](a) = (i == j ? 1.0 : 2.0) * green(i, j);
    }
    ginv[p] = metric_ref.inverse();
    weight[p] = length * rule[p].weight * radius * radius * std::sqrt(metric_ref.determinant());
    weight_sum += weight[p];
    axial_mean += weight[p] * strain[p](kAxial);
  }
  axial_mean /= weight_sum;

  ElementOutput out;
  std::array<Mat6x18, kMaxSectionPoints> bmat;
  std::array<Vec6, kMaxSectionPoints> stress;
  std::array<Mat6, kMaxSectionPoints> elasticity;
  std::array<double, kMaxSectionPoints> fluct_modulus;
  Row18 bmat_axial_mean = Row18::Zero();
  double stress_axial_mean = 0.0;
  double fluct_stress_mean = 0.0;

  for (int p = 0; p < n_points; ++p) {
    // Strain with the axial component replaced by its section mean (the split of the law).
    Vec6 strain_mean_axial = strain[p];
    strain_mean_axial(kAxial) = axial_mean;
    elasticity[p] = voigt_elasticity(ginv[p], lambda, mu);
    const Vec6 s = elasticity[p] * strain_mean_axial;
    fluct_modulus[p] = young * ginv[p](2, 2) * ginv[p](2, 2);
    const double fluct = strain[p](kAxial) - axial_mean;
    out.energy +=
        weight[p] * (0.5 * strain_mean_axial.dot(s) + 0.5 * fluct_modulus[p] * fluct * fluct);
    if (need == Need::energy) continue;
    stress[p] = s;
    stress_axial_mean += weight[p] * s(kAxial);
    fluct_stress_mean += weight[p] * fluct_modulus[p] * fluct;
    // B: derivative of the engineering strains with respect to the 18 unknowns.
    const Mat36& c = coeff[p];
    const Eigen::Matrix3d& g = base[p];
    Mat6x18& b = bmat[p];
    for (int a = 0; a < 6; ++a) {
      const int i = kVoigtPairs[a][0];
      const int j = kVoigtPairs[a][1];
      for (int node_vec = 0; node_vec < 6; ++node_vec) {
        const Eigen::Vector3d row =
            (i == j) ? Eigen::Vector3d(c(i, node_vec) * g.col(i))
                     : Eigen::Vector3d(c(i, node_vec) * g.col(j) + c(j, node_vec) * g.col(i));
        b.block<1, 3>(a, 3 * node_vec) = row.transpose();
      }
    }
    bmat_axial_mean += weight[p] * b.row(kAxial);
  }
  if (need == Need::energy) return out;
  bmat_axial_mean /= weight_sum;
  stress_axial_mean /= weight_sum;
  fluct_stress_mean /= weight_sum;

  Mat6 geometric = Mat6::Zero();
  for (int p = 0; p < n_points; ++p) {
    const double fluct = strain[p](kAxial) - axial_mean;
    // Effective stress conjugate to the strain at this point (derivation in docs/theory.md).
    Vec6 s_eff = stress[p];
    s_eff(kAxial) = stress_axial_mean + fluct_modulus[p] * fluct - fluct_stress_mean;
    out.force.noalias() += weight[p] * bmat[p].transpose() * s_eff;
    if (need != Need::tangent) continue;
    Mat6x18 b_hat = bmat[p];
    b_hat.row(kAxial) = bmat_axial_mean;
    const Row18 b_fluct = bmat[p].row(kAxial) - bmat_axial_mean;
    out.stiffness.noalias() += weight[p] * (b_hat.transpose() * (elasticity[p] * b_hat));
    out.stiffness.noalias() += (weight[p] * fluct_modulus[p]) * (b_fluct.transpose() * b_fluct);
    Eigen::Matrix3d t;
    t << s_eff(0), s_eff(5), s_eff(4), s_eff(5), s_eff(1), s_eff(3), s_eff(4), s_eff(3), s_eff(2);
    geometric.noalias() += weight[p] * (coeff[p].transpose() * t * coeff[p]);
  }
  if (need == Need::tangent) {
    for (int a = 0; a < 6; ++a)
      for (int b = 0; b < 6; ++b)
        out.stiffness.block<3, 3>(3 * a, 3 * b).diagonal().array() += geometric(a, b);
  }
  return out;
}

} // namespace entangle::beam

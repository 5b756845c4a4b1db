#include "entangle/beam/beam_element.hpp"

#include <Eigen/Dense>

#include <array>
#include <cmath>
#include <cstddef>
#include <stdexcept>

namespace entangle::beam {

namespace {

using Mat6 = Eigen::Matrix<double, 6, 6>;
using Vec6 = Eigen::Matrix<double, 6, 1>;
using Mat5 = Eigen::Matrix<double, 5, 5>;
// The element's strains depend on the nodal unknowns only through five vectors, its *section
// coordinates* y = (M1, M2, D0, D1, D2): the directors at the Gauss point M1 = (g1a + g1b) / 2,
// M2 = (g2a + g2b) / 2 and the derivatives along the axis D0 = (x0b - x0a) / l,
// D1 = (g1b - g1a) / l, D2 = (g2b - g2a) / l. The base at the section point (xi1, xi2) is
// g_1 = M1, g_2 = M2, g_3 = D0 + xi1 D1 + xi2 D2. The kernel works on those 15 numbers (the
// mean centroid does not enter: a translation) and maps back to the 18 unknowns at the end.
constexpr int kY = 15;
using MatY = Eigen::Matrix<double, 6, kY>;
using RowY = Eigen::Matrix<double, 1, kY>;
using VecY = Eigen::Matrix<double, kY, 1>;
using StiffnessY = Eigen::Matrix<double, kY, kY>;
enum : int { kM1 = 0, kM2 = 3, kD0 = 6, kD1 = 9, kD2 = 12 };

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

/// The section coordinates of an element state q = (x0a, g1a, g2a, x0b, g1b, g2b).
VecY section_coordinates(const ElementVector& q, double length) {
  VecY y;
  y.segment<3>(kM1) = 0.5 * (q.segment<3>(3) + q.segment<3>(12));
  y.segment<3>(kM2) = 0.5 * (q.segment<3>(6) + q.segment<3>(15));
  y.segment<3>(kD0) = (q.segment<3>(9) - q.segment<3>(0)) / length;
  y.segment<3>(kD1) = (q.segment<3>(12) - q.segment<3>(3)) / length;
  y.segment<3>(kD2) = (q.segment<3>(15) - q.segment<3>(6)) / length;
  return y;
}

/// Convected base vectors (columns) at the section point (xi1, xi2).
Eigen::Matrix3d base_vectors(const VecY& y, double xi1, double xi2) {
  Eigen::Matrix3d g;
  g.col(0) = y.segment<3>(kM1);
  g.col(1) = y.segment<3>(kM2);
  g.col(2) = y.segment<3>(kD0) + xi1 * y.segment<3>(kD1) + xi2 * y.segment<3>(kD2);
  return g;
}

/// How each of the six nodal vectors enters the section coordinates: at most two of them,
/// (section vector, factor) pairs; the second has factor 0 where there is one.
struct Entry {
  int y;
  double factor;
};
std::array<std::array<Entry, 2>, 6> nodal_map(double length) {
  const double d = 1.0 / length;
  return {{{{{kD0, -d}, {kD0, 0.0}}},
           {{{kM1, 0.5}, {kD1, -d}}},
           {{{kM2, 0.5}, {kD2, -d}}},
           {{{kD0, d}, {kD0, 0.0}}},
           {{{kM1, 0.5}, {kD1, d}}},
           {{{kM2, 0.5}, {kD2, d}}}}};
}

} // namespace

ElementReference element_reference(const ElementVector& reference, double radius,
                                   const std::vector<SectionPoint>& rule) {
  if (static_cast<int>(rule.size()) > kMaxSectionPoints)
    throw std::invalid_argument("element_reference: section rule too large");
  ElementReference out;
  out.length = (reference.segment<3>(9) - reference.segment<3>(0)).norm();
  // One Gauss point at the middle of the element (reduced integration along the axis).
  const VecY y_ref = section_coordinates(reference, out.length);
  out.points.resize(rule.size());
  for (std::size_t p = 0; p < rule.size(); ++p) {
    SectionPointReference& point = out.points[p];
    point.xi1 = radius * rule[p].xi1;
    point.xi2 = radius * rule[p].xi2;
    const Eigen::Matrix3d big_g = base_vectors(y_ref, point.xi1, point.xi2);
    point.metric = big_g.transpose() * big_g;
    point.inverse_metric = point.metric.inverse();
    point.weight =
        out.length * rule[p].weight * radius * radius * std::sqrt(point.metric.determinant());
  }
  return out;
}

ElementReference element_reference(const ElementVector& reference, double radius,
                                   const Material& material,
                                   const std::vector<SectionPoint>& rule) {
  ElementReference out = element_reference(reference, radius, rule);
  const double lambda = material.lame_lambda();
  const double mu = material.shear_modulus();
  for (SectionPointReference& point : out.points)
    point.elasticity = voigt_elasticity(point.inverse_metric, lambda, mu);
  out.lame = std::array<double, 2>{lambda, mu};
  return out;
}

ElementOutput beam_element(const ElementVector& reference, const ElementVector& current,
                           double radius, const Material& material, Need need,
                           const std::vector<SectionPoint>& rule) {
  return beam_element(element_reference(reference, radius, rule), current, material, need);
}

ElementOutput beam_element(const ElementReference& reference, const ElementVector& current,
                           const Material& material, Need need) {
  ElementOutput out;
  beam_element(reference, current, material, need, out);
  return out;
}

void beam_element(const ElementReference& reference, const ElementVector& current,
                  const Material& material, Need need, ElementOutput& out) {
  out.energy = 0.0;
  out.force.setZero();
  const int n_points = static_cast<int>(reference.points.size());
  if (n_points > kMaxSectionPoints)
    throw std::invalid_argument("beam_element: section rule too large");
  const double length = reference.length;
  const double lambda = material.lame_lambda();
  const double mu = material.shear_modulus();
  const double young = material.young_modulus;
  const VecY y_cur = section_coordinates(current, length);
  const bool cached =
      reference.lame && (*reference.lame)[0] == lambda && (*reference.lame)[1] == mu;

  std::array<Vec6, kMaxSectionPoints> strain;
  std::array<double, kMaxSectionPoints> weight;
  std::array<Eigen::Matrix3d, kMaxSectionPoints> ginv;
  std::array<Eigen::Matrix3d, kMaxSectionPoints> base;
  std::array<double, kMaxSectionPoints> xi1;
  std::array<double, kMaxSectionPoints> xi2;

  double weight_sum = 0.0;
  double axial_mean = 0.0;
  for (int p = 0; p < n_points; ++p) {
    const SectionPointReference& point = reference.points[static_cast<std::size_t>(p)];
    xi1[p] = point.xi1;
    xi2[p] = point.xi2;
    base[p] = base_vectors(y_cur, xi1[p], xi2[p]);
    const Eigen::Matrix3d metric = base[p].transpose() * base[p];
    const Eigen::Matrix3d green = 0.5 * (metric - point.metric);
    for (int a = 0; a < 6; ++a) {
      const int i = kVoigtPairs[a][0];
      const int j = kVoigtPairs[a][1];
      strain[p](a) = (i == j ? 1.0 : 2.0) * green(i, j);
    }
    ginv[p] = point.inverse_metric;
    weight[p] = point.weight;
    weight_sum += weight[p];
    axial_mean += weight[p] * strain[p](kAxial);
  }
  axial_mean /= weight_sum;

  std::array<MatY, kMaxSectionPoints> bmat;
  std::array<Vec6, kMaxSectionPoints> stress;
  std::array<Mat6, kMaxSectionPoints> elasticity;
  std::array<double, kMaxSectionPoints> fluct_modulus;
  RowY bmat_axial_mean = RowY::Zero();
  double stress_axial_mean = 0.0;
  double fluct_stress_mean = 0.0;

  for (int p = 0; p < n_points; ++p) {
    // Strain with the axial component replaced by its section mean (the split of the law).
    Vec6 strain_mean_axial = strain[p];
    strain_mean_axial(kAxial) = axial_mean;
    elasticity[p] = cached ? reference.points[static_cast<std::size_t>(p)].elasticity
                           : voigt_elasticity(ginv[p], lambda, mu);
    const Vec6 s = elasticity[p] * strain_mean_axial;
    fluct_modulus[p] = young * ginv[p](2, 2) * ginv[p](2, 2);
    const double fluct = strain[p](kAxial) - axial_mean;
    out.energy +=
        weight[p] * (0.5 * strain_mean_axial.dot(s) + 0.5 * fluct_modulus[p] * fluct * fluct);
    if (need == Need::energy) continue;
    stress[p] = s;
    stress_axial_mean += weight[p] * s(kAxial);
    fluct_stress_mean += weight[p] * fluct_modulus[p] * fluct;
    // B: derivative of the engineering strains with respect to the section coordinates.
    const Eigen::Vector3d g1 = base[p].col(0);
    const Eigen::Vector3d g2 = base[p].col(1);
    const Eigen::Vector3d g3 = base[p].col(2);
    MatY& b = bmat[p];
    // A row's D blocks from a vector v: (v, xi1 v, xi2 v), g_3's weights on D0, D1, D2.
    const auto along_g3 = [&](int row, const Eigen::Vector3d& v) {
      b.block<1, 3>(row, kD0) = v.transpose();
      b.block<1, 3>(row, kD1) = xi1[p] * v.transpose();
      b.block<1, 3>(row, kD2) = xi2[p] * v.transpose();
    };
    b.setZero();
    b.block<1, 3>(0, kM1) = g1.transpose();
    b.block<1, 3>(1, kM2) = g2.transpose();
    along_g3(2, g3);
    b.block<1, 3>(3, kM2) = g3.transpose();
    along_g3(3, g2);
    b.block<1, 3>(4, kM1) = g3.transpose();
    along_g3(4, g1);
    b.block<1, 3>(5, kM1) = g2.transpose();
    b.block<1, 3>(5, kM2) = g1.transpose();
    bmat_axial_mean += weight[p] * b.row(kAxial);
  }
  if (need == Need::energy) return;
  bmat_axial_mean /= weight_sum;
  stress_axial_mean /= weight_sum;
  fluct_stress_mean /= weight_sum;

  VecY force_y = VecY::Zero();
  StiffnessY k_y = StiffnessY::Zero();
  Mat5 geometric = Mat5::Zero();
  for (int p = 0; p < n_points; ++p) {
    const double fluct = strain[p](kAxial) - axial_mean;
    // Effective stress conjugate to the strain at this point (derivation in docs/theory.md).
    Vec6 s_eff = stress[p];
    s_eff(kAxial) = stress_axial_mean + fluct_modulus[p] * fluct - fluct_stress_mean;
    force_y.noalias() += weight[p] * bmat[p].transpose() * s_eff;
    if (need != Need::tangent) continue;
    // Material part, sum_p w_p (B^_p^T D_p B^_p + f_p b_p^T b_p), with B's zeros skipped:
    // B^ is B with its axial row replaced by the section mean m of that row (D blocks only),
    // b = B's axial row - m. By rows of B^: 0 = (g1 | 0 | 0), 1 = (0 | g2 | 0),
    // 2 = (0 | 0 | m), 3 = (0 | g3 | along (x) g2), 4 = (g3 | 0 | along (x) g1),
    // 5 = (g2 | g1 | 0), in the blocks (M1 | M2 | D0 D1 D2), along = (1, xi1, xi2).
    const Eigen::Vector3d& g1 = base[p].col(0);
    const Eigen::Vector3d& g2 = base[p].col(1);
    const Eigen::Vector3d& g3 = base[p].col(2);
    const std::array<double, 3> along{1.0, xi1[p], xi2[p]};
    const Mat6 wd = weight[p] * elasticity[p];
    MatY dr; // D B^
    dr.middleCols<3>(kM1).noalias() =
        wd.col(0) * g1.transpose() + wd.col(4) * g3.transpose() + wd.col(5) * g2.transpose();
    dr.middleCols<3>(kM2).noalias() =
        wd.col(1) * g2.transpose() + wd.col(3) * g3.transpose() + wd.col(5) * g1.transpose();
    const Eigen::Matrix<double, 6, 3> shear_d =
        wd.col(3) * g2.transpose() + wd.col(4) * g1.transpose();
    for (int k = 0; k < 3; ++k)
      dr.middleCols<3>(kD0 + 3 * k).noalias() =
          wd.col(2) * bmat_axial_mean.segment<3>(kD0 + 3 * k) + along[k] * shear_d;
    k_y.middleRows<3>(kM1).noalias() += g1 * dr.row(0) + g3 * dr.row(4) + g2 * dr.row(5);
    k_y.middleRows<3>(kM2).noalias() += g2 * dr.row(1) + g3 * dr.row(3) + g1 * dr.row(5);
    const Eigen::Matrix<double, 3, kY> shear_k = g2 * dr.row(3) + g1 * dr.row(4);
    Eigen::Matrix<double, 9, 1> fluct_row;
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3d mean_k = bmat_axial_mean.segment<3>(kD0 + 3 * k).transpose();
      k_y.middleRows<3>(kD0 + 3 * k).noalias() += mean_k * dr.row(2) + along[k] * shear_k;
      fluct_row.segment<3>(3 * k) = along[k] * g3 - mean_k;
    }
    k_y.bottomRightCorner<9, 9>().noalias() +=
        (weight[p] * fluct_modulus[p]) * (fluct_row * fluct_row.transpose());
    // Geometric part: the stress times the second derivative of the strains, sum over the
    // base pairs (i, j) of S^ij dg_i . dg_j, with g_3's weights (1, xi1, xi2) on D0, D1, D2.
    const double w = weight[p];
    geometric(0, 0) += w * s_eff(0);
    geometric(1, 1) += w * s_eff(1);
    geometric(0, 1) += w * s_eff(5);
    geometric(1, 0) += w * s_eff(5);
    for (int m = 0; m < 3; ++m) {
      geometric(0, 2 + m) += w * s_eff(4) * along[m];
      geometric(2 + m, 0) += w * s_eff(4) * along[m];
      geometric(1, 2 + m) += w * s_eff(3) * along[m];
      geometric(2 + m, 1) += w * s_eff(3) * along[m];
      for (int n = 0; n < 3; ++n) geometric(2 + m, 2 + n) += w * s_eff(2) * along[m] * along[n];
    }
  }

  // Back to the nodal unknowns: q-vector A enters y through nodal_map(A).
  const auto map = nodal_map(length);
  for (int a = 0; a < 6; ++a)
    for (const Entry& e : map[a])
      if (e.factor != 0.0) out.force.segment<3>(3 * a) += e.factor * force_y.segment<3>(e.y);
  if (need != Need::tangent) return;

  for (int a = 0; a < 5; ++a)
    for (int b = 0; b < 5; ++b) k_y.block<3, 3>(3 * a, 3 * b).diagonal().array() += geometric(a, b);
  for (int a = 0; a < 6; ++a)
    for (int b = 0; b < 6; ++b) {
      Eigen::Matrix3d block = Eigen::Matrix3d::Zero();
      for (const Entry& ea : map[a])
        for (const Entry& eb : map[b])
          if (ea.factor != 0.0 && eb.factor != 0.0)
            block.noalias() += (ea.factor * eb.factor) * k_y.block<3, 3>(ea.y, eb.y);
      out.stiffness.block<3, 3>(3 * a, 3 * b) = block;
    }
}

} // namespace entangle::beam

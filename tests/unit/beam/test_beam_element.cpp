// Unit tests of the beam element kernel: finite-difference tangent, stress-free reference,
// objectivity, section quadrature.
#include <gtest/gtest.h>

#include <Eigen/Dense>

#include <cmath>
#include <numbers>
#include <random>

#include "entangle/beam/beam_element.hpp"
#include "entangle/geometry/rotation.hpp"

namespace entangle::beam {
namespace {

/// A curved, twisted reference element: nodes on a helix with directors perpendicular to the
/// chord-bisecting tangents.
ElementVector curved_reference(double length) {
  ElementVector q;
  const Eigen::Vector3d xa(0.0, 0.0, 0.0);
  const Eigen::Vector3d xb(length, 0.2 * length, 0.05 * length);
  const Eigen::Vector3d ta = Eigen::Vector3d(1.0, 0.1, 0.0).normalized();
  const Eigen::Vector3d tb = Eigen::Vector3d(1.0, 0.3, 0.1).normalized();
  const Eigen::Vector3d g1a = geometry::any_perpendicular(ta);
  const Eigen::Vector3d g1b = geometry::parallel_transport(g1a, ta, tb);
  const Eigen::Vector3d twist_b = geometry::rotation_matrix(0.05 * tb) * g1b;
  q << xa, g1a, ta.cross(g1a), xb, twist_b, tb.cross(twist_b);
  return q;
}

/// A random large deformation of `ref`: rotation, stretch of the chord, director
/// perturbations (section stretch and shear), bending.
ElementVector deformed(const ElementVector& ref, std::mt19937& rng, double amount) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  ElementVector q = ref;
  const Eigen::Matrix3d rot = geometry::rotation_matrix(Eigen::Vector3d(u(rng), u(rng), u(rng)));
  for (int a = 0; a < 6; ++a) q.segment<3>(3 * a) = rot * q.segment<3>(3 * a);
  const double length = (ref.segment<3>(9) - ref.segment<3>(0)).norm();
  for (int i = 0; i < 18; ++i) {
    const bool position = (i % 9) < 3;
    q(i) += amount * u(rng) * (position ? length : 1.0);
  }
  return q;
}

Material some_material(double nu) {
  return Material{2.0e5, nu};
}

TEST(BeamElement, ForceIsTheGradientOfTheEnergy) {
  std::mt19937 rng(7);
  const ElementVector ref = curved_reference(0.1);
  for (double nu : {0.0, 0.3, 0.49}) {
    for (int trial = 0; trial < 5; ++trial) {
      const ElementVector q = deformed(ref, rng, 0.05);
      const ElementOutput out = beam_element(ref, q, 0.02, some_material(nu), Need::force);
      ElementVector fd;
      for (int i = 0; i < 18; ++i) {
        const double h = 1e-6 * ((i % 9) < 3 ? 0.1 : 1.0);
        ElementVector qp = q, qm = q;
        qp(i) += h;
        qm(i) -= h;
        fd(i) = (beam_element(ref, qp, 0.02, some_material(nu), Need::energy).energy -
                 beam_element(ref, qm, 0.02, some_material(nu), Need::energy).energy) /
                (2 * h);
      }
      EXPECT_LT((fd - out.force).norm(), 1e-6 * out.force.norm()) << "nu=" << nu;
    }
  }
}

TEST(BeamElement, TangentMatchesFiniteDifferenceOfForce) {
  std::mt19937 rng(11);
  const ElementVector ref = curved_reference(0.1);
  for (double nu : {0.0, 0.3, 0.49}) {
    for (int trial = 0; trial < 5; ++trial) {
      const ElementVector q = deformed(ref, rng, 0.1);
      const ElementOutput out = beam_element(ref, q, 0.02, some_material(nu), Need::tangent);
      ElementMatrix fd;
      for (int i = 0; i < 18; ++i) {
        const double h = 1e-6 * ((i % 9) < 3 ? 0.1 : 1.0);
        ElementVector qp = q, qm = q;
        qp(i) += h;
        qm(i) -= h;
        fd.col(i) = (beam_element(ref, qp, 0.02, some_material(nu), Need::force).force -
                     beam_element(ref, qm, 0.02, some_material(nu), Need::force).force) /
                    (2 * h);
      }
      const double rel = (fd - out.stiffness).norm() / out.stiffness.norm();
      EXPECT_LT(rel, 1e-6) << "nu=" << nu << " trial " << trial;
      EXPECT_LT((out.stiffness - out.stiffness.transpose()).norm(), 1e-12 * out.stiffness.norm());
      // The lower levels of Need give the same energy and force.
      const ElementOutput f = beam_element(ref, q, 0.02, some_material(nu), Need::force);
      EXPECT_EQ(f.energy, out.energy);
      EXPECT_EQ((f.force - out.force).norm(), 0.0);
    }
  }
}

TEST(BeamElement, CurvedReferenceIsStressFree) {
  const ElementVector ref = curved_reference(0.1);
  const ElementOutput out = beam_element(ref, ref, 0.02, some_material(0.3), Need::tangent);
  EXPECT_NEAR(out.energy, 0.0, 1e-30);
  EXPECT_LT(out.force.norm(), 1e-9);
  // The tangent at rest is positive semi-definite with exactly six rigid-body zero modes.
  Eigen::SelfAdjointEigenSolver<ElementMatrix> eig(out.stiffness);
  const auto values = eig.eigenvalues();
  const double largest = values.maxCoeff();
  int zero_modes = 0;
  for (int i = 0; i < 18; ++i) {
    EXPECT_GT(values(i), -1e-10 * largest);
    if (values(i) < 1e-10 * largest) ++zero_modes;
  }
  EXPECT_EQ(zero_modes, 6);
}

TEST(BeamElement, RigidMotionChangesNoEnergyAndRotatesForce) {
  std::mt19937 rng(3);
  const ElementVector ref = curved_reference(0.1);
  const ElementVector q = deformed(ref, rng, 0.05);
  const ElementOutput base = beam_element(ref, q, 0.02, some_material(0.3), Need::tangent);
  for (double angle : {std::numbers::pi / 2, std::numbers::pi}) {
    const Eigen::Matrix3d rot =
        geometry::rotation_matrix(angle * Eigen::Vector3d(1, 2, -0.5).normalized());
    const Eigen::Vector3d shift(0.3, -1.0, 2.0);
    ElementVector moved;
    ElementMatrix big_r = ElementMatrix::Zero();
    for (int a = 0; a < 6; ++a) {
      const bool position = a % 3 == 0;
      moved.segment<3>(3 * a) =
          rot * q.segment<3>(3 * a) + (position ? shift : Eigen::Vector3d::Zero());
      big_r.block<3, 3>(3 * a, 3 * a) = rot;
    }
    const ElementOutput out = beam_element(ref, moved, 0.02, some_material(0.3), Need::tangent);
    EXPECT_NEAR(out.energy, base.energy, 1e-12 * base.energy);
    EXPECT_LT((out.force - big_r * base.force).norm(), 1e-10 * base.force.norm());
    EXPECT_LT((out.stiffness - big_r * base.stiffness * big_r.transpose()).norm(),
              1e-10 * base.stiffness.norm());
  }
}

TEST(SectionQuadrature, IntegratesMonomialsExactly) {
  const auto rule = disk_quadrature(3, 6);
  // Integral over the unit disk of x^2 = pi/4, x^4 = pi/8, x^2 y^2 = pi/24, 1 = pi.
  double area = 0, x2 = 0, x4 = 0, x2y2 = 0, x3y = 0;
  for (const auto& p : rule) {
    area += p.weight;
    x2 += p.weight * p.xi1 * p.xi1;
    x4 += p.weight * std::pow(p.xi1, 4);
    x2y2 += p.weight * p.xi1 * p.xi1 * p.xi2 * p.xi2;
    x3y += p.weight * std::pow(p.xi1, 3) * p.xi2;
  }
  EXPECT_NEAR(area, std::numbers::pi, 1e-14);
  EXPECT_NEAR(x2, std::numbers::pi / 4, 1e-14);
  EXPECT_NEAR(x4, std::numbers::pi / 8, 1e-14);
  EXPECT_NEAR(x2y2, std::numbers::pi / 24, 1e-14);
  EXPECT_NEAR(x3y, 0.0, 1e-14);
}

} // namespace
} // namespace entangle::beam

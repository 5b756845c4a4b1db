// Unit tests of the beam element kernel: finite-difference tangent, stress-free reference,
// objectivity, section quadrature.
#include <gtest/gtest.h>

#include <Eigen/Dense>

#include <cmath>
#include <cstdio>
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

// The in-place evaluation an assembly keeps its outputs in: the by-value one's numbers, bit
// for bit, from an output left by another element; its stiffness untouched below
// Need::tangent.
TEST(BeamElement, InPlaceEvaluationEqualsTheReturnedOneAndKeepsTheStiffnessBelowTangent) {
  std::mt19937 rng(5);
  const ElementVector ref = curved_reference(0.1);
  const ElementReference reference = element_reference(ref, 0.02);
  const Material material = some_material(0.3);
  ElementOutput kept;
  kept.energy = 7.0;
  kept.force.setConstant(3.0);
  kept.stiffness.setConstant(-2.0);
  for (Need need : {Need::tangent, Need::force, Need::energy}) {
    const ElementVector q = deformed(ref, rng, 0.05);
    const ElementMatrix before = kept.stiffness;
    beam_element(reference, q, material, need, kept);
    const ElementOutput fresh = beam_element(reference, q, material, need);
    EXPECT_EQ(kept.energy, fresh.energy);
    if (need != Need::energy) {
      EXPECT_EQ((kept.force - fresh.force).norm(), 0.0);
    }
    if (need == Need::tangent) {
      EXPECT_EQ((kept.stiffness - fresh.stiffness).norm(), 0.0);
    } else {
      EXPECT_EQ((kept.stiffness - before).norm(), 0.0) << "left as it was";
    }
  }
}

// A reference part with the material's elasticity computed once gives the evaluation's numbers
// bit for bit; given another material, the kernel computes that one's (the cache is not used).
TEST(BeamElement, ReferenceWithTheElasticityGivesTheSameNumbers) {
  std::mt19937 rng(13);
  const ElementVector ref = curved_reference(0.1);
  const Material material = some_material(0.3);
  const ElementReference plain = element_reference(ref, 0.02);
  const ElementReference cached = element_reference(ref, 0.02, material);
  ASSERT_TRUE(cached.lame.has_value());
  EXPECT_FALSE(plain.lame.has_value());
  for (int trial = 0; trial < 3; ++trial) {
    const ElementVector q = deformed(ref, rng, 0.05);
    const ElementOutput a = beam_element(plain, q, material, Need::tangent);
    const ElementOutput b = beam_element(cached, q, material, Need::tangent);
    EXPECT_EQ(a.energy, b.energy);
    EXPECT_EQ((a.force - b.force).norm(), 0.0);
    EXPECT_EQ((a.stiffness - b.stiffness).norm(), 0.0);
    const Material other = some_material(0.45);
    const ElementOutput c = beam_element(plain, q, other, Need::tangent);
    const ElementOutput d = beam_element(cached, q, other, Need::tangent);
    EXPECT_EQ(c.energy, d.energy) << "another material: its own elasticity";
    EXPECT_EQ((c.stiffness - d.stiffness).norm(), 0.0);
    EXPECT_NE(c.energy, a.energy);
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

/// A straight reference along x (directors constant) when `bend` = 0; otherwise the directors
/// turn by `bend` radians about the section direction e3 over the element (curvature
/// bend / length in the x-y plane), the chord staying along x.
ElementVector bent_reference(double length, double bend) {
  ElementVector q;
  const Eigen::Vector3d e1 = Eigen::Vector3d::UnitX();
  const Eigen::Vector3d g1 = Eigen::Vector3d::UnitY();
  const Eigen::Vector3d g2 = Eigen::Vector3d::UnitZ();
  const Eigen::Matrix3d half = geometry::rotation_matrix(0.5 * bend * g2);
  q << Eigen::Vector3d::Zero(), half.transpose() * g1, g2, length * e1, half * g1, g2;
  return q;
}

double relative(const ElementMatrix& a, const ElementMatrix& b) {
  return (a - b).norm() / b.norm();
}

TEST(BeamElement, SevenPointRuleEqualsThePolarRuleOnAStraightReference) {
  // The energy of a strain quadratic in the section coordinates is a polynomial of degree 4
  // there, which both rules integrate exactly: the element is the same to round-off.
  const auto polar = disk_quadrature(3, 6);
  const auto& radon = default_section_rule();
  ASSERT_EQ(radon.size(), 7u);
  std::mt19937 rng(5);
  const double radius = 0.02;
  const double length = 0.1;
  const ElementVector straight = bent_reference(length, 0.0);
  for (double nu : {0.0, 0.3, 0.49}) {
    for (int trial = 0; trial < 3; ++trial) {
      const ElementVector q = deformed(straight, rng, 0.1);
      const ElementOutput a =
          beam_element(straight, q, radius, some_material(nu), Need::tangent, radon);
      const ElementOutput b =
          beam_element(straight, q, radius, some_material(nu), Need::tangent, polar);
      EXPECT_NEAR(a.energy, b.energy, 1e-12 * b.energy);
      EXPECT_LT((a.force - b.force).norm(), 1e-12 * b.force.norm());
      EXPECT_LT(relative(a.stiffness, b.stiffness), 1e-12);
    }
  }
  // On a curved reference the metric's inverse varies across the section as a rational
  // function and the rules differ by their quadrature errors, of high order in r kappa: an
  // element bent to r kappa = 0.1 (a fibre of radius 0.015 curved to a radius of 0.15).
  const double bend = 0.1 * length / radius;
  const ElementVector curved = bent_reference(length, bend);
  const ElementVector q = deformed(curved, rng, 0.05);
  const ElementOutput a = beam_element(curved, q, radius, some_material(0.3), Need::tangent, radon);
  const ElementOutput b = beam_element(curved, q, radius, some_material(0.3), Need::tangent, polar);
  const ElementOutput fine =
      beam_element(curved, q, radius, some_material(0.3), Need::tangent, disk_quadrature(5, 12));
  std::printf("r kappa 0.1: energy %.3e %.3e, force %.3e %.3e, tangent %.3e %.3e "
              "(seven points, polar 3 x 6, against 5 x 12)\n",
              std::abs(a.energy - fine.energy) / fine.energy,
              std::abs(b.energy - fine.energy) / fine.energy,
              (a.force - fine.force).norm() / fine.force.norm(),
              (b.force - fine.force).norm() / fine.force.norm(),
              relative(a.stiffness, fine.stiffness), relative(b.stiffness, fine.stiffness));
  EXPECT_LT(std::abs(a.energy - fine.energy), 1e-5 * fine.energy);
  EXPECT_LT((a.force - fine.force).norm(), 1e-5 * fine.force.norm());
  EXPECT_LT(relative(a.stiffness, fine.stiffness), 1e-5);
}

TEST(SectionQuadrature, SevenPointRuleIntegratesAllMonomialsToDegreeFive) {
  // Integral over the unit disk of x^a y^b: 0 unless a and b are both even, then
  // 2 Gamma((a+1)/2) Gamma((b+1)/2) / ((a + b + 2) Gamma((a+b)/2 + 1)).
  const auto rule = radon_disk_rule();
  for (int a = 0; a <= 6; ++a)
    for (int b = 0; a + b <= 6; ++b) {
      double sum = 0.0;
      for (const auto& p : rule) sum += p.weight * std::pow(p.xi1, a) * std::pow(p.xi2, b);
      const double exact = (a % 2 == 0 && b % 2 == 0)
                               ? 2.0 * std::tgamma((a + 1) / 2.0) * std::tgamma((b + 1) / 2.0) /
                                     ((a + b + 2) * std::tgamma((a + b) / 2.0 + 1.0))
                               : 0.0;
      if (a + b <= 5) {
        EXPECT_NEAR(sum, exact, 1e-14) << "x^" << a << " y^" << b;
      } else if (a % 2 == 0 && b % 2 == 0) {
        EXPECT_GT(std::abs(sum - exact), 1e-6) << "degree 6 is beyond the rule: x^" << a;
      }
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

// Unit tests of the contact-friction laws (seed eq. 14-18) and of the contact element kernel:
// branch continuity, the Coulomb limit, and finite-difference tangents in every regime.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "entangle/contact/contact_element.hpp"
#include "entangle/contact/contact_law.hpp"

namespace entangle::contact {
namespace {

TEST(NormalLaw, RegularizedPenaltyIsC1AndLinearBeyondTheThreshold) {
  const NormalLaw law{2.0e3, 1e-3};
  EXPECT_EQ(normal_response(1e-6, law).pressure, 0.0);
  EXPECT_EQ(normal_response(0.0, law).pressure, 0.0);
  // Continuity of p and dp at the end of the quadratic branch.
  const auto below = normal_response(-1e-3 * (1 - 1e-9), law);
  const auto above = normal_response(-1e-3 * (1 + 1e-9), law);
  EXPECT_NEAR(below.pressure, above.pressure, 1e-6);
  EXPECT_NEAR(below.stiffness, above.stiffness, 1e-3);
  EXPECT_NEAR(above.stiffness, law.penalty, 1e-9);
  // Quadratic branch: p = k g^2 / (2 g_r); linear: p = k (g - g_r / 2).
  EXPECT_NEAR(normal_response(-5e-4, law).pressure, 2e3 * 25e-8 / 2e-3, 1e-12);
  EXPECT_NEAR(normal_response(-3e-3, law).pressure, 2e3 * (3e-3 - 0.5e-3), 1e-12);
  // Derivative by finite differences.
  for (double gap : {-2e-4, -8e-4, -2e-3}) {
    const double h = 1e-9;
    const double fd =
        (normal_response(gap - h, law).pressure - normal_response(gap + h, law).pressure) / (2 * h);
    EXPECT_NEAR(normal_response(gap, law).stiffness, fd, 1e-4 * law.penalty);
  }
}

TEST(NormalLaw, EnergyIsThePotentialOfThePressure) {
  const NormalLaw law{2.0e3, 1e-3};
  EXPECT_EQ(normal_energy(1e-6, law), 0.0);
  // d energy / d penetration = pressure, on both branches and across the threshold.
  for (double gap : {-2e-4, -8e-4, -1e-3, -2e-3, -1e-2}) {
    const double h = 1e-9;
    const double fd = (normal_energy(gap - h, law) - normal_energy(gap + h, law)) / (2 * h);
    EXPECT_NEAR(fd, normal_response(gap, law).pressure, 1e-6 * law.penalty) << gap;
  }
}

TEST(FrictionLaw, StickIsElasticAndSlipSaturatesAtMuP) {
  const double mu = 0.2, p = 3.0, rev = 1e-3;
  // Stick: linear in the slip, reaching mu p at the reversible slip.
  const auto stick = friction_response(Vec3(0.5e-3, 0, 0), p, mu, rev);
  EXPECT_FALSE(stick.state.sliding);
  EXPECT_NEAR(stick.force.x(), mu * p * 0.5, 1e-12);
  // Slip: |R_T| = mu p whatever the slip, the elastic slip returns to u_rev.
  for (double u : {2e-3, 1e-2, 1.0}) {
    const auto slip = friction_response(Vec3(0, u, 0), p, mu, rev);
    EXPECT_TRUE(slip.state.sliding);
    EXPECT_NEAR(slip.force.norm(), mu * p, 1e-12);
    EXPECT_NEAR(slip.state.elastic_slip.norm(), rev, 1e-15);
  }
}

/// Two beam elements crossing at right angles, the second slightly below the first,
/// displaced at random (section directors perturbed too).
ContactInput crossing(std::mt19937& rng, double penetration, const Vec3& slide, double friction) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  ContactInput in;
  const double r = 0.01, h = 0.05;
  // Element i along x at height z = r, element j along y at z = -r (+ penetration).
  Eigen::Matrix<double, 18, 1> ei, ej;
  ei << -h, 0, r, 0, 1, 0, 0, 0, 1, h, 0, r, 0, 1, 0, 0, 0, 1;
  ej << 0, -h, -r, 1, 0, 0, 0, 0, 1, 0, h, -r, 1, 0, 0, 0, 0, 1;
  in.start << ei, ej;
  in.current = in.start;
  for (int k = 0; k < 36; ++k) in.current(k) += 1e-6 * u(rng);
  // Move element i down by the penetration and along `slide`.
  for (int node = 0; node < 2; ++node) {
    in.current(9 * node + 2) -= penetration;
    in.current.segment<3>(9 * node) += slide;
  }
  in.particle_i = {0.5 + 0.1 * u(rng), 0.0, -r}; // bottom of the section of i
  in.particle_j = {0.5 + 0.1 * u(rng), 0.0, r};  // top of the section of j
  in.normal = Vec3(0.05 * u(rng), 0.05 * u(rng), 1).normalized();
  in.normal_law = {1e3, 2e-4};
  in.friction = friction;
  in.reversible_slip = 1e-4;
  in.history.elastic_slip = Vec3(2e-5, -1e-5, 0);
  return in;
}

/// Turns the section directors of both nodes of element `side` (0: i, 1: j) by `angle` about
/// `axis` and scales them by `stretch`.
void turn_sections(ContactInput& in, int side, const Vec3& axis, double angle, double stretch) {
  const Mat3 rotation = Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix();
  for (int node = 0; node < 2; ++node)
    for (int director = 0; director < 2; ++director) {
      auto g = in.current.segment<3>(18 * side + 9 * node + 3 + 3 * director);
      g = stretch * (rotation * Vec3(g));
    }
}

void expect_tangent_matches_finite_differences(const ContactInput& in, const char* regime) {
  const ContactOutput out = contact_element(in, true);
  ContactMatrix fd;
  for (int k = 0; k < 36; ++k) {
    const double h = 1e-8;
    ContactInput plus = in, minus = in;
    plus.current(k) += h;
    minus.current(k) -= h;
    fd.col(k) =
        (contact_element(plus, false).force - contact_element(minus, false).force) / (2 * h);
  }
  ASSERT_GT(out.stiffness.norm(), 0.0) << regime;
  EXPECT_LT((fd - out.stiffness).norm() / out.stiffness.norm(), 1e-6) << regime;
}

TEST(ContactElement, TangentMatchesFiniteDifferencesInEveryRegime) {
  std::mt19937 rng(4);
  // Normal only, quadratic branch and linear branch.
  for (double penetration : {1e-4, 1e-3}) {
    const ContactInput in = crossing(rng, penetration, Vec3::Zero(), 0.0);
    ASSERT_LT(contact_element(in, false).gap, 0.0);
    expect_tangent_matches_finite_differences(in, penetration < 2e-4 ? "quadratic" : "linear");
  }
  // Sections turned, tilted and stretched: the border point along the normal moves on them.
  {
    ContactInput in = crossing(rng, 1e-3, Vec3(1e-5, 2e-5, 0), 0.3);
    turn_sections(in, 0, Vec3(1, 0.3, 0.2), 0.5, 1.05);
    turn_sections(in, 1, Vec3(0.2, 1, -0.1), -0.3, 0.97);
    expect_tangent_matches_finite_differences(in, "turned sections");
  }
  // Stick: a tangential motion below the reversible slip.
  {
    const ContactInput in = crossing(rng, 1e-3, Vec3(1e-5, 2e-5, 0), 0.3);
    const ContactOutput out = contact_element(in, false);
    ASSERT_FALSE(out.history.sliding);
    ASSERT_GT(out.tangential_force.norm(), 0.0);
    expect_tangent_matches_finite_differences(in, "stick");
  }
  // Slip: well beyond it.
  {
    const ContactInput in = crossing(rng, 1e-3, Vec3(2e-3, -1e-3, 0), 0.3);
    const ContactOutput out = contact_element(in, false);
    ASSERT_TRUE(out.history.sliding);
    EXPECT_NEAR(out.tangential_force.norm(), 0.3 * out.pressure, 1e-12 * out.pressure);
    EXPECT_GT(out.dissipation, 0.0);
    expect_tangent_matches_finite_differences(in, "slip");
    // Unsymmetric in slip (the tangential force follows the pressure).
    const ContactMatrix k = contact_element(in, true).stiffness;
    EXPECT_GT((k - k.transpose()).norm(), 1e-6 * k.norm());
  }
}

// The normal gap is measured to the border point of each section farthest along the normal,
// whatever the section's turn in its plane: a material particle on the border would turn away
// from the contact with the section (a spurious negative torsional stiffness, p r per element,
// that made wrapped fibres twist without end). Section stretch (lateral contraction) counts.
TEST(ContactElement, GapFollowsTheSectionBorderAlongTheNormal) {
  std::mt19937 rng(5);
  ContactInput in = crossing(rng, 1e-3, Vec3::Zero(), 0.0);
  in.current = in.start;
  in.normal = Vec3::UnitZ();
  in.current(2) -= 1e-3;
  in.current(11) -= 1e-3;
  const double gap = contact_element(in, false).gap;
  EXPECT_NEAR(gap, -1e-3, 1e-15);
  ContactInput turned = in;
  turn_sections(turned, 0, Vec3::UnitX(), 0.4, 1.0); // i along x: a twist of 0.4 rad
  turn_sections(turned, 1, Vec3::UnitY(), -0.7, 1.0);
  EXPECT_NEAR(contact_element(turned, false).gap, gap, 1e-15);
  // Sections contracted by 2%: the borders recede by 2% of the radii.
  ContactInput contracted = in;
  turn_sections(contracted, 0, Vec3::UnitX(), 0.0, 0.98);
  turn_sections(contracted, 1, Vec3::UnitY(), 0.0, 0.98);
  EXPECT_NEAR(contact_element(contracted, false).gap, gap + 0.02 * 0.02, 1e-15);
}

TEST(ContactElement, ForcesBalanceAndSeparatedElementsDoNothing) {
  std::mt19937 rng(9);
  ContactInput in = crossing(rng, 1e-3, Vec3(2e-3, 0, 0), 0.2);
  const ContactOutput out = contact_element(in, false);
  // The two particles receive opposite forces: the sum over the centroid unknowns of both
  // elements vanishes (translation invariance of the element's virtual work).
  Vec3 total = Vec3::Zero();
  for (int node = 0; node < 4; ++node) total += out.force.segment<3>(9 * node);
  EXPECT_LT(total.norm(), 1e-12 * out.force.norm());
  // Separated: nothing, and the friction history is forgotten.
  in = crossing(rng, -1e-3, Vec3::Zero(), 0.2);
  const ContactOutput apart = contact_element(in, true);
  EXPECT_GT(apart.gap, 0.0);
  EXPECT_EQ(apart.force.norm(), 0.0);
  EXPECT_EQ(apart.stiffness.norm(), 0.0);
  EXPECT_EQ(apart.history.elastic_slip.norm(), 0.0);
}

} // namespace
} // namespace entangle::contact

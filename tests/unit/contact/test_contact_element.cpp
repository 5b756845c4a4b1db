// Unit tests of the contact-friction laws (seed eq. 14-18) and of the contact element kernel:
// branch continuity, the Coulomb limit, and finite-difference tangents in every regime.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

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

/// Central differences (step 1e-8) of what `of` takes from the element's output, along each
/// of the 36 unknowns: column k.
template <typename Of> auto central_differences(const ContactInput& in, Of of) {
  Eigen::Matrix<double, decltype(of(ContactOutput{}))::RowsAtCompileTime, 36> fd;
  for (int k = 0; k < 36; ++k) {
    const double h = 1e-8;
    ContactInput plus = in, minus = in;
    plus.current(k) += h;
    minus.current(k) -= h;
    fd.col(k) = (of(contact_element(plus, false)) - of(contact_element(minus, false))) / (2 * h);
  }
  return fd;
}

void expect_tangent_matches_finite_differences(const ContactInput& in, const char* regime) {
  const ContactOutput out = contact_element(in, true);
  const ContactMatrix fd = central_differences(in, [](const ContactOutput& o) { return o.force; });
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

// The in-place evaluation an assembly keeps one output for: every field as the by-value one's,
// bit for bit, from an output another element left; the stiffness written where the element
// presses (with a tangent) and left as it was out of contact or without one.
TEST(ContactElement, InPlaceEvaluationEqualsTheReturnedOne) {
  std::mt19937 rng(9);
  ContactOutput kept;
  kept = contact_element(crossing(rng, 1e-3, Vec3(2e-3, -1e-3, 0), 0.3), true); // sliding
  for (const double penetration : {1e-3, -1e-3, 1e-4})
    for (const bool tangent : {true, false}) {
      const ContactInput in = crossing(rng, penetration, Vec3(1e-5, 2e-5, 0), 0.3);
      const ContactMatrix before = kept.stiffness;
      contact_element(in, tangent, kept);
      const ContactOutput fresh = contact_element(in, tangent);
      EXPECT_EQ(kept.gap, fresh.gap);
      EXPECT_EQ(kept.pressure, fresh.pressure);
      EXPECT_EQ(kept.energy, fresh.energy);
      EXPECT_EQ(kept.dissipation, fresh.dissipation);
      EXPECT_EQ((kept.force - fresh.force).norm(), 0.0);
      EXPECT_EQ((kept.tangential_force - fresh.tangential_force).norm(), 0.0);
      EXPECT_EQ((kept.history.elastic_slip - fresh.history.elastic_slip).norm(), 0.0);
      EXPECT_EQ(kept.history.sliding, fresh.history.sliding);
      EXPECT_EQ((kept.separation - fresh.separation).norm(), 0.0);
      EXPECT_EQ((kept.normal - fresh.normal).norm(), 0.0);
      if (tangent && fresh.pressure > 0.0) {
        EXPECT_EQ((kept.stiffness - fresh.stiffness).norm(), 0.0);
      } else {
        EXPECT_EQ((kept.stiffness - before).norm(), 0.0) << "left as it was";
      }
      if (penetration < 0.0) {
        EXPECT_EQ(fresh.pressure, 0.0) << "apart";
      }
    }
}

/// The crossing with its normal followed (ContactInput::follow_normal): the chords tilted
/// (the normal off z), the particles off the crossing along both chords (the support points'
/// separation has a part across the normal), the frozen normal a little off the chords'.
ContactInput followed_crossing(std::mt19937& rng, double penetration, const Vec3& slide,
                               double friction) {
  ContactInput in = crossing(rng, penetration, slide, friction);
  in.follow_normal = true;
  in.current(2) += 0.004; // i's node a up and b down, j's node b sideways: the chords tilt
  in.current(11) -= 0.004;
  in.current(27) += 0.003;
  in.particle_i.s = 0.8;
  in.particle_j.s = 0.25;
  return in;
}

TEST(ContactElement, FollowedNormalTangentMatchesFiniteDifferences) {
  std::mt19937 rng(11);
  for (double penetration : {1e-4, 1e-3}) {
    const ContactInput in = followed_crossing(rng, penetration, Vec3::Zero(), 0.0);
    const ContactOutput out = contact_element(in, false);
    ASSERT_LT(out.gap, 0.0);
    ASSERT_GT((out.normal - in.normal).norm(), 1e-3); // the followed normal is not the frozen one
    expect_tangent_matches_finite_differences(in, penetration < 2e-4 ? "followed, quadratic"
                                                                     : "followed, linear");
  }
  {
    ContactInput in = followed_crossing(rng, 1e-3, Vec3(1e-5, 2e-5, 0), 0.3);
    turn_sections(in, 0, Vec3(1, 0.3, 0.2), 0.5, 1.05);
    turn_sections(in, 1, Vec3(0.2, 1, -0.1), -0.3, 0.97);
    expect_tangent_matches_finite_differences(in, "followed, turned sections, stick");
  }
  {
    const ContactInput in = followed_crossing(rng, 1e-3, Vec3(2e-3, -1e-3, 0), 0.3);
    ASSERT_TRUE(contact_element(in, false).history.sliding);
    expect_tangent_matches_finite_differences(in, "followed, slip");
  }
}

// Without friction a followed element's force is the gradient of its penalty energy (the
// gap is a function of the unknowns alone: no frozen direction), and at a crossing the gap
// is the same at every pair of particles along the two chords: the distance of the chords'
// lines less the radii, so that elements built again elsewhere on the same chords measure
// the same penetration. A frozen normal tilted by 0.01 rad measures gaps that move with the
// particles' offset across it.
TEST(ContactElement, FollowedNormalGapIsTheChordsDistanceWhereverTheParticles) {
  std::mt19937 rng(12);
  ContactInput in = followed_crossing(rng, 1e-3, Vec3::Zero(), 0.0);
  const ContactOutput out = contact_element(in, false);
  const ContactVector fd = central_differences(in, [](const ContactOutput& o) {
                             return Eigen::Matrix<double, 1, 1>(o.energy);
                           }).transpose();
  EXPECT_LT((fd - out.force).norm(), 1e-6 * out.force.norm());
  // Sections undeformed (unit directors square to the chords): the border reaches r along
  // any direction square to the chord, so the gap is the chords' lines' distance - 2 r.
  in.current = in.start;
  in.current(2) += 0.004 - 1e-3;
  in.current(11) -= 0.004 + 1e-3;
  const Vec3 ai = in.current.segment<3>(0), bi = in.current.segment<3>(9);
  const Vec3 aj = in.current.segment<3>(18), bj = in.current.segment<3>(27);
  const Vec3 m = (bi - ai).cross(bj - aj).normalized();
  const double lines = std::abs(m.dot(ai - aj));
  // Directors of i square to its tilted chord: the border reaches r along m only then.
  const Vec3 ti = (bi - ai).normalized();
  for (int node = 0; node < 2; ++node) {
    Vec3 g1 = in.current.segment<3>(9 * node + 3), g2 = in.current.segment<3>(9 * node + 6);
    g1 = (g1 - g1.dot(ti) * ti).normalized();
    g2 = (g2 - g2.dot(ti) * ti - g2.dot(g1) * g1).normalized();
    in.current.segment<3>(9 * node + 3) = g1;
    in.current.segment<3>(9 * node + 6) = g2;
  }
  ContactInput frozen = in;
  frozen.follow_normal = false;
  frozen.normal = Eigen::AngleAxisd(0.01, Vec3::UnitX()) * m;
  std::vector<double> followed_gaps, frozen_gaps;
  for (double si : {0.1, 0.5, 0.9})
    for (double sj : {0.2, 0.7}) {
      in.particle_i.s = frozen.particle_i.s = si;
      in.particle_j.s = frozen.particle_j.s = sj;
      followed_gaps.push_back(contact_element(in, false).gap);
      frozen_gaps.push_back(contact_element(frozen, false).gap);
    }
  for (double g : followed_gaps) EXPECT_NEAR(g, lines - 0.02, 1e-12);
  const auto [lo, hi] = std::minmax_element(frozen_gaps.begin(), frozen_gaps.end());
  EXPECT_GT(*hi - *lo, 1e-4); // 0.01 rad times offsets of up to 0.08 across the normal
}

// Nearly parallel chords (a sine below kFollowedSine): the frozen normal.
TEST(ContactElement, FollowedNormalFallsBackToTheFrozenOneOnParallelChords) {
  std::mt19937 rng(13);
  ContactInput in = crossing(rng, 1e-3, Vec3::Zero(), 0.0);
  in.follow_normal = true;
  // Element j turned to run along x too, 0.02 rad off.
  const double h = 0.05;
  in.current.segment<3>(18) = Vec3(-h, -0.02 * h, -0.01 + 1e-3);
  in.current.segment<3>(27) = Vec3(h, 0.02 * h, -0.01 + 1e-3);
  EXPECT_EQ(contact_element(in, false).normal, in.normal);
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

// Contact detection on the geometries the issue names as normal, not edge cases: crossings,
// long parallel stretches, a fibre wrapped around another, very different radii, a fibre
// touching itself, and a pair that touches only through the periodic box.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <numbers>

#include "entangle/contact/contact_element.hpp"
#include "entangle/contact/detection.hpp"
#include "entangle/sample/sample.hpp"

namespace entangle::contact {
namespace {

using std::numbers::pi;

/// Gap of a detected element in state x (the kernel's eq. 11).
double gap_at(const model::FibreModel& model, const VecX& x, const ContactElementGeometry& g) {
  ContactInput in;
  for (int side = 0; side < 2; ++side) {
    const auto& e =
        model.elements()[static_cast<std::size_t>(side == 0 ? g.element_i : g.element_j)];
    for (int m = 0; m < 9; ++m) {
      in.current(18 * side + m) = x(model::dof_index(e.node_a, m));
      in.current(18 * side + 9 + m) = x(model::dof_index(e.node_b, m));
    }
  }
  in.start = in.current;
  in.particle_i = g.particle_i;
  in.particle_j = g.particle_j;
  in.normal = g.normal;
  in.offset_j = g.offset_j;
  in.offset_j_start = g.offset_j;
  return contact_element(in, false).gap;
}

/// Gap of a detected element in the reference state.
double gap_of(const model::FibreModel& model, const ContactElementGeometry& g) {
  return gap_at(model, model.reference(), g);
}

/// The smallest gap over the detected elements.
double smallest_gap(const model::FibreModel& model, const Detection& d) {
  double smallest = INFINITY;
  for (const auto& g : d.elements) smallest = std::min(smallest, gap_of(model, g));
  return smallest;
}

void expect_well_formed(const model::FibreModel& model, const Detection& d) {
  for (const auto& g : d.elements) {
    EXPECT_NEAR(g.normal.norm(), 1.0, 1e-12);
    EXPECT_TRUE(g.normal.allFinite());
    const double ri = model
                          .fibres()[static_cast<std::size_t>(
                              model.elements()[static_cast<std::size_t>(g.element_i)].fibre)]
                          .radius;
    const double rj = model
                          .fibres()[static_cast<std::size_t>(
                              model.elements()[static_cast<std::size_t>(g.element_j)].fibre)]
                          .radius;
    EXPECT_NEAR(std::hypot(g.particle_i.xi1, g.particle_i.xi2), ri, 1e-12 * ri); // on the border
    EXPECT_NEAR(std::hypot(g.particle_j.xi1, g.particle_j.xi2), rj, 1e-12 * rj);
    EXPECT_GE(g.particle_i.s, 0.0);
    EXPECT_LE(g.particle_i.s, 1.0);
  }
}

TEST(Detection, CrossingGivesOneZoneWithAPointAtTheCrossing) {
  const double r = 0.01, gap = 0.002;
  const model::FibreModel model(
      {{{Vec3(-0.3, 0, 0), Vec3(0.3, 0, 0)}, 24, r},
       {{Vec3(0.01, -0.3, 2 * r + gap), Vec3(0.01, 0.3, 2 * r + gap)}, 24, r}},
      beam::Material{});
  const Detection d = detect_contacts(model, model.reference(), std::nullopt, DetectionSettings{});
  ASSERT_EQ(d.zones.size(), 1u);
  expect_well_formed(model, d);
  const double smallest = smallest_gap(model, d);
  EXPECT_NEAR(smallest, gap, 1e-9);
  // At 90 degrees the normal is the tangents' cross product, from the upper fibre down.
  EXPECT_NEAR(std::abs(d.elements[d.elements.size() / 2].normal.z()), 1.0, 1e-12);
}

// follow_normal: where a point's normal is its two elements' chords' common perpendicular
// (the crossing regime), its element follows the chords (ContactElementGeometry::
// follow_normal); the points whose chords' closest approach lies off them (their normal the
// direction of that approach: the chords' extended lines would see a penetration where the
// fibres are apart) and those along parallel fibres (the centroids' direction) are frozen.
// Off by default.
TEST(Detection, CrossingPointsFollowTheChordsNormal) {
  const double r = 0.01, gap = 0.002;
  const model::FibreModel crossing(
      {{{Vec3(-0.3, 0, 0), Vec3(0.3, 0, 0)}, 24, r},
       {{Vec3(0.01, -0.2, 2 * r + gap), Vec3(0.01, 0.3, 2 * r + 2 * gap)}, 24, r}},
      beam::Material{});
  DetectionSettings follow;
  follow.follow_normal = true;
  const Detection d = detect_contacts(crossing, crossing.reference(), std::nullopt, follow);
  ASSERT_EQ(d.zones.size(), 1u);
  ASSERT_GE(d.elements.size(), 3u);
  const auto chord = [&](int element) {
    const auto& e = crossing.elements()[static_cast<std::size_t>(element)];
    const VecX& x = crossing.reference();
    return Vec3(x.segment<3>(model::dof_index(e.node_b, 0)) -
                x.segment<3>(model::dof_index(e.node_a, 0)));
  };
  int followed = 0, frozen = 0;
  for (const auto& g : d.elements) {
    const double along =
        std::abs(g.normal.dot(chord(g.element_i).cross(chord(g.element_j)).normalized()));
    EXPECT_EQ(g.follow_normal, along > 1.0 - 1e-10) << "cosine " << along;
    (g.follow_normal ? followed : frozen) += 1;
  }
  // The point nearest the crossing (x = 0.01 on fibre i, y = 0 on fibre j) follows.
  const auto nearest = std::min_element(d.elements.begin(), d.elements.end(), [](auto& a, auto& b) {
    return std::abs(a.abscissa_i - 0.31) + std::abs(a.abscissa_j - 0.2) <
           std::abs(b.abscissa_i - 0.31) + std::abs(b.abscissa_j - 0.2);
  });
  EXPECT_TRUE(nearest->follow_normal);
  EXPECT_GE(followed, 1);
  EXPECT_GE(frozen, 1);
  for (const auto& g :
       detect_contacts(crossing, crossing.reference(), std::nullopt, DetectionSettings{}).elements)
    EXPECT_FALSE(g.follow_normal);
  const model::FibreModel parallel(
      {{{Vec3(0, 0, 0), Vec3(0.5, 0, 0)}, 40, r},
       {{Vec3(0.1, 0, 2 * r + gap), Vec3(0.4, 0, 2 * r + gap)}, 20, r}},
      beam::Material{});
  const Detection along = detect_contacts(parallel, parallel.reference(), std::nullopt, follow);
  ASSERT_FALSE(along.elements.empty());
  for (const auto& g : along.elements) EXPECT_FALSE(g.follow_normal);
}

// lateral_reach: at a crossing at 90 degrees every point of the zone measures the crossing's
// gap along the tangents' cross product, however far its centroids are apart across it. With
// a reach, a point's load follows the offset of its centroids across the normal (full to a
// quarter of the reach, none beyond it): the point at the crossing keeps its full load, those
// a reach off it are dropped, the others are the same elements as without. Along parallel
// fibres the centroids face each other: every point keeps its full load.
TEST(Detection, LateralReachLoadsThePointsWhereTheCentroidsFaceEachOther) {
  const double r = 0.01, gap = 0.002;
  const model::FibreModel crossing(
      {{{Vec3(-0.3, 0, 0), Vec3(0.3, 0, 0)}, 24, r},
       {{Vec3(0.01, -0.3, 2 * r + gap), Vec3(0.01, 0.3, 2 * r + gap)}, 24, r}},
      beam::Material{});
  DetectionSettings reach;
  reach.lateral_reach = 1.0;
  const Detection all =
      detect_contacts(crossing, crossing.reference(), std::nullopt, DetectionSettings{});
  const Detection loaded = detect_contacts(crossing, crossing.reference(), std::nullopt, reach);
  ASSERT_EQ(loaded.zones.size(), 1u);
  expect_well_formed(crossing, loaded);
  for (const auto& g : all.elements) EXPECT_EQ(g.weight, 1.0);
  // The centroids' offset across the normal, in radii: fibre i runs along x from -0.3, j
  // along y from -0.3 at x = 0.01, 2 r + gap above.
  auto offset = [&](const ContactElementGeometry& g) {
    const Vec3 d(-0.3 + g.abscissa_i - 0.01, 0.3 - g.abscissa_j, -(2 * r + gap));
    return (d - d.dot(g.normal) * g.normal).norm() / r;
  };
  int full = 0, dropped = 0;
  for (const auto& g : all.elements) {
    const double off = offset(g);
    const double x = std::clamp((off - 0.25) / 0.75, 0.0, 1.0);
    const double weight = 1.0 - x * x * (3.0 - 2.0 * x);
    const auto same =
        std::find_if(loaded.elements.begin(), loaded.elements.end(), [&](const auto& h) {
          return h.abscissa_i == g.abscissa_i && h.abscissa_j == g.abscissa_j;
        });
    if (weight < 1e-3) {
      EXPECT_EQ(same, loaded.elements.end()) << "offset " << off;
      ++dropped;
      continue;
    }
    ASSERT_NE(same, loaded.elements.end()) << "offset " << off;
    EXPECT_NEAR(same->weight, weight, 1e-9) << "offset " << off;
    if (off <= 0.25) ++full;
  }
  EXPECT_GE(full, 1);
  EXPECT_GE(dropped, 1);
  EXPECT_NEAR(smallest_gap(crossing, loaded), gap, 1e-9);

  const model::FibreModel parallel(
      {{{Vec3(0, 0, 0), Vec3(0.5, 0, 0)}, 40, r},
       {{Vec3(0.1, 0, 2 * r + gap), Vec3(0.4, 0, 2 * r + gap)}, 20, r}},
      beam::Material{});
  const Detection along = detect_contacts(parallel, parallel.reference(), std::nullopt, reach);
  EXPECT_EQ(along.elements.size(),
            detect_contacts(parallel, parallel.reference(), std::nullopt, DetectionSettings{})
                .elements.size());
  for (const auto& g : along.elements) EXPECT_NEAR(g.weight, 1.0, 1e-12);
}

TEST(Detection, ParallelFibresGiveALongZoneWithCentroidNormals) {
  const double r = 0.01, gap = 0.001;
  const model::FibreModel model({{{Vec3(0, 0, 0), Vec3(0.5, 0, 0)}, 40, r},
                                 {{Vec3(0.1, 0, 2 * r + gap), Vec3(0.4, 0, 2 * r + gap)}, 20, r}},
                                beam::Material{});
  const Detection d = detect_contacts(model, model.reference(), std::nullopt, DetectionSettings{});
  ASSERT_EQ(d.zones.size(), 1u);
  expect_well_formed(model, d);
  EXPECT_GE(d.elements.size(), 25u); // a point every radius over 0.3
  int inside = 0;
  for (const auto& g : d.elements) {
    // Along the part where both fibres run (the zone reaches a little past B's ends).
    const double x = 0.1 + g.abscissa_j;
    if (x < 0.1 + 2 * r || x > 0.4 - 2 * r) continue;
    ++inside;
    EXPECT_NEAR(std::abs(g.normal.z()), 1.0, 1e-9);
    EXPECT_NEAR(gap_of(model, g), gap, 1e-9);
  }
  EXPECT_GE(inside, 20);
}

// Two fibres at 24 degrees (the blended regime of seed 3.4), apart by half a radius where
// they are closest, in parallel planes 0.3 r apart: the common perpendicular of their lines
// (the tangents' cross product) is nearly normal to those planes, and their lines meet that
// far from each other only beyond the fibres' ends. Along that normal the surfaces would
// overlap by 1.7 r; no element may see a penetration where the fibres are apart.
TEST(Detection, FibresAtASmallAngleApartAreNotSeenAsPenetrating) {
  const double r = 0.01;
  const double angle = 24.0 * pi / 180.0;
  const Vec3 start_j(0, 2.5 * r, 0.3 * r);
  const Vec3 end_j = start_j + 0.3 * Vec3(std::cos(angle), std::sin(angle), 0);
  const model::FibreModel model(
      {{{Vec3(0, 0, 0), Vec3(0.3, 0, 0)}, 30, r}, {{start_j, end_j}, 30, r}}, beam::Material{});
  const Detection d = detect_contacts(model, model.reference(), std::nullopt, DetectionSettings{});
  ASSERT_EQ(d.zones.size(), 1u);
  ASSERT_FALSE(d.elements.empty());
  expect_well_formed(model, d);
  // The surfaces' distance at the closest approach (fibre j's start over fibre i).
  const double apart = std::hypot(2.5 * r, 0.3 * r) - 2.0 * r;
  for (const auto& g : d.elements) EXPECT_GE(gap_of(model, g), apart - 0.02 * r);
  // And they still see the fibres close: points a radius apart along a gap that opens at
  // sin(24 deg) per length are within half of that of the closest approach.
  EXPECT_LT(smallest_gap(model, d), apart + 0.5 * std::sin(angle) * r);
}

// A crimped fibre along another: j runs along i (+x) over 0.2 at a surface gap of 0.8 r, but
// its closest approach is a short kink where it doubles back (-x) while dipping to 0.05 r
// (a bend of a crimped fibre; crimp120_seed3 of the study at 73% strain had such a pair, its
// zone walked one way and the other at alternate rebuilds). The zone is long on both fibres
// and the close pairs advance together along both: both intervals walked the same way,
// whatever the tangents at the kink.
TEST(Detection, ACrimpedFibreAlongAnotherIsWalkedTheWayItRuns) {
  const double r = 0.01;
  const std::vector<Vec3> crimped{Vec3(0.10, 0, 2.8 * r),  Vec3(0.25, 0, 2.8 * r),
                                  Vec3(0.245, 0, 2.4 * r), Vec3(0.235, 0, 2.05 * r),
                                  Vec3(0.225, 0, 2.4 * r), Vec3(0.26, 0, 2.8 * r),
                                  Vec3(0.40, 0, 2.8 * r)};
  const model::FibreModel model({{{Vec3(0, 0, 0), Vec3(0.6, 0, 0)}, 120, r}, {crimped, 80, r}},
                                beam::Material{});
  const Detection d = detect_contacts(model, model.reference(), std::nullopt, DetectionSettings{});
  ASSERT_EQ(d.zones.size(), 1u);
  const Zone& zone = d.zones[0];
  expect_well_formed(model, d);
  EXPECT_GT(zone.b_i - zone.a_i, 0.2);
  EXPECT_GT(std::abs(zone.b_j - zone.a_j), 0.2);
  // The kink's tangent points back along i: the tangents at the closest approach alone would
  // walk j the other way.
  EXPECT_LT(zone.min_distance, 2.1 * r);
  EXPECT_LT(zone.a_j, zone.b_j);
  // Where j runs straight over i, away from the kink, its elements see the 0.8 r gap (walked
  // the other way, as the tangents at the kink had it before, fewer than five sampled it).
  int straight = 0;
  for (const auto& g : d.elements) {
    const double x = 0.10 + g.abscissa_j; // along j's first straight part
    if (x < 0.12 || x > 0.20) continue;
    ++straight;
    EXPECT_NEAR(gap_of(model, g), 0.8 * r, 0.02 * r);
  }
  EXPECT_GE(straight, 5);
}

// Two fibres crossing (at 90 and at 50 degrees), pressed 0.05 r into each other; then one
// moves rigidly by 0.6 r along both (the crossing slides across the pairs of abscissae its
// elements froze, off the line of a zone's points). In a zone marked for patches, a patch
// around the crossing holds a pair of material points within a lattice step of the pair
// that now touches, the line does not, and the patch built again in the new place is
// largely the same material pairs (each a fixed element: built again, it adds no energy).
TEST(Detection, ACrossingPatchKeepsTheMaterialPointsOfACrossingThatSlid) {
  const double r = 0.01;
  for (const double angle : {0.5 * pi, 50.0 * pi / 180.0}) {
    const Vec3 t(std::cos(angle), std::sin(angle), 0.0);
    const double z = 1.95 * r;
    const model::FibreModel model({{{Vec3(-0.3, 0, 0), Vec3(0.3, 0, 0)}, 24, r},
                                   {{Vec3(0, 0, z) - 0.3 * t, Vec3(0, 0, z) + 0.3 * t}, 24, r}},
                                  beam::Material{});
    DetectionSettings line;
    line.point_spacing = 0.5;
    DetectionSettings patch = line;
    patch.crossing_patch = 2;
    for (const double sign : {1.0, -1.0}) {
      // Fibre j moved by d: the crossing is then at x = d_x - d_y cos/sin on i, and at
      // -d_y / sin along j, from the middles.
      const Vec3 d(0.6 * r, sign * 0.6 * r, 0.0);
      const double si = 0.3 + d.x() - d.y() * std::cos(angle) / std::sin(angle);
      const double sj = 0.3 - d.y() / std::sin(angle);
      VecX slid = model.reference();
      const auto& fj = model.fibres()[1];
      for (int n = fj.first_node; n < fj.first_node + fj.n_nodes; ++n)
        slid.segment<3>(model::dof_index(n, 0)) += d;
      const auto nearest = [&](const Detection& det) {
        double best = INFINITY;
        for (const auto& g : det.elements)
          best = std::min(best, std::max(std::abs(g.abscissa_i - si), std::abs(g.abscissa_j - sj)));
        return best / r;
      };
      const Detection before_line = detect_contacts(model, model.reference(), std::nullopt, line);
      // Patches only in a zone marked so (ContactSet::patch_slid_zones): not in this one yet.
      ASSERT_EQ(before_line.zones.size(), 1u);
      EXPECT_EQ(detect_contacts(model, model.reference(), std::nullopt, patch).elements.size(),
                before_line.elements.size());
      PreviousZone marked{before_line.zones[0], {}};
      marked.zone.patched = true;
      const Detection before =
          detect_contacts(model, model.reference(), std::nullopt, patch, {marked});
      const Detection after = detect_contacts(model, slid, std::nullopt, patch, {marked});
      ASSERT_EQ(before.zones.size(), 1u);
      EXPECT_TRUE(before.zones[0].patched);
      ASSERT_EQ(after.zones.size(), 1u);
      expect_well_formed(model, before);
      EXPECT_NEAR(smallest_gap(model, before), -0.05 * r, 1e-9);
      EXPECT_GE(before.elements.size(), 25u);
      EXPECT_LE(nearest(before), 0.3) << "angle " << angle << " sign " << sign;
      // The line: pairs of abscissae that advance together; one of the two slides is off it.
      // The line: pairs of abscissae that advance together along both fibres; the crossing
      // that moves forward along i and back along j leaves it.
      if (sign > 0.0) {
        EXPECT_GT(nearest(before_line), 0.5) << "angle " << angle;
      }
      int same = 0;
      for (const auto& a : after.elements)
        for (const auto& b : before.elements)
          if (a.abscissa_i == b.abscissa_i && a.abscissa_j == b.abscissa_j) ++same;
      EXPECT_GE(same, 9) << "angle " << angle << " sign " << sign;
    }
  }
}

TEST(Detection, FibreWrappedAroundAnother) {
  // B wraps half-way around A's axis (the z axis) at a distance 2r + gap: A's axis lies in
  // the normal plane of the intermediate geometry.
  const double r = 0.01, gap = 0.001, radius = 2 * r + gap;
  std::vector<Vec3> arc;
  for (int k = 0; k <= 40; ++k) {
    const double a = pi * k / 40;
    arc.emplace_back(radius * std::cos(a), radius * std::sin(a), 0.0);
  }
  const model::FibreModel model({{{Vec3(0, 0, -0.2), Vec3(0, 0, 0.2)}, 20, r}, {arc, 20, r}},
                                beam::Material{});
  const Detection d = detect_contacts(model, model.reference(), std::nullopt, DetectionSettings{});
  ASSERT_GE(d.zones.size(), 1u);
  expect_well_formed(model, d);
  int touching = 0;
  for (const auto& g : d.elements) {
    const double gp = gap_of(model, g);
    EXPECT_TRUE(std::isfinite(gp));
    if (std::abs(gp - gap) < 0.2 * r) ++touching;
  }
  EXPECT_GE(touching, 3);
}

TEST(Detection, VeryDifferentRadii) {
  const double thick = 0.05, thin = 0.002, gap = 0.0005;
  const model::FibreModel model(
      {{{Vec3(-0.3, 0, 0), Vec3(0.3, 0, 0)}, 24, thick},
       {{Vec3(0, -0.1, thick + thin + gap), Vec3(0, 0.1, thick + thin + gap)}, 40, thin}},
      beam::Material{});
  const Detection d = detect_contacts(model, model.reference(), std::nullopt, DetectionSettings{});
  ASSERT_EQ(d.zones.size(), 1u);
  expect_well_formed(model, d);
  const double smallest = smallest_gap(model, d);
  EXPECT_NEAR(smallest, gap, 1e-9);
}

TEST(Detection, FibreTouchingItself) {
  // A loop: straight along x, round a horizontal circle while rising by 2r + gap, then
  // straight along -y over its own start, which it crosses 2r + gap higher.
  const double r = 0.01, gap = 0.001, h = 2 * r + gap;
  std::vector<Vec3> loop{Vec3(-0.2, 0, 0), Vec3(0, 0, 0)};
  for (int k = 1; k <= 30; ++k) {
    const double theta = -0.5 * pi + 1.5 * pi * k / 30;
    loop.emplace_back(0.1 * std::cos(theta), 0.1 + 0.1 * std::sin(theta), h * k / 30.0);
  }
  loop.emplace_back(-0.1, -0.2, h);
  const model::FibreModel model({{loop, 80, r}}, beam::Material{});
  const Detection d = detect_contacts(model, model.reference(), std::nullopt, DetectionSettings{});
  ASSERT_GE(d.zones.size(), 1u);
  for (const auto& z : d.zones) EXPECT_EQ(z.fibre_i, z.fibre_j);
  expect_well_formed(model, d);
  const double smallest = smallest_gap(model, d);
  EXPECT_NEAR(smallest, gap, 1e-6);
}

TEST(Detection, ThroughThePeriodicBoxOnly) {
  const double r = 0.01, gap = 0.001;
  const geometry::PeriodicBox box{Vec3(1, 1, 1)};
  // A near x = 1, B near x = 0: they touch only through the face.
  const model::FibreModel model(
      {{{Vec3(0.995, 0.3, 0.5), Vec3(0.995, 0.7, 0.5)}, 16, r},
       {{Vec3(0.995 + 2 * r + gap - 1.0, 0.5, 0.3), Vec3(0.995 + 2 * r + gap - 1.0, 0.5, 0.7)},
        16,
        r}},
      beam::Material{});
  EXPECT_TRUE(
      detect_contacts(model, model.reference(), std::nullopt, DetectionSettings{}).zones.empty());
  const Detection d = detect_contacts(model, model.reference(), box, DetectionSettings{});
  ASSERT_EQ(d.zones.size(), 1u);
  EXPECT_EQ(std::abs(d.zones[0].image.x()), 1);
  expect_well_formed(model, d);
  const double smallest = smallest_gap(model, d);
  EXPECT_NEAR(smallest, gap, 1e-9);
}

// A line cut at a box face is two fibres tied across it (model::FibreLink): a fibre that
// crosses the line at the tie touches it as it would anywhere else along it. One zone, whose
// points see the same gaps as where the same crossing is in the middle of a fibre; with a zone
// per fibre, the two pieces each had a zone there (two sets of points on one crossing, each
// clamped at the tie).
TEST(Detection, AZoneGoesOnAcrossATie) {
  const double r = 0.01, gap = 0.001;
  const geometry::PeriodicBox box{Vec3(1, 1, 1)};
  // Line A along x: x from 0.6 to 1 (fibre 0), then on from 0 to 0.4 (fibre 1, met as its
  // image +x): its nodes every 0.01. Fibre B along y at x_b, 2r + gap above A.
  auto detect = [&](double x_b) {
    const model::FibreModel model(
        {{{Vec3(0.6, 0.5, 0.5), Vec3(1.0, 0.5, 0.5)}, 40, r},
         {{Vec3(0.0, 0.5, 0.5), Vec3(0.4, 0.5, 0.5)}, 40, r},
         {{Vec3(x_b, 0.3, 0.5 + 2 * r + gap), Vec3(x_b, 0.7, 0.5 + 2 * r + gap)}, 40, r}},
        beam::Material{}, {{0, 1, Eigen::Vector3i(1, 0, 0)}});
    const Detection d = detect_contacts(model, model.reference(), box, DetectionSettings{});
    expect_well_formed(model, d);
    std::vector<double> gaps;
    for (const auto& g : d.elements) gaps.push_back(gap_of(model, g));
    std::sort(gaps.begin(), gaps.end());
    return std::make_pair(d.zones.size(), gaps);
  };
  // B crosses A 0.001 before the tie, and (the same geometry, 0.2 along) in fibre 0's middle.
  const auto [zones_at_tie, at_tie] = detect(0.999);
  const auto [zones_inside, inside] = detect(0.799);
  EXPECT_EQ(zones_at_tie, 1u);
  EXPECT_EQ(zones_inside, 1u);
  ASSERT_EQ(at_tie.size(), inside.size());
  for (std::size_t k = 0; k < at_tie.size(); ++k) EXPECT_NEAR(at_tie[k], inside[k], 1e-9);
  EXPECT_NEAR(at_tie.front(), gap, 1e-9);
}

// A ring (a line that closes on itself through the box: a straight fibre tied to itself, or
// pieces tied round) has a head where its arc length starts again, nowhere on the fibre. A
// fibre that crosses it there touches it as anywhere else: one zone, its interval reaching
// across the head, whose points see the same gaps as the same crossing in the middle. Before
// the zones went round rings, the pairs on both sides of the head were two zones, each with
// a full set of points on the one crossing (compressed, twice the load: see
// Compression.ACrossingAtARingsHeadLoadsAsAnywhere).
TEST(Detection, AZoneGoesRoundARingsHead) {
  const double r = 0.01, gap = 0.001;
  const geometry::PeriodicBox box{Vec3(1, 1, 1)};
  // `pieces` 1: line A is one fibre along x from x = 0.6, tied to itself across x; 2: from
  // x = 0.6 to 1 (fibre 0) and on from 0 to 0.6 (fibre 1), tied round. Nodes every 1/90 on A,
  // 0.4/37 on B (no point of a zone on a node, no pair on a zone's thresholds: there which
  // of two elements takes a point is round-off). B crosses A at x_b, 2r + gap above it.
  auto detect = [&](int pieces, double x_b) {
    std::vector<model::FibreGeometry> geometries;
    std::vector<model::FibreLink> links;
    if (pieces == 1) {
      geometries.push_back({{Vec3(0.6, 0.5, 0.5), Vec3(1.6, 0.5, 0.5)}, 90, r});
      links.push_back({0, 0, Eigen::Vector3i(1, 0, 0)});
    } else {
      geometries.push_back({{Vec3(0.6, 0.5, 0.5), Vec3(1.0, 0.5, 0.5)}, 36, r});
      geometries.push_back({{Vec3(0.0, 0.5, 0.5), Vec3(0.6, 0.5, 0.5)}, 54, r});
      links.push_back({0, 1, Eigen::Vector3i(1, 0, 0)});
      links.push_back({1, 0, Eigen::Vector3i(0, 0, 0)});
    }
    geometries.push_back(
        {{Vec3(x_b, 0.3, 0.5 + 2 * r + gap), Vec3(x_b, 0.7, 0.5 + 2 * r + gap)}, 37, r});
    const model::FibreModel model(geometries, beam::Material{}, links);
    EXPECT_FALSE(model.fibres()[0].loop_image.isZero());
    const Detection d = detect_contacts(model, model.reference(), box, DetectionSettings{});
    expect_well_formed(model, d);
    std::vector<double> gaps;
    for (const auto& g : d.elements) gaps.push_back(gap_of(model, g));
    std::sort(gaps.begin(), gaps.end());
    return std::make_tuple(d.zones.size(), gaps, d.zones);
  };
  for (const int pieces : {1, 2})
    // Just after the head, just before it; against the same offsets from a node half a turn
    // round (x = 0.1).
    for (const double offset : {0.003, -0.003, 0.0051}) {
      const auto [zones_inside, inside, zi] = detect(pieces, 0.1 + offset);
      const auto [zones_at_head, at_head, zones] = detect(pieces, 0.6 + offset);
      EXPECT_EQ(zones_inside, 1u);
      EXPECT_EQ(zones_at_head, 1u) << pieces << " piece(s), offset " << offset;
      ASSERT_EQ(at_head.size(), inside.size()) << pieces << " piece(s), offset " << offset;
      for (std::size_t k = 0; k < at_head.size(); ++k)
        EXPECT_NEAR(at_head[k], inside[k], 1e-9) << pieces << " piece(s), offset " << offset;
      EXPECT_NEAR(at_head.front(), gap, 1e-9);
      // The zone reaches across the head (its arc lengths on A run below 0 or beyond 1).
      ASSERT_FALSE(zones.empty());
      EXPECT_TRUE(zones[0].a_i < 0.0 || zones[0].b_i > 1.0) << zones[0].a_i << " " << zones[0].b_i;
    }
}

// Two rings along each other all round (straight fibres along x, each tied to itself, their
// heads together or apart): a zone longer than half a ring is not put on one turn (it would
// cover the ring more than once); it is split at the heads as the lines' own clusters. Every
// point sees the gap, and the zones cover the ring about once: measured 1.069 with the heads
// together (two short zones of the pairs that meet diagonally across the heads, 0.04 each,
// beside the main one; the same before the zones went round rings, then clamped at the head),
// 1.033 with them apart (two zones, abutting at one head and overlapping by 0.033 at the
// other). A zone all round a ring, one closed intermediate geometry, is not built.
TEST(Detection, RingsAlongEachOtherAllRound) {
  const double r = 0.01, gap = 0.001;
  const geometry::PeriodicBox box{Vec3(1, 1, 1)};
  for (const double head_b : {0.6, 0.37}) {
    const model::FibreModel model(
        {{{Vec3(0.6, 0.5, 0.5), Vec3(1.6, 0.5, 0.5)}, 90, r},
         {{Vec3(head_b, 0.5, 0.5 + 2 * r + gap), Vec3(head_b + 1, 0.5, 0.5 + 2 * r + gap)}, 90, r}},
        beam::Material{}, {{0, 0, Eigen::Vector3i(1, 0, 0)}, {1, 1, Eigen::Vector3i(1, 0, 0)}});
    const Detection d = detect_contacts(model, model.reference(), box, DetectionSettings{});
    expect_well_formed(model, d);
    ASSERT_FALSE(d.elements.empty());
    double covered = 0.0;
    for (const Zone& z : d.zones) covered += z.b_i - z.a_i;
    EXPECT_GT(covered, 1.0 - 1e-9) << "heads at 0.6 and " << head_b;
    EXPECT_LT(covered, 1.1) << "heads at 0.6 and " << head_b;
    for (const auto& g : d.elements)
      EXPECT_NEAR(gap_of(model, g), gap, 1e-9) << "heads at 0.6 and " << head_b;
    // About one point a radius (DetectionSettings::point_spacing) along the ring, not two.
    EXPECT_LT(d.elements.size(), 1.2 / r) << "heads at 0.6 and " << head_b;
    EXPECT_GT(d.elements.size(), 0.9 / r) << "heads at 0.6 and " << head_b;
    std::printf("[ rings along ] heads at 0.6 and %.2f: %zu zones covering %.4f, %zu points\n",
                head_b, d.zones.size(), covered, d.elements.size());
  }
}

// A random periodic sample with its fibres moved rigidly at random (overlapping, as in a
// compression step that went too far): in every zone some contact element sees the fibres as
// close as the zone's closest element chords are, within a tenth of a radius. The points of
// the intermediate geometry alone can miss that spot where the centrelines kink at a node or
// parts of fibres cross at a wide angle: one zone of the 78 here by 0.14 r, before the nearest
// point was moved onto each local minimum of the chords' distance. What remains (measured:
// 0.094 r at most) is the sections' tilt against the chords at the kinks of this coarse mesh:
// a section is a disc normal to the interpolated directors, the chords' distance a capsule.
TEST(Detection, EveryZoneSeesItsClosestApproach) {
  int zones = 0;
  for (const double shift : {1.0, 2.0, 3.0})
    for (const std::uint64_t seed : {1u, 2u, 3u, 4u, 5u, 6u, 7u, 8u}) {
      sample::SampleParameters p; // the paper's material (radius 0.015, crimp 90 degrees)
      p.box = Vec3(0.5, 0.5, 0.5);
      p.volume_fraction = 0.05;
      p.seed = seed;
      const sample::Sample sample = sample::generate_sample(p);
      const model::FibreModel model(sample::fibre_geometries(sample), beam::Material{},
                                    sample::fibre_links(sample));
      // Each fibre moved rigidly by up to `shift` radii (sections stay normal to the axes;
      // the ties across the box faces open).
      VecX x = model.reference();
      std::uint64_t state = seed * 2654435761u + 1;
      auto uniform = [&] {
        state = state * 6364136223846793005u + 1442695040888963407u;
        return static_cast<double>(state >> 11) / 9007199254740992.0 * 2.0 - 1.0;
      };
      std::map<int, std::vector<double>> ends; // the fibres' ends along each line
      for (const auto& f : model.fibres()) {
        const Vec3 move = shift * p.radius * Vec3(uniform(), uniform(), uniform());
        for (int n = f.first_node; n < f.first_node + f.n_nodes; ++n)
          x.segment<3>(model::dof_index(n, 0)) += move;
        ends[f.chain].push_back(f.chain_offset);
        ends[f.chain].push_back(f.chain_offset + f.arc_length.back());
      }
      const geometry::PeriodicBox box = sample.box;
      const Detection d = detect_contacts(model, x, box, DetectionSettings{});
      std::vector<double> seen(d.zones.size(), INFINITY);
      for (const auto& g : d.elements)
        seen[static_cast<std::size_t>(g.zone)] =
            std::min(seen[static_cast<std::size_t>(g.zone)], gap_at(model, x, g));
      for (std::size_t z = 0; z < d.zones.size(); ++z) {
        const Zone& zone = d.zones[z];
        const double chords = zone.min_distance - 2.0 * p.radius;
        if (chords > 0.0) continue; // overlapping zones only
        // Not at a fibre's end: a beam ends in a flat section, which the chords' distance
        // (a round cap) does not measure, and the moves opened the ties (a zone goes on
        // along its lines across them).
        auto at_end = [&](int line, double a, double b) {
          return std::any_of(ends[line].begin(), ends[line].end(),
                             [&](double s) { return s >= std::min(a, b) && s <= std::max(a, b); });
        };
        if (at_end(zone.fibre_i, zone.a_i, zone.b_i) || at_end(zone.fibre_j, zone.a_j, zone.b_j))
          continue;
        ++zones;
        EXPECT_LT(seen[z], chords + 0.1 * p.radius)
            << "seed " << seed << " shift " << shift << " zone " << z;
      }
    }
  EXPECT_GT(zones, 60); // measured: 68 (78 before the zones went on across ties)
}

// A zone one increment later is matched to its former self, not to another zone of the same
// two fibres that abuts it along one of them (in the paper's sample at 70% strain, two zones of
// fibres 18 and 32 shared the abscissa 0.9791 of fibre 18: the stiffened penalty of one went to
// the other at every increment, and the solver stiffened it again, for hundreds of increments).
TEST(Detection, ZoneOverlapMatchesAZoneToItsFormerSelf) {
  Zone first{18, 32, Eigen::Vector3i::Zero(), 0.916, 0.9791, 1.996, 2.079, 0.0};
  Zone second{18, 32, Eigen::Vector3i::Zero(), 0.9791, 1.1126, 0.5899, 0.7262, 0.0};
  Zone second_later = second;
  second_later.a_i += 0.001;
  second_later.b_j += 0.002;
  EXPECT_LT(zone_overlap(first, second_later), 0.0); // abut along fibre i, apart along j
  EXPECT_GT(zone_overlap(second, second_later), 0.2);
  // Fibres walked in opposite directions (b_j < a_j) overlap the same.
  Zone reversed = second_later;
  std::swap(reversed.a_j, reversed.b_j);
  EXPECT_DOUBLE_EQ(zone_overlap(second, reversed), zone_overlap(second, second_later));
  // Another image or pair of fibres never matches.
  Zone image = second;
  image.image = Eigen::Vector3i(0, 0, 1);
  EXPECT_LT(zone_overlap(second, image), 0.0);
  Zone other = second;
  other.fibre_j = 33;
  EXPECT_LT(zone_overlap(second, other), 0.0);
}

// On a ring (ZoneLoops), a zone described a turn round (its arc lengths shifted by the
// period, its image by the turn's) is the same zone: matched, with the turns that put it
// back, and nothing matches it without the loops.
TEST(Detection, ZoneOverlapMatchesAZoneAcrossARingsHead) {
  const ZoneLoops loops{1.0, 0.0, Eigen::Vector3i(1, 0, 0), Eigen::Vector3i::Zero()};
  const Zone before{0, 1, Eigen::Vector3i(0, 0, -1), -0.05, 0.05, 0.4, 0.6, 0.0};
  const Zone later{0, 1, Eigen::Vector3i(1, 0, -1), 0.951, 1.051, 0.41, 0.61, 0.0};
  std::array<int, 2> turns{0, 0};
  EXPECT_LT(zone_overlap(before, later), 0.0);
  EXPECT_NEAR(zone_overlap(before, later, loops, &turns), 0.099 + 0.19, 1e-12);
  EXPECT_EQ(turns[0], -1);
  EXPECT_EQ(turns[1], 0);
  const Zone back = turned(later, loops, turns[0], turns[1]);
  EXPECT_EQ(back.image, before.image);
  EXPECT_NEAR(back.a_i, -0.049, 1e-12);
  // Zones on rings are keyed by their lines alone.
  EXPECT_EQ(zone_key(before, true), zone_key(later, true));
  EXPECT_NE(zone_key(before), zone_key(later));
}

} // namespace
} // namespace entangle::contact

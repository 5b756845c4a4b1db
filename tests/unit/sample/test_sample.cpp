// Tests of the random periodic samples (seed section 5): the checks, each against an
// independent computation where one is possible.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>

#include <cmath>
#include <numbers>

#include "entangle/geometry/bspline.hpp"
#include "entangle/geometry/segment_distance.hpp"
#include "entangle/model/boundary.hpp"
#include "entangle/model/fibre_problem.hpp"
#include "entangle/sample/sample.hpp"

namespace entangle::sample {
namespace {

SampleParameters paper_sample(std::uint64_t seed, double bending_max = 90.0) {
  SampleParameters p; // box 1, radius 0.015, phi 2% (the seed's Table I)
  p.seed = seed;
  p.bending_angle_deg = {0.0, bending_max};
  return p;
}

double length_of(const std::vector<Vec3>& points) {
  double l = 0.0;
  for (std::size_t i = 1; i < points.size(); ++i) l += (points[i] - points[i - 1]).norm();
  return l;
}

TEST(BSpline, SpansJoinWithC2Continuity) {
  const std::vector<Vec3> c{{0, 0, 0}, {1, 0.2, 0},   {1.5, 1, 0.3},
                            {1, 2, 1}, {0, 2.5, 0.5}, {-1, 2, 0}};
  for (std::size_t k = 0; k + 4 < c.size(); ++k) {
    const auto left = geometry::bspline_span(c[k], c[k + 1], c[k + 2], c[k + 3], 1.0);
    const auto right = geometry::bspline_span(c[k + 1], c[k + 2], c[k + 3], c[k + 4], 0.0);
    EXPECT_LT((left.position - right.position).norm(), 1e-14);
    EXPECT_LT((left.first - right.first).norm(), 1e-14);
    EXPECT_LT((left.second - right.second).norm(), 1e-14);
  }
  // The derivatives are those of the position (central differences).
  const double h = 1e-5;
  const auto p = geometry::bspline_span(c[0], c[1], c[2], c[3], 0.4);
  const auto pp = geometry::bspline_span(c[0], c[1], c[2], c[3], 0.4 + h);
  const auto pm = geometry::bspline_span(c[0], c[1], c[2], c[3], 0.4 - h);
  EXPECT_LT((p.first - (pp.position - pm.position) / (2 * h)).norm(), 1e-8);
  EXPECT_LT((p.second - (pp.first - pm.first) / (2 * h)).norm(), 1e-8);
}

TEST(Sample, VolumeFractionAndPairings) {
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    const SampleParameters p = paper_sample(seed);
    const Sample s = generate_sample(p);
    double volume = 0.0;
    for (const auto& f : s.fibres)
      volume += length_of(f.points) * std::numbers::pi * f.radius * f.radius;
    EXPECT_NEAR(volume / s.box.volume() / p.volume_fraction, 1.0, 0.005) << "seed " << seed;
    // About 50 fibres, as the seed's samples.
    EXPECT_GT(s.fibres.size(), 20u);
    EXPECT_LT(s.fibres.size(), 150u);
    // Every end but the first and the last is paired.
    EXPECT_EQ(2 * s.pairs.size(), 2 * s.fibres.size() - 2);
    for (const auto& f : s.fibres)
      for (const Vec3& x : f.points)
        for (int k = 0; k < 3; ++k) {
          EXPECT_GE(x(k), 0.0);
          EXPECT_LE(x(k), s.box.lengths(k));
        }
    for (const EndPair& pair : s.pairs) {
      const auto& fa = s.fibres[static_cast<std::size_t>(pair.a.fibre)].points;
      const auto& fb = s.fibres[static_cast<std::size_t>(pair.b.fibre)].points;
      const Vec3 xa = pair.a.end ? fa.back() : fa.front();
      const Vec3 xb = pair.b.end ? fb.back() : fb.front();
      // a on the upper face of the axis, b on the lower, the same position otherwise.
      EXPECT_EQ(xa(pair.axis), s.box.lengths(pair.axis));
      EXPECT_EQ(xb(pair.axis), 0.0);
      Vec3 d = xa - xb;
      d(pair.axis) -= s.box.lengths(pair.axis);
      EXPECT_LT(d.norm(), 1e-12);
      // Same tangent: the line goes on through the face (outgoing direction at a, incoming at b).
      const Vec3 ta = pair.a.end ? (fa.back() - fa[fa.size() - 2]).normalized()
                                 : (fa.front() - fa[1]).normalized();
      const Vec3 tb = pair.b.end ? (fb[fb.size() - 2] - fb.back()).normalized()
                                 : (fb[1] - fb.front()).normalized();
      EXPECT_GT(ta.dot(tb), 1.0 - 1e-3) << "seed " << seed;
      EXPECT_GT(ta(pair.axis), 0.0);
    }
  }
}

TEST(Sample, SameSeedSameSampleBitForBit) {
  const Sample a = generate_sample(paper_sample(7));
  const Sample b = generate_sample(paper_sample(7));
  ASSERT_EQ(a.fibres.size(), b.fibres.size());
  for (std::size_t i = 0; i < a.fibres.size(); ++i) {
    ASSERT_EQ(a.fibres[i].points.size(), b.fibres[i].points.size());
    for (std::size_t k = 0; k < a.fibres[i].points.size(); ++k)
      for (int c = 0; c < 3; ++c) ASSERT_EQ(a.fibres[i].points[k](c), b.fibres[i].points[k](c));
    EXPECT_EQ(a.fibres[i].elements, b.fibres[i].elements);
  }
  const Sample other = generate_sample(paper_sample(8));
  EXPECT_NE(other.fibres.front().points[1](0), a.fibres.front().points[1](0));
}

TEST(Sample, LargerBendingIntervalGivesLargerCrimp) {
  double previous = 0.0;
  for (double amplitude : {30.0, 60.0, 90.0, 120.0}) {
    double crimp = 0.0;
    for (std::uint64_t seed : {1u, 2u, 3u})
      crimp += compute_stats(generate_sample(paper_sample(seed, amplitude)), 0.015).crimp_mean;
    crimp /= 3;
    EXPECT_GT(crimp, previous) << "amplitude " << amplitude;
    previous = crimp;
  }
}

/// Smallest distance between the axes of the meshed fibres, periodic images included, by
/// brute force, skipping element pairs that are neighbours along the generating line.
double brute_force_min_axis_distance(const Sample& s, double exclusion) {
  struct Chord {
    Vec3 a, b;
    double s0, s1;
  };
  std::vector<Chord> chords;
  for (const auto& f : s.fibres) {
    std::vector<double> arc;
    const auto nodes = model::resample_polyline(f.points, f.elements, &arc);
    for (std::size_t k = 1; k < nodes.size(); ++k)
      chords.push_back({nodes[k - 1], nodes[k], f.line_start + arc[k - 1], f.line_start + arc[k]});
  }
  double best = INFINITY;
  for (std::size_t i = 0; i < chords.size(); ++i)
    for (std::size_t j = i + 1; j < chords.size(); ++j) {
      const Chord& c = chords[i];
      const Chord& d = chords[j];
      if (std::max(d.s0 - c.s1, c.s0 - d.s1) < exclusion) continue;
      const Vec3 mid_c = 0.5 * (c.a + c.b), mid_d = 0.5 * (d.a + d.b);
      const Vec3 shift = s.box.minimum_image(mid_d - mid_c) - (mid_d - mid_c);
      best = std::min(best, geometry::closest_points(c.a, c.b, d.a + shift, d.b + shift).distance);
    }
  return best;
}

TEST(Sample, NoInitialInterpenetrationAcrossSeeds) {
  for (std::uint64_t seed = 1; seed <= 12; ++seed) {
    for (double amplitude : {60.0, 120.0}) {
      const SampleParameters p = paper_sample(seed, amplitude);
      const Sample s = generate_sample(p);
      // Exclusion: parts of the line within a few radii of each other along it.
      const double exclusion = (2 * (2 + p.clearance) + p.min_curvature_radius) * p.radius;
      EXPECT_GT(brute_force_min_axis_distance(s, exclusion), 2 * p.radius) << "seed " << seed;
      const SampleStats st = compute_stats(s, p.radius);
      EXPECT_GT(st.min_surface_distance, 0.0);
    }
  }
}

TEST(Sample, OrientationIsNearIsotropicForAnIsotropicLine) {
  // Bending uniform in [0, 180] degrees and torsion in [0, 360]: successive segment
  // directions decorrelate within a few segments. The tolerance on the eigenvalues of the
  // orientation tensor comes from the sample size: with N effectively independent directions
  // (line length over a correlation length of about 2 segments), each entry of the tensor
  // fluctuates by about sqrt(4 / (45 N)) (the variance of n_i n_j for isotropic n), and the
  // eigenvalues by about twice that; 4 standard deviations.
  SampleParameters p = paper_sample(11, 180.0);
  p.volume_fraction = 0.05;
  const Sample s = generate_sample(p);
  const SampleStats st = compute_stats(s, p.radius);
  const double mean_segment = 0.5 * (p.segment_length.min + p.segment_length.max);
  const double independent = s.report.line_length / (2.0 * mean_segment);
  const double tolerance = 4.0 * 2.0 * std::sqrt(4.0 / (45.0 * independent));
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(st.orientation_eigenvalues(k), 1.0 / 3.0, tolerance);
  EXPECT_NEAR(st.orientation.trace(), 1.0, 1e-12);
}

TEST(Sample, GeneratedShapeIsStressFree) {
  const Sample s = generate_sample(paper_sample(3));
  const model::FibreModel model(fibre_geometries(s), beam::Material{1e4, 0.3});
  // Hold one node per fibre so that the problem is well posed; at zero load the internal
  // force vanishes everywhere.
  std::vector<model::NodeCondition> holds;
  for (const auto& f : model.fibres()) {
    model::NodeCondition c;
    c.node = f.first_node;
    c.prescribed.fill(true);
    holds.push_back(c);
  }
  const model::BoundaryConditions bc(model, holds);
  model::FibreProblem problem(model, bc);
  const auto ev = problem.evaluate(problem.initial_unknowns(), 0.0, {});
  EXPECT_LT(ev.residual.norm(), 1e-12);
  problem.commit(problem.initial_unknowns(), 0.0);
  EXPECT_LT(problem.internal_force().norm(), 1e-12);
  EXPECT_LT(problem.elastic_energy(), 1e-20);
}

TEST(Sample, ImpossibleParametersFailWithAHint) {
  SampleParameters p = paper_sample(1);
  p.box = Vec3(0.2, 0.2, 0.2);
  p.volume_fraction = 0.6;
  try {
    generate_sample(p);
    FAIL() << "expected an error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("volume_fraction"), std::string::npos) << e.what();
  }
}

} // namespace
} // namespace entangle::sample

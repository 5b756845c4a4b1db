// Statistics of a periodic fibre sample, on the meshed fibres.
#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <numbers>
#include <set>

#include "entangle/geometry/segment_distance.hpp"
#include "entangle/geometry/segment_grid.hpp"
#include "entangle/sample/sample.hpp"

namespace entangle::sample {

namespace {

double polyline_length(const std::vector<Vec3>& points) {
  double length = 0.0;
  for (std::size_t i = 1; i < points.size(); ++i) length += (points[i] - points[i - 1]).norm();
  return length;
}

/// Chain and arc coordinate of each fibre's start along the line it belongs to: from the
/// generator's record, or by following the end pairings (an end paired with a start).
void line_coordinates(const Sample& sample, const std::vector<double>& lengths,
                      std::vector<int>& chain, std::vector<double>& start) {
  const std::size_t n = sample.fibres.size();
  chain.assign(n, -1);
  start.assign(n, 0.0);
  bool recorded = true;
  for (const auto& f : sample.fibres) recorded = recorded && f.line_start >= 0.0;
  if (recorded) {
    for (std::size_t i = 0; i < n; ++i) {
      chain[i] = 0;
      start[i] = sample.fibres[i].line_start;
    }
    return;
  }
  std::vector<int> next(n, -1), previous(n, -1);
  for (const EndPair& p : sample.pairs) {
    const FibreEnd* e = p.a.end == 1 ? &p.a : &p.b;
    const FibreEnd* s = p.a.end == 1 ? &p.b : &p.a;
    if (e->end != 1 || s->end != 0 || e->fibre == s->fibre) continue;
    next[static_cast<std::size_t>(e->fibre)] = s->fibre;
    previous[static_cast<std::size_t>(s->fibre)] = e->fibre;
  }
  int chains = 0;
  auto walk = [&](std::size_t head) {
    double s = 0.0;
    for (int f = static_cast<int>(head); f >= 0 && chain[static_cast<std::size_t>(f)] < 0;
         f = next[static_cast<std::size_t>(f)]) {
      chain[static_cast<std::size_t>(f)] = chains;
      start[static_cast<std::size_t>(f)] = s;
      s += lengths[static_cast<std::size_t>(f)];
    }
    ++chains;
  };
  for (std::size_t i = 0; i < n; ++i)
    if (previous[i] < 0) walk(i);
  for (std::size_t i = 0; i < n; ++i) // closed loops
    if (chain[i] < 0) walk(i);
}

} // namespace

double line_exclusion(const Sample& sample) {
  if (sample.parameters)
    return (2.0 * (2.0 + sample.parameters->clearance) + sample.parameters->min_curvature_radius) *
           sample.parameters->radius;
  double r_max = 0.0;
  for (const auto& f : sample.fibres) r_max = std::max(r_max, f.radius);
  return 5.0 * r_max;
}

bool for_each_close_pair(const Sample& sample, double cutoff, double exclusion,
                         const std::function<void(int, int, double)>& visit) {
  const std::size_t n = sample.fibres.size();
  std::vector<double> lengths(n);
  for (std::size_t i = 0; i < n; ++i) lengths[i] = polyline_length(sample.fibres[i].points);
  std::vector<int> chain;
  std::vector<double> line_start;
  line_coordinates(sample, lengths, chain, line_start);
  struct Chord {
    int fibre;
    Vec3 a, b;
    double s0, s1; // arc coordinates along the line
  };
  std::vector<Chord> chords;
  double longest = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    std::vector<double> arc;
    const auto nodes =
        model::resample_polyline(sample.fibres[i].points, sample.fibres[i].elements, &arc);
    for (std::size_t k = 1; k < nodes.size(); ++k) {
      chords.push_back({static_cast<int>(i), nodes[k - 1], nodes[k], line_start[i] + arc[k - 1],
                        line_start[i] + arc[k]});
      longest = std::max(longest, (nodes[k] - nodes[k - 1]).norm());
    }
  }
  for (int k = 0; k < 3; ++k)
    if (!(sample.box.lengths(k) > 2.0 * (cutoff + longest))) return false;
  geometry::SegmentGrid grid(sample.box, cutoff, longest);
  for (std::size_t e = 0; e < chords.size(); ++e) {
    const Chord& c = chords[e];
    grid.for_each_candidate(c.a, c.b, [&](int id, const Vec3& a2, const Vec3& b2) {
      const Chord& other = chords[static_cast<std::size_t>(id)];
      if (chain[static_cast<std::size_t>(c.fibre)] ==
              chain[static_cast<std::size_t>(other.fibre)] &&
          std::max(other.s0 - c.s1, c.s0 - other.s1) < exclusion)
        return; // neighbours along the same line
      const double distance = geometry::closest_points(c.a, c.b, a2, b2).distance;
      if (distance < cutoff) visit(c.fibre, other.fibre, distance);
    });
    grid.add(static_cast<int>(e), c.a, c.b);
  }
  return true;
}

SampleStats compute_stats(const Sample& sample, double near_distance) {
  SampleStats st;
  const std::size_t n = sample.fibres.size();
  st.fibres = static_cast<int>(n);
  st.near_distance = near_distance;
  if (n == 0) return st;
  std::vector<double> lengths(n), crimps(n);
  double r_max = 0.0, volume = 0.0, total_length = 0.0;
  Mat3 orientation = Mat3::Zero();
  for (std::size_t i = 0; i < n; ++i) {
    const SampleFibre& f = sample.fibres[i];
    lengths[i] = polyline_length(f.points);
    crimps[i] = lengths[i] / std::max(1e-300, (f.points.back() - f.points.front()).norm());
    r_max = std::max(r_max, f.radius);
    volume += lengths[i] * std::numbers::pi * f.radius * f.radius;
    total_length += lengths[i];
    for (std::size_t k = 1; k < f.points.size(); ++k) {
      const Vec3 d = f.points[k] - f.points[k - 1];
      const double l = d.norm();
      if (l > 0.0) orientation += (d / l) * (d / l).transpose() * l;
    }
    st.elements += f.elements;
  }
  auto mean_std = [](const std::vector<double>& v, double& mean, double& std_dev) {
    mean = 0.0;
    for (double x : v) mean += x;
    mean /= static_cast<double>(v.size());
    double var = 0.0;
    for (double x : v) var += (x - mean) * (x - mean);
    std_dev = v.size() > 1 ? std::sqrt(var / static_cast<double>(v.size() - 1)) : 0.0;
  };
  st.volume_fraction = volume / sample.box.volume();
  mean_std(lengths, st.length_mean, st.length_std);
  st.length_min = *std::min_element(lengths.begin(), lengths.end());
  st.length_max = *std::max_element(lengths.begin(), lengths.end());
  mean_std(crimps, st.crimp_mean, st.crimp_std);
  st.crimp_min = *std::min_element(crimps.begin(), crimps.end());
  st.crimp_max = *std::max_element(crimps.begin(), crimps.end());
  st.orientation = orientation / total_length;
  Eigen::SelfAdjointEigenSolver<Mat3> eig(st.orientation);
  st.orientation_eigenvalues = eig.eigenvalues();
  st.paired_ends = 2 * static_cast<int>(sample.pairs.size());
  st.unpaired_ends = 2 * static_cast<int>(n) - st.paired_ends;

  const double exclusion = line_exclusion(sample);
  const double cutoff = std::max(near_distance, 0.0) + 2.0 * r_max;
  st.min_surface_distance = std::numeric_limits<double>::infinity();
  std::set<std::pair<int, int>> near;
  for_each_close_pair(sample, cutoff, exclusion, [&](int fa, int fb, double distance) {
    const double gap = distance - sample.fibres[static_cast<std::size_t>(fa)].radius -
                       sample.fibres[static_cast<std::size_t>(fb)].radius;
    st.min_surface_distance = std::min(st.min_surface_distance, gap);
    if (gap < near_distance && fa != fb) near.insert({std::min(fa, fb), std::max(fa, fb)});
  });
  st.near_pairs = static_cast<int>(near.size());
  return st;
}

} // namespace entangle::sample

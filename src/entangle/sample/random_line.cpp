// The random periodic line of seed section 5: segments, B-spline smoothing, periodic cutting.
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>

#include "entangle/core/random.hpp"
#include "entangle/geometry/bspline.hpp"
#include "entangle/geometry/rotation.hpp"
#include "entangle/geometry/segment_distance.hpp"
#include "entangle/geometry/segment_grid.hpp"
#include "entangle/sample/sample.hpp"

namespace entangle::sample {

namespace {

using Vec3i = Eigen::Vector3i;
constexpr double kDegree = std::numbers::pi / 180.0;

/// One accepted span of the smoothed line and the state before it (for backtracking).
struct Span {
  Vec3 control;              ///< the control point this span added
  Vec3 direction, binormal;  ///< frame of the segment that ends at `control`
  std::vector<Vec3> samples; ///< points of the span, u = 0 .. 1 (unwrapped space)
  std::vector<double> arc;   ///< arc length of the line at each sample
  std::vector<double> cuts;  ///< arc lengths where the span crosses a face
  Vec3i cell_after;          ///< periodic cell of the span's last point
};

Vec3i cell_of(const Vec3& x, const Vec3& box) {
  return Vec3i(static_cast<int>(std::floor(x.x() / box.x())),
               static_cast<int>(std::floor(x.y() / box.y())),
               static_cast<int>(std::floor(x.z() / box.z())));
}

/// The face crossings of the segment [p, q] (cells cp, cq): parameters t in (0, 1] with the
/// axis and the plane coordinate, sorted.
struct Crossing {
  double t;
  int axis;
  double plane;
  int step; ///< +1: towards higher cells
};

std::vector<Crossing> crossings_of(const Vec3& p, const Vec3& q, const Vec3i& cp, const Vec3i& cq,
                                   const Vec3& box) {
  std::vector<Crossing> out;
  for (int k = 0; k < 3; ++k) {
    if (cp(k) == cq(k)) continue;
    const int step = cq(k) > cp(k) ? 1 : -1;
    // Segments are much shorter than the box: at most one plane per axis.
    const double plane = (step > 0 ? cq(k) : cp(k)) * box(k);
    const double t = (plane - p(k)) / (q(k) - p(k));
    out.push_back({std::clamp(t, 0.0, 1.0), k, plane, step});
  }
  std::sort(out.begin(), out.end(), [](const Crossing& a, const Crossing& b) {
    return a.t < b.t || (a.t == b.t && a.axis < b.axis);
  });
  return out;
}

double curvature(const geometry::SplinePoint& p) {
  const double speed = p.first.norm();
  return p.first.cross(p.second).norm() / (speed * speed * speed);
}

class LineBuilder {
public:
  explicit LineBuilder(const SampleParameters& p)
      : p_(p), box_{p.box}, rng_(p.seed), d_min_((2.0 + p.clearance) * p.radius),
        exclusion_(2.0 * d_min_ + p.min_curvature_radius * p.radius),
        grid_(box_, d_min_, 0.5 * p.radius) {
    target_ = p.volume_fraction * box_.volume() / (std::numbers::pi * p.radius * p.radius);
  }

  Sample build() {
    start();
    const double expected_spans = target_ / (0.5 * (p_.segment_length.min + p_.segment_length.max));
    const long long redraw_limit = static_cast<long long>(200.0 * expected_spans) + 2000;
    int failures = 0;
    int depth = 1;               // spans removed by the next backtrack
    double last_dead_end = -1.0; // line length at the last backtrack
    while (true) {
      const double end = final_length();
      if (end >= 0.0) return finish(end);
      const Attempt attempt = try_span();
      if (attempt == Attempt::accepted) {
        failures = 0;
        continue;
      }
      ++report_.redraws;
      if (report_.redraws > redraw_limit)
        throw std::runtime_error(fmt::format(
            "could not grow the random line past {:.4g} of the {:.4g} needed for volume fraction "
            "{} ({} segments drawn again: {} too close, {} too curved, {} leaving too short a "
            "fibre): lower sample.volume_fraction, sample.clearance or "
            "sample.min_curvature_radius, or widen sample.segment_length",
            length(), target_, p_.volume_fraction, report_.redraws, report_.too_close,
            report_.too_curved, report_.too_short));
      if (attempt == Attempt::redraw && ++failures < p_.max_attempts) continue;
      failures = 0;
      if (spans_.empty()) {
        start(); // the start itself is a dead end (e.g. next to another face): start elsewhere
        continue;
      }
      // A dead end: remove spans, more of them (up to 8) while the line keeps getting stuck
      // at about the same place.
      const double here = length();
      depth =
          std::abs(here - last_dead_end) < 2.0 * p_.segment_length.max ? std::min(2 * depth, 8) : 1;
      last_dead_end = here;
      for (int k = 0; k < depth && !spans_.empty(); ++k) backtrack();
    }
  }

private:
  double length() const { return spans_.empty() ? 0.0 : spans_.back().arc.back(); }
  const Vec3& control(int back) const {
    return controls_[controls_.size() - 1 - static_cast<std::size_t>(back)];
  }

  void start() {
    // Start on the face z = 0, heading into the box (uniform on the hemisphere).
    const Vec3 origin(rng_.uniform(0.0, box_.lengths.x()), rng_.uniform(0.0, box_.lengths.y()),
                      0.0);
    const double cos_polar = rng_.uniform(0.05, 1.0);
    const double azimuth = rng_.uniform(0.0, 2.0 * std::numbers::pi);
    const double sin_polar = std::sqrt(1.0 - cos_polar * cos_polar);
    const Vec3 d(sin_polar * std::cos(azimuth), sin_polar * std::sin(azimuth), cos_polar);
    const double l = rng_.uniform(p_.segment_length.min, p_.segment_length.max);
    // Three collinear control points make the spline start exactly at `origin` with tangent d.
    controls_ = {origin - l * d, origin, origin + l * d};
    direction_ = d;
    binormal_ = geometry::any_perpendicular(d);
    cell_ = cell_of(origin, box_.lengths);
    cell_(2) = 0; // on the face z = 0: inside the box
    start_direction_ = direction_;
    start_binormal_ = binormal_;
    start_cell_ = cell_;
  }

  enum class Attempt { accepted, redraw, dead_end };

  /// Draws one segment and accepts its span if it keeps every constraint.
  Attempt try_span() {
    const double l = rng_.uniform(p_.segment_length.min, p_.segment_length.max);
    const double torsion =
        rng_.uniform(p_.torsion_angle_deg.min, p_.torsion_angle_deg.max) * kDegree;
    const double bending =
        rng_.uniform(p_.bending_angle_deg.min, p_.bending_angle_deg.max) * kDegree;
    // Seed Fig. 4: the bending axis turns about the previous segment by the torsion angle, the
    // new segment turns about the bending axis by the bending angle.
    const Vec3 binormal = geometry::rotation_matrix(torsion * direction_) * binormal_;
    const Vec3 direction =
        (geometry::rotation_matrix(bending * binormal) * direction_).normalized();
    const Vec3 new_control = control(0) + l * direction;

    Span span;
    span.control = new_control;
    span.direction = direction;
    span.binormal = (binormal - binormal.dot(direction) * direction).normalized();
    const Vec3& c0 = control(2);
    const Vec3& c1 = control(1);
    const Vec3& c2 = control(0);
    const double chord = (geometry::bspline_span(c0, c1, c2, new_control, 1.0).position -
                          geometry::bspline_span(c0, c1, c2, new_control, 0.0).position)
                             .norm();
    const int n = std::max(4, static_cast<int>(std::ceil(4.0 * chord / p_.radius)));
    const double start_arc = length();
    double arc = start_arc;
    Vec3i cell = cell_;
    double last_cut = last_cut_;
    const double max_curvature = 1.0 / (p_.min_curvature_radius * p_.radius);
    for (int j = 0; j <= n; ++j) {
      const geometry::SplinePoint point =
          geometry::bspline_span(c0, c1, c2, new_control, static_cast<double>(j) / n);
      if (curvature(point) > max_curvature) {
        ++report_.too_curved;
        return Attempt::redraw;
      }
      if (j > 0) {
        const Vec3& prev = span.samples.back();
        arc += (point.position - prev).norm();
        const Vec3i next_cell = cell_of(point.position, box_.lengths);
        for (const Crossing& c :
             crossings_of(prev, point.position, cell, next_cell, box_.lengths)) {
          const double cut = arc - (1.0 - c.t) * (point.position - prev).norm();
          if (cut - last_cut < p_.min_fibre_length * p_.radius) {
            ++report_.too_short;
            return Attempt::redraw;
          }
          span.cuts.push_back(cut);
          last_cut = cut;
        }
        cell = next_cell;
      }
      span.samples.push_back(point.position);
      span.arc.push_back(arc);
    }
    if (const int j = first_too_close(span); j >= 0) {
      ++report_.too_close;
      // The first part of a span is set by the previous control points: no redraw of this
      // segment can move it, only a backtrack can.
      return 4 * j < n ? Attempt::dead_end : Attempt::redraw;
    }
    // Accepted.
    for (int j = 0; j < n; ++j) {
      grid_.add(static_cast<int>(segment_arc_.size()), span.samples[static_cast<std::size_t>(j)],
                span.samples[static_cast<std::size_t>(j) + 1]);
      segment_arc_.push_back(
          {span.arc[static_cast<std::size_t>(j)], span.arc[static_cast<std::size_t>(j) + 1]});
    }
    span.cell_after = cell;
    controls_.push_back(new_control);
    direction_ = span.direction;
    binormal_ = span.binormal;
    cell_ = cell;
    last_cut_ = last_cut;
    spans_.push_back(std::move(span));
    ++report_.spans;
    return Attempt::accepted;
  }

  /// The first sample segment of `span` closer than d_min to another part of the line
  /// (periodic images included) that is farther along the line than the exclusion length, or
  /// -1 when there is none.
  int first_too_close(const Span& span) const {
    const std::size_t n = span.samples.size() - 1;
    for (std::size_t j = 0; j < n; ++j) {
      const Vec3& a = span.samples[j];
      const Vec3& b = span.samples[j + 1];
      const double s0 = span.arc[j];
      bool clear = true;
      grid_.for_each_candidate(a, b, [&](int id, const Vec3& a2, const Vec3& b2) {
        if (!clear) return;
        const auto& arc2 = segment_arc_[static_cast<std::size_t>(id)];
        if (s0 - arc2[1] < exclusion_) return; // a neighbour along the line
        if (geometry::closest_points(a, b, a2, b2).distance < d_min_) clear = false;
      });
      if (!clear) return static_cast<int>(j);
      // Within the span itself (a tight loop).
      for (std::size_t i = 0; i + 1 < j; ++i) {
        if (s0 - span.arc[i + 1] < exclusion_) break;
        const Vec3 shift = box_.minimum_image(span.samples[i] - a) - (span.samples[i] - a);
        if (geometry::closest_points(a, b, span.samples[i] + shift, span.samples[i + 1] + shift)
                .distance < d_min_)
          return static_cast<int>(j);
      }
    }
    return -1;
  }

  void backtrack() {
    const Span& last = spans_.back();
    for (std::size_t j = 0; j + 1 < last.samples.size(); ++j) {
      grid_.pop_back();
      segment_arc_.pop_back();
    }
    spans_.pop_back();
    controls_.pop_back();
    if (spans_.empty()) {
      direction_ = start_direction_;
      binormal_ = start_binormal_;
      cell_ = start_cell_;
    } else {
      const Span& previous = spans_.back();
      direction_ = previous.direction;
      binormal_ = previous.binormal;
      cell_ = previous.cell_after;
    }
    last_cut_ = 0.0;
    for (const Span& s : spans_)
      if (!s.cuts.empty()) last_cut_ = s.cuts.back();
    ++report_.backtracks;
    --report_.spans;
  }

  /// The arc length at which to end the line, or -1 while it is too short. Ends at the target
  /// length, moved on so that the last fibre is not shorter than min_fibre_length.
  double final_length() const {
    const double total = length();
    if (total < target_) return -1.0;
    double last_cut_before = 0.0;
    for (const Span& s : spans_)
      for (double c : s.cuts)
        if (c <= target_) last_cut_before = c;
    const double end = std::max(target_, last_cut_before + p_.min_fibre_length * p_.radius);
    return end <= total ? end : -1.0;
  }

  Sample finish(double end_arc) {
    // The whole line, unwrapped, truncated at end_arc.
    std::vector<Vec3> line;
    std::vector<double> arc;
    for (const Span& s : spans_) {
      for (std::size_t j = line.empty() ? 0 : 1; j < s.samples.size(); ++j) {
        if (s.arc[j] >= end_arc) {
          const double t = (end_arc - arc.back()) / (s.arc[j] - arc.back());
          line.push_back(line.back() + t * (s.samples[j] - line.back()));
          arc.push_back(end_arc);
          goto truncated;
        }
        line.push_back(s.samples[j]);
        arc.push_back(s.arc[j]);
      }
    }
  truncated:
    Sample sample;
    sample.box = box_;
    sample.parameters = p_;
    Vec3i cell = cell_of(line.front(), box_.lengths);
    cell(2) = 0;
    SampleFibre fibre;
    fibre.radius = p_.radius;
    fibre.line_start = 0.0;
    auto in_box = [&](const Vec3& x, const Vec3i& c) {
      return Vec3(x.x() - c.x() * box_.lengths.x(), x.y() - c.y() * box_.lengths.y(),
                  x.z() - c.z() * box_.lengths.z());
    };
    fibre.points.push_back(in_box(line.front(), cell));
    for (std::size_t j = 1; j < line.size(); ++j) {
      const Vec3& p = line[j - 1];
      const Vec3& q = line[j];
      const Vec3i next = cell_of(q, box_.lengths);
      for (const Crossing& c : crossings_of(p, q, cell, next, box_.lengths)) {
        Vec3 x = p + c.t * (q - p);
        x(c.axis) = c.plane;
        Vec3 end_point = in_box(x, cell);
        end_point(c.axis) = c.step > 0 ? box_.lengths(c.axis) : 0.0;
        if ((end_point - fibre.points.back()).norm() > 1e-12 * p_.radius)
          fibre.points.push_back(end_point);
        else
          fibre.points.back() = end_point;
        const double cut_arc = arc[j - 1] + c.t * (arc[j] - arc[j - 1]);
        const int ending = static_cast<int>(sample.fibres.size());
        sample.fibres.push_back(std::move(fibre));
        cell(c.axis) += c.step;
        fibre = SampleFibre{};
        fibre.radius = p_.radius;
        fibre.line_start = cut_arc;
        Vec3 start_point = in_box(x, cell);
        start_point(c.axis) = c.step > 0 ? 0.0 : box_.lengths(c.axis);
        fibre.points.push_back(start_point);
        const FibreEnd leaving{ending, 1};
        const FibreEnd entering{ending + 1, 0};
        // `a` is the end at the upper face of the axis.
        sample.pairs.push_back(c.step > 0 ? EndPair{leaving, entering, c.axis}
                                          : EndPair{entering, leaving, c.axis});
      }
      cell = next;
      const Vec3 point = in_box(q, cell);
      if ((point - fibre.points.back()).norm() > 1e-12 * p_.radius) fibre.points.push_back(point);
    }
    sample.fibres.push_back(std::move(fibre));
    refine_where_close(sample);
    report_.line_length = end_arc;
    report_.target_length = target_;
    sample.report = report_;
    return sample;
  }

  /// Meshes every fibre at the target element length, then refines the fibres whose meshed
  /// axes come closer than (2 + clearance / 2) r to another part of the line. The smoothed
  /// line keeps (2 + clearance) r everywhere and the mesh tends to it under refinement, so
  /// this ends, with the meshed fibres (what the simulation sees) clear of each other too.
  void refine_where_close(Sample& sample) {
    for (SampleFibre& f : sample.fibres)
      f.elements = elements_for(f.points, p_.element_length * p_.radius,
                                std::numeric_limits<double>::infinity());
    const double threshold = (2.0 + 0.5 * p_.clearance) * p_.radius;
    std::vector<bool> refined(sample.fibres.size(), false);
    for (int round = 0; round < 60; ++round) {
      std::vector<bool> close(sample.fibres.size(), false);
      bool any = false;
      for_each_close_pair(sample, threshold, line_exclusion(sample), [&](int a, int b, double) {
        close[static_cast<std::size_t>(a)] = close[static_cast<std::size_t>(b)] = true;
        any = true;
      });
      if (!any) break;
      for (std::size_t i = 0; i < close.size(); ++i)
        if (close[i]) {
          sample.fibres[i].elements += std::max(1, sample.fibres[i].elements / 4);
          refined[i] = true;
        }
    }
    report_.refined_fibres = static_cast<int>(std::count(refined.begin(), refined.end(), true));
  }

  SampleParameters p_;
  geometry::PeriodicBox box_;
  Random rng_;
  double d_min_;
  double exclusion_;
  double target_ = 0.0;
  geometry::SegmentGrid grid_;
  std::vector<std::array<double, 2>> segment_arc_;
  std::vector<Vec3> controls_;
  std::vector<Span> spans_;
  Vec3 direction_, binormal_;
  Vec3i cell_;
  Vec3 start_direction_, start_binormal_;
  Vec3i start_cell_;
  double last_cut_ = 0.0;
  GenerationReport report_;
};

} // namespace

int elements_for(const std::vector<Vec3>& points, double target_element_length,
                 double max_deviation) {
  double length = 0.0;
  for (std::size_t i = 1; i < points.size(); ++i) length += (points[i] - points[i - 1]).norm();
  int n = std::max(1, static_cast<int>(std::lround(length / target_element_length)));
  if (!std::isfinite(max_deviation)) return n;
  // Refine until every chord is within max_deviation of the polyline it replaces (the largest
  // distance is at a polyline vertex, distance to a segment being convex).
  for (; n < 100000; n = n + std::max(1, n / 4)) {
    std::vector<double> node_arc;
    const std::vector<Vec3> nodes = model::resample_polyline(points, n, &node_arc);
    double worst = 0.0;
    double s = 0.0;
    std::size_t element = 0;
    for (std::size_t i = 0; i < points.size(); ++i) {
      if (i > 0) s += (points[i] - points[i - 1]).norm();
      while (element + 1 < static_cast<std::size_t>(n) && node_arc[element + 1] < s) ++element;
      const Vec3& a = nodes[element];
      const Vec3& b = nodes[element + 1];
      const Vec3 ab = b - a;
      const double t = std::clamp((points[i] - a).dot(ab) / ab.squaredNorm(), 0.0, 1.0);
      worst = std::max(worst, (a + t * ab - points[i]).norm());
    }
    if (worst <= max_deviation) return n;
  }
  return n;
}

Sample generate_sample(const SampleParameters& parameters) {
  return LineBuilder(parameters).build();
}

std::vector<model::FibreGeometry> fibre_geometries(const Sample& sample) {
  std::vector<model::FibreGeometry> out;
  out.reserve(sample.fibres.size());
  for (const SampleFibre& f : sample.fibres) out.push_back({f.points, f.elements, f.radius});
  return out;
}

} // namespace entangle::sample

#include "entangle/contact/detection.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <map>
#include <numbers>
#include <numeric>
#include <tuple>

#include "entangle/geometry/segment_distance.hpp"
#include "entangle/geometry/segment_grid.hpp"

namespace entangle::contact {

namespace {

/// The current centreline of one line (a chain of fibres tied across the box faces, or a
/// fibre alone), by reference arc length along it: its elements in order, each fibre's placed
/// at the image that continues the line (model::Fibre::chain_image).
struct Curve {
  const VecX* state = nullptr;
  int head = 0;             ///< the line's first fibre
  double radius = 0;        ///< of its fibres (the pieces of one line)
  std::vector<int> element; ///< global element index of each of its elements
  std::vector<int> node_a, node_b;
  std::vector<int> image_index;        ///< per element: index into `images`
  std::vector<Eigen::Vector3i> images; ///< the pieces' images along the line
  std::vector<Vec3> shifts;            ///< images times the box lengths
  std::vector<double> arc;             ///< elements + 1 arc lengths

  /// A ring (a line that closes on itself through the box): the arc length and the shift of
  /// one turn; x(sigma + period) = x(sigma) + loop_shift. Zero for an open line.
  double period = 0.0;
  Eigen::Vector3i loop = Eigen::Vector3i::Zero();
  Vec3 loop_shift = Vec3::Zero();

  int elements() const { return static_cast<int>(element.size()); }
  double length() const { return arc.back(); }
  bool ring() const { return period > 0.0; }
  /// The turn round a ring that arc length sigma lies on (0 on [0, period); 0 on an open line).
  int turns(double sigma) const {
    return ring() ? static_cast<int>(std::floor((sigma - arc.front()) / period)) : 0;
  }
  const Eigen::Vector3i& image(int k) const {
    return images[static_cast<std::size_t>(image_index[static_cast<std::size_t>(k)])];
  }
  /// The image of element k on turn `turn` (its piece's image, plus the turns' shift).
  Eigen::Vector3i image(int k, int turn) const { return image(k) + turn * loop; }
  /// End 0 (first node) or 1 of element k, placed on the line (positions shifted), on turn
  /// `turn` of a ring.
  Vec3 end(int k, int side, int component, int turn = 0) const {
    const auto kk = static_cast<std::size_t>(k);
    const Vec3 v =
        state->segment<3>(model::dof_index(side == 0 ? node_a[kk] : node_b[kk], component));
    if (component != 0) return v;
    return v + shifts[static_cast<std::size_t>(image_index[kk])] + turn * loop_shift;
  }
  double arc_at(int k) const { return arc[static_cast<std::size_t>(k)]; }
  /// Element and local coordinate of arc length sigma (clamped to an open line; on a ring,
  /// of the turn sigma lies on: turns(sigma)).
  std::pair<int, double> locate(double sigma) const {
    sigma -= turns(sigma) * period;
    sigma = std::clamp(sigma, 0.0, arc.back());
    int k = static_cast<int>(std::upper_bound(arc.begin(), arc.end(), sigma) - arc.begin()) - 1;
    k = std::clamp(k, 0, elements() - 1);
    return {k, (sigma - arc_at(k)) / (arc_at(k + 1) - arc_at(k))};
  }
  Vec3 at(double sigma, int component = 0) const {
    const auto [k, s] = locate(sigma);
    const int turn = component == 0 ? turns(sigma) : 0;
    return (1.0 - s) * end(k, 0, component, turn) + s * end(k, 1, component, turn);
  }
  /// d x0 / d sigma (the element chord direction, scaled by its stretch).
  Vec3 derivative(double sigma) const {
    const int k = locate(sigma).first;
    return (end(k, 1, 0) - end(k, 0, 0)) / (arc_at(k + 1) - arc_at(k));
  }
  /// The elements of arc lengths [lo, hi] in order along the line (clamped to an open line,
  /// at most one turn of a ring, centred on `centre`), as (element, turn) pairs.
  std::vector<std::pair<int, int>> span(double lo, double hi, double centre) const {
    if (!ring()) {
      lo = std::max(lo, 0.0);
      hi = std::min(hi, length());
    } else if (hi - lo > period) {
      lo = std::max(lo, centre - 0.5 * period);
      hi = std::min(hi, lo + period);
    }
    std::vector<std::pair<int, int>> out;
    if (!(hi >= lo)) return out;
    const int n = elements();
    const long first = static_cast<long>(turns(lo)) * n + locate(lo).first;
    const long last = static_cast<long>(turns(hi)) * n + locate(hi).first;
    for (long e = first; e <= last; ++e) {
      const long turn = e >= 0 ? e / n : -((-e + n - 1) / n);
      out.emplace_back(static_cast<int>(e - turn * n), static_cast<int>(turn));
    }
    return out;
  }
};

/// The point of the centreline (shifted by `shift`) in the plane through c normal to T,
/// nearest to the expected abscissa within [lo, hi]; when the centreline runs (nearly) in that
/// plane, or does not cross it there, the point of the centreline nearest to c instead.
double section_in_plane(const Curve& curve, const Vec3& shift, const Vec3& c, const Vec3& t,
                        double expected, double lo, double hi) {
  double best = NAN;
  double best_distance = INFINITY;
  double closest = expected;
  double closest_distance = INFINITY;
  for (const auto& [k, turn] : curve.span(lo, hi, expected)) {
    const Vec3 xa = curve.end(k, 0, 0, turn) + shift;
    const Vec3 xb = curve.end(k, 1, 0, turn) + shift;
    const double sa = curve.arc_at(k) + turn * curve.period;
    const double sb = curve.arc_at(k + 1) + turn * curve.period;
    const Vec3 chord = xb - xa;
    // Nearest point of the element to c (fallback).
    const double u = std::clamp((c - xa).dot(chord) / chord.squaredNorm(), 0.0, 1.0);
    const double d = (xa + u * chord - c).norm();
    if (d < closest_distance) {
      closest_distance = d;
      closest = sa + u * (sb - sa);
    }
    // Intersection with the normal plane, if the element crosses it at a fair angle.
    const double fa = (xa - c).dot(t);
    const double fb = (xb - c).dot(t);
    if (std::abs(chord.normalized().dot(t)) < 0.2) continue;
    if ((fa <= 0.0 && fb >= 0.0) || (fa >= 0.0 && fb <= 0.0)) {
      const double v = fa == fb ? 0.5 : fa / (fa - fb);
      const double sigma = sa + v * (sb - sa);
      const double distance = (xa + v * chord - c).norm();
      if (distance < best_distance) {
        best_distance = distance;
        best = sigma;
      }
    }
  }
  // A crossing of the plane far from c belongs to another part of the fibre.
  if (std::isfinite(best) && best_distance <= 2.0 * closest_distance + 1e-12) return best;
  return closest;
}

/// Section coordinates of the border particle whose offset from the centroid points along
/// `direction` projected on the section plane spanned by the current directors.
std::pair<double, double> border_particle(const Vec3& g1, const Vec3& g2, const Vec3& direction,
                                          double radius) {
  Eigen::Matrix2d gram;
  gram << g1.dot(g1), g1.dot(g2), g1.dot(g2), g2.dot(g2);
  const Eigen::Vector2d a =
      gram.ldlt().solve(Eigen::Vector2d(g1.dot(direction), g2.dot(direction)));
  const double norm = a.norm();
  if (!(norm > 0.0)) return {radius, 0.0};
  return {radius * a(0) / norm, radius * a(1) / norm};
}

double smoothstep(double x) {
  x = std::clamp(x, 0.0, 1.0);
  return x * x * (3.0 - 2.0 * x);
}

/// The lattice of material abscissae on a fibre within (k + 1/2) spacings of sigma0: each beam
/// element cut into the whole number of parts nearest to its length over the spacing, its
/// nodes included. The same material points whatever sigma0 within an element's reach, so
/// elements built on them again after a slide are the same elements.
std::vector<double> lattice_near(const Curve& curve, double sigma0, int k, double spacing) {
  const double reach = (k + 0.5) * spacing;
  std::vector<double> out;
  // The elements within k + 1 of sigma0's (those within reach, and one more each way).
  const int n = curve.elements();
  const int e0 = curve.locate(sigma0).first;
  const int t0 = curve.turns(sigma0);
  for (int d = -k - 1; d <= k + 1; ++d) {
    int e = e0 + d, turn = t0;
    if (curve.ring()) {
      if (e < 0) e += n, --turn;
      if (e >= n) e -= n, ++turn;
    } else if (e < 0 || e >= n) {
      continue;
    }
    const double a = curve.arc_at(e) + turn * curve.period;
    const double b = curve.arc_at(e + 1) + turn * curve.period;
    const int parts = std::max(1, static_cast<int>(std::lround((b - a) / spacing)));
    for (int q = out.empty() ? 0 : 1; q <= parts; ++q) {
      const double sigma = q == parts ? b : a + (b - a) * q / parts;
      if (std::abs(sigma - sigma0) <= reach) out.push_back(sigma);
    }
  }
  return out;
}

struct ClosePair {
  int fibre_p, fibre_q;  // lines (indices of their curves), p <= q
  int local_p, local_q;  // elements along the lines
  Eigen::Vector3i image; // of q's line, relative to p's
  double sigma_p, sigma_q, distance;
};

} // namespace

ZoneLoops zone_loops(const model::FibreModel& model, const Zone& z) {
  const auto& fi = model.fibres()[static_cast<std::size_t>(z.fibre_i)];
  const auto& fj = model.fibres()[static_cast<std::size_t>(z.fibre_j)];
  ZoneLoops loops;
  if (!fi.loop_image.isZero()) {
    loops.period_i = fi.loop_length;
    loops.loop_i = fi.loop_image;
  }
  if (!fj.loop_image.isZero()) {
    loops.period_j = fj.loop_length;
    loops.loop_j = fj.loop_image;
  }
  return loops;
}

bool on_a_ring(const model::FibreModel& model, const Zone& z) {
  return zone_loops(model, z).any();
}

Zone turned(const Zone& z, const ZoneLoops& loops, int turns_i, int turns_j) {
  Zone out = z;
  out.a_i += turns_i * loops.period_i;
  out.b_i += turns_i * loops.period_i;
  out.a_j += turns_j * loops.period_j;
  out.b_j += turns_j * loops.period_j;
  // x_i(s + P_i) = x_i(s) + loop_i, x_j(s + P_j) = x_j(s) + loop_j (in box lengths).
  out.image += turns_i * loops.loop_i - turns_j * loops.loop_j;
  return out;
}

double zone_overlap(const Zone& a, const Zone& b, const ZoneLoops& loops,
                    std::array<int, 2>* turns) {
  const auto shared = [&a](const Zone& c) {
    if (a.fibre_i != c.fibre_i || a.fibre_j != c.fibre_j || a.image != c.image) return -1.0;
    const double along_i = std::min(a.b_i, c.b_i) - std::max(a.a_i, c.a_i);
    const double along_j = std::min(std::max(a.a_j, a.b_j), std::max(c.a_j, c.b_j)) -
                           std::max(std::min(a.a_j, a.b_j), std::min(c.a_j, c.b_j));
    if (along_i < 0.0 || along_j < 0.0) return -1.0;
    return along_i + along_j;
  };
  if (turns) *turns = {0, 0};
  double best = shared(b);
  const int reach_i = loops.period_i > 0.0 ? 1 : 0;
  const int reach_j = loops.period_j > 0.0 ? 1 : 0;
  for (int ti = -reach_i; ti <= reach_i; ++ti)
    for (int tj = -reach_j; tj <= reach_j; ++tj) {
      if (ti == 0 && tj == 0) continue;
      const double s = shared(turned(b, loops, ti, tj));
      if (s > best) {
        best = s;
        if (turns) *turns = {ti, tj};
      }
    }
  return best;
}

Detection detect_contacts(const model::FibreModel& model, const VecX& state,
                          const std::optional<geometry::PeriodicBox>& box,
                          const DetectionSettings& settings,
                          const std::vector<PreviousZone>& previous) {
  Detection out;
  const auto& fibres = model.fibres();
  const auto& elements = model.elements();
  if (elements.empty()) return out;
  std::vector<int> first_element(fibres.size(), 0);
  for (std::size_t e = elements.size(); e-- > 0;)
    first_element[static_cast<std::size_t>(elements[e].fibre)] = static_cast<int>(e);
  double r_max = 0.0, longest = 0.0;
  Vec3 lower = Vec3::Constant(INFINITY), upper = Vec3::Constant(-INFINITY);
  for (const auto& f : fibres) r_max = std::max(r_max, f.radius);
  for (const auto& e : elements) {
    const Vec3 xa = state.segment<3>(model::dof_index(e.node_a, 0));
    const Vec3 xb = state.segment<3>(model::dof_index(e.node_b, 0));
    longest = std::max(longest, (xb - xa).norm());
    lower = lower.cwiseMin(xa.cwiseMin(xb));
    upper = upper.cwiseMax(xa.cwiseMax(xb));
  }
  const double cutoff = (2.0 + settings.proximity) * r_max;
  // Without a periodic box, a box so large that no periodic image comes near.
  geometry::PeriodicBox search_box;
  if (box) {
    search_box = *box;
  } else {
    search_box.lengths = (3.0 * (upper - lower)).cwiseMax(Vec3::Constant(0.0)) +
                         Vec3::Constant(10.0 * (cutoff + longest));
  }
  const Vec3& lengths = search_box.lengths;

  // The lines: each chain of tied fibres, its pieces in order along it (a ring from its first
  // fibre: the line's two ends meet there). Without a box, no piece is shifted.
  std::vector<Curve> curves;
  std::vector<int> line_of(fibres.size(), -1);
  std::vector<int> local_of(elements.size(), 0);          // an element's index along its line
  std::vector<std::vector<int>> pieces_of(fibres.size()); // by chain head, in fibre order
  for (std::size_t f = 0; f < fibres.size(); ++f)
    pieces_of[static_cast<std::size_t>(fibres[f].chain)].push_back(static_cast<int>(f));
  for (std::size_t head = 0; head < fibres.size(); ++head) {
    if (fibres[head].chain != static_cast<int>(head)) continue;
    std::vector<int>& pieces = pieces_of[head];
    std::stable_sort(pieces.begin(), pieces.end(), [&](int x, int y) {
      return fibres[static_cast<std::size_t>(x)].chain_offset <
             fibres[static_cast<std::size_t>(y)].chain_offset;
    });
    Curve c;
    c.state = &state;
    c.head = static_cast<int>(head);
    c.radius = fibres[head].radius;
    if (box && !fibres[head].loop_image.isZero()) {
      c.period = fibres[head].loop_length;
      c.loop = fibres[head].loop_image;
      c.loop_shift = c.loop.cast<double>().cwiseProduct(lengths);
    }
    for (const int f : pieces) {
      const auto& fibre = fibres[static_cast<std::size_t>(f)];
      line_of[static_cast<std::size_t>(f)] = static_cast<int>(curves.size());
      c.images.push_back(box ? fibre.chain_image : Eigen::Vector3i::Zero());
      c.shifts.push_back(c.images.back().cast<double>().cwiseProduct(lengths));
      if (c.arc.empty()) c.arc.push_back(fibre.chain_offset + fibre.arc_length.front());
      for (int k = 0; k + 1 < fibre.n_nodes; ++k) {
        const int e = first_element[static_cast<std::size_t>(f)] + k;
        local_of[static_cast<std::size_t>(e)] = c.elements();
        c.element.push_back(e);
        c.node_a.push_back(elements[static_cast<std::size_t>(e)].node_a);
        c.node_b.push_back(elements[static_cast<std::size_t>(e)].node_b);
        c.image_index.push_back(static_cast<int>(c.images.size()) - 1);
        c.arc.push_back(fibre.chain_offset + fibre.arc_length[static_cast<std::size_t>(k) + 1]);
      }
    }
    curves.push_back(std::move(c));
  }

  // Broad phase and closest points of element pairs.
  std::vector<ClosePair> pairs;
  geometry::SegmentGrid grid(search_box, cutoff, longest);
  for (std::size_t e = 0; e < elements.size(); ++e) {
    const auto& el = elements[e];
    const Vec3 xa = state.segment<3>(model::dof_index(el.node_a, 0));
    const Vec3 xb = state.segment<3>(model::dof_index(el.node_b, 0));
    const model::Fibre& fe = fibres[static_cast<std::size_t>(el.fibre)];
    const int line_e = line_of[static_cast<std::size_t>(el.fibre)];
    const int local_e = local_of[e];
    grid.for_each_candidate(xa, xb, [&](int id, const Vec3& a2, const Vec3& b2) {
      const auto& other = elements[static_cast<std::size_t>(id)];
      const model::Fibre& fo = fibres[static_cast<std::size_t>(other.fibre)];
      const int line_o = line_of[static_cast<std::size_t>(other.fibre)];
      const int local_o = local_of[static_cast<std::size_t>(id)];
      const Vec3 original = state.segment<3>(model::dof_index(other.node_a, 0));
      const Eigen::Vector3i image =
          ((a2 - original).cwiseQuotient(lengths)).array().round().cast<int>();
      const double r_e = fe.radius, r_o = fo.radius;
      // Neighbours along one line (one fibre, or fibres linked across the box faces, met as
      // the image that continues the line) never touch.
      // On a ring, the image k turns further round is the line k loop lengths further.
      const Eigen::Vector3i delta = image - (fo.chain_image - fe.chain_image);
      const Eigen::Vector3i& loop = fo.loop_image;
      int turns = 0;
      bool same_line = delta.isZero();
      if (!same_line && !loop.isZero()) {
        const int axis = loop.x() != 0 ? 0 : (loop.y() != 0 ? 1 : 2);
        turns = delta(axis) / loop(axis);
        same_line = delta == turns * loop;
      }
      if (fe.chain == fo.chain && same_line) {
        const Curve& line = curves[static_cast<std::size_t>(line_e)];
        const double so = turns * fo.loop_length;
        const double gap_along = std::max(line.arc_at(local_e) - (so + line.arc_at(local_o + 1)),
                                          so + line.arc_at(local_o) - line.arc_at(local_e + 1));
        if (gap_along < settings.self_exclusion * r_e) return;
      }
      const auto closest = geometry::closest_points(a2, b2, xa, xb);
      // The sections as they are (the enriched kinematics lets them flatten): the extent of
      // the section at the closest point along the line between the axes, r |G^T u|.
      const double overlap = [&] {
        if (closest.distance > r_e + r_o) return 0.0;
        const Vec3 po = a2 + closest.s * (b2 - a2), pe = xa + closest.t * (xb - xa);
        if (!(closest.distance > 0.0)) return (r_e + r_o) / std::min(r_e, r_o);
        const Vec3 u = (pe - po) / closest.distance;
        auto extent = [&](const model::Element& el2, double s, double radius) {
          Eigen::Vector2d gu;
          for (int a = 0; a < 2; ++a)
            gu(a) = ((1.0 - s) * state.segment<3>(model::dof_index(el2.node_a, 3 + 3 * a)) +
                     s * state.segment<3>(model::dof_index(el2.node_b, 3 + 3 * a)))
                        .dot(u);
          return radius * gu.norm();
        };
        return (extent(other, closest.s, r_o) + extent(el, closest.t, r_e) - closest.distance) /
               std::min(r_e, r_o);
      }();
      if (overlap > out.deepest_overlap) {
        out.deepest_overlap = overlap;
        out.overlap_fibre_i = other.fibre;
        out.overlap_fibre_j = el.fibre;
      }
      if (closest.distance > r_e + r_o + settings.proximity * std::min(r_e, r_o)) return;
      // p = the stored element, q = e, whose image is -image relative to p; on the lines,
      // placed as their pieces continue them, q's line's image is that less the pieces'
      // own. In each pair the line of smaller index is p (along one line, the element
      // nearer its start), so that the pairs of one zone are of one kind.
      auto line_sigma = [&](int line, int local, double u) {
        const Curve& c = curves[static_cast<std::size_t>(line)];
        return c.arc_at(local) + u * (c.arc_at(local + 1) - c.arc_at(local));
      };
      ClosePair p;
      p.fibre_p = line_o;
      p.fibre_q = line_e;
      p.local_p = local_o;
      p.local_q = local_e;
      p.image = -image;
      if (box) p.image += fo.chain_image - fe.chain_image;
      p.sigma_p = line_sigma(line_o, local_o, closest.s);
      p.sigma_q = line_sigma(line_e, local_e, closest.t);
      p.distance = closest.distance;
      if (std::tie(p.fibre_p, p.local_p) > std::tie(p.fibre_q, p.local_q)) {
        std::swap(p.fibre_p, p.fibre_q);
        std::swap(p.local_p, p.local_q);
        std::swap(p.sigma_p, p.sigma_q);
        p.image = -p.image;
      }
      pairs.push_back(p);
    });
    grid.add(static_cast<int>(e), xa, xb);
  }

  // Zones: clusters of close pairs of the same two fibres (and image) that are neighbours
  // along both fibres (union-find), in a deterministic order.
  const auto pair_less = [](const ClosePair& a, const ClosePair& b) {
    return std::tie(a.fibre_p, a.fibre_q, a.image.x(), a.image.y(), a.image.z(), a.local_p,
                    a.local_q) < std::tie(b.fibre_p, b.fibre_q, b.image.x(), b.image.y(),
                                          b.image.z(), b.local_p, b.local_q);
  };
  std::sort(pairs.begin(), pairs.end(), pair_less);
  std::vector<int> parent(pairs.size());
  std::iota(parent.begin(), parent.end(), 0);
  const std::function<int(int)> root = [&](int i) {
    while (parent[static_cast<std::size_t>(i)] != i)
      i = parent[static_cast<std::size_t>(i)] =
          parent[static_cast<std::size_t>(parent[static_cast<std::size_t>(i)])];
    return i;
  };
  for (std::size_t a = 0; a < pairs.size(); ++a) {
    for (std::size_t b = a + 1; b < pairs.size(); ++b) {
      const ClosePair& x = pairs[a];
      const ClosePair& y = pairs[b];
      if (x.fibre_p != y.fibre_p || x.fibre_q != y.fibre_q || x.image != y.image) break;
      if (y.local_p > x.local_p + 1) break; // sorted by local_p within the group
      if (std::abs(x.local_q - y.local_q) <= 1)
        parent[static_cast<std::size_t>(root(static_cast<int>(b)))] = root(static_cast<int>(a));
    }
  }
  // Across a ring's head (its line closes on itself through the box), the pairs of its last
  // and first elements are neighbours too, the image of the other line one turn apart.
  const auto ring_step = [&](const Curve& c, int local, int step, int& wrapped) {
    wrapped = 0;
    int l = local + step;
    if (c.ring() && l < 0) l += c.elements(), wrapped = -1;
    if (c.ring() && l >= c.elements()) l -= c.elements(), wrapped = 1;
    return l;
  };
  // The index of the pair of these lines, image and elements, -1 if none (ordered as stored).
  const auto find_pair = [&](int fp, int fq, Eigen::Vector3i image, int lp, int lq) {
    if (fp == fq && lp > lq) {
      std::swap(lp, lq);
      image = -image;
    }
    ClosePair key;
    key.fibre_p = fp;
    key.fibre_q = fq;
    key.local_p = lp;
    key.local_q = lq;
    key.image = image;
    const auto it = std::lower_bound(pairs.begin(), pairs.end(), key, pair_less);
    if (it == pairs.end() || pair_less(key, *it)) return -1;
    return static_cast<int>(it - pairs.begin());
  };
  // The clusters of the lines as they are (no ring: the only ones), kept where a cluster round
  // a ring's head cannot be put on one turn.
  const bool rings =
      std::any_of(curves.begin(), curves.end(), [](const Curve& c) { return c.ring(); });
  std::vector<int> open_parent;
  if (rings)
    for (std::size_t a = 0; a < pairs.size(); ++a) open_parent.push_back(root(static_cast<int>(a)));
  bool any_ring = false;
  for (std::size_t a = 0; rings && a < pairs.size(); ++a) {
    const ClosePair& x = pairs[a];
    const Curve& cp = curves[static_cast<std::size_t>(x.fibre_p)];
    const Curve& cq = curves[static_cast<std::size_t>(x.fibre_q)];
    const bool at_head_p = cp.ring() && (x.local_p == 0 || x.local_p == cp.elements() - 1);
    const bool at_head_q = cq.ring() && (x.local_q == 0 || x.local_q == cq.elements() - 1);
    if (!at_head_p && !at_head_q) continue;
    any_ring = true;
    for (int dp = -1; dp <= 1; ++dp)
      for (int dq = -1; dq <= 1; ++dq) {
        int wp = 0, wq = 0;
        const int lp = ring_step(cp, x.local_p, dp, wp);
        const int lq = ring_step(cq, x.local_q, dq, wq);
        if ((wp == 0 && wq == 0) || lp < 0 || lq < 0 || lp >= cp.elements() || lq >= cq.elements())
          continue;
        const int b =
            find_pair(x.fibre_p, x.fibre_q, x.image + wq * cq.loop - wp * cp.loop, lp, lq);
        if (b >= 0) parent[static_cast<std::size_t>(root(b))] = root(static_cast<int>(a));
      }
  }
  // Each cluster's pairs, described on the turns of its closest pair: on a ring, the pairs
  // a turn round from it are put back on its turn (their arc lengths and elements shifted by
  // the ring's, the image by its shift), so that a zone across a ring's head is one interval.
  // A cluster that would be longer than half a ring (fibres along each other all round it) is
  // split at the head instead, as the lines' own clusters.
  std::map<int, std::vector<int>> clusters;
  for (std::size_t a = 0; a < pairs.size(); ++a)
    clusters[root(static_cast<int>(a))].push_back(static_cast<int>(a));
  std::vector<std::vector<ClosePair>> zone_pairs;
  const auto keep_as_found = [&](const std::vector<int>& members) {
    std::vector<ClosePair> found;
    for (int m : members) found.push_back(pairs[static_cast<std::size_t>(m)]);
    zone_pairs.push_back(std::move(found));
  };
  for (const auto& [cluster_root, members] : clusters) {
    if (!any_ring) {
      keep_as_found(members);
      continue;
    }
    const ClosePair* centre = &pairs[static_cast<std::size_t>(members.front())];
    for (int m : members)
      if (pairs[static_cast<std::size_t>(m)].distance < centre->distance)
        centre = &pairs[static_cast<std::size_t>(m)];
    const Curve& cp = curves[static_cast<std::size_t>(centre->fibre_p)];
    const Curve& cq = curves[static_cast<std::size_t>(centre->fibre_q)];
    std::vector<ClosePair> unwrapped;
    bool consistent = true;
    double lo_p = INFINITY, hi_p = -INFINITY, lo_q = INFINITY, hi_q = -INFINITY;
    for (int m : members) {
      ClosePair x = pairs[static_cast<std::size_t>(m)];
      const int tp =
          cp.ring() ? static_cast<int>(std::lround((centre->sigma_p - x.sigma_p) / cp.period)) : 0;
      const int tq =
          cq.ring() ? static_cast<int>(std::lround((centre->sigma_q - x.sigma_q) / cq.period)) : 0;
      x.sigma_p += tp * cp.period;
      x.sigma_q += tq * cq.period;
      x.local_p += tp * cp.elements();
      x.local_q += tq * cq.elements();
      x.image += tp * cp.loop - tq * cq.loop;
      consistent = consistent && x.image == centre->image;
      lo_p = std::min(lo_p, x.sigma_p);
      hi_p = std::max(hi_p, x.sigma_p);
      lo_q = std::min(lo_q, x.sigma_q);
      hi_q = std::max(hi_q, x.sigma_q);
      unwrapped.push_back(x);
    }
    const bool short_enough = (!cp.ring() || hi_p - lo_p <= 0.5 * cp.period) &&
                              (!cq.ring() || hi_q - lo_q <= 0.5 * cq.period);
    if (consistent && short_enough) {
      zone_pairs.push_back(std::move(unwrapped));
      continue;
    }
    std::map<int, std::vector<int>> parts;
    for (int m : members) parts[open_parent[static_cast<std::size_t>(m)]].push_back(m);
    for (const auto& [part_root, part] : parts) keep_as_found(part);
  }

  const auto previous_by_key =
      zones_by_key(model, previous, [](const PreviousZone& pz) -> const Zone& { return pz.zone; });
  const std::vector<int> no_zones;
  const double cos_parallel = std::sin(settings.parallel_angle_deg * std::numbers::pi / 180.0);
  const double cos_crossing = std::sin(settings.crossing_angle_deg * std::numbers::pi / 180.0);
  for (const std::vector<ClosePair>& members : zone_pairs) {
    const ClosePair& first = members.front();
    const Curve& ci = curves[static_cast<std::size_t>(first.fibre_p)];
    const Curve& cj = curves[static_cast<std::size_t>(first.fibre_q)];
    const Vec3 shift = first.image.cast<double>().cwiseProduct(lengths);
    const ClosePair* centre = &first;
    double lo_i = INFINITY, hi_i = -INFINITY, lo_j = INFINITY, hi_j = -INFINITY;
    for (const ClosePair& p : members) {
      if (p.distance < centre->distance) centre = &p;
      lo_i = std::min(lo_i, p.sigma_p);
      hi_i = std::max(hi_i, p.sigma_p);
      lo_j = std::min(lo_j, p.sigma_q);
      hi_j = std::max(hi_j, p.sigma_q);
    }
    const double r_i = ci.radius, r_j = cj.radius;
    // Seed 3.2 corrections: a minimal length, centred on the smallest distance, both parts
    // walked in the same direction.
    const double min_half = r_i + r_j;
    // A short cluster (a crossing) is centred on its closest approach; a long one (fibres
    // along each other, at a nearly constant distance) on its middle.
    const double mid_i = hi_i - lo_i < 2.0 * min_half ? centre->sigma_p : 0.5 * (lo_i + hi_i);
    const double mid_j = hi_j - lo_j < 2.0 * min_half ? centre->sigma_q : 0.5 * (lo_j + hi_j);
    const double half_i = std::max({mid_i - lo_i, hi_i - mid_i, min_half});
    const double half_j = std::max({mid_j - lo_j, hi_j - mid_j, min_half});
    Zone zone;
    zone.fibre_i = ci.head;
    zone.fibre_j = cj.head;
    zone.image = first.image;
    zone.min_distance = centre->distance;
    // On a ring a zone may reach across the head (ZoneLoops).
    zone.a_i = ci.ring() ? mid_i - half_i : std::max(0.0, mid_i - half_i);
    zone.b_i = ci.ring() ? mid_i + half_i : std::min(ci.length(), mid_i + half_i);
    // Which way fibre j's part runs against fibre i's. Where the close part is long on both
    // fibres (fibres along each other, or one wrapped round the other), the way the close pairs
    // advance together along both: the tangents at the closest pair alone can point either
    // way there (a crimped fibre's bend, a turn of a wrap), and a zone walked the wrong way
    // pairs the wrong parts of the fibres in its intermediate geometry, its elements blind
    // where the fibres press together. Elsewhere (a crossing: short along one fibre) the
    // tangents at the closest approach.
    bool same_direction = ci.derivative(centre->sigma_p).dot(cj.derivative(centre->sigma_q)) >= 0.0;
    if (hi_i - lo_i >= 2.0 * min_half && hi_j - lo_j >= 2.0 * min_half) {
      double mean_i = 0.0, mean_j = 0.0;
      for (const ClosePair& p : members) {
        mean_i += p.sigma_p;
        mean_j += p.sigma_q;
      }
      mean_i /= static_cast<double>(members.size());
      mean_j /= static_cast<double>(members.size());
      double covariance = 0.0;
      for (const ClosePair& p : members) {
        covariance += (p.sigma_p - mean_i) * (p.sigma_q - mean_j);
      }
      if (covariance != 0.0) same_direction = covariance > 0.0;
    }
    const double j_lo = cj.ring() ? mid_j - half_j : std::max(0.0, mid_j - half_j);
    const double j_hi = cj.ring() ? mid_j + half_j : std::min(cj.length(), mid_j + half_j);
    zone.a_j = same_direction ? j_lo : j_hi;
    zone.b_j = same_direction ? j_hi : j_lo;
    // The previous normals of this zone, if it persists; its patches, if a zone it overlaps
    // had them.
    const PreviousZone* previous_zone = nullptr;
    // On rings, the previous zone may be described a turn round from this one: its points'
    // arc lengths less these periods are this zone's.
    double previous_shift_i = 0.0, previous_shift_j = 0.0;
    double shared = -1.0;
    const ZoneLoops loops{ci.period, cj.period, ci.loop, cj.loop};
    const auto same_key = previous_by_key.find(zone_key(zone, loops.any()));
    for (const int pk : same_key == previous_by_key.end() ? no_zones : same_key->second) {
      const PreviousZone& pz = previous[static_cast<std::size_t>(pk)];
      std::array<int, 2> turns{0, 0};
      const double overlap = zone_overlap(pz.zone, zone, loops, &turns);
      if (overlap > shared && !pz.normals.empty()) {
        shared = overlap;
        previous_zone = &pz;
        previous_shift_i = turns[0] * ci.period;
        previous_shift_j = turns[1] * cj.period;
      }
      if (pz.zone.patched && overlap >= 0.0) zone.patched = true;
    }
    const int zone_index = static_cast<int>(out.zones.size());
    out.zones.push_back(zone);

    // Seed 3.3: N_c points on the intermediate geometry (eq. 9).
    const double zone_length = std::max(zone.b_i - zone.a_i, std::abs(zone.b_j - zone.a_j));
    const double spacing = settings.point_spacing * std::min(r_i, r_j);
    int n_points = std::max(settings.min_points,
                            static_cast<int>(std::ceil(zone_length / spacing - 1e-9)) + 1);
    if (n_points % 2 == 0) ++n_points; // odd: a point at the zone's centre, the closest approach
    const double window = 2.0 * min_half + spacing;
    // Where one fibre's close part is a point next to the other's (a fibre wrapped around a
    // thicker one), walking its stretched interval would tilt the intermediate geometry and
    // drag it along that fibre, away from the contact: its part is held at its closest
    // approach instead.
    double walk_ai = zone.a_i, walk_bi = zone.b_i, walk_aj = zone.a_j, walk_bj = zone.b_j;
    if (hi_i - lo_i < 0.1 * (hi_j - lo_j)) walk_ai = walk_bi = mid_i;
    if (hi_j - lo_j < 0.1 * (hi_i - lo_i)) walk_aj = walk_bj = mid_j;
    struct Point {
      double si, sj;              // abscissae on fibres i and j
      bool closest = false;       // on the element chords' closest approach
      Vec3 normal = Vec3::Zero(); // a patch's point: its crossing's normal (else zero)
    };
    std::vector<Point> points;
    for (int k = 0; k < n_points; ++k) {
      const double s = static_cast<double>(k) / (n_points - 1);
      const double sigma_i = (1.0 - s) * walk_ai + s * walk_bi;
      const double sigma_j = (1.0 - s) * walk_aj + s * walk_bj;
      const Vec3 c = 0.5 * (ci.at(sigma_i) + cj.at(sigma_j) + shift);
      Vec3 t = 0.5 * (ci.derivative(sigma_i) * (walk_bi - walk_ai) +
                      cj.derivative(sigma_j) * (walk_bj - walk_aj));
      if (t.norm() < 1e-12 * (r_i + r_j)) t = ci.derivative(sigma_i);
      t.normalize();
      // The centroids in the normal plane at c (seed Fig. 3).
      points.push_back(
          {section_in_plane(ci, Vec3::Zero(), c, t, sigma_i, zone.a_i - window, zone.b_i + window),
           section_in_plane(cj, shift, c, t, sigma_j, std::min(zone.a_j, zone.b_j) - window,
                            std::max(zone.a_j, zone.b_j) + window)});
    }
    // The points sample the gap; between them it can be smaller, most where the centrelines
    // (polylines) kink at a node or two parts of fibres cross at a wide angle, where the
    // normal planes of the intermediate geometry can put every point on a neighbouring beam
    // element. At each local minimum of the element chords' distance within reach of contact,
    // the nearest point is moved onto the chords' closest approach if its centroids are
    // further apart than the chords there by more than `closest_tolerance` radii (not where
    // it nearly sees it already: moved onto the minimum at every rebuild, the points of a
    // contact that rolls jump with it, and a run's work balance drifts by a few percent).
    // There the normal is the direction of the closest approach (where the chords' closest
    // points are inside both, the common perpendicular of seed 3.4; at a kink, the true one).
    const double reach = r_i + r_j + 0.1 * std::min(r_i, r_j);
    std::vector<const ClosePair*> minima;
    for (std::size_t m = 0; m < members.size(); ++m) {
      const ClosePair& p = members[m];
      if (p.distance > reach) continue;
      bool minimum = true;
      for (std::size_t o = 0; o < members.size(); ++o) {
        const ClosePair& q = members[o];
        if (o != m && std::abs(q.local_p - p.local_p) <= 1 &&
            std::abs(q.local_q - p.local_q) <= 1 &&
            (q.distance < p.distance || (q.distance == p.distance && o < m)))
          minimum = false;
      }
      if (minimum) minima.push_back(&p);
    }
    // Where the fibres cross at more than the parallel angle, the points of a line sample one
    // path through the pairs of abscissae (s_i, s_j); the fibres slide across it in any
    // direction, and frozen elements that lose sight of the crossing leave the fibres to
    // overlap where none looks (a slide of a radius moves a crossing off them). A patch of
    // (2k + 1)^2 points around each minimum, on a lattice of material points of both fibres
    // (fixed along each fibre: built again after a slide, the elements are the same ones),
    // replaces the line's points there (`crossing_patch` k, 0: none).
    if (settings.crossing_patch > 0 && zone.patched) {
      const int k = settings.crossing_patch;
      std::vector<std::pair<double, double>> patch;
      std::vector<Vec3> patch_normals;
      for (const ClosePair* p : minima) {
        const Vec3 cross =
            ci.derivative(p->sigma_p).normalized().cross(cj.derivative(p->sigma_q).normalized());
        if (cross.norm() < cos_parallel) continue;
        // One normal for the patch: the direction of the chords' closest approach (their
        // common perpendicular where it is inside both). Its points pair particles that do not
        // face each other: the direction between those would tilt their normals off the
        // crossing's.
        const Vec3 d = ci.at(p->sigma_p) - cj.at(p->sigma_q) - shift;
        const Vec3 normal =
            d.norm() > 1e-12 * (r_i + r_j) ? Vec3(d.normalized()) : Vec3(cross.normalized());
        const double half = (k + 0.5) * spacing;
        std::erase_if(points, [&](const Point& q) {
          return std::abs(q.si - p->sigma_p) <= half && std::abs(q.sj - p->sigma_q) <= half;
        });
        for (double si : lattice_near(ci, p->sigma_p, k, spacing))
          for (double sj : lattice_near(cj, p->sigma_q, k, spacing)) {
            patch.emplace_back(si, sj);
            patch_normals.push_back(normal);
          }
      }
      // Where two patches share a pair, the first one's (minima in the order of the pairs).
      std::vector<std::size_t> order(patch.size());
      std::iota(order.begin(), order.end(), std::size_t{0});
      std::stable_sort(order.begin(), order.end(),
                       [&](std::size_t a, std::size_t b) { return patch[a] < patch[b]; });
      for (std::size_t n = 0; n < order.size(); ++n) {
        if (n > 0 && patch[order[n]] == patch[order[n - 1]]) continue;
        points.push_back(
            {patch[order[n]].first, patch[order[n]].second, false, patch_normals[order[n]]});
      }
    }
    for (const ClosePair* pm : minima) {
      const ClosePair& p = *pm;
      std::size_t nearest = 0;
      double nearest_distance = INFINITY;
      for (std::size_t k = 0; k < points.size(); ++k) {
        const double d = std::abs(points[k].si - p.sigma_p) + std::abs(points[k].sj - p.sigma_q);
        if (d < nearest_distance) {
          nearest_distance = d;
          nearest = k;
        }
      }
      const double seen = (ci.at(points[nearest].si) - cj.at(points[nearest].sj) - shift).norm();
      if (seen > p.distance + settings.closest_tolerance * std::min(r_i, r_j))
        points[nearest] = {p.sigma_p, p.sigma_q, true};
    }
    for (const auto& [si, sj, on_closest, patch_normal] : points) {
      const Vec3 xi = ci.at(si);
      const Vec3 xj = cj.at(sj) + shift;
      const Vec3* previous_normal = nullptr;
      if (previous_zone) {
        double nearest = INFINITY;
        for (const auto& pn : previous_zone->normals) {
          const double distance = std::abs(pn.abscissa_i - (si + previous_shift_i)) +
                                  std::abs(pn.abscissa_j - (sj + previous_shift_j));
          if (distance < nearest) {
            nearest = distance;
            previous_normal = &pn.normal;
          }
        }
      }
      Vec3 d = xi - xj;
      // Seed 3.4: the normal.
      const Vec3 ti = ci.derivative(si).normalized();
      const Vec3 tj = cj.derivative(sj).normalized();
      Vec3 cross = ti.cross(tj);
      const double sine = cross.norm();
      Vec3 n_centroids =
          d.norm() > 1e-12 * (r_i + r_j) ? Vec3(d.normalized()) : Vec3(cross.normalized());
      // The last increment's orientation only where the axes are closer than the larger
      // radius (fibres that interpenetrate deeply, to be pushed back, not through):
      // elsewhere the centroids' side is unambiguous, and the nearest previous point may
      // belong to another part of the zone.
      const bool ambiguous = previous_normal && d.norm() < std::max(r_i, r_j);
      if (ambiguous && n_centroids.dot(*previous_normal) < 0.0) n_centroids = -n_centroids;
      Vec3 normal = n_centroids;
      const double w = smoothstep((sine - cos_parallel) / (cos_crossing - cos_parallel));
      const bool in_patch = patch_normal.squaredNorm() > 0.0;
      if (in_patch) {
        normal = patch_normal;
      } else if (w > 0.0 && sine > 0.0 && !on_closest) {
        cross /= sine;
        if (cross.dot(n_centroids) < 0.0) cross = -cross;
        normal = (w * cross + (1.0 - w) * n_centroids).normalized();
      }
      if (ambiguous && normal.dot(*previous_normal) < 0.0) normal = -normal;
      // The normal of the crossing regime is the common perpendicular of the two tangent
      // lines; where their closest approach lies off the fibres (fibres at a small angle, or
      // curved, away from where they cross) it measures the distance of the extended lines,
      // a penetration where the fibres are apart. Never less than the two beam elements are
      // apart: there the normal is the direction of the elements' closest approach.
      const auto [ki, ui] = ci.locate(si);
      const auto [kj, uj] = cj.locate(sj);
      const int turn_i = ci.turns(si), turn_j = cj.turns(sj);
      {
        const Vec3 ai = ci.end(ki, 0, 0, turn_i), bi = ci.end(ki, 1, 0, turn_i);
        const Vec3 aj = cj.end(kj, 0, 0, turn_j) + shift, bj = cj.end(kj, 1, 0, turn_j) + shift;
        const auto closest = geometry::closest_points(ai, bi, aj, bj);
        const double tolerance = 0.02 * std::min(r_i, r_j);
        if (!ambiguous && closest.distance > std::max(r_i, r_j) &&
            d.dot(normal) < closest.distance - tolerance) {
          const Vec3 pi = ai + closest.s * (bi - ai);
          const Vec3 pj = cj.end(kj, 0, 0, turn_j) + shift +
                          closest.t * (cj.end(kj, 1, 0, turn_j) - cj.end(kj, 0, 0, turn_j));
          normal = (pi - pj) / closest.distance;
        }
      }
      // The particles on the section borders, facing each other.
      const Vec3 facing = !in_patch && d.dot(normal) > 0.0 ? d : Vec3(normal);
      const auto pi = border_particle(ci.at(si, 3), ci.at(si, 6), -facing, r_i);
      const auto pj = border_particle(cj.at(sj, 3), cj.at(sj, 6), facing, r_j);
      ContactElementGeometry g;
      g.zone = zone_index;
      g.element_i = ci.element[static_cast<std::size_t>(ki)];
      g.element_j = cj.element[static_cast<std::size_t>(kj)];
      g.particle_i = {ui, pi.first, pi.second};
      g.particle_j = {uj, pj.first, pj.second};
      g.normal = normal;
      // The kernel measures x_i - (x_j + offset_j) of the elements' own fibres.
      g.image = zone.image + cj.image(kj, turn_j) - ci.image(ki, turn_i);
      g.offset_j = g.image.cast<double>().cwiseProduct(lengths);
      g.abscissa_i = si;
      g.abscissa_j = sj;
      if (settings.follow_normal) {
        const Vec3 ei = ci.end(ki, 1, 0) - ci.end(ki, 0, 0);
        const Vec3 ej = cj.end(kj, 1, 0) - cj.end(kj, 0, 0);
        const Vec3 m = ei.cross(ej);
        g.follow_normal = m.norm() > kFollowedSine * ei.norm() * ej.norm() &&
                          std::abs(normal.dot(m.normalized())) > 1.0 - 1e-10;
      }
      if (settings.lateral_reach > 0.0 && !in_patch) {
        const double offset = (d - d.dot(normal) * normal).norm() / std::min(r_i, r_j);
        const double full = 0.25 * settings.lateral_reach;
        g.weight = 1.0 - smoothstep((offset - full) / (settings.lateral_reach - full));
        if (g.weight < 1e-3) continue;
      }
      out.elements.push_back(g);
    }
  }
  return out;
}

} // namespace entangle::contact

#include "entangle/model/fibre_model.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "entangle/geometry/rotation.hpp"

namespace entangle::model {

std::vector<Vec3> resample_polyline(const std::vector<Vec3>& polyline, int n_elements,
                                    std::vector<double>* arc_length) {
  std::vector<double> cumulative(polyline.size(), 0.0);
  for (std::size_t i = 1; i < polyline.size(); ++i)
    cumulative[i] = cumulative[i - 1] + (polyline[i] - polyline[i - 1]).norm();
  const double total = cumulative.back();
  std::vector<Vec3> nodes;
  if (arc_length) arc_length->clear();
  std::size_t segment = 0;
  for (int k = 0; k <= n_elements; ++k) {
    const double s = total * k / n_elements;
    while (segment + 2 < polyline.size() && cumulative[segment + 1] < s) ++segment;
    const double span = cumulative[segment + 1] - cumulative[segment];
    const double t = std::clamp((s - cumulative[segment]) / span, 0.0, 1.0);
    nodes.push_back((1.0 - t) * polyline[segment] + t * polyline[segment + 1]);
    if (arc_length) arc_length->push_back(s);
  }
  nodes.front() = polyline.front();
  nodes.back() = polyline.back();
  return nodes;
}

FibreModel::FibreModel(const std::vector<FibreGeometry>& fibres, const beam::Material& material,
                       const std::vector<FibreLink>& links)
    : material_(material) {
  const std::size_t n_fibres = fibres.size();
  int total_nodes = 0;
  for (const auto& f : fibres) {
    if (f.points.size() < 2 || f.elements < 1 || !(f.radius > 0.0))
      throw std::invalid_argument(
          "FibreModel: a fibre needs >= 2 points, >= 1 element, radius > 0");
    total_nodes += f.elements + 1;
  }
  std::vector<int> next(n_fibres, -1), previous(n_fibres, -1);
  std::vector<Eigen::Vector3i> next_image(n_fibres, Eigen::Vector3i::Zero());
  for (const auto& l : links) {
    if (l.from < 0 || l.to < 0 || static_cast<std::size_t>(l.from) >= n_fibres ||
        static_cast<std::size_t>(l.to) >= n_fibres)
      throw std::invalid_argument("FibreModel: a link names a fibre that does not exist");
    if (next[static_cast<std::size_t>(l.from)] >= 0 ||
        previous[static_cast<std::size_t>(l.to)] >= 0)
      throw std::invalid_argument("FibreModel: a fibre end is linked twice");
    next[static_cast<std::size_t>(l.from)] = l.to;
    next_image[static_cast<std::size_t>(l.from)] = l.image;
    previous[static_cast<std::size_t>(l.to)] = l.from;
  }
  std::vector<std::vector<Vec3>> nodes(n_fibres);
  std::vector<std::vector<double>> arcs(n_fibres);
  for (std::size_t fi = 0; fi < n_fibres; ++fi) {
    nodes[fi] = resample_polyline(fibres[fi].points, fibres[fi].elements, &arcs[fi]);
    for (std::size_t k = 1; k < nodes[fi].size(); ++k)
      if ((nodes[fi][k] - nodes[fi][k - 1]).norm() <= 1e-12 * arcs[fi].back())
        throw std::invalid_argument(
            "FibreModel: an element has zero length (the fibre folds back)");
  }
  // Node tangents: the mean of the adjacent unit chords, across links too.
  auto first_chord = [&](std::size_t f) { return (nodes[f][1] - nodes[f][0]).normalized(); };
  auto last_chord = [&](std::size_t f) {
    const auto& n = nodes[f];
    return (n[n.size() - 1] - n[n.size() - 2]).normalized();
  };
  std::vector<std::vector<Vec3>> tangents(n_fibres);
  for (std::size_t fi = 0; fi < n_fibres; ++fi) {
    const auto& n = nodes[fi];
    for (std::size_t k = 0; k < n.size(); ++k) {
      Vec3 t = Vec3::Zero();
      if (k > 0)
        t += (n[k] - n[k - 1]).normalized();
      else if (previous[fi] >= 0)
        t += last_chord(static_cast<std::size_t>(previous[fi]));
      if (k + 1 < n.size())
        t += (n[k + 1] - n[k]).normalized();
      else if (next[fi] >= 0)
        t += first_chord(static_cast<std::size_t>(next[fi]));
      if (t.norm() < 1e-12) throw std::invalid_argument("FibreModel: a fibre folds back on itself");
      tangents[fi].push_back(t.normalized());
    }
  }
  // Directors by parallel transport along each chain of linked fibres, from its first fibre.
  std::vector<std::vector<Vec3>> g1(n_fibres);
  std::vector<int> chain(n_fibres, 0);
  std::vector<double> chain_offset(n_fibres, 0.0);
  std::vector<Eigen::Vector3i> chain_image(n_fibres, Eigen::Vector3i::Zero());
  std::vector<double> loop_length(n_fibres, 0.0);
  std::vector<Eigen::Vector3i> loop_image(n_fibres, Eigen::Vector3i::Zero());
  std::vector<bool> placed(n_fibres, false);
  // Open chains from their first fibre, then closed loops (rings) from their lowest fibre.
  for (int pass = 0; pass < 2; ++pass)
    for (std::size_t head = 0; head < n_fibres; ++head) {
      if (placed[head] || (pass == 0 && previous[head] >= 0)) continue;
      Vec3 g = geometry::any_perpendicular(tangents[head][0]);
      double offset = 0.0;
      Eigen::Vector3i image = Eigen::Vector3i::Zero();
      for (int f = static_cast<int>(head); f >= 0 && !placed[static_cast<std::size_t>(f)];
           f = next[static_cast<std::size_t>(f)]) {
        const auto fi = static_cast<std::size_t>(f);
        placed[fi] = true;
        chain[fi] = static_cast<int>(head);
        chain_offset[fi] = offset;
        chain_image[fi] = image;
        offset += arcs[fi].back();
        image += next_image[fi];
        const auto& t = tangents[fi];
        for (std::size_t k = 0; k < t.size(); ++k) {
          if (k > 0) {
            g = geometry::parallel_transport(g, t[k - 1], t[k]);
            g = (g - g.dot(t[k]) * t[k]).normalized();
          }
          g1[fi].push_back(g);
        }
      }
      if (pass == 1) // a ring: the walk came back to its head
        for (std::size_t f = 0; f < n_fibres; ++f)
          if (chain[f] == static_cast<int>(head) && placed[f]) {
            loop_length[f] = offset;
            loop_image[f] = image;
          }
    }

  reference_.resize(kDofsPerNode * total_nodes);
  node_fibre_.reserve(static_cast<std::size_t>(total_nodes));
  for (std::size_t fi = 0; fi < n_fibres; ++fi) {
    Fibre fibre;
    fibre.radius = fibres[fi].radius;
    fibre.first_node = n_nodes_;
    fibre.n_nodes = static_cast<int>(nodes[fi].size());
    fibre.arc_length = std::move(arcs[fi]);
    fibre.chain = chain[fi];
    fibre.chain_offset = chain_offset[fi];
    fibre.chain_image = chain_image[fi];
    fibre.loop_length = loop_length[fi];
    fibre.loop_image = loop_image[fi];
    for (std::size_t k = 0; k < nodes[fi].size(); ++k) {
      const int node = n_nodes_ + static_cast<int>(k);
      reference_.segment<3>(dof_index(node, 0)) = nodes[fi][k];
      reference_.segment<3>(dof_index(node, 3)) = g1[fi][k];
      reference_.segment<3>(dof_index(node, 6)) = tangents[fi][k].cross(g1[fi][k]);
      node_fibre_.push_back(static_cast<int>(fi));
      if (k > 0) elements_.push_back({static_cast<int>(fi), node - 1, node});
    }
    n_nodes_ += fibre.n_nodes;
    fibres_.push_back(std::move(fibre));
  }
}

} // namespace entangle::model

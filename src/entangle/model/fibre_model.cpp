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

FibreModel::FibreModel(const std::vector<FibreGeometry>& fibres, const beam::Material& material)
    : material_(material) {
  int total_nodes = 0;
  for (const auto& f : fibres) {
    if (f.points.size() < 2 || f.elements < 1 || !(f.radius > 0.0))
      throw std::invalid_argument(
          "FibreModel: a fibre needs >= 2 points, >= 1 element, radius > 0");
    total_nodes += f.elements + 1;
  }
  reference_.resize(kDofsPerNode * total_nodes);
  node_fibre_.reserve(static_cast<std::size_t>(total_nodes));
  for (std::size_t fi = 0; fi < fibres.size(); ++fi) {
    const FibreGeometry& geometry = fibres[fi];
    Fibre fibre;
    fibre.radius = geometry.radius;
    fibre.first_node = n_nodes_;
    const std::vector<Vec3> nodes =
        resample_polyline(geometry.points, geometry.elements, &fibre.arc_length);
    fibre.n_nodes = static_cast<int>(nodes.size());
    for (std::size_t k = 1; k < nodes.size(); ++k)
      if ((nodes[k] - nodes[k - 1]).norm() <= 1e-12 * fibre.arc_length.back())
        throw std::invalid_argument(
            "FibreModel: an element has zero length (the fibre folds back)");
    // Node tangents: the mean of the adjacent unit chords.
    std::vector<Vec3> tangents(nodes.size());
    for (std::size_t k = 0; k < nodes.size(); ++k) {
      Vec3 t = Vec3::Zero();
      if (k > 0) t += (nodes[k] - nodes[k - 1]).normalized();
      if (k + 1 < nodes.size()) t += (nodes[k + 1] - nodes[k]).normalized();
      if (t.norm() < 1e-12) throw std::invalid_argument("FibreModel: a fibre folds back on itself");
      tangents[k] = t.normalized();
    }
    Vec3 g1 = geometry::any_perpendicular(tangents[0]);
    for (std::size_t k = 0; k < nodes.size(); ++k) {
      if (k > 0) {
        g1 = geometry::parallel_transport(g1, tangents[k - 1], tangents[k]);
        g1 = (g1 - g1.dot(tangents[k]) * tangents[k]).normalized();
      }
      const int node = n_nodes_ + static_cast<int>(k);
      reference_.segment<3>(dof_index(node, 0)) = nodes[k];
      reference_.segment<3>(dof_index(node, 3)) = g1;
      reference_.segment<3>(dof_index(node, 6)) = tangents[k].cross(g1);
      node_fibre_.push_back(static_cast<int>(fi));
      if (k > 0) elements_.push_back({static_cast<int>(fi), node - 1, node});
    }
    n_nodes_ += fibre.n_nodes;
    fibres_.push_back(std::move(fibre));
  }
}

} // namespace entangle::model

#pragma once
/// @file
/// The fibre assembly: fibres meshed into two-node beam elements, their nodes, the global
/// numbering of the 9 unknowns per node and the stress-free reference state.

#include <vector>

#include "entangle/beam/material.hpp"
#include "entangle/core/types.hpp"

namespace entangle::model {

/// The geometry of one fibre as given: a centreline polyline, the number of elements to mesh
/// it into (>= 1) and the section radius.
struct FibreGeometry {
  std::vector<Vec3> points; ///< >= 2 points, consecutive points distinct
  int elements = 1;
  double radius = 0.0;
};

/// Nodes of a polyline meshed into `n_elements` elements: `n_elements + 1` points equally
/// spaced in arc length along it, the first and last exactly the polyline's ends. Fills
/// `arc_length` (when given) with each node's arc length from the start.
std::vector<Vec3> resample_polyline(const std::vector<Vec3>& polyline, int n_elements,
                                    std::vector<double>* arc_length = nullptr);

/// One meshed fibre: its nodes are `first_node .. first_node + n_nodes - 1`.
struct Fibre {
  double radius = 0.0;
  int first_node = 0;
  int n_nodes = 0;
  std::vector<double> arc_length; ///< reference arc length of each node from the start
};

/// A two-node element joining consecutive nodes of one fibre.
struct Element {
  int fibre = 0;
  int node_a = 0;
  int node_b = 0;
};

/// Index of unknown `component` (0..8: x, y, z, g1x, g1y, g1z, g2x, g2y, g2z) of `node`.
inline int dof_index(int node, int component) {
  return kDofsPerNode * node + component;
}

/// The meshed assembly and its reference configuration. Immutable once built.
class FibreModel {
public:
  /// Meshes every fibre: nodes equally spaced in arc length along the polyline; reference
  /// directors perpendicular to the mean of the adjacent element chords, carried from node to
  /// node by parallel transport (no reference twist), right-handed: g1 x g2 = tangent.
  FibreModel(const std::vector<FibreGeometry>& fibres, const beam::Material& material);

  int n_nodes() const { return n_nodes_; }
  int n_dofs() const { return kDofsPerNode * n_nodes_; }
  const std::vector<Fibre>& fibres() const { return fibres_; }
  const std::vector<Element>& elements() const { return elements_; }
  const beam::Material& material() const { return material_; }
  /// Reference (stress-free) value of every unknown.
  const VecX& reference() const { return reference_; }
  /// The fibre that owns `node`.
  int fibre_of_node(int node) const { return node_fibre_[static_cast<std::size_t>(node)]; }

private:
  std::vector<Fibre> fibres_;
  std::vector<Element> elements_;
  std::vector<int> node_fibre_;
  beam::Material material_;
  VecX reference_;
  int n_nodes_ = 0;
};

} // namespace entangle::model

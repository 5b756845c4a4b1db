#pragma once
/// @file
/// The fibre assembly: fibres meshed into two-node beam elements, their nodes, the global
/// numbering of the 9 unknowns per node and the stress-free reference state.

#include <vector>

#include <Eigen/Core>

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
  /// Linked fibres (FibreLink) form chains, pieces of one line: the first fibre of this one's
  /// chain, the arc length along the chain at this fibre's start, and the periodic image of
  /// this fibre that continues the chain's first fibre. A fibre alone is its own chain.
  int chain = 0;
  double chain_offset = 0.0;
  Eigen::Vector3i chain_image = Eigen::Vector3i::Zero();
  /// For a chain that closes on itself (a ring through the periodic box): its length and the
  /// image that one turn round it shifts by (zero for an open chain).
  double loop_length = 0.0;
  Eigen::Vector3i loop_image = Eigen::Vector3i::Zero();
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

/// Fibre `to` continues fibre `from`: the end of `from` and the start of `to` are one point of
/// the same line (on opposite faces of a periodic box), with the same tangent.
struct FibreLink {
  int from = 0;
  int to = 0;
  /// The periodic image of `to` (in box lengths) that continues `from` (e.g. +e_z when `from`
  /// leaves through the upper z face).
  Eigen::Vector3i image = Eigen::Vector3i::Zero();
};

/// The meshed assembly and its reference configuration. Immutable once built.
class FibreModel {
public:
  /// Meshes every fibre: nodes equally spaced in arc length along the polyline; reference
  /// directors perpendicular to the mean of the adjacent element chords, carried from node to
  /// node by parallel transport (no reference twist), right-handed: g1 x g2 = tangent.
  /// Along `links` the transport goes on from one fibre into the next, and the two joined
  /// nodes take the mean of the chords on both sides: they get the same directors, so that
  /// the line is as stress-free across the join as along a fibre (a closed loop, a ring,
  /// only if its directors come back to themselves: straight, or untwisted by its shape).
  /// Throws std::invalid_argument for a fibre linked twice at one end.
  FibreModel(const std::vector<FibreGeometry>& fibres, const beam::Material& material,
             const std::vector<FibreLink>& links = {});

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

#pragma once
/// @file
/// Output of fibre states: ParaView poly data and the nodes table (docs/outputs.md).

#include <string>

#include "entangle/contact/contact_set.hpp"
#include "entangle/core/types.hpp"
#include "entangle/io/vtk_writer.hpp"
#include "entangle/model/fibre_model.hpp"

namespace entangle::io {

/// Fibres as polylines through their nodes, with point data `radius`, `displacement`
/// (centroid), `g1`, `g2` (current section directors) and cell data `fibre_id`. ParaView's
/// Tube filter with "vary radius: by absolute scalar" on `radius` shows the real fibres.
PolyData fibre_poly_data(const model::FibreModel& model, const VecX& state);

/// Contact elements as vertices at the middle of their two particles, with point data
/// `normal_force` (pressure times normal, on fibre i), `pressure`, `tangential_force`, `gap`,
/// `state` (0 open, 1 stick, 2 slip), `zone`, `penalty`. Images of fibres in a periodic box
/// are placed with the current `box_lengths` (any value without a box).
PolyData contact_poly_data(const model::FibreModel& model, const VecX& state,
                           const contact::ContactSet& contacts,
                           const std::vector<contact::ContactOutput>& outputs,
                           const Vec3& box_lengths);

/// The 12 edges of a periodic box as polylines (for ParaView: the compression is visible).
PolyData box_poly_data(const geometry::PeriodicBox& box);

/// Writes `fibre,node,s,x,y,z` (s = reference arc length) for every node, atomically.
void write_nodes_csv(const std::string& path, const model::FibreModel& model, const VecX& state);

/// Writes `text` to `path` through a temporary file and a rename.
void write_text_atomically(const std::string& path, const std::string& text);

} // namespace entangle::io

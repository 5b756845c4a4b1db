#include "entangle/io/fibre_output.hpp"

#include <fmt/format.h>

#include <filesystem>
#include <fstream>
#include <stdexcept>

namespace entangle::io {

PolyData fibre_poly_data(const model::FibreModel& model, const VecX& state) {
  PolyData data;
  const int n = model.n_nodes();
  data.points.reserve(static_cast<std::size_t>(n));
  DataArray radius{"radius", 1, {}};
  DataArray displacement{"displacement", 3, {}};
  DataArray g1{"g1", 3, {}};
  DataArray g2{"g2", 3, {}};
  IntArray fibre_id{"fibre_id", {}};
  const VecX& ref = model.reference();
  for (std::size_t f = 0; f < model.fibres().size(); ++f) {
    const model::Fibre& fibre = model.fibres()[f];
    std::vector<int> line;
    for (int k = 0; k < fibre.n_nodes; ++k) {
      const int node = fibre.first_node + k;
      line.push_back(static_cast<int>(data.points.size()));
      data.points.push_back(state.segment<3>(model::dof_index(node, 0)));
      radius.values.push_back(fibre.radius);
      for (int c = 0; c < 3; ++c) {
        displacement.values.push_back(state(model::dof_index(node, c)) -
                                      ref(model::dof_index(node, c)));
        g1.values.push_back(state(model::dof_index(node, 3 + c)));
        g2.values.push_back(state(model::dof_index(node, 6 + c)));
      }
    }
    data.polylines.push_back(std::move(line));
    fibre_id.values.push_back(static_cast<int>(f));
  }
  data.point_data = {std::move(radius), std::move(displacement), std::move(g1), std::move(g2)};
  data.cell_int_data = {std::move(fibre_id)};
  return data;
}

PolyData contact_poly_data(const model::FibreModel& model, const VecX& state,
                           const contact::ContactSet& contacts,
                           const std::vector<contact::ContactOutput>& outputs,
                           const Vec3& box_lengths) {
  PolyData data;
  DataArray normal_force{"normal_force", 3, {}};
  DataArray pressure{"pressure", 1, {}};
  DataArray tangential{"tangential_force", 3, {}};
  DataArray gap{"gap", 1, {}};
  DataArray state_array{"state", 1, {}};
  DataArray zone{"zone", 1, {}};
  DataArray penalty{"penalty", 1, {}};
  DataArray followed{"followed_normal", 1, {}};
  const auto& elements = model.elements();
  for (std::size_t k = 0; k < contacts.contacts().size() && k < outputs.size(); ++k) {
    const auto& g = contacts.contacts()[k].geometry;
    const auto& out = outputs[k];
    auto particle = [&](int element, const contact::Particle& p, const Vec3& offset) {
      const auto& e = elements[static_cast<std::size_t>(element)];
      Eigen::Matrix<double, 18, 1> q;
      for (int m = 0; m < 9; ++m) {
        q(m) = state(model::dof_index(e.node_a, m));
        q(9 + m) = state(model::dof_index(e.node_b, m));
      }
      return Vec3(contact::particle_map(p) * q + offset);
    };
    const Vec3 xi = particle(g.element_i, g.particle_i, Vec3::Zero());
    const Vec3 xj = particle(g.element_j, g.particle_j,
                             contacts.image(static_cast<int>(k)).cwiseProduct(box_lengths));
    data.vertices.push_back(static_cast<int>(data.points.size()));
    data.points.push_back(0.5 * (xi + xj));
    for (int c = 0; c < 3; ++c) {
      normal_force.values.push_back(out.pressure * out.normal(c));
      tangential.values.push_back(out.tangential_force(c));
    }
    pressure.values.push_back(out.pressure);
    gap.values.push_back(out.gap);
    state_array.values.push_back(out.pressure <= 0.0 ? 0.0 : (out.history.sliding ? 2.0 : 1.0));
    zone.values.push_back(g.zone);
    penalty.values.push_back(contacts.zones()[static_cast<std::size_t>(g.zone)].penalty);
    followed.values.push_back(g.follow_normal ? 1.0 : 0.0);
  }
  data.point_data = {normal_force, pressure, tangential, gap, state_array, zone, penalty, followed};
  return data;
}

PolyData box_poly_data(const geometry::PeriodicBox& box) {
  PolyData data;
  for (int k = 0; k < 8; ++k)
    data.points.push_back(Vec3((k & 1) ? box.lengths.x() : 0.0, (k & 2) ? box.lengths.y() : 0.0,
                               (k & 4) ? box.lengths.z() : 0.0));
  for (int k = 0; k < 8; ++k)
    for (int bit : {1, 2, 4})
      if (!(k & bit)) data.polylines.push_back({k, k | bit});
  return data;
}

void write_text_atomically(const std::string& path, const std::string& text) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw std::runtime_error("cannot write " + path);
    out << text;
    if (!out.flush()) throw std::runtime_error("cannot write " + path);
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::filesystem::remove(tmp, ec);
    throw std::runtime_error("cannot write " + path);
  }
}

void write_nodes_csv(const std::string& path, const model::FibreModel& model, const VecX& state) {
  std::string text = "fibre,node,s,x,y,z\n";
  for (std::size_t f = 0; f < model.fibres().size(); ++f) {
    const model::Fibre& fibre = model.fibres()[f];
    for (int k = 0; k < fibre.n_nodes; ++k) {
      const int node = fibre.first_node + k;
      text += fmt::format("{},{},{:.17g},{:.17g},{:.17g},{:.17g}\n", f, k,
                          fibre.arc_length[static_cast<std::size_t>(k)],
                          state(model::dof_index(node, 0)), state(model::dof_index(node, 1)),
                          state(model::dof_index(node, 2)));
    }
  }
  write_text_atomically(path, text);
}

} // namespace entangle::io

#include "entangle/model/boundary.hpp"

#include <stdexcept>
#include <string>

#include "entangle/geometry/rotation.hpp"

namespace entangle::model {

double NodeCondition::factor(double t) const {
  if (t <= ramp_start) return 0.0;
  if (t >= ramp_end) return 1.0;
  return (t - ramp_start) / (ramp_end - ramp_start);
}

bool NodeCondition::constrains() const {
  for (bool p : prescribed)
    if (p) return true;
  return false;
}

BoundaryConditions::BoundaryConditions(const FibreModel& model,
                                       std::vector<NodeCondition> conditions)
    : conditions_(std::move(conditions)) {
  std::vector<bool> taken(static_cast<std::size_t>(model.n_dofs()), false);
  for (const auto& c : conditions_) {
    if (c.node < 0 || c.node >= model.n_nodes())
      throw std::invalid_argument("boundary: node " + std::to_string(c.node) + " does not exist");
    for (int k = 0; k < kDofsPerNode; ++k) {
      if (!c.prescribed[static_cast<std::size_t>(k)]) continue;
      const auto d = static_cast<std::size_t>(dof_index(c.node, k));
      if (taken[d])
        throw std::invalid_argument("boundary: unknown " + std::to_string(k) + " of node " +
                                    std::to_string(c.node) + " is prescribed twice");
      taken[d] = true;
      prescribed_dofs_.push_back(static_cast<int>(d));
    }
  }
  free_index_.assign(taken.size(), -1);
  for (std::size_t d = 0; d < taken.size(); ++d)
    if (!taken[d]) free_index_[d] = n_free_++;
}

void BoundaryConditions::apply_prescribed(double t, const VecX& reference, VecX& x) const {
  for (const auto& c : conditions_) {
    const double f = c.factor(t);
    const Mat3 rot = geometry::rotation_matrix(f * c.rotation);
    for (int k = 0; k < kDofsPerNode; ++k) {
      if (!c.prescribed[static_cast<std::size_t>(k)]) continue;
      const int d = dof_index(c.node, k);
      if (k < 3) {
        x(d) = reference(d) + f * c.displacement(k);
      } else {
        const int director_start = dof_index(c.node, k < 6 ? 3 : 6);
        const Vec3 rotated = rot * reference.segment<3>(director_start);
        x(d) = rotated((k - 3) % 3);
      }
    }
  }
}

VecX BoundaryConditions::external_force(double t, int n_dofs) const {
  VecX f = VecX::Zero(n_dofs);
  for (const auto& c : conditions_) f.segment<3>(dof_index(c.node, 0)) += c.factor(t) * c.force;
  return f;
}

std::array<double, 6> BoundaryConditions::reaction(int i, const VecX& f_int, const VecX& f_ext,
                                                   const VecX& x) const {
  const NodeCondition& c = conditions_[static_cast<std::size_t>(i)];
  // Equilibrium at a node: f_int = f_ext + support reaction.
  auto r = [&](int k) { return f_int(dof_index(c.node, k)) - f_ext(dof_index(c.node, k)); };
  std::array<double, 6> out{};
  for (int k = 0; k < 3; ++k)
    out[static_cast<std::size_t>(k)] = c.prescribed[static_cast<std::size_t>(k)] ? r(k) : 0.0;
  Vec3 moment = Vec3::Zero();
  for (int a = 0; a < 2; ++a) {
    Vec3 ra;
    for (int k = 0; k < 3; ++k) {
      const int comp = 3 + 3 * a + k;
      ra(k) = c.prescribed[static_cast<std::size_t>(comp)] ? r(comp) : 0.0;
    }
    moment += x.segment<3>(dof_index(c.node, 3 + 3 * a)).cross(ra);
  }
  for (int k = 0; k < 3; ++k) out[static_cast<std::size_t>(3 + k)] = moment(k);
  return out;
}

} // namespace entangle::model

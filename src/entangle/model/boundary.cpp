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

Vec3 BoxLoading::lengths(double t) const {
  Vec3 l = initial.lengths;
  l(axis) *= 1.0 - strain * t;
  return l;
}

BoundaryConditions::BoundaryConditions(const FibreModel& model,
                                       std::vector<NodeCondition> conditions,
                                       std::optional<Periodicity> periodicity)
    : conditions_(std::move(conditions)), periodicity_(std::move(periodicity)) {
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
  std::vector<int> partner(static_cast<std::size_t>(model.n_nodes()), -1);
  if (periodicity_) {
    const VecX& ref = model.reference();
    const Vec3 lengths = periodicity_->box.initial.lengths;
    for (const auto& tie : periodicity_->ties) {
      for (int n : {tie.node, tie.partner})
        if (n < 0 || n >= model.n_nodes())
          throw std::invalid_argument("periodic tie: node " + std::to_string(n) +
                                      " does not exist");
      if (tie.axis < 0 || tie.axis > 2) throw std::invalid_argument("periodic tie: axis");
      for (int n : {tie.node, tie.partner})
        for (int k = 0; k < kDofsPerNode; ++k)
          if (taken[static_cast<std::size_t>(dof_index(n, k))])
            throw std::invalid_argument("periodic tie: node " + std::to_string(n) +
                                        " is also held by a boundary condition");
      if (partner[static_cast<std::size_t>(tie.node)] >= 0 ||
          partner[static_cast<std::size_t>(tie.partner)] >= 0 || tie.node == tie.partner)
        throw std::invalid_argument("periodic tie: node " + std::to_string(tie.node) +
                                    " is tied twice");
      partner[static_cast<std::size_t>(tie.node)] = tie.partner;
      partner[static_cast<std::size_t>(tie.partner)] = tie.partner; // a partner is its own
      Vec3 gap = ref.segment<3>(dof_index(tie.node, 0)) - ref.segment<3>(dof_index(tie.partner, 0));
      gap(tie.axis) -= lengths(tie.axis);
      if (gap.norm() > 1e-6 * lengths.maxCoeff() ||
          (ref.segment<6>(dof_index(tie.node, 3)) - ref.segment<6>(dof_index(tie.partner, 3)))
                  .norm() > 1e-6)
        throw std::invalid_argument("periodic tie: nodes " + std::to_string(tie.node) + " and " +
                                    std::to_string(tie.partner) +
                                    " are not one box length apart with equal directors");
    }
  }
  free_index_.assign(taken.size(), -1);
  for (std::size_t d = 0; d < taken.size(); ++d) {
    if (taken[d]) continue;
    const int node = static_cast<int>(d) / kDofsPerNode;
    const int p = partner[static_cast<std::size_t>(node)];
    if (p >= 0 && p != node) continue; // a tied node: numbered with its partner below
    free_index_[d] = n_free_++;
    free_dofs_.push_back(static_cast<int>(d));
  }
  if (periodicity_)
    for (const auto& tie : periodicity_->ties)
      for (int k = 0; k < kDofsPerNode; ++k)
        free_index_[static_cast<std::size_t>(dof_index(tie.node, k))] =
            free_index_[static_cast<std::size_t>(dof_index(tie.partner, k))];
}

VecX BoundaryConditions::full_state(const VecX& u, double t, const VecX& reference) const {
  return full_state(u, t, reference,
                    periodicity_ ? periodicity_->box.lengths(t) : Vec3(Vec3::Zero()));
}

VecX BoundaryConditions::full_state(const VecX& u, double t, const VecX& reference,
                                    const Vec3& lengths) const {
  VecX x = reference;
  for (std::size_t d = 0; d < free_index_.size(); ++d)
    if (free_index_[d] >= 0) x(static_cast<Eigen::Index>(d)) = u(free_index_[d]);
  if (periodicity_) {
    for (const auto& tie : periodicity_->ties)
      x(dof_index(tie.node, tie.axis)) += lengths(tie.axis);
  }
  apply_prescribed(t, reference, x);
  return x;
}

VecX BoundaryConditions::free_values(const VecX& x) const {
  VecX u(n_free_);
  for (int f = 0; f < n_free_; ++f) u(f) = x(free_dofs_[static_cast<std::size_t>(f)]);
  return u;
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

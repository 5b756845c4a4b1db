#include "entangle/model/fibre_problem.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include "entangle/beam/beam_element.hpp"

namespace entangle::model {

namespace {
/// Elements evaluated together before their results are summed in order.
constexpr int kBlock = 1024;
} // namespace

FibreProblem::FibreProblem(const FibreModel& model, const BoundaryConditions& boundary,
                           const contact::ContactParameters& contact,
                           std::optional<geometry::PeriodicBox> box)
    : FibreProblem(model, boundary) {
  if (!contact.enabled) return;
  double r_min = std::numeric_limits<double>::infinity();
  for (const auto& f : model.fibres()) r_min = std::min(r_min, f.radius);
  // Starting penalty: E r (force per length), stiff against the bending of fibre spans.
  contact_.emplace(contact, model.material().young_modulus * r_min);
  box_ = box;
  increment_start_ = model.reference();
}

FibreProblem::FibreProblem(const FibreModel& model, const BoundaryConditions& boundary)
    : model_(model), boundary_(boundary) {
  const auto& elements = model.elements();
  element_global_dofs_.reserve(elements.size() * 18);
  for (const auto& e : elements)
    for (int node : {e.node_a, e.node_b})
      for (int k = 0; k < kDofsPerNode; ++k) element_global_dofs_.push_back(dof_index(node, k));
  build_assembler();
  // Round-off level of the residual. Positions are absolute, so the axial base vector
  // (x_b - x_a) / h carries an error of about eps |x| / h, hence a stress error of about
  // eps (lambda + 2 mu) |x| / h and an element force error of that times the area; summed
  // over the elements like random errors, with a margin of 10.
  double area_max = 0.0;
  for (const auto& f : model.fibres())
    area_max = std::max(area_max, f.radius * f.radius * 3.141592653589793);
  double extent = 0.0;
  double h_min = std::numeric_limits<double>::infinity();
  const VecX& ref = model.reference();
  for (int n = 0; n < model.n_nodes(); ++n)
    extent = std::max(extent, ref.segment<3>(dof_index(n, 0)).lpNorm<Eigen::Infinity>());
  for (const auto& e : elements)
    h_min = std::min(
        h_min,
        (ref.segment<3>(dof_index(e.node_b, 0)) - ref.segment<3>(dof_index(e.node_a, 0))).norm());
  const beam::Material& m = model.material();
  const double modulus = m.lame_lambda() + 2.0 * m.shear_modulus();
  residual_floor_ = 10.0 * std::numeric_limits<double>::epsilon() * modulus * area_max *
                    std::max(1.0, extent / h_min) *
                    std::sqrt(static_cast<double>(std::max<std::size_t>(1, elements.size())));
  force_floor_ = residual_floor_;
  state_ = model.reference();
  internal_force_ = VecX::Zero(model.n_dofs());
  external_force_ = VecX::Zero(model.n_dofs());
}

void FibreProblem::build_assembler() {
  // Beam elements (18 unknowns), then contact elements (36: both beam elements).
  const std::vector<int>& free_index = boundary_.free_index();
  std::vector<int> dofs;
  std::vector<int> offsets{0};
  for (int d : element_global_dofs_) {
    dofs.push_back(free_index[static_cast<std::size_t>(d)]);
    if (dofs.size() % 18 == 0) offsets.push_back(static_cast<int>(dofs.size()));
  }
  if (contact_) {
    for (const auto& c : contact_->contacts()) {
      for (int e : {c.geometry.element_i, c.geometry.element_j})
        for (int k = 0; k < 18; ++k)
          dofs.push_back(free_index[static_cast<std::size_t>(
              element_global_dofs_[18 * static_cast<std::size_t>(e) +
                                   static_cast<std::size_t>(k)])]);
      offsets.push_back(static_cast<int>(dofs.size()));
    }
  }
  assembler_ = std::make_unique<solver::SparseAssembler>(boundary_.n_free(), dofs, offsets);
}

void FibreProblem::begin_increment(const VecX& u, double t) {
  if (!contact_) return;
  increment_start_ = full_state(u, t);
  contact_->rebuild(model_, increment_start_, box_);
  build_assembler();
}

bool FibreProblem::adapt(const VecX& u, double t) {
  if (!contact_) return false;
  VecX f_int;
  std::vector<contact::ContactOutput> outputs;
  const VecX x = full_state(u, t);
  assemble(x, false, nullptr, f_int, nullptr, nullptr, &outputs);
  bool again = contact_->adapt(outputs);
  // Elements that the fibres have slid far past are built again from the converged state.
  if (contact_->follow(model_, x, box_, outputs)) {
    build_assembler();
    again = true;
  }
  return again;
}

VecX FibreProblem::initial_unknowns() const {
  VecX u(size());
  const VecX& ref = model_.reference();
  for (int d = 0; d < model_.n_dofs(); ++d) {
    const int f = boundary_.free_index()[static_cast<std::size_t>(d)];
    if (f >= 0) u(f) = ref(d);
  }
  return u;
}

VecX FibreProblem::full_state(const VecX& u, double t) const {
  VecX x = model_.reference();
  for (int d = 0; d < model_.n_dofs(); ++d) {
    const int f = boundary_.free_index()[static_cast<std::size_t>(d)];
    if (f >= 0) x(d) = u(f);
  }
  boundary_.apply_prescribed(t, model_.reference(), x);
  return x;
}

double FibreProblem::assemble(const VecX& x, bool tangent, const VecX* dx, VecX& f_int,
                              VecX* coupled, bool* symmetric,
                              std::vector<contact::ContactOutput>* contact_out) {
  const auto& elements = model_.elements();
  const auto& fibres = model_.fibres();
  const VecX& ref = model_.reference();
  const int n_elements = static_cast<int>(elements.size());
  const beam::Need need = (tangent || dx) ? beam::Need::tangent : beam::Need::force;
  f_int.setZero(model_.n_dofs());
  if (tangent) assembler_->zero();
  const std::vector<int>& free_index = boundary_.free_index();
  double energy = 0.0;
  std::vector<beam::ElementOutput> block(static_cast<std::size_t>(std::min(kBlock, n_elements)));
  for (int start = 0; start < n_elements; start += kBlock) {
    const int count = std::min(kBlock, n_elements - start);
#pragma omp parallel for schedule(static)
    for (int i = 0; i < count; ++i) {
      const int e = start + i;
      const int* dofs = element_global_dofs_.data() + 18 * static_cast<std::size_t>(e);
      beam::ElementVector q_ref;
      beam::ElementVector q;
      for (int k = 0; k < 18; ++k) {
        q_ref(k) = ref(dofs[k]);
        q(k) = x(dofs[k]);
      }
      const double radius =
          fibres[static_cast<std::size_t>(elements[static_cast<std::size_t>(e)].fibre)].radius;
      block[static_cast<std::size_t>(i)] =
          beam::beam_element(q_ref, q, radius, model_.material(), need);
    }
    // Fixed-order sums: the result does not depend on the number of threads.
    for (int i = 0; i < count; ++i) {
      const int e = start + i;
      const beam::ElementOutput& out = block[static_cast<std::size_t>(i)];
      const int* dofs = element_global_dofs_.data() + 18 * static_cast<std::size_t>(e);
      energy += out.energy;
      for (int k = 0; k < 18; ++k) f_int(dofs[k]) += out.force(k);
      if (tangent) assembler_->add(e, out.stiffness.data());
      if (dx) {
        for (int c = 0; c < 18; ++c) {
          const double dxc = (*dx)(dofs[c]);
          if (dxc == 0.0 || free_index[static_cast<std::size_t>(dofs[c])] >= 0) continue;
          for (int r = 0; r < 18; ++r) {
            const int fr = free_index[static_cast<std::size_t>(dofs[r])];
            if (fr >= 0) (*coupled)(fr) += out.stiffness(r, c) * dxc;
          }
        }
      }
    }
  }
  if (symmetric) *symmetric = true;
  if (contact_) {
    const auto& contacts = contact_->contacts();
    if (contact_out) contact_out->assign(contacts.size(), contact::ContactOutput{});
    for (std::size_t k = 0; k < contacts.size(); ++k) {
      contact::ContactVector current, start;
      std::array<int, 36> dofs{};
      for (int side = 0; side < 2; ++side) {
        const int e = side == 0 ? contacts[k].geometry.element_i : contacts[k].geometry.element_j;
        for (int m = 0; m < 18; ++m)
          dofs[static_cast<std::size_t>(18 * side + m)] =
              element_global_dofs_[18 * static_cast<std::size_t>(e) + static_cast<std::size_t>(m)];
      }
      for (int m = 0; m < 36; ++m) {
        current(m) = x(dofs[static_cast<std::size_t>(m)]);
        start(m) = increment_start_(dofs[static_cast<std::size_t>(m)]);
      }
      const contact::ContactOutput out = contact::contact_element(
          contact_->input(static_cast<int>(k), current, start), tangent || dx);
      for (int m = 0; m < 36; ++m) f_int(dofs[static_cast<std::size_t>(m)]) += out.force(m);
      if (out.pressure > 0.0 && contact_->parameters().friction > 0.0 && symmetric)
        *symmetric = false;
      if (tangent) assembler_->add(n_elements + static_cast<int>(k), out.stiffness.data());
      if (dx) {
        for (int c = 0; c < 36; ++c) {
          const double dxc = (*dx)(dofs[static_cast<std::size_t>(c)]);
          if (dxc == 0.0 ||
              free_index[static_cast<std::size_t>(dofs[static_cast<std::size_t>(c)])] >= 0)
            continue;
          for (int r = 0; r < 36; ++r) {
            const int fr = free_index[static_cast<std::size_t>(dofs[static_cast<std::size_t>(r)])];
            if (fr >= 0) (*coupled)(fr) += out.stiffness(r, c) * dxc;
          }
        }
      }
      if (contact_out) (*contact_out)[k] = out;
    }
  }
  return energy;
}

solver::Evaluation FibreProblem::evaluate(const VecX& u, double t,
                                          const solver::EvaluationRequest& request) {
  const VecX x = full_state(u, t);
  VecX f_int;
  VecX dx;
  solver::Evaluation ev;
  const VecX f_ext = boundary_.external_force(t, model_.n_dofs());
  if (request.load_target) {
    const double t_next = *request.load_target;
    dx = full_state(u, t_next) - x; // non-zero only on prescribed unknowns
    ev.load_change = VecX::Zero(size());
  }
  assemble(x, request.tangent, request.load_target ? &dx : nullptr, f_int,
           request.load_target ? &ev.load_change : nullptr, &ev.symmetric);
  ev.residual.resize(size());
  const std::vector<int>& free_index = boundary_.free_index();
  for (int d = 0; d < model_.n_dofs(); ++d) {
    const int f = free_index[static_cast<std::size_t>(d)];
    if (f >= 0) ev.residual(f) = f_int(d) - f_ext(d);
  }
  if (request.load_target) {
    const VecX df = boundary_.external_force(*request.load_target, model_.n_dofs()) - f_ext;
    for (int d = 0; d < model_.n_dofs(); ++d) {
      const int f = free_index[static_cast<std::size_t>(d)];
      if (f >= 0) ev.load_change(f) -= df(d);
    }
  }
  ev.force_scale = std::max({f_int.norm(), f_ext.norm(), force_floor_});
  ev.residual_floor = residual_floor_;
  if (request.tangent) ev.tangent = &assembler_->matrix();
  return ev;
}

void FibreProblem::commit(const VecX& u, double t) {
  state_ = full_state(u, t);
  external_force_ = boundary_.external_force(t, model_.n_dofs());
  energy_ = assemble(state_, false, nullptr, internal_force_, nullptr, nullptr,
                     contact_ ? &contact_outputs_ : nullptr);
  if (contact_) contact_->commit(contact_outputs_);
  load_factor_ = t;
}

} // namespace entangle::model

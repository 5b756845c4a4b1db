#pragma once
/// @file
/// The quasi-static problem of a fibre assembly under boundary conditions: assembles the beam
/// element kernels into the residual and tangent seen by the generic solver.

#include <memory>
#include <optional>
#include <vector>

#include "entangle/contact/contact_set.hpp"
#include "entangle/geometry/periodic_box.hpp"
#include "entangle/model/boundary.hpp"
#include "entangle/model/fibre_model.hpp"
#include "entangle/solver/incremental_solver.hpp"

namespace entangle::model {

/// Residual r(u, t) = f_int(x) - f_ext(t) on the free unknowns u, where the full state x holds
/// u and the values prescribed at load factor t. Elements are evaluated in parallel in fixed
/// blocks and summed in element order, so results are bitwise the same for any thread count.
class FibreProblem final : public solver::IncrementalProblem {
public:
  FibreProblem(const FibreModel& model, const BoundaryConditions& boundary);
  /// With contact-friction between the fibres (seed sections 3-4), in a periodic box or not.
  FibreProblem(const FibreModel& model, const BoundaryConditions& boundary,
               const contact::ContactParameters& contact,
               std::optional<geometry::PeriodicBox> box = std::nullopt);

  int size() const override { return boundary_.n_free(); }
  solver::Evaluation evaluate(const VecX& u, double t,
                              const solver::EvaluationRequest& request) override;
  void commit(const VecX& u, double t) override;
  void begin_increment(const VecX& u, double t) override;
  bool adapt(const VecX& u, double t) override;

  /// The contact set (null without contact) and the kernel outputs at the committed state.
  const contact::ContactSet* contact() const { return contact_ ? &*contact_ : nullptr; }
  const std::vector<contact::ContactOutput>& contact_outputs() const { return contact_outputs_; }

  /// The free unknowns of the reference state (the start of a run).
  VecX initial_unknowns() const;
  /// The full state for free unknowns `u` at load factor `t`.
  VecX full_state(const VecX& u, double t) const;

  /// Committed state: full unknowns, internal and external forces on all unknowns, energy.
  const VecX& state() const { return state_; }
  const VecX& internal_force() const { return internal_force_; }
  const VecX& external_force() const { return external_force_; }
  double elastic_energy() const { return energy_; }
  double load_factor() const { return load_factor_; }

  const FibreModel& model() const { return model_; }
  const BoundaryConditions& boundary() const { return boundary_; }

private:
  /// Element sums at full state x: energy, internal force on all unknowns; tangent into the
  /// assembler when asked; K_(free,prescribed) dx into `coupled` when `dx` is given.
  double assemble(const VecX& x, bool tangent, const VecX* dx, VecX& f_int, VecX* coupled,
                  bool* symmetric = nullptr,
                  std::vector<contact::ContactOutput>* contact_out = nullptr);
  void build_assembler();

  const FibreModel& model_;
  const BoundaryConditions& boundary_;
  std::vector<int> element_global_dofs_; ///< 18 per element
  std::optional<contact::ContactSet> contact_;
  std::optional<geometry::PeriodicBox> box_;
  VecX increment_start_; ///< full state at the start of the increment (friction slip)
  std::vector<contact::ContactOutput> contact_outputs_;
  std::unique_ptr<solver::SparseAssembler> assembler_;
  double force_floor_ = 0.0;
  double residual_floor_ = 0.0;

  VecX state_;
  VecX internal_force_;
  VecX external_force_;
  double energy_ = 0.0;
  double load_factor_ = 0.0;
};

} // namespace entangle::model

#pragma once
/// @file
/// Boundary conditions on single nodes: held or prescribed unknowns (position components,
/// section directors via a prescribed rotation) and dead loads; reactions.

#include <array>
#include <optional>
#include <vector>

#include "entangle/core/types.hpp"
#include "entangle/geometry/periodic_box.hpp"
#include "entangle/model/fibre_model.hpp"

namespace entangle::model {

/// One boundary entry, already resolved to a node. Values are totals, reached at load
/// factor 1 (or at ramp_end); with f = factor(t), a prescribed displacement is f * displacement,
/// a prescribed rotation is the rotation vector f * rotation applied to the reference
/// directors, a load is f * force.
struct NodeCondition {
  int node = 0;
  /// Which of the node's 9 unknowns are prescribed (x, y, z, g1x..g1z, g2x..g2z).
  std::array<bool, kDofsPerNode> prescribed{};
  Vec3 displacement = Vec3::Zero(); ///< applies to the prescribed position components
  Vec3 rotation = Vec3::Zero();     ///< applies to the prescribed director components
  Vec3 force = Vec3::Zero();        ///< dead load on the centroid
  /// Whether this entry holds or prescribes anything (it then gets reaction columns).
  bool constrains() const;
  /// Load sequencing: the values grow from 0 at load factor `ramp_start` to their totals at
  /// `ramp_end` and stay there (default: over the whole load, 0 to 1).
  double ramp_start = 0.0;
  double ramp_end = 1.0;
  /// The fraction of the totals applied at load factor t.
  double factor(double t) const;
};

/// Two fibre ends paired across a periodic box (seed section 5.2): `node`, on the upper face
/// of `axis`, follows `partner` on the lower face: x_node = x_partner + L_axis e_axis with the
/// current box length, section directors equal. The node's unknowns are not free: they are
/// the partner's.
struct PeriodicTie {
  int node = 0;
  int partner = 0;
  int axis = 2;
};

/// The periodic box of a run and how it deforms (seed section 6): its length along `axis`
/// goes linearly from the initial one at load factor 0 to (1 - strain) times it at load
/// factor 1; the other lengths stay (confined lateral sides) or, with `lateral_free`, are
/// unknowns of the problem that make the lateral box forces vanish (FibreProblem).
struct BoxLoading {
  geometry::PeriodicBox initial;
  int axis = 2;
  double strain = 0.0;
  bool lateral_free = false;
  /// The prescribed lengths at load factor t: the lateral ones are the initial ones (with
  /// `lateral_free`, FibreProblem::box gives the current ones).
  Vec3 lengths(double t) const;
  geometry::PeriodicBox box(double t) const { return {lengths(t)}; }
};

/// Periodic conditions: the box, its loading and the tied ends.
struct Periodicity {
  BoxLoading box;
  std::vector<PeriodicTie> ties;
};

/// The conditions of a run, with the map from global unknowns to the free unknowns that the
/// solver sees.
class BoundaryConditions {
public:
  /// Throws std::invalid_argument if two conditions prescribe the same unknown, a node does
  /// not exist, a tied node is also held or tied twice, or a tie's two ends are not one box
  /// length apart in the reference (the case reader reports these with file and line before
  /// this is reached).
  BoundaryConditions(const FibreModel& model, std::vector<NodeCondition> conditions,
                     std::optional<Periodicity> periodicity = std::nullopt);

  const std::vector<NodeCondition>& conditions() const { return conditions_; }
  const std::optional<Periodicity>& periodicity() const { return periodicity_; }
  /// Free index of each global unknown, -1 where prescribed; a tied node's unknowns have the
  /// free indices of its partner's.
  const std::vector<int>& free_index() const { return free_index_; }
  int n_free() const { return n_free_; }
  /// The global unknown that each free unknown is (never a tied node's).
  const std::vector<int>& free_dofs() const { return free_dofs_; }
  /// Global indices of the prescribed unknowns.
  const std::vector<int>& prescribed_dofs() const { return prescribed_dofs_; }

  /// The full state for free unknowns `u` at load factor `t`: prescribed values, tied nodes
  /// placed from their partners in the box of load factor t (its prescribed lengths).
  VecX full_state(const VecX& u, double t, const VecX& reference) const;
  /// The same in a box of the given `lengths` (free lateral sides: the problem's current ones).
  VecX full_state(const VecX& u, double t, const VecX& reference, const Vec3& lengths) const;
  /// The free unknowns of a full state.
  VecX free_values(const VecX& x) const;
  /// Writes the prescribed values at load factor `t` into the global state `x`.
  void apply_prescribed(double t, const VecX& reference, VecX& x) const;
  /// External dead loads at load factor `t` as a global vector.
  VecX external_force(double t, int n_dofs) const;

  /// Force and moment (about the centroid) that the support of condition `i` exerts on the
  /// fibre, from the global internal force `f_int`, external load `f_ext` and state `x`: the
  /// force is the reaction on the position unknowns, the moment sum_a g_a x r_a from the
  /// reactions r_a on the directors.
  std::array<double, 6> reaction(int i, const VecX& f_int, const VecX& f_ext, const VecX& x) const;

private:
  std::vector<NodeCondition> conditions_;
  std::optional<Periodicity> periodicity_;
  std::vector<int> free_index_;
  std::vector<int> free_dofs_;
  std::vector<int> prescribed_dofs_;
  int n_free_ = 0;
};

} // namespace entangle::model

#pragma once
/// @file
/// The quasi-static problem of a fibre assembly under boundary conditions: assembles the beam
/// element kernels into the residual and tangent seen by the generic solver.

#include <array>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "entangle/beam/beam_element.hpp"
#include "entangle/contact/contact_set.hpp"
#include "entangle/geometry/periodic_box.hpp"
#include "entangle/model/boundary.hpp"
#include "entangle/model/fibre_model.hpp"
#include "entangle/solver/incremental_solver.hpp"
#include "entangle/solver/linear_solver.hpp"

namespace entangle::model {

/// The committed state of a FibreProblem: what it carries from one increment to the next (a
/// checkpoint of it, restored, continues bit for bit).
struct FibreProblemState {
  VecX state;          ///< full unknowns
  VecX internal_force; ///< on all unknowns
  VecX external_force;
  double energy = 0.0;
  double beam_energy = 0.0;
  double load_factor = 0.0;
  Vec3 box_force = Vec3::Zero();
  Vec3 virial = Vec3::Zero();
  double stabilization_work = 0.0;
  double contact_rebuild_energy = 0.0; ///< FibreProblem::contact_rebuild_energy
  /// Box lengths at the committed load factor, and the rate d L / d t of the free lateral ones
  /// in the last increment (the predictor of the next); empty: the box's prescribed lengths,
  /// rate 0 (a state without a periodic box, or written before lateral sides could be free).
  std::optional<Vec3> box_lengths;
  std::optional<Vec3> lateral_rate;
  std::optional<contact::ContactSetState> contact; ///< with contact
};

/// Where a FibreProblem's time went, accumulated since its creation (wall-clock seconds).
struct ProblemTimings {
  double detection = 0.0;        ///< contact elements built or followed, missed contacts sought
  double pattern = 0.0;          ///< the tangent's sparsity pattern built for new elements
  double beam_assembly = 0.0;    ///< beam kernels and their sums into residual and tangent
  double contact_assembly = 0.0; ///< contact kernels and their sums
};

/// Residual r(u, t) = f_int(x) - f_ext(t) on the free unknowns u, where the full state x holds
/// u and the values prescribed at load factor t. Elements are evaluated in parallel in fixed
/// blocks and summed in element order, so results are bitwise the same for any thread count.
///
/// In a periodic box (BoundaryConditions::periodicity) the box lengths follow the load factor,
/// tied nodes follow their partners, and contacts with periodic images of fibres follow the
/// box. An optional viscous stabilization (docs/theory.md, "Compression") holds every free
/// node back against its motion relative to the box's affine motion in the increment.
class FibreProblem final : public solver::IncrementalProblem {
public:
  FibreProblem(const FibreModel& model, const BoundaryConditions& boundary);
  /// With contact-friction between the fibres (seed sections 3-4), in a periodic box or not.
  /// The box of the periodicity of `boundary`, if any, takes the place of `box`.
  FibreProblem(const FibreModel& model, const BoundaryConditions& boundary,
               const contact::ContactParameters& contact,
               std::optional<geometry::PeriodicBox> box = std::nullopt);

  /// Viscous stabilization: on every free unknown a force (c / dt) w (x - x_a), with dt the
  /// load-factor step of the increment, x_a the increment's start state carried by the box's
  /// affine motion, w the node's share of fibre length (times r^2 on directors); c >= 0 is
  /// `viscosity` (force per length^2). 0 (the default) turns it off.
  void set_stabilization(double viscosity) { viscosity_ = viscosity; }
  double stabilization() const { return viscosity_; }

  int size() const override { return boundary_.n_free(); }
  solver::Evaluation evaluate(const VecX& u, double t,
                              const solver::EvaluationRequest& request) override;
  void commit(const VecX& u, double t) override;
  /// Contact elements built again for the attempt: at the committed state, or with
  /// contact.predict_elements at the predicted end state where the driver gives one (sliding
  /// contacts then slide little past their elements, and the increment needs no rebuild after
  /// it converged); friction histories, penalties and normals from the committed elements,
  /// slips measured from (u, t) as ever.
  void begin_increment(const VecX& u, double t, const VecX* predicted, double t_new) override;
  /// Adaptive penalty (redo); elements built again where the fibres slid past them by more
  /// than contact.follow_slip (redo), as long as each rebuild leaves a slide shorter than
  /// kFollowContraction times the one before (where it does not, the fibres roll on through
  /// an instability and the rebuilt elements would not stay closer to them); and a check
  /// against contacts that the increment's frozen
  /// elements missed: where a new detection at the converged state finds fibres
  /// interpenetrating by more than twice the allowed penetration, the elements are built
  /// again there and the increment solved again (redo), up to kMaxRedetections times while
  /// each rebuild reduces the overlap (by a tenth of the allowed penetration at least); then
  /// the increment is rejected (the step is cut back) if the overlap has grown by more than
  /// the allowed penetration since the first check, and accepted if not (elements built at
  /// the converged state that still leave it are measuring it differently: a shorter step
  /// would not change that).
  ///
  /// With free lateral sides (BoxLoading::lateral_free), last: if a lateral box force exceeds
  /// the lateral tolerance, the lateral lengths take a Newton step on the lateral balance
  /// (with the stiffness of the equilibrium path, u re-equilibrated at fixed t) and the
  /// increment is solved again (rebalance); after kMaxLateralUpdates steps in one increment the
  /// increment is rejected (cut back).
  Verdict adapt(const VecX& u, double t) override;
  /// The elements built again at (u, t) where the last evaluation (there) found the fibres slid
  /// past them by more than `contact.follow_slip`, by the rule adapt() follows after a solve.
  bool rebuild_in_solve(const VecX& u, double t) override;
  /// The contact elements of the last converged increment kept through the next attempts,
  /// until the next commit or restore (no rebuild at the increment's start, in the solve or
  /// after it, no `max_slide` check; the adaptive penalty may still raise a zone's penalty,
  /// and an overlap the elements miss rejects the step); false without contact.
  bool hold_parameters() override;
  void release_parameters() override { holding_ = false; }
  bool keep_unadapted(const VecX& u, double t) override;
  /// After a lateral step: u moved by its linearized response to the step.
  VecX rebalanced_start(const VecX& u) const override;
  static constexpr int kMaxRedetections = 3;
  /// Elements are built again after sliding (contact.follow_slip) while each rebuild leaves a
  /// slide shorter than this times the one before.
  static constexpr double kFollowContraction = 0.75;
  static constexpr int kMaxLateralUpdates = 6;
  static constexpr int kLateralCorrections = 8; ///< of u in a lateral stiffness column
  std::string rejection() const override { return rejection_; }

  /// Free lateral sides: balanced when every lateral box force is at most `tolerance` times
  /// max(|axial box force|, force floor) (docs/theory.md, "Free lateral sides").
  void set_lateral_tolerance(double tolerance) { lateral_tolerance_ = tolerance; }
  double lateral_tolerance() const { return lateral_tolerance_; }
  /// Energy check of a periodic box's increments. An increment whose external work (trapezoid
  /// rule on the box forces against the box lengths) exceeds the change of the elastic energy
  /// plus the friction and stabilization dissipation has lost energy: an instability crossed in
  /// one step, whose energy the viscous term (weak at long steps) did not take. It is rejected
  /// (the step is cut back, so that the viscous term takes that energy at shorter steps) where
  /// it takes what the path has lost so far beyond `max_loss` times the work done (`work_done`
  /// plus this increment's) and itself lost more than kEnergyLossShare of that, while the step
  /// is longer than `min_step`. 0: no check.
  void set_energy_check(double max_loss, double min_step) {
    max_energy_loss_ = max_loss;
    energy_check_min_step_ = min_step;
  }
  /// contact.max_slide cuts back no increment whose load-factor step is `min_step` or shorter
  /// (it is kept): the run passes twice loading.line_search_step, so that no such cut-back
  /// goes where the driver would try the line search instead (and keep it on).
  void set_slide_check(double min_step) { slide_check_min_step_ = min_step; }
  /// set_energy_check: the share of the allowed loss an increment must lose to be rejected
  /// (smaller losses pass, so that a path at the limit does not creep).
  static constexpr double kEnergyLossShare = 0.2;
  /// The external work done up to the committed state (the caller's account of it).
  void set_work_done(double work) { work_done_ = work; }
  /// Increments the energy check rejected so far.
  int energy_rejections() const { return energy_rejections_; }
  /// Whether the lateral box lengths are unknowns.
  bool lateral_free() const;
  /// Lateral Newton steps of the whole run so far.
  int lateral_updates() const { return total_lateral_updates_; }

  /// The contact set (null without contact) and the kernel outputs at the committed state.
  const contact::ContactSet* contact() const { return contact_ ? &*contact_ : nullptr; }
  contact::ContactSet* contact() { return contact_ ? &*contact_ : nullptr; }
  const std::vector<contact::ContactOutput>& contact_outputs() const { return contact_outputs_; }

  /// The couplings of the free unknowns through the beam elements (with the diagonal): the
  /// strong part of the tangent, whose factorization preconditions the iterative solver
  /// (solver::make_iterative_solver). Each chain of tied fibres is a band in it; contacts
  /// between fibres are outside it.
  solver::SparseMatrix beam_pattern() const;

  /// Coarse modes of the free unknowns for the iterative solver's second level: per fibre, its
  /// centroids translated along x, y and z (3 columns a fibre; a fibre without free centroids
  /// has none). (Modes linear along the fibre too, 6 a fibre, made GMRES fail more often on
  /// the paper's sample: not kept.)
  solver::SparseMatrix coarse_basis() const;

  /// The free unknowns of the reference state (the start of a run).
  VecX initial_unknowns() const;
  /// The full state for free unknowns `u` at load factor `t`.
  VecX full_state(const VecX& u, double t) const;
  /// The box at load factor `t` (none without a box): with free lateral sides, the lateral
  /// lengths of the increment in progress (or of the committed state at its load factor).
  std::optional<geometry::PeriodicBox> box(double t) const;

  /// Committed state: full unknowns, internal and external forces on all unknowns (internal:
  /// elements, contacts and stabilization), energies.
  const VecX& state() const { return state_; }
  const VecX& internal_force() const { return internal_force_; }
  const VecX& external_force() const { return external_force_; }
  /// Stored energy of the beams and of the contacts (penalty and elastic tangential springs).
  double elastic_energy() const { return energy_; }
  double beam_energy() const { return beam_energy_; }
  double load_factor() const { return load_factor_; }
  /// Generalized force conjugate to each box length at the committed state: d(energy)/dL_k
  /// through the ties and the contacts with periodic images (with the stabilization forces
  /// on tied nodes). The compressive load along the loading axis is minus its component.
  const Vec3& box_force() const { return box_force_; }
  /// Virial of the committed state, diagonal: sum over elements and contacts of x_k f_k over
  /// their nodes (images where they act on one), plus the stabilization forces' x_k f_k. In
  /// equilibrium it equals L_k box_force_k (a check of the load, docs/theory.md).
  const Vec3& virial() const { return virial_; }
  /// Work of the stabilization forces, accumulated over the committed increments.
  double stabilization_work() const { return stabilization_work_; }
  /// The contact energy that changes of the contact elements added at a fixed configuration,
  /// accumulated over the committed increments: the elements built again at an increment's
  /// start (their energy at the committed state against the last elements'), penalties
  /// raised or lowered, elements built again within an increment. No force does this work,
  /// and the solves after a change release about as much again off equilibrium, counted
  /// nowhere: the work balance (external work against elastic energy, friction dissipation
  /// and stabilization work) holds to the difference of the two (docs/theory.md, "Work
  /// balance, measured").
  double contact_rebuild_energy() const { return contact_rebuild_energy_; }

  const FibreModel& model() const { return model_; }
  const BoundaryConditions& boundary() const { return boundary_; }
  /// Where the time went so far (not part of the committed state: a measurement).
  const ProblemTimings& timings() const { return timings_; }

  /// The committed state (for a checkpoint).
  FibreProblemState committed_state() const;
  /// Back to a committed state (from a checkpoint of the same model and conditions), with its
  /// load factor taken as `load_factor` (the committed one unless the load factor's scale
  /// changed, e.g. a raised compression strain). The kernel outputs of the contacts are not
  /// in a checkpoint: contact_outputs() is zero until the next commit. Throws
  /// std::invalid_argument when the sizes do not fit this problem (its unknowns, contact on or
  /// off, elements that do not exist).
  void restore(const FibreProblemState& state, double load_factor);

private:
  /// What one pass over the elements computes besides forces.
  struct Pass {
    bool tangent = false;
    const VecX* dx = nullptr; ///< change of the full state with the load, u held
    double t_next = 0.0;      ///< ... to this load factor
    VecX* coupled = nullptr;  ///< K dx on the free unknowns (with the box's motion)
    std::vector<contact::ContactOutput>* contact_out = nullptr;
    bool virial = false;
    // outputs
    double beam_energy = 0.0;
    double contact_energy = 0.0;
    double stabilization_work = 0.0; ///< f_stab . (x - x_start)
    bool symmetric = true;
    Vec3 box_force = Vec3::Zero();
    Vec3 virial_sum = Vec3::Zero();
    double largest_slide = 0.0; ///< ContactSet::slide, the largest over the elements
  };
  void assemble(const VecX& x, double t, VecX& f_int, Pass& pass);
  /// Contact element k's input at the full state x (box lengths l_now, l_start at the
  /// increment's start), and its 36 global unknowns.
  contact::ContactInput contact_input(std::size_t k, const VecX& x, const Vec3& l_now,
                                      const Vec3& l_start, std::array<int, 36>& dofs) const;
  /// Energy of the current contact elements at the full state x, load factor t.
  double contact_energy(const VecX& x, double t) const;
  /// The same by pair of fibres and image (the elements' fibres i and j, image j), for the
  /// log of what a rebuild of the elements changes (`-v`).
  using PairEnergies = std::map<std::array<int, 5>, double>;
  PairEnergies pair_energies(const VecX& x, double t) const;
  /// What a rebuild at x did, from elements whose pair energies were `before`, for the log:
  /// the pair whose contact energy it changed most (empty where the log does not show it).
  std::string rebuild_change(const PairEnergies& before, const VecX& x, double t) const;
  void build_assembler();
  Vec3 lengths(double t) const;
  /// The box force at free unknowns `u`, load factor `t`.
  Vec3 box_force_at(const VecX& u, double t);
  /// Largest lateral box force over its tolerance at (u, t) (<= 1: balanced), with the box
  /// force there.
  double lateral_imbalance(const VecX& u, double t, Vec3& force);
  /// The lateral step of adapt().
  Verdict balance_lateral(const VecX& u, double t);
  /// set_energy_check: accept, or reject (rejection_ says why) the converged state x at t.
  Verdict check_energy(double t, const Pass& pass,
                       const std::vector<contact::ContactOutput>& outputs);

  const FibreModel& model_;
  const BoundaryConditions& boundary_;
  std::vector<int> element_global_dofs_;                ///< 18 per element
  std::vector<beam::ElementReference> beam_references_; ///< per element (beam::element_reference)
  std::optional<contact::ContactSet> contact_;
  std::optional<geometry::PeriodicBox> box_; ///< a fixed box (no periodicity)
  VecX increment_start_; ///< full state at the start of the increment (friction slip)
  double t_start_ = 0.0; ///< load factor at the start of the increment
  std::vector<contact::ContactOutput> contact_outputs_;
  std::unique_ptr<solver::SparseAssembler> assembler_;
  double force_floor_ = 0.0;
  double residual_floor_ = 0.0;
  double viscosity_ = 0.0;
  std::string rejection_;
  double evaluated_slide_ = 0.0;  ///< Pass::largest_slide of the last evaluate()
  bool in_solve_refused_ = false; ///< rebuild_in_solve refused once in this increment
  bool holding_ = false;          ///< hold_parameters() until the next commit
  /// rebuild_in_solve keeps the elements where those built again at the iterate would hold
  /// more energy than this share of the work done.
  static constexpr double kInSolveRebuildShare = 1e-3;
  int redetections_ = 0;              ///< in this increment
  int follows_ = 0;                   ///< rebuilds after sliding in this increment
  double last_slide_ = 0.0;           ///< the slide (radii) that made the last one
  double first_missed_overlap_ = 0.0; ///< the overlap that started them
  double last_missed_overlap_ = 0.0;  ///< the overlap at the last check

  // Free lateral sides: L_k(t) = box_start_(k) + lateral_rate_(k) (t - t_start_) in an
  // increment; the committed lengths and rate start the next one.
  Vec3 box_start_ = Vec3::Ones();
  Vec3 lateral_rate_ = Vec3::Zero();
  Vec3 committed_box_ = Vec3::Ones();
  Vec3 committed_rate_ = Vec3::Zero();
  double lateral_tolerance_ = 1e-5;
  double max_energy_loss_ = 0.0;
  double energy_check_min_step_ = 0.0;
  double slide_check_min_step_ = 0.0;
  double work_done_ = 0.0;
  int energy_rejections_ = 0;
  int lateral_updates_ = 0; ///< in this increment
  int total_lateral_updates_ = 0;
  std::unique_ptr<solver::LinearSolver> lateral_solver_;
  VecX lateral_response_; ///< linearized change of u with the last lateral step

  ProblemTimings timings_;
  VecX weight_; ///< stabilization weight of every global unknown (0 where prescribed)

  VecX state_;
  VecX internal_force_;
  VecX external_force_;
  double energy_ = 0.0;
  double beam_energy_ = 0.0;
  double load_factor_ = 0.0;
  Vec3 box_force_ = Vec3::Zero();
  Vec3 virial_ = Vec3::Zero();
  double stabilization_work_ = 0.0;
  double contact_rebuild_energy_ = 0.0;           ///< committed (contact_rebuild_energy())
  double increment_rebuild_energy_ = 0.0;         ///< ... added by the attempt in progress
  std::vector<beam::ElementOutput> beam_outputs_; ///< assemble's block of element outputs
  contact::ContactOutput contact_output_;         ///< assemble's output of a contact element
};

} // namespace entangle::model

#include "entangle/model/fibre_problem.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "entangle/beam/beam_element.hpp"
#include "entangle/core/timer.hpp"

namespace entangle::model {

namespace {
/// Elements evaluated together before their results are summed in order.
constexpr int kBlock = 1024;
} // namespace

FibreProblem::FibreProblem(const FibreModel& model, const BoundaryConditions& boundary,
                           const contact::ContactParameters& contact,
                           std::optional<geometry::PeriodicBox> box)
    : FibreProblem(model, boundary) {
  box_ = box;
  if (!contact.enabled) return;
  double r_min = std::numeric_limits<double>::infinity();
  for (const auto& f : model.fibres()) r_min = std::min(r_min, f.radius);
  // Starting penalty: E r (force per length), stiff against the bending of fibre spans.
  contact_.emplace(contact, model.material().young_modulus * r_min);
}

FibreProblem::FibreProblem(const FibreModel& model, const BoundaryConditions& boundary)
    : model_(model), boundary_(boundary) {
  const auto& elements = model.elements();
  element_global_dofs_.reserve(elements.size() * 18);
  for (const auto& e : elements)
    for (int node : {e.node_a, e.node_b})
      for (int k = 0; k < kDofsPerNode; ++k) element_global_dofs_.push_back(dof_index(node, k));
  // The beam kernel's reference part, once: the stress-free state does not change.
  const VecX& ref = model.reference();
  beam_references_.reserve(elements.size());
  for (std::size_t e = 0; e < elements.size(); ++e) {
    const int* dofs = element_global_dofs_.data() + 18 * e;
    beam::ElementVector q_ref;
    for (int k = 0; k < 18; ++k) q_ref(k) = ref(dofs[k]);
    beam_references_.push_back(beam::element_reference(
        q_ref, model.fibres()[static_cast<std::size_t>(elements[e].fibre)].radius,
        model.material()));
  }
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
  // Stabilization weights: each node's share of fibre length; times r^2 on the directors
  // (a director change moves the section border by r times it).
  weight_ = VecX::Zero(model.n_dofs());
  for (const auto& e : elements) {
    const double h =
        (ref.segment<3>(dof_index(e.node_b, 0)) - ref.segment<3>(dof_index(e.node_a, 0))).norm();
    const double r = model.fibres()[static_cast<std::size_t>(e.fibre)].radius;
    for (int node : {e.node_a, e.node_b})
      for (int k = 0; k < kDofsPerNode; ++k)
        weight_(dof_index(node, k)) += 0.5 * h * (k < 3 ? 1.0 : r * r);
  }
  for (int d = 0; d < model.n_dofs(); ++d)
    if (boundary.free_index()[static_cast<std::size_t>(d)] < 0) weight_(d) = 0.0;
  if (const auto& p = boundary.periodicity()) box_start_ = committed_box_ = p->box.initial.lengths;
  state_ = model.reference();
  increment_start_ = state_;
  internal_force_ = VecX::Zero(model.n_dofs());
  external_force_ = VecX::Zero(model.n_dofs());
}

void FibreProblem::build_assembler() {
  const ScopedTimer timer(timings_.pattern);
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

solver::SparseMatrix FibreProblem::beam_pattern() const {
  const std::vector<int>& free_index = boundary_.free_index();
  std::vector<int> dofs;
  dofs.reserve(element_global_dofs_.size());
  for (int d : element_global_dofs_) dofs.push_back(free_index[static_cast<std::size_t>(d)]);
  return solver::SparseAssembler(boundary_.n_free(), 18, dofs).matrix();
}

solver::SparseMatrix FibreProblem::coarse_basis() const {
  const std::vector<int>& free_index = boundary_.free_index();
  const std::vector<int>& free_dofs = boundary_.free_dofs();
  std::vector<Eigen::Triplet<double>> entries;
  int columns = 0;
  for (const Fibre& f : model_.fibres())
    for (int k = 0; k < 3; ++k) {
      bool any = false;
      for (int a = 0; a < f.n_nodes; ++a) {
        const int d = dof_index(f.first_node + a, k);
        const int i = free_index[static_cast<std::size_t>(d)];
        // A tied node's unknowns are its partner's: counted with the partner's fibre.
        if (i < 0 || free_dofs[static_cast<std::size_t>(i)] != d) continue;
        any = true;
        entries.emplace_back(i, columns, 1.0);
      }
      if (any) ++columns; // no empty column: the coarse matrix would be singular
    }
  solver::SparseMatrix basis(boundary_.n_free(), columns);
  basis.setFromTriplets(entries.begin(), entries.end());
  return basis;
}

Vec3 FibreProblem::lengths(double t) const {
  if (const auto& p = boundary_.periodicity()) {
    Vec3 l = p->box.lengths(t);
    if (p->box.lateral_free)
      for (int k = 0; k < 3; ++k)
        if (k != p->box.axis) l(k) = box_start_(k) + lateral_rate_(k) * (t - t_start_);
    return l;
  }
  return box_ ? box_->lengths : Vec3::Ones();
}

bool FibreProblem::lateral_free() const {
  const auto& p = boundary_.periodicity();
  return p && p->box.lateral_free;
}

std::optional<geometry::PeriodicBox> FibreProblem::box(double t) const {
  if (boundary_.periodicity()) return geometry::PeriodicBox{lengths(t)};
  return box_;
}

void FibreProblem::begin_increment(const VecX& u, double t, const VecX* predicted, double t_new) {
  // Every attempt starts from the committed lateral lengths, at the last increment's rate.
  t_start_ = t;
  box_start_ = committed_box_;
  lateral_rate_ = committed_rate_;
  lateral_updates_ = 0;
  increment_start_ = full_state(u, t);
  redetections_ = 0;
  follows_ = 0;
  last_slide_ = 0.0;
  in_solve_refused_ = false;
  increment_rebuild_energy_ = 0.0;
  if (!contact_) return;
  {
    const ScopedTimer timer(timings_.detection);
    if (holding_)
      contact_->keep_committed();
    else if (predicted && contact_->parameters().predict_elements)
      contact_->rebuild(model_, full_state(*predicted, t_new), box(t_new));
    else
      contact_->rebuild(model_, increment_start_, box(t));
  }
  if (contact_->kept_zones() > 0)
    spdlog::debug("    {} zone(s) at the penalty's ceiling kept their contact elements",
                  contact_->kept_zones());
  build_assembler();
  // The new elements' energy at the committed state against the committed elements' (after
  // the penalties the commit lowered: rebuild() starts from them).
  increment_rebuild_energy_ = contact_energy(increment_start_, t) - (energy_ - beam_energy_);
}

solver::IncrementalProblem::Verdict FibreProblem::adapt(const VecX& u, double t) {
  if (!contact_) return lateral_free() ? balance_lateral(u, t) : Verdict::accept;
  const VecX x = full_state(u, t);
  VecX f_int;
  std::vector<contact::ContactOutput> outputs;
  Pass pass;
  pass.contact_out = &outputs;
  assemble(x, t, f_int, pass);
  const double energy_before = pass.contact_energy; // of the elements that converged
  const PairEnergies pairs_before = pair_energies(x, t);
  bool again = contact_->adapt(outputs);
  if (again) spdlog::debug("    redo: penalty raised where a zone's penetration exceeds the limit");
  // Elements that the fibres have slid far past are built again from the converged state.
  // Only while each rebuild shortens the slide: where the equilibrium with the rebuilt
  // elements slides as far again (fibres rolling over one another through an instability),
  // a rebuild costs a solve and leaves the elements no closer to the fibres.
  const double slide = contact_->largest_slide(outputs);
  // Held (hold_parameters): the elements stay as they converged, whatever the fibres did.
  const double follow_slip = holding_ ? 0.0 : contact_->parameters().follow_slip;
  const double max_slide = contact_->parameters().max_slide;
  if (!holding_ && max_slide > 0.0 && slide > max_slide && t - t_start_ > slide_check_min_step_) {
    rejection_ = fmt::format("fibres slid {:.3g} radius past their contact elements (more than "
                             "contact.max_slide = {:.3g})",
                             slide, max_slide);
    return Verdict::reject;
  }
  if (follow_slip > 0.0 && slide > follow_slip) {
    if (follows_ == 0 || slide < kFollowContraction * last_slide_) {
      {
        const ScopedTimer timer(timings_.detection);
        contact_->build(model_, x, box(t));
      }
      spdlog::debug("    redo: contact elements built again, fibres slid {:.3g} radius past "
                    "one of them{}",
                    slide, rebuild_change(pairs_before, x, t));
      build_assembler();
      ++follows_;
      last_slide_ = slide;
      again = true;
    } else {
      spdlog::debug("    contact elements kept: fibres slid {:.3g} radius past one of them, "
                    "{:.3g} before the last rebuild",
                    slide, last_slide_);
      // Built again where the fibres slid to, the elements gave an equilibrium that slid as
      // far: from the next detection on, patches of points sample those zones' crossings.
      if (contact_->parameters().detection.crossing_patch > 0) {
        const int marked = contact_->patch_slid_zones(outputs, follow_slip);
        if (marked > 0) spdlog::debug("    {} zone(s) patched from the next detection on", marked);
      }
    }
  }
  if (again) {
    increment_rebuild_energy_ += contact_energy(x, t) - energy_before;
    return Verdict::redo;
  }
  double seen = 0.0;
  for (std::size_t k = 0; k < outputs.size(); ++k)
    seen = std::max(seen, -outputs[k].gap / contact_->contacts()[k].radius);
  std::optional<contact::ContactSet::MissedContact> missed;
  {
    const ScopedTimer timer(timings_.detection);
    missed = contact_->missed_contact(model_, x, box(t), seen);
  }
  if (missed && holding_) {
    // Held elements are not built again: the step fails, as any that lets fibres overlap.
    rejection_ = missed->description;
    return Verdict::reject;
  }
  if (missed) {
    // Contact elements built again where the fibres are now, and the increment solved again;
    // if a few rounds do not settle it and the overlap grew, the step is too long. An overlap
    // that the elements built at the converged state hold where it was is no missed contact
    // (the overlap is measured on the element chords, the elements' gaps at their points, a
    // radius apart on curved fibres): no shorter step would remove it.
    const double limit = contact_->parameters().max_penetration;
    if (redetections_ == 0) first_missed_overlap_ = missed->overlap;
    // A rebuild that did not reduce the overlap will not do so a second time.
    const bool helped = redetections_ == 0 || missed->overlap < last_missed_overlap_ - 0.1 * limit;
    last_missed_overlap_ = missed->overlap;
    if (helped && redetections_ < kMaxRedetections) {
      ++redetections_;
      {
        const ScopedTimer timer(timings_.detection);
        contact_->build(model_, x, box(t));
      }
      spdlog::debug("    redo: contact elements built again, {}{}", missed->description,
                    rebuild_change(pairs_before, x, t));
      build_assembler();
      increment_rebuild_energy_ += contact_energy(x, t) - energy_before;
      return Verdict::redo;
    }
    if (missed->overlap > first_missed_overlap_ + limit) {
      rejection_ = missed->description;
      return Verdict::reject;
    }
  }
  const Verdict verdict = lateral_free() ? balance_lateral(u, t) : Verdict::accept;
  return verdict == Verdict::accept ? check_energy(t, pass, outputs) : verdict;
}

solver::IncrementalProblem::Verdict
FibreProblem::check_energy(double t, const Pass& pass,
                           const std::vector<contact::ContactOutput>& outputs) {
  if (!(max_energy_loss_ > 0.0) || !boundary_.periodicity() ||
      t - t_start_ <= energy_check_min_step_)
    return Verdict::accept;
  // The increment's work on the box, as the history's external_work counts it: the box force
  // conjugate to each length, trapezoid rule (lengths held: no work).
  const Vec3 l = lengths(t);
  double work = 0.0;
  for (int k = 0; k < 3; ++k)
    work += 0.5 * (box_force_(k) + pass.box_force(k)) * (l(k) - committed_box_(k));
  double friction = 0.0;
  for (const auto& o : outputs) friction += o.dissipation;
  const double stored = pass.beam_energy + pass.contact_energy - energy_;
  const double lost = work - stored - friction - pass.stabilization_work;
  // What the path lost before, as the history's columns count it.
  const double lost_before =
      work_done_ - energy_ - (contact_ ? contact_->dissipation() : 0.0) - stabilization_work_;
  const double work_done = work_done_ + work;
  if (!(lost > kEnergyLossShare * max_energy_loss_ * work_done) ||
      !(lost_before + lost > max_energy_loss_ * work_done))
    return Verdict::accept;
  ++energy_rejections_;
  rejection_ = fmt::format("the increment lost {:.3e} of energy (work {:.3e}, stored {:.3e}, "
                           "dissipated {:.3e}), the path {:.3g} of its work",
                           lost, work, stored, friction + pass.stabilization_work,
                           (lost_before + lost) / work_done);
  return Verdict::reject;
}

Vec3 FibreProblem::box_force_at(const VecX& u, double t) {
  const VecX x = full_state(u, t);
  VecX f_int;
  Pass pass;
  assemble(x, t, f_int, pass);
  return pass.box_force;
}

double FibreProblem::lateral_imbalance(const VecX& u, double t, Vec3& force) {
  force = box_force_at(u, t);
  const int axis = boundary_.periodicity()->box.axis;
  const double allowed = lateral_tolerance_ * std::max(std::abs(force(axis)), force_floor_);
  double worst = 0.0;
  for (int k = 0; k < 3; ++k)
    if (k != axis) worst = std::max(worst, std::abs(force(k)) / allowed);
  return worst;
}

VecX FibreProblem::rebalanced_start(const VecX& u) const {
  return lateral_response_.size() == u.size() ? VecX(u + lateral_response_) : u;
}

bool FibreProblem::rebuild_in_solve(const VecX& u, double t) {
  if (!contact_ || holding_) return false;
  const double follow_slip = contact_->parameters().follow_slip;
  const double slide = evaluated_slide_;
  if (!(follow_slip > 0.0 && slide > follow_slip)) return false;
  if (in_solve_refused_ || (follows_ > 0 && !(slide < kFollowContraction * last_slide_)))
    return false;
  const VecX x = full_state(u, t);
  const double before = contact_energy(x, t);
  const PairEnergies pairs_before = pair_energies(x, t);
  contact::ContactSet kept = *contact_;
  {
    const ScopedTimer timer(timings_.detection);
    contact_->build(model_, x, box(t));
  }
  const double added = contact_energy(x, t) - before;
  const std::string change = rebuild_change(pairs_before, x, t);
  if (added > kInSolveRebuildShare * work_done_) {
    // An iterate is no converged state: where the fibres overlap there, elements built on it
    // would hold energy that the solve does not give back. Those wait for the converged state
    // (adapt), as without this.
    *contact_ = std::move(kept);
    in_solve_refused_ = true;
    spdlog::debug("    contact elements kept in the solve: built again they would add {:.3e} "
                  "(the work done {:.3e}){}",
                  added, work_done_, change);
    return false;
  }
  build_assembler();
  ++follows_;
  last_slide_ = slide;
  increment_rebuild_energy_ += added;
  spdlog::debug("    contact elements built again in the solve: fibres slid {:.3g} radius past "
                "one of them{}",
                slide, change);
  return true;
}

bool FibreProblem::hold_parameters() {
  if (!contact_) return false;
  holding_ = true;
  return true;
}

bool FibreProblem::keep_unadapted(const VecX& u, double t) {
  if (!lateral_free()) return true;
  Vec3 force;
  const double imbalance = lateral_imbalance(u, t, force);
  if (imbalance <= 1.0) return true;
  rejection_ = fmt::format("lateral box forces ({:.3e}, {:.3e}, {:.3e}) not balanced (a lateral "
                           "one {:.3g} times its tolerance) when the redos ran out",
                           force(0), force(1), force(2), imbalance);
  return false;
}

solver::IncrementalProblem::Verdict FibreProblem::balance_lateral(const VecX& u, double t) {
  Vec3 force;
  const double imbalance = lateral_imbalance(u, t, force);
  if (imbalance <= 1.0) return Verdict::accept;
  const int axis = boundary_.periodicity()->box.axis;
  const std::array<int, 2> lateral{(axis + 1) % 3, (axis + 2) % 3};
  const double dt = t - t_start_;
  auto fail = [&](const std::string& why) {
    rejection_ = fmt::format("lateral box forces ({:.3e}, {:.3e}, {:.3e}) not balanced: {}",
                             force(0), force(1), force(2), why);
    return Verdict::reject;
  };
  if (lateral_updates_ >= kMaxLateralUpdates)
    return fail(fmt::format("{} lateral steps in the increment", lateral_updates_));
  if (!(dt > 0.0)) return fail("no load step");
  // The stiffness of the lateral forces along the equilibrium path at fixed t, column by
  // column: L_k moved by delta, u re-equilibrated by one linear solve with the tangent at
  // (u, t), the change of the lateral forces over delta (the Schur complement of the tangent
  // with the box lengths as unknowns, by differences).
  const solver::Evaluation ev = evaluate(u, t, solver::EvaluationRequest{true, nullptr});
  if (!lateral_solver_) lateral_solver_ = solver::make_direct_solver();
  if (!lateral_solver_->factorize(*ev.tangent, ev.symmetric)) return fail("singular tangent");
  const VecX r0 = ev.residual;
  const Vec3 l0 = lengths(t);
  Eigen::Matrix2d stiffness;
  std::array<VecX, 2> response; // d u / d L_k
  for (int j = 0; j < 2; ++j) {
    const int k = lateral[static_cast<std::size_t>(j)];
    const double rate = lateral_rate_(k);
    lateral_rate_(k) = rate + 1e-6 * l0(k) / dt;
    const double delta = lengths(t)(k) - l0(k);
    const VecX r1 = evaluate(u, t, solver::EvaluationRequest{}).residual;
    // The lateral forces change far less than the tie forces with u held (the fibres follow
    // the box): u is re-equilibrated to well below the change of the residual, by a few
    // corrections with the same factorization.
    VecX du = lateral_solver_->solve(r0 - r1);
    const double change = (r1 - r0).norm();
    for (int pass = 0; pass < kLateralCorrections; ++pass) {
      const VecX r2 = evaluate(u + du, t, solver::EvaluationRequest{}).residual - r0;
      if (!(r2.norm() > 1e-9 * change)) break;
      du -= lateral_solver_->solve(r2);
    }
    const Vec3 f1 = box_force_at(u + du, t);
    response[static_cast<std::size_t>(j)] = du / delta;
    lateral_rate_(k) = rate;
    for (int i = 0; i < 2; ++i) {
      const int m = lateral[static_cast<std::size_t>(i)];
      stiffness(i, j) = (f1(m) - force(m)) / delta;
    }
  }
  const Eigen::Vector2d f_lateral(force(lateral[0]), force(lateral[1]));
  Eigen::Vector2d step = stiffness.fullPivLu().solve(-f_lateral);
  if (!stiffness.allFinite() || !(stiffness.determinant() > 0.0) || !step.allFinite())
    return fail(fmt::format("lateral stiffness [[{:.3e}, {:.3e}], [{:.3e}, {:.3e}]]",
                            stiffness(0, 0), stiffness(0, 1), stiffness(1, 0), stiffness(1, 1)));
  // At most 5% of a length in one step.
  double limit = 1.0;
  for (int i = 0; i < 2; ++i)
    limit = std::min(limit, 0.05 * l0(lateral[static_cast<std::size_t>(i)]) / std::abs(step(i)));
  spdlog::debug("    lateral step {}: box forces ({:.3e}, {:.3e}, {:.3e}), lengths {:.6g} {:.6g} + "
                "({:.3e}, {:.3e})",
                lateral_updates_ + 1, force(0), force(1), force(2), l0(lateral[0]), l0(lateral[1]),
                limit * step(0), limit * step(1));
  for (int i = 0; i < 2; ++i)
    lateral_rate_(lateral[static_cast<std::size_t>(i)]) += limit * step(i) / dt;
  lateral_response_ = limit * (step(0) * response[0] + step(1) * response[1]);
  ++lateral_updates_;
  ++total_lateral_updates_;
  return Verdict::rebalance;
}

VecX FibreProblem::initial_unknowns() const {
  return boundary_.free_values(model_.reference());
}

VecX FibreProblem::full_state(const VecX& u, double t) const {
  return boundary_.full_state(u, t, model_.reference(), lengths(t));
}

void FibreProblem::assemble(const VecX& x, double t, VecX& f_int, Pass& pass) {
  const auto& elements = model_.elements();
  const int n_elements = static_cast<int>(elements.size());
  const bool tangent = pass.tangent;
  const VecX* dx = pass.dx;
  const beam::Need need = (tangent || dx) ? beam::Need::tangent : beam::Need::force;
  f_int.setZero(model_.n_dofs());
  if (tangent) assembler_->zero();
  const std::vector<int>& free_index = boundary_.free_index();
  auto free_of = [&](int d) { return free_index[static_cast<std::size_t>(d)]; };
  // Kept from one assembly to the next: 2.7 kB an element, zeroed and freed at every
  // evaluation otherwise.
  std::vector<beam::ElementOutput>& block = beam_outputs_;
  block.resize(static_cast<std::size_t>(std::min(kBlock, n_elements)));
  const Stopwatch beam_clock;
  for (int start = 0; start < n_elements; start += kBlock) {
    const int count = std::min(kBlock, n_elements - start);
#pragma omp parallel for schedule(static)
    for (int i = 0; i < count; ++i) {
      const int e = start + i;
      const int* dofs = element_global_dofs_.data() + 18 * static_cast<std::size_t>(e);
      beam::ElementVector q;
      for (int k = 0; k < 18; ++k) q(k) = x(dofs[k]);
      beam::beam_element(beam_references_[static_cast<std::size_t>(e)], q, model_.material(), need,
                         block[static_cast<std::size_t>(i)]);
    }
    // Fixed-order sums: the result does not depend on the number of threads.
    for (int i = 0; i < count; ++i) {
      const int e = start + i;
      const beam::ElementOutput& out = block[static_cast<std::size_t>(i)];
      const int* dofs = element_global_dofs_.data() + 18 * static_cast<std::size_t>(e);
      pass.beam_energy += out.energy;
      for (int k = 0; k < 18; ++k) f_int(dofs[k]) += out.force(k);
      if (pass.virial)
        for (int node = 0; node < 2; ++node)
          for (int k = 0; k < 3; ++k)
            pass.virial_sum(k) += x(dofs[9 * node + k]) * out.force(9 * node + k);
      if (tangent) assembler_->add(e, out.stiffness.data());
      if (dx) {
        for (int c = 0; c < 18; ++c) {
          const double dxc = (*dx)(dofs[c]);
          if (dxc == 0.0) continue;
          for (int r = 0; r < 18; ++r) {
            const int fr = free_of(dofs[r]);
            if (fr >= 0) (*pass.coupled)(fr) += out.stiffness(r, c) * dxc;
          }
        }
      }
    }
  }
  timings_.beam_assembly += beam_clock.seconds();
  if (contact_) {
    const Stopwatch contact_clock;
    const Vec3 l_now = lengths(t);
    const Vec3 l_start = lengths(t_start_);
    const Vec3 l_change = dx ? Vec3(lengths(pass.t_next) - l_now) : Vec3::Zero();
    const auto& contacts = contact_->contacts();
    if (pass.contact_out) pass.contact_out->assign(contacts.size(), contact::ContactOutput{});
    for (std::size_t k = 0; k < contacts.size(); ++k) {
      std::array<int, 36> dofs{};
      const contact::ContactInput in = contact_input(k, x, l_now, l_start, dofs);
      const contact::ContactVector& current = in.current;
      contact::ContactOutput& out = contact_output_;
      contact::contact_element(in, tangent || dx, out);
      for (int m = 0; m < 36; ++m) f_int(dofs[static_cast<std::size_t>(m)]) += out.force(m);
      pass.contact_energy += out.energy;
      pass.largest_slide = std::max(pass.largest_slide, contact_->slide(k, out));
      // Fibre j is met as its image x_j + offset_j: d energy / d L_k = image_k sum f_j,k.
      const Vec3 image = contact_->image(static_cast<int>(k));
      for (int node = 0; node < 2; ++node) {
        const Vec3 f_i = out.force.segment<3>(9 * node);
        const Vec3 f_j = out.force.segment<3>(18 + 9 * node);
        pass.box_force += image.cwiseProduct(f_j);
        if (pass.virial)
          pass.virial_sum += current.segment<3>(9 * node).cwiseProduct(f_i) +
                             (current.segment<3>(18 + 9 * node) + in.offset_j).cwiseProduct(f_j);
      }
      if (out.pressure > 0.0 && contact_->parameters().friction > 0.0) pass.symmetric = false;
      // Without pressure an element has no stiffness (contact::contact_element): nothing to add.
      const bool stiff = out.pressure > 0.0;
      if (tangent && stiff) assembler_->add(n_elements + static_cast<int>(k), out.stiffness.data());
      if (dx && stiff) {
        contact::ContactVector dq;
        for (int m = 0; m < 36; ++m) dq(m) = (*dx)(dofs[static_cast<std::size_t>(m)]);
        const Vec3 offset_change = image.cwiseProduct(l_change);
        for (int node = 0; node < 2; ++node) dq.segment<3>(18 + 9 * node) += offset_change;
        for (int c = 0; c < 36; ++c) {
          if (dq(c) == 0.0) continue;
          for (int r = 0; r < 36; ++r) {
            const int fr = free_of(dofs[static_cast<std::size_t>(r)]);
            if (fr >= 0) (*pass.coupled)(fr) += out.stiffness(r, c) * dq(c);
          }
        }
      }
      if (pass.contact_out) {
        contact::ContactOutput& kept = (*pass.contact_out)[k];
        kept = out;
        // The scratch output's stiffness is another element's where this one has none.
        if (!(stiff && (tangent || dx))) kept.stiffness.setZero();
      }
    }
    timings_.contact_assembly += contact_clock.seconds();
  }
  const double dt = (dx ? pass.t_next : t) - t_start_;
  if (viscosity_ > 0.0 && dt > 0.0) {
    // The start state carried by the box's affine motion; directors stay.
    const Vec3 scale = lengths(t).cwiseQuotient(lengths(t_start_));
    const Vec3 scale_next =
        dx ? Vec3(lengths(pass.t_next).cwiseQuotient(lengths(t_start_))) : scale;
    VecX diagonal;
    if (tangent) diagonal = VecX::Zero(size());
    const double c = viscosity_ / dt;
    for (int d = 0; d < model_.n_dofs(); ++d) {
      const double w = weight_(d);
      if (w == 0.0) continue;
      const int k = d % kDofsPerNode;
      const double anchor = increment_start_(d) * (k < 3 ? scale(k) : 1.0);
      const double f = c * w * (x(d) - anchor);
      f_int(d) += f;
      pass.stabilization_work += f * (x(d) - increment_start_(d));
      if (pass.virial && k < 3) pass.virial_sum(k) += x(d) * f;
      const int fd = free_of(d);
      if (tangent) diagonal(fd) += c * w;
      if (dx) {
        const double anchor_change = increment_start_(d) * (k < 3 ? scale_next(k) - scale(k) : 0.0);
        (*pass.coupled)(fd) += c * w * ((*dx)(d)-anchor_change);
      }
    }
    if (tangent) assembler_->add_diagonal(diagonal);
  }
  if (const auto& p = boundary_.periodicity())
    for (const auto& tie : p->ties)
      pass.box_force(tie.axis) += f_int(dof_index(tie.node, tie.axis));
}

contact::ContactInput FibreProblem::contact_input(std::size_t k, const VecX& x, const Vec3& l_now,
                                                  const Vec3& l_start,
                                                  std::array<int, 36>& dofs) const {
  const contact::ActiveContact& c = contact_->contacts()[k];
  for (int side = 0; side < 2; ++side) {
    const int e = side == 0 ? c.geometry.element_i : c.geometry.element_j;
    for (int m = 0; m < 18; ++m)
      dofs[static_cast<std::size_t>(18 * side + m)] =
          element_global_dofs_[18 * static_cast<std::size_t>(e) + static_cast<std::size_t>(m)];
  }
  contact::ContactVector current, start;
  for (int m = 0; m < 36; ++m) {
    current(m) = x(dofs[static_cast<std::size_t>(m)]);
    start(m) = increment_start_(dofs[static_cast<std::size_t>(m)]);
  }
  return contact_->input(static_cast<int>(k), current, start, l_now, l_start);
}

double FibreProblem::contact_energy(const VecX& x, double t) const {
  const Vec3 l_now = lengths(t);
  const Vec3 l_start = lengths(t_start_);
  double energy = 0.0;
  std::array<int, 36> dofs{};
  for (std::size_t k = 0; k < contact_->contacts().size(); ++k)
    energy += contact::contact_element(contact_input(k, x, l_now, l_start, dofs), false).energy;
  return energy;
}

FibreProblem::PairEnergies FibreProblem::pair_energies(const VecX& x, double t) const {
  PairEnergies energies;
  if (!spdlog::should_log(spdlog::level::debug)) return energies;
  const Vec3 l_now = lengths(t);
  const Vec3 l_start = lengths(t_start_);
  std::array<int, 36> dofs{};
  for (std::size_t k = 0; k < contact_->contacts().size(); ++k) {
    const auto& g = contact_->contacts()[k].geometry;
    const auto& elements = model_.elements();
    energies[{elements[static_cast<std::size_t>(g.element_i)].fibre,
              elements[static_cast<std::size_t>(g.element_j)].fibre, g.image(0), g.image(1),
              g.image(2)}] +=
        contact::contact_element(contact_input(k, x, l_now, l_start, dofs), false).energy;
  }
  return energies;
}

std::string FibreProblem::rebuild_change(const PairEnergies& before, const VecX& x,
                                         double t) const {
  if (!spdlog::should_log(spdlog::level::debug)) return {};
  PairEnergies change = pair_energies(x, t);
  for (const auto& [key, energy] : before) change[key] -= energy;
  const auto largest = std::max_element(change.begin(), change.end(), [](auto& a, auto& b) {
    return std::abs(a.second) < std::abs(b.second);
  });
  if (largest == change.end()) return {};
  const auto& k = largest->first;
  const auto old = before.find(k);
  return fmt::format("; the contact energy changed most between fibres {} and {} (image {} {} "
                     "{}): {:+.3e}, from {:.3e}",
                     k[0], k[1], k[2], k[3], k[4], largest->second,
                     old == before.end() ? 0.0 : old->second);
}

solver::Evaluation FibreProblem::evaluate(const VecX& u, double t,
                                          const solver::EvaluationRequest& request) {
  const VecX x = full_state(u, t);
  VecX f_int;
  VecX dx;
  solver::Evaluation ev;
  const VecX f_ext = boundary_.external_force(t, model_.n_dofs());
  Pass pass;
  pass.tangent = request.tangent;
  if (request.load_target) {
    pass.t_next = *request.load_target;
    dx = full_state(u, pass.t_next) - x; // non-zero only on prescribed and tied unknowns
    ev.load_change = VecX::Zero(size());
    pass.dx = &dx;
    pass.coupled = &ev.load_change;
  }
  assemble(x, t, f_int, pass);
  evaluated_slide_ = pass.largest_slide;
  ev.symmetric = pass.symmetric;
  ev.residual = VecX::Zero(size());
  const std::vector<int>& free_index = boundary_.free_index();
  for (int d = 0; d < model_.n_dofs(); ++d) {
    const int f = free_index[static_cast<std::size_t>(d)];
    if (f >= 0) ev.residual(f) += f_int(d) - f_ext(d);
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
  holding_ = false;
  state_ = full_state(u, t);
  external_force_ = boundary_.external_force(t, model_.n_dofs());
  Pass pass;
  pass.contact_out = contact_ ? &contact_outputs_ : nullptr;
  pass.virial = true;
  assemble(state_, t, internal_force_, pass);
  beam_energy_ = pass.beam_energy;
  energy_ = pass.beam_energy + pass.contact_energy;
  box_force_ = pass.box_force;
  virial_ = pass.virial_sum;
  stabilization_work_ += pass.stabilization_work;
  contact_rebuild_energy_ += increment_rebuild_energy_;
  increment_rebuild_energy_ = 0.0;
  if (contact_) contact_->commit(contact_outputs_);
  load_factor_ = t;
  committed_box_ = lengths(t);
  committed_rate_ = lateral_rate_;
}

FibreProblemState FibreProblem::committed_state() const {
  FibreProblemState s;
  s.state = state_;
  s.internal_force = internal_force_;
  s.external_force = external_force_;
  s.energy = energy_;
  s.beam_energy = beam_energy_;
  s.load_factor = load_factor_;
  s.box_force = box_force_;
  s.virial = virial_;
  s.stabilization_work = stabilization_work_;
  s.contact_rebuild_energy = contact_rebuild_energy_;
  if (boundary_.periodicity()) {
    s.box_lengths = committed_box_;
    s.lateral_rate = committed_rate_;
  }
  if (contact_) s.contact = contact_->committed_state();
  return s;
}

void FibreProblem::restore(const FibreProblemState& s, double load_factor) {
  holding_ = false;
  const auto n = static_cast<Eigen::Index>(model_.n_dofs());
  if (s.state.size() != n || s.internal_force.size() != n || s.external_force.size() != n)
    throw std::invalid_argument("fibre problem: a state of " + std::to_string(s.state.size()) +
                                " unknowns for a model of " + std::to_string(n));
  if (s.contact.has_value() != contact_.has_value())
    throw std::invalid_argument(contact_ ? "fibre problem: no contact state for a problem with "
                                           "contact"
                                         : "fibre problem: a contact state for a problem "
                                           "without contact");
  if (contact_) {
    const int n_elements = static_cast<int>(model_.elements().size());
    for (const auto& c : s.contact->contacts)
      for (int e : {c.geometry.element_i, c.geometry.element_j})
        if (e < 0 || e >= n_elements)
          throw std::invalid_argument("fibre problem: a contact on beam element " +
                                      std::to_string(e) + " of " + std::to_string(n_elements));
    contact_->restore(*s.contact);
    contact_outputs_.assign(s.contact->contacts.size(), contact::ContactOutput{});
    build_assembler();
  }
  state_ = s.state;
  internal_force_ = s.internal_force;
  external_force_ = s.external_force;
  energy_ = s.energy;
  beam_energy_ = s.beam_energy;
  load_factor_ = load_factor;
  box_force_ = s.box_force;
  virial_ = s.virial;
  stabilization_work_ = s.stabilization_work;
  contact_rebuild_energy_ = s.contact_rebuild_energy;
  increment_rebuild_energy_ = 0.0;
  if (const auto& p = boundary_.periodicity()) {
    // The lateral rate per load factor follows a change of the load factor's scale.
    const double scale =
        load_factor > 0.0 && s.load_factor > 0.0 ? s.load_factor / load_factor : 1.0;
    committed_box_ = s.box_lengths.value_or(p->box.lengths(load_factor));
    committed_rate_ = s.lateral_rate.value_or(Vec3::Zero()) * scale;
    box_start_ = committed_box_;
    lateral_rate_ = committed_rate_;
    lateral_updates_ = 0;
  }
  increment_start_ = state_;
  t_start_ = load_factor;
}

} // namespace entangle::model

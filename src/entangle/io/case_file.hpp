#pragma once
/// @file
/// The case file: YAML -> validated, typed description of a run (docs/case-format.md).
/// Every check that can be made without computing is made here, so that a bad case fails
/// before any output is written.

#include <yaml-cpp/yaml.h>

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "entangle/beam/material.hpp"
#include "entangle/contact/contact_set.hpp"
#include "entangle/io/checked_yaml.hpp"
#include "entangle/model/boundary.hpp"
#include "entangle/model/fibre_model.hpp"
#include "entangle/sample/sample.hpp"
#include "entangle/solver/incremental_solver.hpp"

namespace entangle::io {

/// One `boundary:` entry as written, with the node it resolves to.
struct BoundaryEntry {
  int fibre = 0;
  std::string end; ///< "start", "end" or "" when `node` was given
  int node_in_fibre = 0;
  std::vector<std::string> fix; ///< the fix tokens as given ("all", "x", "section", ...)
  bool has_displacement = false, has_rotation = false, has_force = false, has_ramp = false;
  model::NodeCondition condition; ///< resolved: global node, prescribed unknowns, values
};

/// `output:` block.
struct OutputSpec {
  std::string directory = "out";
  int every = 1; ///< write the ParaView files every this many increments (and the last one)
};

/// `checkpoint:` block: the checkpoints a run writes for a restart (docs/outputs.md).
struct CheckpointSpec {
  int every = 50; ///< a checkpoint every this many increments (0: only at the end and when stopped)
  int keep = 2;   ///< the last this many are kept
};

/// `sample:` block: a generated sample (seed section 5) or one read from a file.
struct SampleSpec {
  std::string file;                    ///< as written in the case; empty for a generated sample
  std::string resolved_file;           ///< the path opened (relative to the case file's folder)
  sample::SampleParameters parameters; ///< element_length and near_distance apply to files too
  sample::Sample sample;
};

/// `compression:` block: the compression test of a periodic sample (seed section 6).
struct CompressionSpec {
  int axis = 2;                     ///< 0, 1, 2 for x, y, z
  double strain = 0.9;              ///< final nominal strain, 1 - H / H0
  std::string lateral = "confined"; ///< lateral box sides held
  double stabilization = 1e-3;      ///< viscosity in units of E I / H0^4 (0: none)
  /// Energy check: an increment that loses energy (an instability crossed in one step) and
  /// takes what the path has lost beyond this fraction of the work done is cut back, down to
  /// energy_check_min_step (model::FibreProblem::set_energy_check; 0: no check). 1e-2 by
  /// default, with the line search from the start (kCompressionLineSearch): the study's nine
  /// samples balance their work within 1% at 90% (docs/performance.md, "Session 27"). 0 by
  /// default where `stabilization` is 0 (no viscous term for a shorter step to give it to).
  double max_energy_loss = 1e-2;
  /// The energy check cuts back no step of this load-factor length or shorter.
  double energy_check_min_step = 1e-5;
};

/// `loading.stall_iterations` of a compression test that does not give it: Newton's failed
/// solves there are period-two cycles of the contact network from their fourth to sixth
/// iteration on, and the rule stops them at their ninth to twelfth instead of their
/// max_iterations-th (docs/performance.md, "Session 21"). Elsewhere the default stays 0: a
/// free fibre turned through large rotations may wander for a dozen iterations before it
/// converges (docs/theory.md, section 3).
inline constexpr int kCompressionStallIterations = 4;

/// `loading.step_recovery` of a compression test that does not give it: after a cut-back the
/// step goes back to the one cut back once an increment has converged at the shorter step
/// without one. Its failed solves meet local events (a snap-through, the contact network
/// cycling) that one short increment has passed: the study to 90% in 11% fewer factorizations
/// and 27% fewer increments, the work balance as before (docs/performance.md, "Session 22").
/// Elsewhere the default stays 0 (not measured there).
inline constexpr int kCompressionStepRecovery = 1;

/// `loading.line_search` of a compression test that does not give it: the energy line search
/// on every Newton correction from the first increment. Without it the path creeps through
/// the instabilities of the contact network at steps down to a few hundredths of the longest
/// until the line search comes in where a cut-back would go below `line_search_step` (and
/// stays on, `keep_line_search`); when that happens decides the run's time. With it the
/// study to 90% in 9 minutes against 15 and half the factorizations; the energy of the
/// snap-throughs it crosses at long steps, lost to the work balance, is what the energy check
/// (CompressionSpec::max_energy_loss, on by default with it) takes back: with both the study
/// in 12 minutes, its nine samples within 1% in their work balance at 90% (docs/performance.md,
/// "Session 27"). Elsewhere the default stays false.
inline constexpr bool kCompressionLineSearch = true;

/// `loading.residual_tolerance` of a compression test that does not give it: converged at a
/// residual of 1e-6 times the force scale rather than 1e-8. Below 1e-6 the load is settled
/// to far better than it is read, and the work balance to far better than its 1% goal; the
/// solves that stop earlier count as easy or steady more often, and the step grows sooner.
/// The study to 90% in 8 min 45 s against 9 min 57 s, 11% fewer increments and 12% fewer
/// Newton iterations (about as many per increment), seven of the nine within 1% in their
/// work balance at 90% against five (docs/performance.md, "Session 29"). Elsewhere the
/// default stays 1e-8 (the beam validations compare with analytic values to better than
/// 1e-6).
inline constexpr double kCompressionResidualTolerance = 1e-6;

/// The starting penalty of a compression test whose `contact` block does not give one, in units
/// of E r_min: 0.01, the paper's study's value (1.5 for E = 1e4, r = 0.015), where the default
/// elsewhere is E r_min. The adaptive penalty stiffens the zones that press deeper than
/// `max_penetration` from there. With E r_min the contacts of a compression are far stiffer
/// than the fibres' bending between them, and Newton crawls: a compression along x of a 4%
/// sample took 1 849 increments and 400 s to 80%, its work balance 0.969, against 447
/// increments, 85 s and 1.0004 with this (and kCompressionRegularization); a frictionless 5%
/// sample was at 14.6% strain after 714 increments and 138 s, against 101 increments and 48 s
/// (docs/performance.md, "Session 31").
inline constexpr double kCompressionPenalty = 0.01;

/// The regularization of a compression test whose `contact` block does not give it, in radii:
/// 0.04, the paper's study's value (0.01 elsewhere), or 0.8 `max_penetration` where that is
/// less (the branch must be shorter than the penetration allowed). A quadratic branch this long
/// keeps the soft penalty's contact forces smooth as contacts open and close.
inline constexpr double kCompressionRegularization = 0.04;

/// `loading.rebuild_near` of a compression test that does not give it: within a solve, once
/// the residual is below 1e-2 times the force scale, contact elements the fibres have slid
/// past by more than `contact.follow_slip` are built again there and the solve goes on with
/// them, rather than after it has converged with the old ones (a second solve from the
/// converged state: half of the paper's sample's Newton iterations were those solves), unless
/// they would add more than 1e-3 of the work done there. The paper's sample to 90% in 4 871
/// Newton iterations against 6 394 (78.5 s beside another run, against 103.3 s alone), its
/// work balance 0.9937 against 0.9990; the study in 7 min 10 s against 8 min 51 s. At 1e-1,
/// without the energy rule, a sample of the study gained 11.5% of its work from elements built
/// where the iterates overlapped (docs/performance.md, "Session 31").
/// Elsewhere the default stays 0 (the capstan validations of the sliding elements).
inline constexpr double kCompressionRebuildNear = 1e-2;

/// A whole case, resolved (every default filled in).
struct CaseSpec {
  std::string file;
  beam::Material material;
  double default_radius = 0.0;
  std::vector<model::FibreGeometry> fibres; ///< from fibres.list, or the sample's fibres
  std::optional<SampleSpec> sample;
  std::vector<BoundaryEntry> boundary;
  contact::ContactParameters contact; ///< `contact:` (disabled when the block is absent)
  std::optional<CompressionSpec> compression;
  solver::SolverSettings loading;
  OutputSpec output;
  CheckpointSpec checkpoint;
};

/// Reads and checks a case document. Throws InputError (`file:line: key.path: message`).
CaseSpec parse_case(const YAML::Node& root, std::shared_ptr<const YamlSource> source);

/// Loads `file`, applies the `--set key.path=value` overrides and parses it.
CaseSpec load_case(const std::string& file, const std::vector<std::string>& overrides);

/// The resolved case as YAML (written to case.resolved.yaml); parse_case of it gives the same
/// CaseSpec.
YAML::Node to_yaml(const CaseSpec& spec);

/// The node conditions of all boundary entries, in order.
std::vector<model::NodeCondition> node_conditions(const CaseSpec& spec);

} // namespace entangle::io

#pragma once
/// @file
/// The contact elements of an increment with their laws, per-zone adaptive penalties and
/// friction history carried from one increment to the next (seed sections 3-4).

#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "entangle/contact/contact_element.hpp"
#include "entangle/contact/detection.hpp"

namespace entangle::contact {

/// Contact parameters (case keys `contact.*`, docs/case-format.md). Lengths in radii of the
/// thinner fibre of each pair.
struct ContactParameters {
  bool enabled = false;
  double friction = 0.2;         ///< Coulomb coefficient mu
  double max_penetration = 0.05; ///< the adaptive penalty keeps penetrations below this
  double penalty = 0.0;          ///< starting k_N (force per length); 0: E r_min
  double regularization = 0.01;  ///< length of the quadratic branch of the penalty
  double reversible_slip = 0.01; ///< u_T,rev of the regularized Coulomb law
  bool adapt_penalty = true;
  /// The adaptive penalty raises a zone's penalty to at most this times the starting one.
  /// Where fibres are pressed into a jammed packing (volume fractions of a quarter and more),
  /// holding every penetration under max_penetration took penalties thousands of times the
  /// starting one, and each rebuild of the elements then changed the contact energy by far
  /// more than the work done (docs/theory.md §6, "Work balance, measured"); at the ceiling a
  /// zone's penetration may exceed max_penetration (the history's max_penetration says by how
  /// much), and the zone asks for no more solves again.
  double max_penalty_raise = 100.0;
  /// Contact elements follow sliding: once an increment has converged, if the material
  /// particles of an element in contact have slid further apart than this (radii) since the
  /// elements were built, they are built again from the converged state and the increment is
  /// solved again (ContactSet::largest_slide, FibreProblem::adapt), while each rebuild
  /// shortens the slide. 0: never.
  double follow_slip = 0.1;
  /// A converged increment whose elements in contact the fibres slid past by more than this
  /// (radii, ContactSet::largest_slide) is cut back: frozen for its solve, its elements let the
  /// fibres pass where none looked, and the solve after a rebuild pushes them apart from far
  /// out of equilibrium (docs/theory.md, "Work balance, measured"). Not at steps of the
  /// problem's smallest checked step or shorter (FibreProblem::set_slide_check). 0: never.
  double max_slide = 0.0;
  /// Each increment's elements built at the state the solver predicts for its end (its secant
  /// predictor, where it has one) rather than at the committed state: contacts that slide
  /// with the load then slide little past their elements (FibreProblem::begin_increment).
  bool predict_elements = false;
  /// A zone whose penalty is at the ceiling (max_penalty_raise times the starting one) and
  /// that pressed deeper than max_penetration at the last converged state keeps its elements
  /// from one increment to the next while they slid less than this (radii, as largest_slide
  /// measures) since they were built, and the detection finds it again one to one within its
  /// extent (ContactSet::rebuild). There the adaptive penalty no longer holds the penetration,
  /// and a fresh set of points measures it otherwise by the thousandths of a radius that the
  /// discretization gives: with pressures that high every rebuild changed the contact energy
  /// and forces by more than the increment's load did (docs/theory.md §5, "Zones at the
  /// ceiling keep their elements"). 0: every zone built afresh at each increment.
  double ceiling_keep_slide = 0.05;
  DetectionSettings detection;
};

/// One contact element of the current increment.
struct ActiveContact {
  ContactElementGeometry geometry;
  double radius = 0.0; ///< the thinner of the two fibres
  FrictionState history;
  Vec3 detected_separation = Vec3::Zero(); ///< x_i - x_j of its particles when it was built
};

/// Per-zone state carried across increments.
struct ZoneState {
  Zone zone;
  double penalty = 0.0;
  double max_penetration = 0.0; ///< at the last converged state, as a fraction of the radius
  bool active = false;
  /// The largest slide (ContactSet::slide) of its elements at the last converged state, in
  /// radii; infinite where not known (a checkpoint of an earlier version).
  double slide = std::numeric_limits<double>::infinity();
};

/// What a contact set carries from one increment to the next (its committed elements, zones
/// and statistics): a checkpoint of it restores the set exactly (ContactSet::restore).
struct ContactSetState {
  std::vector<ActiveContact> contacts;
  std::vector<ZoneState> zones;
  int active_contacts = 0;
  int active_zones = 0;
  double max_penetration = 0.0;
  double dissipation = 0.0;
};

/// The set of contact elements, rebuilt at each increment.
class ContactSet {
public:
  ContactSet(ContactParameters parameters, double default_penalty);

  /// Back to the elements and zones of the last committed increment, as the commit left them
  /// (no detection; the penalties it relaxed stay relaxed).
  void keep_committed();
  /// Detection from the converged state: new zones and elements; penalties, normals and
  /// friction histories inherited from the matching zones and elements of the last increment.
  /// A zone at the penalty's ceiling, pressed beyond max_penetration, whose elements slid less
  /// than ceiling_keep_slide keeps them (the same particles, normals and histories), where the
  /// detection finds it again one to one (the only new zone that shares most with it, on the
  /// same turn of a ring) within its extent (a point spacing either way).
  void rebuild(const model::FibreModel& model, const VecX& state,
               const std::optional<geometry::PeriodicBox>& box);
  /// How many zones kept their elements at the last rebuild (at the penalty's ceiling).
  int kept_zones() const { return kept_zones_; }
  const std::vector<ActiveContact>& contacts() const { return contacts_; }
  const std::vector<ZoneState>& zones() const { return zones_; }
  const ContactParameters& parameters() const { return parameters_; }

  /// The kernel input of contact k for the element unknowns now and at the increment start,
  /// with the periodic box lengths now and at the increment start (the image offset of
  /// fibre j follows the box: image times lengths; any lengths without a box).
  ContactInput input(int k, const ContactVector& current, const ContactVector& start,
                     const Vec3& lengths, const Vec3& lengths_start) const;
  /// The periodic image of fibre j of contact k, in box lengths
  /// (ContactElementGeometry::image).
  Vec3 image(int k) const;

  /// Adaptive penalty (seed section 4): after convergence, a zone whose largest penetration
  /// exceeds max_penetration gets a stiffer penalty (k <- k * 2 * p / p_max, at most x 10);
  /// returns whether any did (the increment is then solved again).
  /// When one does, so do the zones beyond kStiffenAlong times the limit (the same factor).
  bool adapt(const std::vector<ContactOutput>& outputs);
  static constexpr double kStiffenAlong = 0.75;
  /// A check of the set against the geometry at `state`: a description of the deepest
  /// overlap of two fibres' sections (Detection::deepest_overlap) when it is deeper than
  /// `seen` (the deepest penetration the set's elements see, in radii) by more than
  /// max_penetration, and deeper than twice max_penetration; or nothing. The elements of an
  /// increment are frozen at its start; fibres that came together unseen, or slid or rolled along
  /// one another, can overlap where no element looks.
  struct MissedContact {
    double overlap = 0.0; ///< in radii of the thinner fibre
    std::string description;
  };
  std::optional<MissedContact> missed_contact(const model::FibreModel& model, const VecX& state,
                                              const std::optional<geometry::PeriodicBox>& box,
                                              double seen) const;
  /// The largest slide (radii, tangential to its normal) of the particles of an element in
  /// contact since the elements were built. Frozen for an increment, an element measures the
  /// gap along a normal and between particles that no longer face each other once the fibres
  /// have slid far: round a curved surface of radius R, a slide s tilts the normal by s / R, a
  /// tangential force of p s / R that acts as extra friction. Beyond `follow_slip` the
  /// problem builds the elements again (build) and solves the increment again
  /// (FibreProblem::adapt).
  double largest_slide(const std::vector<ContactOutput>& outputs) const;
  /// Marks as patched (Zone::patched) the zones of the elements in contact whose particles
  /// slid apart by more than `slip` radii (as largest_slide measures): their crossings are
  /// sampled by patches of points from the next detection on. Returns how many it marked.
  int patch_slid_zones(const std::vector<ContactOutput>& outputs, double slip);
  /// Detection from `state`; penalties, normals and friction histories from the current
  /// elements and zones (within an increment: the elements built again where the fibres are).
  void build(const model::FibreModel& model, const VecX& state,
             const std::optional<geometry::PeriodicBox>& box);
  /// Keeps the friction histories and zone states of a converged increment; a zone whose
  /// penetrations stay below a fifth of the limit relaxes its penalty by half, not below the
  /// starting one.
  void commit(const std::vector<ContactOutput>& outputs);

  /// Statistics of the last committed increment.
  int active_contacts() const { return active_contacts_; }
  int active_zones() const { return active_zones_; }
  double max_penetration() const { return max_penetration_; } ///< fraction of the radius
  double dissipation() const { return dissipation_; }         ///< accumulated

  /// The state of the last committed increment (for a checkpoint).
  ContactSetState committed_state() const;
  /// Back to a committed state (from a checkpoint): the current elements and zones become
  /// the committed ones. Throws std::invalid_argument when an element names a zone that is
  /// not there.
  void restore(const ContactSetState& state);
  /// How far element k's particles slid apart tangentially since it was built (radii), 0 out
  /// of contact.
  double slide(std::size_t k, const ContactOutput& output) const;

private:
  /// The zones and normals of the set, to orient a new detection like them.
  std::vector<PreviousZone> previous_zones() const;
  int kept_zones_ = 0;
  /// build, with the zones at the ceiling kept as rebuild says where `keep_at_ceiling`.
  void build(const model::FibreModel& model, const VecX& state,
             const std::optional<geometry::PeriodicBox>& box, bool keep_at_ceiling);
  ContactParameters parameters_;
  double default_penalty_;
  std::vector<ActiveContact> contacts_;
  std::vector<ZoneState> zones_;
  std::vector<ActiveContact> committed_contacts_; ///< as committed by the last increment
  std::vector<ZoneState> committed_zones_;
  int active_contacts_ = 0;
  int active_zones_ = 0;
  double max_penetration_ = 0.0;
  double dissipation_ = 0.0;
};

} // namespace entangle::contact

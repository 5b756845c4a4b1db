#include "entangle/contact/contact_set.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace entangle::contact {

namespace {

/// x_i - x_j of the particles of contact element `g` in the full state `x`.
Vec3 separation(const model::FibreModel& model, const VecX& x, const ContactElementGeometry& g) {
  Vec3 placement[2];
  for (int side = 0; side < 2; ++side) {
    const auto& e =
        model.elements()[static_cast<std::size_t>(side == 0 ? g.element_i : g.element_j)];
    Eigen::Matrix<double, 18, 1> q;
    q << x.segment<9>(model::dof_index(e.node_a, 0)), x.segment<9>(model::dof_index(e.node_b, 0));
    placement[side] = particle_map(side == 0 ? g.particle_i : g.particle_j) * q;
  }
  return placement[0] - placement[1] - g.offset_j;
}

} // namespace

ContactSet::ContactSet(ContactParameters parameters, double default_penalty)
    : parameters_(std::move(parameters)),
      default_penalty_(parameters_.penalty > 0.0 ? parameters_.penalty : default_penalty) {}

void ContactSet::rebuild(const model::FibreModel& model, const VecX& state,
                         const std::optional<geometry::PeriodicBox>& box) {
  // From the last converged increment, whatever an attempt that did not converge left (its
  // elements, normals and penalties).
  zones_ = committed_zones_;
  contacts_ = committed_contacts_;
  build(model, state, box, true);
}

void ContactSet::keep_committed() {
  zones_ = committed_zones_;
  contacts_ = committed_contacts_;
  kept_zones_ = 0;
}

std::vector<PreviousZone> ContactSet::previous_zones() const {
  std::vector<PreviousZone> previous;
  for (const auto& z : zones_) previous.push_back({z.zone, {}});
  for (const auto& c : contacts_)
    previous[static_cast<std::size_t>(c.geometry.zone)].normals.push_back(
        {c.geometry.abscissa_i, c.geometry.abscissa_j, c.geometry.normal});
  return previous;
}

void ContactSet::build(const model::FibreModel& model, const VecX& state,
                       const std::optional<geometry::PeriodicBox>& box) {
  build(model, state, box, false);
}

void ContactSet::build(const model::FibreModel& model, const VecX& state,
                       const std::optional<geometry::PeriodicBox>& box, bool keep_at_ceiling) {
  const Detection detection =
      detect_contacts(model, state, box, parameters_.detection, previous_zones());
  std::vector<ZoneState> zones;
  std::vector<int> matched(detection.zones.size(), -1);
  // On rings, the old zone's arc lengths less these are the new one's (ZoneLoops).
  std::vector<std::array<double, 2>> matched_shift(detection.zones.size(), {0.0, 0.0});
  const auto old_by_key =
      zones_by_key(model, zones_, [](const ZoneState& z) -> const Zone& { return z.zone; });
  for (std::size_t k = 0; k < detection.zones.size(); ++k) {
    const Zone& z = detection.zones[k];
    ZoneState s;
    s.zone = z;
    s.penalty = default_penalty_;
    // The zone of the last increment that shares the most with this one (two zones of a
    // pair of fibres can abut along one of them: the first that touches it may be the other).
    double shared = -1.0;
    const ZoneLoops loops = zone_loops(model, z);
    const auto same_key = old_by_key.find(zone_key(z, loops.any()));
    if (same_key != old_by_key.end())
      for (const int p : same_key->second) {
        std::array<int, 2> turns{0, 0};
        const double overlap =
            zone_overlap(zones_[static_cast<std::size_t>(p)].zone, z, loops, &turns);
        if (overlap > shared) {
          shared = overlap;
          s.penalty = zones_[static_cast<std::size_t>(p)].penalty;
          matched[k] = p;
          matched_shift[k] = {turns[0] * loops.period_i, turns[1] * loops.period_j};
        }
      }
    zones.push_back(s);
  }
  std::vector<ActiveContact> contacts;
  // The last elements by zone, in their order.
  std::vector<std::vector<int>> old_contacts(zones_.size());
  for (std::size_t o = 0; o < contacts_.size(); ++o)
    old_contacts[static_cast<std::size_t>(contacts_[o].geometry.zone)].push_back(
        static_cast<int>(o));
  // The zones at the ceiling that keep their elements (rebuild).
  std::vector<bool> kept(detection.zones.size(), false);
  const double keep_slide = parameters_.ceiling_keep_slide;
  if (keep_at_ceiling && keep_slide > 0.0) {
    const double ceiling = (1.0 - 1e-12) * parameters_.max_penalty_raise * default_penalty_;
    std::vector<int> matches(zones_.size(), 0);
    for (const int p : matched)
      if (p >= 0) ++matches[static_cast<std::size_t>(p)];
    for (std::size_t k = 0; k < detection.zones.size(); ++k) {
      const int p = matched[k];
      if (p < 0 || matches[static_cast<std::size_t>(p)] != 1 || matched_shift[k][0] != 0.0 ||
          matched_shift[k][1] != 0.0)
        continue;
      const ZoneState& old = zones_[static_cast<std::size_t>(p)];
      const auto& elements = old_contacts[static_cast<std::size_t>(p)];
      if (!(old.penalty >= ceiling) || !(old.max_penetration > parameters_.max_penetration) ||
          !(old.slide < keep_slide) || elements.empty())
        continue;
      const double reach = parameters_.detection.point_spacing *
                           contacts_[static_cast<std::size_t>(elements.front())].radius;
      const auto within = [reach](double a, double b, double old_a, double old_b) {
        return std::min(a, b) >= std::min(old_a, old_b) - reach &&
               std::max(a, b) <= std::max(old_a, old_b) + reach;
      };
      const Zone& z = detection.zones[k];
      if (within(z.a_i, z.b_i, old.zone.a_i, old.zone.b_i) &&
          within(z.a_j, z.b_j, old.zone.a_j, old.zone.b_j)) {
        kept[k] = true;
        zones[k].zone = old.zone; // the extent its elements were built on
      }
    }
  }
  const auto& fibres = model.fibres();
  const auto& elements = model.elements();
  for (const auto& g : detection.elements) {
    if (kept[static_cast<std::size_t>(g.zone)]) continue;
    ActiveContact c;
    c.geometry = g;
    const int fi = elements[static_cast<std::size_t>(g.element_i)].fibre;
    const int fj = elements[static_cast<std::size_t>(g.element_j)].fibre;
    c.radius = std::min(fibres[static_cast<std::size_t>(fi)].radius,
                        fibres[static_cast<std::size_t>(fj)].radius);
    // Friction history follows the material particle: the nearest element of the matching
    // zone of the last increment, if it was within a point spacing.
    const int old_zone = matched[static_cast<std::size_t>(g.zone)];
    const auto& shift = matched_shift[static_cast<std::size_t>(g.zone)];
    if (old_zone >= 0) {
      double best = parameters_.detection.point_spacing * c.radius;
      for (const int o : old_contacts[static_cast<std::size_t>(old_zone)]) {
        const ActiveContact& old = contacts_[static_cast<std::size_t>(o)];
        // Nearest along both fibres (a wrap has all its points at one abscissa of one fibre).
        const double d = std::abs(old.geometry.abscissa_i - (g.abscissa_i + shift[0])) +
                         std::abs(old.geometry.abscissa_j - (g.abscissa_j + shift[1]));
        if (d <= best) {
          best = d;
          c.history = old.history;
        }
      }
    }
    c.detected_separation = separation(model, state, g);
    contacts.push_back(c);
  }
  for (std::size_t k = 0; k < detection.zones.size(); ++k) {
    if (!kept[k]) continue;
    for (const int o : old_contacts[static_cast<std::size_t>(matched[k])]) {
      ActiveContact c = contacts_[static_cast<std::size_t>(o)];
      c.geometry.zone = static_cast<int>(k);
      contacts.push_back(c);
    }
  }
  kept_zones_ = static_cast<int>(std::count(kept.begin(), kept.end(), true));
  zones_ = std::move(zones);
  contacts_ = std::move(contacts);
}

Vec3 ContactSet::image(int k) const {
  return contacts_[static_cast<std::size_t>(k)].geometry.image.cast<double>();
}

ContactInput ContactSet::input(int k, const ContactVector& current, const ContactVector& start,
                               const Vec3& lengths, const Vec3& lengths_start) const {
  const ActiveContact& c = contacts_[static_cast<std::size_t>(k)];
  const ZoneState& z = zones_[static_cast<std::size_t>(c.geometry.zone)];
  ContactInput in;
  in.current = current;
  in.start = start;
  in.particle_i = c.geometry.particle_i;
  in.particle_j = c.geometry.particle_j;
  in.normal = c.geometry.normal;
  in.follow_normal = c.geometry.follow_normal;
  const Vec3 image = c.geometry.image.cast<double>();
  in.offset_j = image.cwiseProduct(lengths);
  in.offset_j_start = image.cwiseProduct(lengths_start);
  in.normal_law = {z.penalty * c.geometry.weight, parameters_.regularization * c.radius};
  in.friction = parameters_.friction;
  in.reversible_slip = parameters_.reversible_slip * c.radius;
  in.history = c.history;
  return in;
}

bool ContactSet::adapt(const std::vector<ContactOutput>& outputs) {
  if (!parameters_.adapt_penalty) return false;
  std::vector<double> worst(zones_.size(), 0.0);
  for (std::size_t k = 0; k < contacts_.size(); ++k) {
    const double penetration = std::max(0.0, -outputs[k].gap) / contacts_[k].radius;
    double& w = worst[static_cast<std::size_t>(contacts_[k].geometry.zone)];
    w = std::max(w, penetration);
  }
  // A zone at the ceiling (max_penalty_raise) is stiffened no further.
  const double ceiling = parameters_.max_penalty_raise * default_penalty_;
  bool changed = false;
  for (std::size_t z = 0; z < zones_.size(); ++z)
    changed |= worst[z] > parameters_.max_penetration && zones_[z].penalty < ceiling;
  if (!changed) return false;
  // The increment is solved again anyway: the zones close to the limit are stiffened with
  // those beyond it (to about half the limit), rather than one increment later, each with a
  // solve of its own, as the load grows.
  for (std::size_t z = 0; z < zones_.size(); ++z)
    if (worst[z] > kStiffenAlong * parameters_.max_penetration)
      zones_[z].penalty =
          std::min(ceiling, zones_[z].penalty *
                                std::min(10.0, 2.0 * worst[z] / parameters_.max_penetration));
  return true;
}

std::optional<ContactSet::MissedContact>
ContactSet::missed_contact(const model::FibreModel& model, const VecX& state,
                           const std::optional<geometry::PeriodicBox>& box, double seen) const {
  const Detection detection = detect_contacts(model, state, box, parameters_.detection);
  // Deeper than the elements saw by more than the allowed penetration, and beyond twice it.
  const double overlap = detection.deepest_overlap;
  const double limit = parameters_.max_penetration;
  if (overlap <= std::max(seen + limit, 2.0 * limit)) return std::nullopt;
  return MissedContact{overlap, "fibres " + std::to_string(detection.overlap_fibre_i) + " and " +
                                    std::to_string(detection.overlap_fibre_j) +
                                    " overlap at the end of the increment beyond what its "
                                    "contact elements saw (by " +
                                    std::to_string(overlap) + " radius)"};
}

double ContactSet::slide(std::size_t k, const ContactOutput& output) const {
  if (!(output.pressure > 0.0)) return 0.0;
  const Vec3& n = contacts_[k].geometry.normal;
  Vec3 moved = output.separation - contacts_[k].detected_separation;
  moved -= n.dot(moved) * n;
  return moved.norm() / contacts_[k].radius;
}

double ContactSet::largest_slide(const std::vector<ContactOutput>& outputs) const {
  double largest = 0.0;
  for (std::size_t k = 0; k < contacts_.size(); ++k)
    largest = std::max(largest, slide(k, outputs[k]));
  return largest;
}

int ContactSet::patch_slid_zones(const std::vector<ContactOutput>& outputs, double slip) {
  int marked = 0;
  for (std::size_t k = 0; k < contacts_.size(); ++k) {
    Zone& zone = zones_[static_cast<std::size_t>(contacts_[k].geometry.zone)].zone;
    if (!zone.patched && slide(k, outputs[k]) > slip) {
      zone.patched = true;
      ++marked;
    }
  }
  return marked;
}

void ContactSet::commit(const std::vector<ContactOutput>& outputs) {
  active_contacts_ = 0;
  max_penetration_ = 0.0;
  std::vector<double> worst(zones_.size(), 0.0);
  std::vector<double> slid(zones_.size(), 0.0);
  std::vector<bool> active(zones_.size(), false);
  for (std::size_t k = 0; k < contacts_.size(); ++k) {
    const auto zone = static_cast<std::size_t>(contacts_[k].geometry.zone);
    slid[zone] = std::max(slid[zone], slide(k, outputs[k]));
    contacts_[k].history = outputs[k].history;
    dissipation_ += outputs[k].dissipation;
    const double penetration = std::max(0.0, -outputs[k].gap) / contacts_[k].radius;
    worst[zone] = std::max(worst[zone], penetration);
    max_penetration_ = std::max(max_penetration_, penetration);
    if (outputs[k].gap < 0.0) {
      ++active_contacts_;
      active[zone] = true;
    }
  }
  active_zones_ = static_cast<int>(std::count(active.begin(), active.end(), true));
  for (std::size_t z = 0; z < zones_.size(); ++z) {
    zones_[z].max_penetration = worst[z];
    zones_[z].slide = slid[z];
    zones_[z].active = active[z];
    if (parameters_.adapt_penalty && worst[z] < 0.2 * parameters_.max_penetration)
      zones_[z].penalty = std::max(default_penalty_, 0.5 * zones_[z].penalty);
  }
  committed_zones_ = zones_;
  committed_contacts_ = contacts_;
}

ContactSetState ContactSet::committed_state() const {
  ContactSetState s;
  s.contacts = committed_contacts_;
  s.zones = committed_zones_;
  s.active_contacts = active_contacts_;
  s.active_zones = active_zones_;
  s.max_penetration = max_penetration_;
  s.dissipation = dissipation_;
  return s;
}

void ContactSet::restore(const ContactSetState& state) {
  for (const auto& c : state.contacts)
    if (c.geometry.zone < 0 || c.geometry.zone >= static_cast<int>(state.zones.size()))
      throw std::invalid_argument("contact set: an element names zone " +
                                  std::to_string(c.geometry.zone) + " of " +
                                  std::to_string(state.zones.size()));
  committed_contacts_ = state.contacts;
  committed_zones_ = state.zones;
  contacts_ = state.contacts;
  zones_ = state.zones;
  active_contacts_ = state.active_contacts;
  active_zones_ = state.active_zones;
  max_penetration_ = state.max_penetration;
  dissipation_ = state.dissipation;
}

} // namespace entangle::contact

// The contact set's adaptive penalty (seed section 4) and its measure of how far the
// particles of an element slid, on elements and outputs set by hand (no detection); what a set
// built again inherits from its former zones and elements.
#include <gtest/gtest.h>

#include <array>
#include <vector>

#include "entangle/geometry/periodic_box.hpp"
#include "entangle/model/fibre_model.hpp"

#include "entangle/contact/contact_set.hpp"

namespace entangle::contact {
namespace {

/// A set of `penetrations.size()` zones of penalty 100 (the starting penalty 1) with one
/// element each (radius 0.5),
/// and the kernel outputs that give each element its penetration (fraction of the radius).
struct Fixture {
  ContactParameters parameters;
  ContactSetState state;
  std::vector<ContactOutput> outputs;

  explicit Fixture(const std::vector<double>& penetrations) {
    parameters.enabled = true;
    parameters.max_penetration = 0.05;
    parameters.max_penalty_raise = 1e6; // no ceiling but where a test sets one
    for (std::size_t z = 0; z < penetrations.size(); ++z) {
      ZoneState zone;
      zone.zone.fibre_i = 0;
      zone.zone.fibre_j = static_cast<int>(z) + 1;
      zone.penalty = 100.0;
      state.zones.push_back(zone);
      ActiveContact c;
      c.geometry.zone = static_cast<int>(z);
      c.geometry.normal = Vec3(0.0, 0.0, 1.0);
      c.radius = 0.5;
      state.contacts.push_back(c);
      ContactOutput out;
      out.gap = -penetrations[z] * c.radius;
      out.pressure = penetrations[z] > 0.0 ? 1.0 : 0.0;
      outputs.push_back(out);
    }
  }
  ContactSet set() const {
    ContactSet s(parameters, 1.0);
    s.restore(state);
    return s;
  }
};

// A point's weight (DetectionSettings::lateral_reach) scales its zone's penalty in the kernel's
// input, and nothing else of its law.
TEST(ContactSet, APointsWeightScalesItsZonesPenalty) {
  Fixture f({0.01, 0.01});
  f.state.contacts[1].geometry.weight = 0.25;
  const ContactSet set = f.set();
  const ContactVector q = ContactVector::Zero();
  const ContactInput full = set.input(0, q, q, Vec3::Ones(), Vec3::Ones());
  const ContactInput quarter = set.input(1, q, q, Vec3::Ones(), Vec3::Ones());
  EXPECT_EQ(full.normal_law.penalty, 100.0);
  EXPECT_EQ(quarter.normal_law.penalty, 25.0);
  EXPECT_EQ(quarter.normal_law.regularization, full.normal_law.regularization);
  EXPECT_EQ(quarter.friction, full.friction);
}

TEST(ContactSet, PenaltyRaisedInZonesBeyondTheLimitAndThoseCloseToIt) {
  // Beyond the limit (0.06), close to it (0.04 > 0.75 x 0.05), well within it (0.03).
  const Fixture f({0.06, 0.04, 0.03});
  ContactSet set = f.set();
  ASSERT_TRUE(set.adapt(f.outputs));
  EXPECT_NEAR(set.zones()[0].penalty, 100.0 * 2.0 * 0.06 / 0.05, 1e-9);
  EXPECT_NEAR(set.zones()[1].penalty, 100.0 * 2.0 * 0.04 / 0.05, 1e-9);
  EXPECT_EQ(set.zones()[2].penalty, 100.0);
}

TEST(ContactSet, PenaltyKeptWhileEveryZoneIsWithinTheLimit) {
  // Close to the limit but not beyond: no solve again, so no zone is stiffened in advance.
  const Fixture f({0.049, 0.04, 0.0});
  ContactSet set = f.set();
  EXPECT_FALSE(set.adapt(f.outputs));
  for (const auto& zone : set.zones()) EXPECT_EQ(zone.penalty, 100.0);
}

TEST(ContactSet, PenaltyRaisedTenfoldAtMost) {
  const Fixture f({0.9});
  ContactSet set = f.set();
  ASSERT_TRUE(set.adapt(f.outputs));
  EXPECT_NEAR(set.zones()[0].penalty, 1000.0, 1e-9);
}

// contact.max_penalty_raise: no zone is stiffened beyond that times the starting penalty, and a
// zone at the ceiling asks for no solve again, however deep its penetration.
TEST(ContactSet, PenaltyRaisedToTheCeilingAtMost) {
  Fixture f({0.9, 0.06});
  f.parameters.max_penalty_raise = 300.0; // the starting penalty is 1
  ContactSet set = f.set();
  ASSERT_TRUE(set.adapt(f.outputs));
  EXPECT_EQ(set.zones()[0].penalty, 300.0); // tenfold would be 1000
  EXPECT_NEAR(set.zones()[1].penalty, 100.0 * 2.0 * 0.06 / 0.05, 1e-9);
  ASSERT_TRUE(set.adapt(f.outputs)); // the second zone is still below the ceiling
  EXPECT_EQ(set.zones()[0].penalty, 300.0);
  EXPECT_EQ(set.zones()[1].penalty, 300.0);
  EXPECT_FALSE(set.adapt(f.outputs)); // both at the ceiling
  EXPECT_EQ(set.zones()[0].penalty, 300.0);
  EXPECT_EQ(set.zones()[1].penalty, 300.0);
}

TEST(ContactSet, PenaltyNeverAdaptedWhenTheCaseSaysSo) {
  Fixture f({0.2});
  f.parameters.adapt_penalty = false;
  ContactSet set = f.set();
  EXPECT_FALSE(set.adapt(f.outputs));
  EXPECT_EQ(set.zones()[0].penalty, 100.0);
}

TEST(ContactSet, LargestSlideIsTangentialInRadiiAndOnlyWhereInContact) {
  Fixture f({0.01, 0.01, 0.0});
  f.state.contacts[0].detected_separation = Vec3(0.1, 0.2, 0.3);
  // Element 0: moved (0.03, 0.04) tangentially and 0.7 along its normal: slide 0.05 / 0.5.
  f.outputs[0].separation = Vec3(0.13, 0.24, 1.0);
  // Element 1: along its normal only.
  f.outputs[1].separation = Vec3(0.0, 0.0, -2.0);
  // Element 2: slid far, but not in contact.
  f.outputs[2].separation = Vec3(5.0, 0.0, 0.0);
  const ContactSet set = f.set();
  EXPECT_NEAR(set.largest_slide(f.outputs), 0.1, 1e-12);
  f.outputs[0].pressure = 0.0;
  EXPECT_EQ(set.largest_slide(f.outputs), 0.0);
}

TEST(ContactSet, ZonesSlidPastArePatchedOnceAndKeepTheirFlagThroughACommit) {
  Fixture f({0.01, 0.01, 0.0, 0.01});
  // Zone 0: slid 0.2 r tangentially; zone 1: 0.06 r; zone 2: far, but not in contact;
  // zone 3: 0.3 r along its normal only.
  f.outputs[0].separation = Vec3(0.1, 0.0, 0.0);
  f.outputs[1].separation = Vec3(0.0, 0.03, 0.0);
  f.outputs[2].separation = Vec3(5.0, 0.0, 0.0);
  f.outputs[3].separation = Vec3(0.0, 0.0, 0.15);
  ContactSet set = f.set();
  EXPECT_EQ(set.patch_slid_zones(f.outputs, 0.1), 1);
  EXPECT_TRUE(set.zones()[0].zone.patched);
  for (int z = 1; z < 4; ++z) EXPECT_FALSE(set.zones()[static_cast<std::size_t>(z)].zone.patched);
  EXPECT_EQ(set.patch_slid_zones(f.outputs, 0.1), 0);  // already patched
  EXPECT_EQ(set.patch_slid_zones(f.outputs, 0.05), 1); // zone 1 at a smaller slip
  set.commit(f.outputs);
  EXPECT_TRUE(set.committed_state().zones[0].zone.patched);
  EXPECT_TRUE(set.committed_state().zones[1].zone.patched);
  EXPECT_FALSE(set.committed_state().zones[2].zone.patched);
}

/// Three zones in a unit box (radius 0.01, pressed by a tenth of a radius): fibre A, 1.5
/// boxes long along x, crosses fibre B and B's image one box along, and a third fibre.
model::FibreModel three_zone_model() {
  const double r = 0.01, z = 0.5 + 2 * r - 0.1 * r;
  return model::FibreModel({{{Vec3(0.1, 0.2, 0.5), Vec3(1.6, 0.8, 0.5)}, 160, r},
                            {{Vec3(0.3, 0.1, z), Vec3(0.3, 0.9, z)}, 80, r},
                            {{Vec3(0.8, 0.7, z), Vec3(0.8, 0.3, z)}, 40, r}},
                           beam::Material{});
}

// Built again, each zone takes the penalty of its former self and each element the friction
// history of the former element of that zone at its abscissae: here two zones of one pair of
// fibres, told apart only by the image (fibre A, 1.5 boxes long along x, crosses fibre B and
// B's image one box along), and a third of A with another fibre.
TEST(ContactSet, ABuiltAgainSetInheritsFromTheFormerZoneOfItsImage) {
  const geometry::PeriodicBox box{Vec3(1, 1, 1)};
  const model::FibreModel model = three_zone_model();
  ContactParameters parameters;
  parameters.enabled = true;
  ContactSet set(parameters, 1.0);
  set.build(model, model.reference(), box);
  ASSERT_EQ(set.zones().size(), 3u);
  int images = 0;
  for (const auto& zs : set.zones()) images += zs.zone.image.x() != 0 ? 1 : 0;
  EXPECT_EQ(images, 1);
  // Each zone its own penalty, each element its own history, and the zones' order reversed
  // (a rebuild matches by what the zones share, not by their places).
  ContactSetState state;
  const int n_zones = static_cast<int>(set.zones().size());
  for (int k = n_zones - 1; k >= 0; --k) {
    ZoneState zs = set.zones()[static_cast<std::size_t>(k)];
    zs.penalty = 100.0 * (k + 1);
    state.zones.push_back(zs);
  }
  for (std::size_t k = 0; k < set.contacts().size(); ++k) {
    ActiveContact c = set.contacts()[k];
    c.geometry.zone = n_zones - 1 - c.geometry.zone;
    c.history.elastic_slip = Vec3(1e-6 * static_cast<double>(k + 1), 0, 0);
    state.contacts.push_back(c);
  }
  const std::vector<ActiveContact> first = set.contacts();
  set.restore(state);
  set.build(model, model.reference(), box);
  ASSERT_EQ(set.zones().size(), 3u);
  for (std::size_t k = 0; k < set.zones().size(); ++k)
    EXPECT_EQ(set.zones()[k].penalty, 100.0 * static_cast<double>(k + 1)) << "zone " << k;
  ASSERT_EQ(set.contacts().size(), first.size());
  for (std::size_t k = 0; k < first.size(); ++k) {
    EXPECT_EQ(set.contacts()[k].geometry.image, first[k].geometry.image);
    EXPECT_EQ(set.contacts()[k].history.elastic_slip.x(), 1e-6 * static_cast<double>(k + 1))
        << "element " << k;
  }
}

// At an increment's start (rebuild) a zone at the penalty's ceiling, pressed beyond the limit,
// whose elements slid little keeps them; one that slid further, below the ceiling or within
// the limit has its elements built afresh.
TEST(ContactSet, AZoneAtTheCeilingThatSlidLittleKeepsItsElements) {
  const geometry::PeriodicBox box{Vec3(1, 1, 1)};
  const model::FibreModel model = three_zone_model();
  ContactParameters parameters;
  parameters.enabled = true;
  ASSERT_EQ(parameters.ceiling_keep_slide, 0.05);
  ContactSet set(parameters, 1.0);
  set.build(model, model.reference(), box);
  ASSERT_EQ(set.zones().size(), 3u);
  const std::vector<ActiveContact> fresh = set.contacts();
  const double ceiling = parameters.max_penalty_raise; // times the starting penalty, 1
  // Zone 0 at the ceiling, slid 0.04 radius; zone 1 at the ceiling, slid 0.06; zone 2 just
  // below the ceiling, slid 0.01; all pressed by 0.08 radius (the limit 0.05). Every element
  // moved along its zone (marked: not where a detection would put it), a history of its own.
  const std::array<double, 3> penalties{ceiling, ceiling, 0.99 * ceiling};
  const std::array<double, 3> slides{0.04, 0.06, 0.01};
  ContactSetState state;
  for (std::size_t k = 0; k < 3; ++k) {
    ZoneState zs = set.zones()[k];
    zs.penalty = penalties[k];
    zs.slide = slides[k];
    zs.max_penetration = 0.08;
    state.zones.push_back(zs);
  }
  for (std::size_t k = 0; k < fresh.size(); ++k) {
    ActiveContact c = fresh[k];
    c.geometry.particle_i.s = 0.5 * c.geometry.particle_i.s + 0.25;
    c.history.elastic_slip = Vec3(1e-6 * static_cast<double>(k + 1), 0, 0);
    state.contacts.push_back(c);
  }
  set.restore(state);
  set.rebuild(model, model.reference(), box);
  ASSERT_EQ(set.zones().size(), 3u);
  ASSERT_EQ(set.contacts().size(), fresh.size());
  // A kept element is one of the state's, as it was; a built one is the detection's.
  const auto count = [&](const ContactSet& s, std::array<int, 3>& kept, std::array<int, 3>& built) {
    for (const auto& c : s.contacts()) {
      bool found = false;
      for (const auto& old : state.contacts)
        if (old.geometry.zone == c.geometry.zone &&
            old.geometry.particle_i.s == c.geometry.particle_i.s &&
            old.geometry.element_i == c.geometry.element_i) {
          found = true;
          EXPECT_EQ(old.history.elastic_slip, c.history.elastic_slip);
          EXPECT_EQ(old.detected_separation, c.detected_separation);
          EXPECT_EQ(old.geometry.normal, c.geometry.normal);
        }
      ++(found ? kept : built)[static_cast<std::size_t>(c.geometry.zone)];
    }
  };
  std::array<int, 3> kept{0, 0, 0}, built{0, 0, 0};
  count(set, kept, built);
  EXPECT_GT(kept[0], 0);
  EXPECT_EQ(built[0], 0);
  EXPECT_EQ(kept[1], 0);
  EXPECT_GT(built[1], 0);
  EXPECT_EQ(kept[2], 0);
  EXPECT_GT(built[2], 0);
  // Zone 0 within the limit: built afresh.
  ContactSetState within = state;
  within.zones[0].max_penetration = 0.04;
  set.restore(within);
  set.rebuild(model, model.reference(), box);
  std::array<int, 3> kept_within{0, 0, 0}, built_within{0, 0, 0};
  count(set, kept_within, built_within);
  EXPECT_EQ(kept_within, (std::array<int, 3>{0, 0, 0}));
  // Within an increment (build: the elements built again after a slide) no zone keeps them.
  set.restore(state);
  set.build(model, model.reference(), box);
  for (const auto& c : set.contacts())
    for (const auto& old : state.contacts)
      EXPECT_FALSE(old.geometry.zone == c.geometry.zone &&
                   old.geometry.particle_i.s == c.geometry.particle_i.s &&
                   old.geometry.element_i == c.geometry.element_i);
  // Off (0): built afresh at the ceiling too.
  parameters.ceiling_keep_slide = 0.0;
  ContactSet off(parameters, 1.0);
  off.restore(state);
  off.rebuild(model, model.reference(), box);
  ASSERT_EQ(off.contacts().size(), fresh.size());
  for (std::size_t k = 0; k < fresh.size(); ++k)
    EXPECT_EQ(off.contacts()[k].geometry.particle_i.s, fresh[k].geometry.particle_i.s);
}

// The slide of each zone is its elements' largest at the commit (ContactSet::slide).
TEST(ContactSet, ACommitKeepsEachZonesLargestSlide) {
  Fixture f({0.01, 0.01, 0.0});
  f.outputs[0].separation = Vec3(0.02, 0.0, 0.0); // 0.04 radius along x, across the normal
  f.outputs[1].separation = Vec3(0.0, 0.0, 0.02); // along the normal: no slide
  f.outputs[2].separation = Vec3(0.05, 0.0, 0.0); // out of contact: no slide
  ContactSet set = f.set();
  set.commit(f.outputs);
  EXPECT_NEAR(set.zones()[0].slide, 0.04, 1e-15);
  EXPECT_EQ(set.zones()[1].slide, 0.0);
  EXPECT_EQ(set.zones()[2].slide, 0.0);
  EXPECT_EQ(set.committed_state().zones[0].slide, set.zones()[0].slide);
}

} // namespace
} // namespace entangle::contact

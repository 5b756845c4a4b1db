/// @file
/// The run's checkpoint contents (simulation/restart.hpp): everything round-trips bit for bit
/// through an HDF5 file; a damaged or foreign checkpoint is an input error naming the entry;
/// a restart may change the loading, output and checkpoint keys, the compression strain and
/// contact.max_slide, nothing else.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <limits>

#include "entangle/core/error.hpp"
#include "entangle/simulation/restart.hpp"

namespace entangle::simulation {
namespace {

namespace fs = std::filesystem;

VecX vec(std::initializer_list<double> values) {
  VecX v(static_cast<Eigen::Index>(values.size()));
  Eigen::Index k = 0;
  for (double x : values) v(k++) = x;
  return v;
}

RunCheckpoint example() {
  RunCheckpoint r;
  r.case_yaml = "material: {young_modulus: 1e4}\n";
  r.version = "0.1.0";
  r.git_commit = "abc";
  r.history_csv = "increment,load_factor\n1,0.5\n";
  r.wall_time = 12.5;
  r.restarts = 2;
  r.solver.origin = 0.0;
  r.solver.load_factor = 0.1 + 0.2; // not a short decimal
  r.solver.step = 1.0 / 3.0;
  r.solver.increment = 17;
  r.solver.easy_in_a_row = 1;
  r.solver.steady_in_a_row = 7;
  r.solver.steady_iterations_sum = 41;
  r.solver.line_search_kept = true;
  r.solver.recovery_step = 1.0 / 7.0;
  r.solver.recovery_wait = 3;
  r.solver.recovering = true;
  r.solver.previous_last_resort = true;
  r.solver.held_in_a_row = 5;
  r.solver.total_cutbacks = 4;
  r.solver.unknowns = vec({1.0, -0.0, std::numeric_limits<double>::denorm_min()});
  r.solver.previous_unknowns = vec({0.5, 1e-300, -2.0});
  r.solver.previous_load_factor = 0.25;
  r.problem.state = vec({1, 2, 3, 4});
  r.problem.internal_force = vec({-1, 0, 1e-17, 7});
  r.problem.external_force = vec({0, 0, 0, 1});
  r.problem.energy = 3.25;
  r.problem.beam_energy = 3.0;
  r.problem.load_factor = r.solver.load_factor;
  r.problem.box_force = Vec3(0.1, -0.2, 0.3);
  r.problem.virial = Vec3(1.5, 2.5, 3.5);
  r.problem.stabilization_work = 1e-9;
  contact::ContactSetState set;
  for (int z = 0; z < 3; ++z) {
    contact::ZoneState zone;
    zone.zone.fibre_i = z;
    zone.zone.fibre_j = z + 3;
    zone.zone.image = Eigen::Vector3i(z, -1, 1);
    zone.zone.a_i = 0.1 * z;
    zone.zone.b_i = 0.2 + z;
    zone.zone.a_j = 0.3;
    zone.zone.b_j = 0.4;
    zone.zone.min_distance = 0.03;
    zone.penalty = 123.0 + z;
    zone.max_penetration = 0.01 * z;
    // A slide, none, and one not known (a checkpoint of an earlier version's zone).
    zone.slide = z == 0 ? 0.037 : z == 1 ? 0.0 : std::numeric_limits<double>::infinity();
    zone.active = z >= 1;
    zone.zone.patched = z != 1; // one flag, the other, both
    set.zones.push_back(zone);
  }
  for (int k = 0; k < 3; ++k) {
    contact::ActiveContact c;
    c.geometry.zone = k % 2;
    c.geometry.element_i = k;
    c.geometry.element_j = 10 + k;
    c.geometry.particle_i = {0.25 * k, 0.01, -0.02};
    c.geometry.particle_j = {0.5, -0.03, 0.04 * k};
    c.geometry.normal = Vec3(0, 0.6, 0.8);
    c.geometry.offset_j = Vec3(0, 0, 1.0 * k);
    c.geometry.image = Eigen::Vector3i(0, -k, k); // not the zone's: pieces of lines
    c.geometry.abscissa_i = 0.7 + k;
    c.geometry.abscissa_j = 0.9;
    c.geometry.weight = 1.0 - 0.25 * k;
    c.geometry.follow_normal = k != 0; // with sliding (k = 2) and without (k = 1)
    c.radius = 0.015;
    c.history.elastic_slip = Vec3(1e-5 * k, -2e-5, 0);
    c.history.sliding = k == 2;
    c.detected_separation = Vec3(0.03, 0.001 * k, -0.0);
    set.contacts.push_back(c);
  }
  set.active_contacts = 2;
  set.active_zones = 1;
  set.max_penetration = 0.04;
  set.dissipation = 5e-8;
  r.problem.contact = set;
  r.compression = std::vector<double>{0.45, 1e-6, 2e-8, 0.5, 0.49, 1e-9, -2e-9};
  r.problem.box_lengths = Vec3(0.5, 0.51, 0.45);
  r.problem.lateral_rate = Vec3(1e-3, -2e-3, 0.0);
  r.fibres_pvd = {{0.0, "vtk/fibres_000000.vtp"}, {0.3, "vtk/fibres_000017.vtp"}};
  r.contacts_pvd = {{0.3, "vtk/contacts_000017.vtp"}};
  r.box_pvd = {};
  return r;
}

bool same_bits(double a, double b) {
  return std::memcmp(&a, &b, sizeof a) == 0;
}

bool same_bits(const VecX& a, const VecX& b) {
  if (a.size() != b.size()) return false;
  for (Eigen::Index k = 0; k < a.size(); ++k)
    if (!same_bits(a(k), b(k))) return false;
  return true;
}

TEST(RunCheckpoint, RoundTripsBitForBitThroughAFile) {
  const RunCheckpoint a = example();
  const fs::path file =
      fs::temp_directory_path() / ("entangle_test_restart_" + std::to_string(::getpid()) + ".h5");
  io::write_checkpoint(file.string(), to_checkpoint(a));
  const RunCheckpoint b = from_checkpoint(io::read_checkpoint(file.string()));
  fs::remove(file);
  EXPECT_EQ(b.case_yaml, a.case_yaml);
  EXPECT_EQ(b.version, a.version);
  EXPECT_EQ(b.git_commit, a.git_commit);
  EXPECT_EQ(b.history_csv, a.history_csv);
  EXPECT_EQ(b.wall_time, a.wall_time);
  EXPECT_EQ(b.restarts, a.restarts);
  EXPECT_TRUE(same_bits(b.solver.origin, a.solver.origin));
  EXPECT_TRUE(same_bits(b.solver.load_factor, a.solver.load_factor));
  EXPECT_TRUE(same_bits(b.solver.step, a.solver.step));
  EXPECT_EQ(b.solver.increment, a.solver.increment);
  EXPECT_EQ(b.solver.easy_in_a_row, a.solver.easy_in_a_row);
  EXPECT_EQ(b.solver.steady_in_a_row, a.solver.steady_in_a_row);
  EXPECT_EQ(b.solver.steady_iterations_sum, a.solver.steady_iterations_sum);
  EXPECT_EQ(b.solver.line_search_kept, a.solver.line_search_kept);
  EXPECT_TRUE(same_bits(b.solver.recovery_step, a.solver.recovery_step));
  EXPECT_EQ(b.solver.recovery_wait, a.solver.recovery_wait);
  EXPECT_EQ(b.solver.recovering, a.solver.recovering);
  EXPECT_EQ(b.solver.previous_last_resort, a.solver.previous_last_resort);
  EXPECT_EQ(b.solver.held_in_a_row, a.solver.held_in_a_row);
  EXPECT_EQ(b.solver.total_cutbacks, a.solver.total_cutbacks);
  EXPECT_TRUE(same_bits(b.solver.unknowns, a.solver.unknowns));
  EXPECT_TRUE(same_bits(b.solver.previous_unknowns, a.solver.previous_unknowns));
  EXPECT_TRUE(same_bits(b.solver.previous_load_factor, a.solver.previous_load_factor));
  EXPECT_TRUE(same_bits(b.problem.state, a.problem.state));
  EXPECT_TRUE(same_bits(b.problem.internal_force, a.problem.internal_force));
  EXPECT_TRUE(same_bits(b.problem.external_force, a.problem.external_force));
  EXPECT_EQ(b.problem.energy, a.problem.energy);
  EXPECT_EQ(b.problem.beam_energy, a.problem.beam_energy);
  EXPECT_EQ(b.problem.load_factor, a.problem.load_factor);
  EXPECT_EQ(b.problem.box_force, a.problem.box_force);
  EXPECT_EQ(b.problem.virial, a.problem.virial);
  EXPECT_EQ(b.problem.stabilization_work, a.problem.stabilization_work);
  ASSERT_TRUE(b.problem.contact.has_value());
  const auto& x = *a.problem.contact;
  const auto& y = *b.problem.contact;
  ASSERT_EQ(y.contacts.size(), x.contacts.size());
  for (std::size_t k = 0; k < x.contacts.size(); ++k) {
    const auto& p = x.contacts[k];
    const auto& q = y.contacts[k];
    EXPECT_EQ(q.geometry.zone, p.geometry.zone);
    EXPECT_EQ(q.geometry.element_i, p.geometry.element_i);
    EXPECT_EQ(q.geometry.element_j, p.geometry.element_j);
    EXPECT_EQ(q.geometry.particle_i.s, p.geometry.particle_i.s);
    EXPECT_EQ(q.geometry.particle_i.xi1, p.geometry.particle_i.xi1);
    EXPECT_EQ(q.geometry.particle_i.xi2, p.geometry.particle_i.xi2);
    EXPECT_EQ(q.geometry.particle_j.s, p.geometry.particle_j.s);
    EXPECT_EQ(q.geometry.particle_j.xi1, p.geometry.particle_j.xi1);
    EXPECT_EQ(q.geometry.particle_j.xi2, p.geometry.particle_j.xi2);
    EXPECT_EQ(q.geometry.normal, p.geometry.normal);
    EXPECT_EQ(q.geometry.offset_j, p.geometry.offset_j);
    EXPECT_EQ(q.geometry.image, p.geometry.image);
    EXPECT_EQ(q.geometry.abscissa_i, p.geometry.abscissa_i);
    EXPECT_EQ(q.geometry.abscissa_j, p.geometry.abscissa_j);
    EXPECT_EQ(q.geometry.weight, p.geometry.weight);
    EXPECT_EQ(q.geometry.follow_normal, p.geometry.follow_normal);
    EXPECT_EQ(q.radius, p.radius);
    EXPECT_EQ(q.history.elastic_slip, p.history.elastic_slip);
    EXPECT_EQ(q.history.sliding, p.history.sliding);
    EXPECT_TRUE(same_bits(q.detected_separation(2), p.detected_separation(2)));
    EXPECT_EQ(q.detected_separation, p.detected_separation);
  }
  ASSERT_EQ(y.zones.size(), x.zones.size());
  for (std::size_t k = 0; k < x.zones.size(); ++k) {
    const auto& p = x.zones[k];
    const auto& q = y.zones[k];
    EXPECT_EQ(q.zone.fibre_i, p.zone.fibre_i);
    EXPECT_EQ(q.zone.fibre_j, p.zone.fibre_j);
    EXPECT_EQ(q.zone.image, p.zone.image);
    EXPECT_EQ(q.zone.a_i, p.zone.a_i);
    EXPECT_EQ(q.zone.b_i, p.zone.b_i);
    EXPECT_EQ(q.zone.a_j, p.zone.a_j);
    EXPECT_EQ(q.zone.b_j, p.zone.b_j);
    EXPECT_EQ(q.zone.min_distance, p.zone.min_distance);
    EXPECT_EQ(q.penalty, p.penalty);
    EXPECT_EQ(q.max_penetration, p.max_penetration);
    EXPECT_EQ(q.slide, p.slide);
    EXPECT_EQ(q.active, p.active);
    EXPECT_EQ(q.zone.patched, p.zone.patched);
  }
  EXPECT_EQ(y.active_contacts, x.active_contacts);
  EXPECT_EQ(y.active_zones, x.active_zones);
  EXPECT_EQ(y.max_penetration, x.max_penetration);
  EXPECT_EQ(y.dissipation, x.dissipation);
  ASSERT_TRUE(b.compression.has_value());
  EXPECT_EQ(*b.compression, *a.compression);
  ASSERT_TRUE(b.problem.box_lengths.has_value());
  EXPECT_EQ(*b.problem.box_lengths, *a.problem.box_lengths);
  ASSERT_TRUE(b.problem.lateral_rate.has_value());
  EXPECT_EQ(*b.problem.lateral_rate, *a.problem.lateral_rate);
  EXPECT_EQ(b.fibres_pvd, a.fibres_pvd);
  EXPECT_EQ(b.contacts_pvd, a.contacts_pvd);
  EXPECT_EQ(b.box_pvd, a.box_pvd);
}

TEST(RunCheckpoint, WithoutContactOrCompression) {
  RunCheckpoint a = example();
  a.problem.contact.reset();
  a.compression.reset();
  const RunCheckpoint b = from_checkpoint(to_checkpoint(a));
  EXPECT_FALSE(b.problem.contact.has_value());
  EXPECT_FALSE(b.compression.has_value());
}

TEST(RunCheckpoint, MissingOrMisshapenEntriesAreInputErrors) {
  io::Checkpoint c = to_checkpoint(example());
  c.source = "run/checkpoints/checkpoint_000017.h5";
  auto message = [](const io::Checkpoint& damaged) {
    try {
      from_checkpoint(damaged);
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  io::Checkpoint missing = c;
  missing.reals.erase("state");
  EXPECT_NE(message(missing).find("checkpoint_000017.h5"), std::string::npos) << message(missing);
  EXPECT_NE(message(missing).find("state"), std::string::npos) << message(missing);
  io::Checkpoint short_force = c;
  short_force.reals["internal_force"].pop_back();
  EXPECT_NE(message(short_force).find("reals/internal_force: 3 values, expected 4"),
            std::string::npos)
      << message(short_force);
  // The points' loads: absent in the checkpoints of earlier versions (full loads), in (0, 1].
  io::Checkpoint earlier = c;
  earlier.reals.erase("contact_weights");
  const RunCheckpoint restored = from_checkpoint(earlier);
  for (const auto& a : restored.problem.contact->contacts) EXPECT_EQ(a.geometry.weight, 1.0);
  // Each element's image: absent in the checkpoints of earlier versions, whose zones were of
  // single fibres (the zone's image).
  io::Checkpoint per_fibre = c;
  per_fibre.integers.erase("contact_images");
  const RunCheckpoint per_fibre_restored = from_checkpoint(per_fibre);
  for (const auto& a : per_fibre_restored.problem.contact->contacts)
    EXPECT_EQ(
        a.geometry.image,
        restored.problem.contact->zones[static_cast<std::size_t>(a.geometry.zone)].zone.image);
  io::Checkpoint short_images = c;
  short_images.integers["contact_images"].pop_back();
  EXPECT_NE(message(short_images).find("integers/contact_images: 8 values, expected 9"),
            std::string::npos)
      << message(short_images);
  // The solver's counters: nine in the checkpoints of earlier versions (no held increments
  // counted: 0), seven never.
  io::Checkpoint nine_counters = c;
  nine_counters.integers["solver_counters"].pop_back();
  const RunCheckpoint nine_restored = from_checkpoint(nine_counters);
  EXPECT_EQ(nine_restored.solver.held_in_a_row, 0);
  EXPECT_EQ(nine_restored.solver.previous_last_resort, true);
  io::Checkpoint seven_counters = c;
  seven_counters.integers["solver_counters"].resize(7);
  EXPECT_NE(message(seven_counters).find("integers/solver_counters: 7 values, expected 10"),
            std::string::npos)
      << message(seven_counters);
  io::Checkpoint eleven_counters = c;
  eleven_counters.integers["solver_counters"].push_back(0);
  EXPECT_NE(message(eleven_counters).find("integers/solver_counters: 11 values"), std::string::npos)
      << message(eleven_counters);
  // The zones' slides: absent in the checkpoints of earlier versions (not known: infinite, so
  // that no zone keeps its elements at the first increment), one a zone, none negative.
  io::Checkpoint no_slides = c;
  no_slides.reals.erase("zone_slides");
  const RunCheckpoint no_slides_restored = from_checkpoint(no_slides);
  for (const auto& z : no_slides_restored.problem.contact->zones)
    EXPECT_EQ(z.slide, std::numeric_limits<double>::infinity());
  io::Checkpoint short_slides = c;
  short_slides.reals["zone_slides"].pop_back();
  EXPECT_NE(message(short_slides).find("reals/zone_slides: 2 values, expected 3"),
            std::string::npos)
      << message(short_slides);
  io::Checkpoint negative_slide = c;
  negative_slide.reals["zone_slides"][0] = -0.1;
  EXPECT_NE(message(negative_slide).find("reals/zone_slides: -0.1 at zone 0, expected >= 0"),
            std::string::npos)
      << message(negative_slide);
  io::Checkpoint no_load = c;
  no_load.reals["contact_weights"][1] = 0.0;
  EXPECT_NE(message(no_load).find("reals/contact_weights: 0 at contact 1, expected in (0, 1]"),
            std::string::npos)
      << message(no_load);
  // The flags of a contact: sliding (bit 0) and a followed normal (bit 1), nothing else.
  io::Checkpoint odd_flags = c;
  odd_flags.integers["contact_integers"][3] = 4;
  EXPECT_NE(
      message(odd_flags).find("integers/contact_integers: flags 4 at contact 0, expected 0 to 3"),
      std::string::npos)
      << message(odd_flags);
  io::Checkpoint odd_contacts = c;
  odd_contacts.reals["contact_reals"].push_back(1.0);
  EXPECT_NE(message(odd_contacts).find("reals/contact_reals"), std::string::npos)
      << message(odd_contacts);
  io::Checkpoint pvd = c;
  pvd.reals["pvd_fibres_times"].push_back(0.5);
  EXPECT_NE(message(pvd).find("pvd_fibres_files: fewer files than times"), std::string::npos)
      << message(pvd);
}

TEST(CaseDifference, OnlyTheModelCounts) {
  const YAML::Node a = YAML::Load(R"(material: {young_modulus: 10000, poisson_ratio: 0.3}
sample: {box: [1, 1, 1], seed: 1}
boundary: []
loading: {increments: 200, min_step: 1e-06}
output: {directory: out, every: 1}
checkpoint: {every: 50, keep: 2}
compression: {axis: z, strain: 0.5, stabilization: 0.001}
contact: {enabled: true, friction: 0.2}
)");
  EXPECT_FALSE(case_difference(a, a).has_value());
  YAML::Node b = YAML::Clone(a);
  b["loading"]["increments"] = 400;
  b["output"]["every"] = 5;
  b["output"]["directory"] = "elsewhere";
  b["checkpoint"]["every"] = 0;
  b["compression"]["strain"] = 0.9;
  b["contact"]["max_slide"] = 0.5;
  EXPECT_FALSE(case_difference(a, b).has_value());
  b = YAML::Clone(a);
  b["contact"]["friction"] = "0.3";
  EXPECT_EQ(case_difference(a, b).value_or(""),
            "contact.friction: 0.2 in the checkpoint, 0.3 here");
  b = YAML::Clone(a);
  b["material"]["young_modulus"] = "20000";
  EXPECT_EQ(case_difference(a, b).value_or(""),
            "material.young_modulus: 10000 in the checkpoint, 20000 here");
  b = YAML::Clone(a);
  b["sample"]["box"][2] = "2";
  EXPECT_EQ(case_difference(a, b).value_or(""), "sample.box.2: 1 in the checkpoint, 2 here");
  b = YAML::Clone(a);
  b["compression"]["axis"] = "x";
  EXPECT_EQ(case_difference(a, b).value_or(""), "compression.axis: z in the checkpoint, x here");
  b = YAML::Clone(a);
  b.remove("contact");
  EXPECT_EQ(case_difference(a, b).value_or("").rfind("contact: ", 0), 0u)
      << case_difference(a, b).value_or("");
  b = YAML::Clone(a);
  b["boundary"].push_back(YAML::Load("{fibre: 0, node: 3, fix: all}"));
  EXPECT_EQ(case_difference(a, b).value_or(""), "boundary: 0 entries in the checkpoint, 1 here");
}

} // namespace
} // namespace entangle::simulation

#include "entangle/simulation/restart.hpp"

#include <fmt/format.h>

#include <cstdint>
#include <set>

#include "entangle/core/error.hpp"

namespace entangle::simulation {

namespace {

constexpr std::size_t kContactIntegers = 4; // zone, element_i, element_j, sliding
constexpr std::size_t kContactReals = 21;   // particles, normal, offset, abscissas, radius, ...
constexpr std::size_t kZoneIntegers = 6;    // fibre_i, fibre_j, image (3), active
constexpr std::size_t kZoneReals = 7;       // a_i, b_i, a_j, b_j, min_distance, penalty, max pen.

std::vector<double> to_vector(const VecX& v) {
  return {v.data(), v.data() + v.size()};
}

VecX to_vecx(const std::vector<double>& v) {
  VecX out(static_cast<Eigen::Index>(v.size()));
  for (std::size_t k = 0; k < v.size(); ++k) out(static_cast<Eigen::Index>(k)) = v[k];
  return out;
}

[[noreturn]] void bad(const io::Checkpoint& c, const std::string& what) {
  throw InputError(c.source + ": " + what);
}

/// The array `name`, checked to hold `size` values (or a multiple of `multiple`).
const std::vector<double>& reals(const io::Checkpoint& c, const std::string& name, std::size_t size,
                                 std::size_t multiple = 0) {
  const std::vector<double>& v = c.real_array(name);
  if (multiple ? v.size() % multiple != 0 : v.size() != size)
    bad(c,
        fmt::format("reals/{}: {} values, expected {}", name, v.size(),
                    multiple ? fmt::format("a multiple of {}", multiple) : std::to_string(size)));
  return v;
}

const std::vector<std::int64_t>& integers(const io::Checkpoint& c, const std::string& name,
                                          std::size_t size, std::size_t multiple = 0) {
  const std::vector<std::int64_t>& v = c.integer_array(name);
  if (multiple ? v.size() % multiple != 0 : v.size() != size)
    bad(c,
        fmt::format("integers/{}: {} values, expected {}", name, v.size(),
                    multiple ? fmt::format("a multiple of {}", multiple) : std::to_string(size)));
  return v;
}

int to_int(const io::Checkpoint& c, std::int64_t v, const std::string& what) {
  if (v < -2147483647 || v > 2147483647) bad(c, what + ": out of range");
  return static_cast<int>(v);
}

void put_pvd(io::Checkpoint& c, const std::string& name, const PvdEntries& entries) {
  std::vector<double>& times = c.reals["pvd_" + name + "_times"];
  std::string& files = c.texts["pvd_" + name + "_files"];
  for (const auto& [time, file] : entries) {
    times.push_back(time);
    files += file + "\n";
  }
}

PvdEntries get_pvd(const io::Checkpoint& c, const std::string& name) {
  const std::vector<double>& times = c.real_array("pvd_" + name + "_times");
  const std::string& files = c.text("pvd_" + name + "_files");
  PvdEntries entries;
  std::size_t at = 0;
  for (double time : times) {
    const std::size_t end = files.find('\n', at);
    if (end == std::string::npos) bad(c, "texts/pvd_" + name + "_files: fewer files than times");
    entries.emplace_back(time, files.substr(at, end - at));
    at = end + 1;
  }
  if (at != files.size()) bad(c, "texts/pvd_" + name + "_files: more files than times");
  return entries;
}

/// Keys a restart may change, as paths (a key.path, or a whole top-level block).
const std::set<std::string>& changeable() {
  // contact.max_slide controls the steps, as loading does, not the model.
  static const std::set<std::string> keys{"loading", "output", "checkpoint", "compression.strain",
                                          "contact.max_slide"};
  return keys;
}

std::string describe(const YAML::Node& n) {
  if (!n.IsDefined() || n.IsNull()) return "absent";
  if (n.IsScalar()) return n.Scalar();
  YAML::Emitter e;
  e << YAML::Flow << n;
  std::string text = e.c_str();
  if (text.size() > 60) text = text.substr(0, 57) + "...";
  return text;
}

std::optional<std::string> difference(const YAML::Node& a, const YAML::Node& b,
                                      const std::string& path) {
  if (changeable().count(path)) return std::nullopt;
  const auto at = [&](const std::string& key) { return path.empty() ? key : path + "." + key; };
  const auto differs = [&] {
    return fmt::format("{}: {} in the checkpoint, {} here", path.empty() ? "(case)" : path,
                       describe(a), describe(b));
  };
  const bool a_there = a.IsDefined() && !a.IsNull();
  const bool b_there = b.IsDefined() && !b.IsNull();
  if (!a_there || !b_there) {
    if (a_there == b_there) return std::nullopt;
    return differs();
  }
  if (a.Type() != b.Type()) return differs();
  if (a.IsScalar()) {
    if (a.Scalar() != b.Scalar()) return differs();
    return std::nullopt;
  }
  if (a.IsSequence()) {
    if (a.size() != b.size())
      return fmt::format("{}: {} entries in the checkpoint, {} here", path, a.size(), b.size());
    for (std::size_t k = 0; k < a.size(); ++k)
      if (auto d = difference(a[k], b[k], at(std::to_string(k)))) return d;
    return std::nullopt;
  }
  // Maps: every key of either.
  std::vector<std::string> keys;
  for (const auto& kv : a) keys.push_back(kv.first.Scalar());
  for (const auto& kv : b)
    if (!a[kv.first.Scalar()]) keys.push_back(kv.first.Scalar());
  for (const auto& key : keys)
    if (auto d = difference(a[key], b[key], at(key))) return d;
  return std::nullopt;
}

} // namespace

io::Checkpoint to_checkpoint(const RunCheckpoint& run) {
  io::Checkpoint c;
  c.texts["case_yaml"] = run.case_yaml;
  c.texts["version"] = run.version;
  c.texts["git_commit"] = run.git_commit;
  c.texts["history_csv"] = run.history_csv;
  c.scalars["wall_time"] = run.wall_time;
  c.integers["restarts"] = {run.restarts};

  // The solver.
  const solver::SolverState& s = run.solver;
  c.scalars["solver_origin"] = s.origin;
  c.scalars["solver_load_factor"] = s.load_factor;
  c.scalars["solver_step"] = s.step;
  c.scalars["solver_previous_load_factor"] = s.previous_load_factor;
  c.integers["solver_counters"] = {s.increment,
                                   s.easy_in_a_row,
                                   s.total_cutbacks,
                                   s.steady_in_a_row,
                                   s.line_search_kept ? 1 : 0,
                                   s.steady_iterations_sum,
                                   s.recovery_wait,
                                   s.recovering ? 1 : 0,
                                   s.previous_last_resort ? 1 : 0,
                                   s.held_in_a_row};
  c.scalars["solver_recovery_step"] = s.recovery_step;
  c.reals["solver_unknowns"] = to_vector(s.unknowns);
  c.reals["solver_previous_unknowns"] = to_vector(s.previous_unknowns);

  // The fibre problem's committed state.
  const model::FibreProblemState& p = run.problem;
  c.reals["state"] = to_vector(p.state);
  c.reals["internal_force"] = to_vector(p.internal_force);
  c.reals["external_force"] = to_vector(p.external_force);
  c.scalars["elastic_energy"] = p.energy;
  c.scalars["beam_energy"] = p.beam_energy;
  c.scalars["load_factor"] = p.load_factor;
  c.reals["box_force"] = {p.box_force(0), p.box_force(1), p.box_force(2)};
  c.reals["virial"] = {p.virial(0), p.virial(1), p.virial(2)};
  c.scalars["stabilization_work"] = p.stabilization_work;
  c.scalars["contact_rebuild_energy"] = p.contact_rebuild_energy;
  if (p.box_lengths)
    c.reals["box_lengths"] = {(*p.box_lengths)(0), (*p.box_lengths)(1), (*p.box_lengths)(2)};
  if (p.lateral_rate)
    c.reals["lateral_rate"] = {(*p.lateral_rate)(0), (*p.lateral_rate)(1), (*p.lateral_rate)(2)};

  // The contact set: elements and zones, flattened, and its statistics.
  c.integers["contact_enabled"] = {p.contact ? 1 : 0};
  std::vector<std::int64_t>& ci = c.integers["contact_integers"];
  std::vector<double>& cr = c.reals["contact_reals"];
  std::vector<std::int64_t>& zi = c.integers["zone_integers"];
  std::vector<double>& zr = c.reals["zone_reals"];
  if (p.contact) {
    for (const auto& a : p.contact->contacts) {
      const auto& g = a.geometry;
      // The last integer: bit 0 sliding, bit 1 a followed normal (ContactElementGeometry::
      // follow_normal; earlier versions wrote 0 or 1).
      ci.insert(ci.end(), {g.zone, g.element_i, g.element_j,
                           (a.history.sliding ? 1 : 0) | (g.follow_normal ? 2 : 0)});
      cr.insert(cr.end(), {g.particle_i.s, g.particle_i.xi1, g.particle_i.xi2, g.particle_j.s,
                           g.particle_j.xi1, g.particle_j.xi2});
      for (const Vec3* v : {&g.normal, &g.offset_j})
        cr.insert(cr.end(), {(*v)(0), (*v)(1), (*v)(2)});
      cr.insert(cr.end(), {g.abscissa_i, g.abscissa_j, a.radius});
      for (const Vec3* v : {&a.history.elastic_slip, &a.detected_separation})
        cr.insert(cr.end(), {(*v)(0), (*v)(1), (*v)(2)});
      c.reals["contact_weights"].push_back(g.weight);
      std::vector<std::int64_t>& images = c.integers["contact_images"];
      images.insert(images.end(), {g.image(0), g.image(1), g.image(2)});
    }
    for (const auto& z : p.contact->zones) {
      zi.insert(zi.end(), {z.zone.fibre_i, z.zone.fibre_j, z.zone.image(0), z.zone.image(1),
                           z.zone.image(2), (z.active ? 1 : 0) | (z.zone.patched ? 2 : 0)});
      zr.insert(zr.end(), {z.zone.a_i, z.zone.b_i, z.zone.a_j, z.zone.b_j, z.zone.min_distance,
                           z.penalty, z.max_penetration});
      c.reals["zone_slides"].push_back(z.slide);
    }
    c.integers["contact_statistics"] = {p.contact->active_contacts, p.contact->active_zones};
    c.scalars["contact_max_penetration"] = p.contact->max_penetration;
    c.scalars["contact_dissipation"] = p.contact->dissipation;
  }

  if (!run.linear_solver.empty()) c.reals["linear_solver"] = run.linear_solver;
  // The run's own accumulators and outputs.
  if (run.compression) c.reals["compression"] = *run.compression;
  put_pvd(c, "fibres", run.fibres_pvd);
  put_pvd(c, "contacts", run.contacts_pvd);
  put_pvd(c, "box", run.box_pvd);
  return c;
}

RunCheckpoint from_checkpoint(const io::Checkpoint& c) {
  RunCheckpoint run;
  run.case_yaml = c.text("case_yaml");
  run.version = c.text("version");
  run.git_commit = c.text("git_commit");
  run.history_csv = c.text("history_csv");
  run.wall_time = c.scalar("wall_time");
  run.restarts = to_int(c, integers(c, "restarts", 1)[0], "integers/restarts");
  if (const auto it = c.reals.find("linear_solver"); it != c.reals.end())
    run.linear_solver = it->second;

  solver::SolverState& s = run.solver;
  s.origin = c.scalar("solver_origin");
  s.load_factor = c.scalar("solver_load_factor");
  s.step = c.scalar("solver_step");
  s.previous_load_factor = c.scalar("solver_previous_load_factor");
  if (c.scalars.count("solver_recovery_step")) s.recovery_step = c.scalar("solver_recovery_step");
  // Three to six, eight or nine counters in the checkpoints of earlier versions (no steady
  // increments counted, no line search kept, no steady iterations summed, no step recovery, no
  // last resort of the last increment recorded, no held increments counted).
  const auto& counters = c.integer_array("solver_counters");
  if (counters.size() < 3 || counters.size() > 10 || counters.size() == 7)
    bad(c, fmt::format("integers/solver_counters: {} values, expected 10", counters.size()));
  s.increment = to_int(c, counters[0], "integers/solver_counters");
  s.easy_in_a_row = to_int(c, counters[1], "integers/solver_counters");
  s.total_cutbacks = to_int(c, counters[2], "integers/solver_counters");
  if (counters.size() >= 4) s.steady_in_a_row = to_int(c, counters[3], "integers/solver_counters");
  if (counters.size() >= 5) {
    if (counters[4] != 0 && counters[4] != 1)
      bad(c, fmt::format("integers/solver_counters: line search kept {}, expected 0 or 1",
                         counters[4]));
    s.line_search_kept = counters[4] == 1;
  }
  if (counters.size() >= 6)
    s.steady_iterations_sum = to_int(c, counters[5], "integers/solver_counters");
  if (counters.size() >= 8) {
    s.recovery_wait = to_int(c, counters[6], "integers/solver_counters");
    if (counters[7] != 0 && counters[7] != 1)
      bad(c, fmt::format("integers/solver_counters: recovering {}, expected 0 or 1", counters[7]));
    s.recovering = counters[7] == 1;
  }
  if (counters.size() >= 9) {
    if (counters[8] != 0 && counters[8] != 1)
      bad(c, fmt::format(
                 "integers/solver_counters: last increment at the last resort {}, expected 0 or 1",
                 counters[8]));
    s.previous_last_resort = counters[8] == 1;
  }
  if (counters.size() >= 10) s.held_in_a_row = to_int(c, counters[9], "integers/solver_counters");
  s.unknowns = to_vecx(c.real_array("solver_unknowns"));
  s.previous_unknowns = to_vecx(c.real_array("solver_previous_unknowns"));
  if (s.previous_unknowns.size() != 0 && s.previous_unknowns.size() != s.unknowns.size())
    bad(c, "reals/solver_previous_unknowns: not the size of reals/solver_unknowns");

  model::FibreProblemState& p = run.problem;
  p.state = to_vecx(c.real_array("state"));
  p.internal_force = to_vecx(reals(c, "internal_force", c.real_array("state").size()));
  p.external_force = to_vecx(reals(c, "external_force", c.real_array("state").size()));
  p.energy = c.scalar("elastic_energy");
  p.beam_energy = c.scalar("beam_energy");
  p.load_factor = c.scalar("load_factor");
  const auto& box_force = reals(c, "box_force", 3);
  p.box_force = Vec3(box_force[0], box_force[1], box_force[2]);
  const auto& virial = reals(c, "virial", 3);
  p.virial = Vec3(virial[0], virial[1], virial[2]);
  p.stabilization_work = c.scalar("stabilization_work");
  // Absent in the checkpoints of earlier versions: counted from the restart on.
  if (c.scalars.count("contact_rebuild_energy"))
    p.contact_rebuild_energy = c.scalar("contact_rebuild_energy");
  // The box lengths (free lateral sides); absent in the checkpoints of earlier versions.
  if (c.reals.count("box_lengths")) {
    const auto& l = reals(c, "box_lengths", 3);
    p.box_lengths = Vec3(l[0], l[1], l[2]);
  }
  if (c.reals.count("lateral_rate")) {
    const auto& l = reals(c, "lateral_rate", 3);
    p.lateral_rate = Vec3(l[0], l[1], l[2]);
  }

  if (integers(c, "contact_enabled", 1)[0] != 0) {
    contact::ContactSetState set;
    const auto& ci = integers(c, "contact_integers", 0, kContactIntegers);
    const auto& cr = reals(c, "contact_reals", 0, kContactReals);
    if (ci.size() / kContactIntegers != cr.size() / kContactReals)
      bad(c, "integers/contact_integers and reals/contact_reals: not the same number of contacts");
    for (std::size_t k = 0; k < ci.size() / kContactIntegers; ++k) {
      const std::int64_t* i = ci.data() + k * kContactIntegers;
      const double* r = cr.data() + k * kContactReals;
      contact::ActiveContact a;
      auto& g = a.geometry;
      g.zone = to_int(c, i[0], "integers/contact_integers");
      g.element_i = to_int(c, i[1], "integers/contact_integers");
      g.element_j = to_int(c, i[2], "integers/contact_integers");
      if (i[3] < 0 || i[3] > 3)
        bad(c, fmt::format("integers/contact_integers: flags {} at contact {}, expected 0 to 3",
                           i[3], k));
      a.history.sliding = (i[3] & 1) != 0;
      g.follow_normal = (i[3] & 2) != 0;
      g.particle_i = {r[0], r[1], r[2]};
      g.particle_j = {r[3], r[4], r[5]};
      g.normal = Vec3(r[6], r[7], r[8]);
      g.offset_j = Vec3(r[9], r[10], r[11]);
      g.abscissa_i = r[12];
      g.abscissa_j = r[13];
      a.radius = r[14];
      a.history.elastic_slip = Vec3(r[15], r[16], r[17]);
      a.detected_separation = Vec3(r[18], r[19], r[20]);
      set.contacts.push_back(a);
    }
    // The points' loads (DetectionSettings::lateral_reach); absent in the checkpoints of
    // earlier versions, whose points all carried their full load.
    if (c.reals.count("contact_weights")) {
      const auto& w = reals(c, "contact_weights", set.contacts.size());
      for (std::size_t k = 0; k < set.contacts.size(); ++k) {
        if (!(w[k] > 0.0 && w[k] <= 1.0))
          bad(c,
              fmt::format("reals/contact_weights: {} at contact {}, expected in (0, 1]", w[k], k));
        set.contacts[k].geometry.weight = w[k];
      }
    }
    // Each element's image (ContactElementGeometry::image); absent in the checkpoints of
    // earlier versions, whose zones were of single fibres: their zone's image.
    const bool has_images = c.integers.count("contact_images") != 0;
    if (has_images) {
      const auto& images = integers(c, "contact_images", 3 * set.contacts.size());
      for (std::size_t k = 0; k < set.contacts.size(); ++k)
        set.contacts[k].geometry.image =
            Eigen::Vector3i(to_int(c, images[3 * k], "integers/contact_images"),
                            to_int(c, images[3 * k + 1], "integers/contact_images"),
                            to_int(c, images[3 * k + 2], "integers/contact_images"));
    }
    const auto& zi = integers(c, "zone_integers", 0, kZoneIntegers);
    const auto& zr = reals(c, "zone_reals", 0, kZoneReals);
    if (zi.size() / kZoneIntegers != zr.size() / kZoneReals)
      bad(c, "integers/zone_integers and reals/zone_reals: not the same number of zones");
    for (std::size_t k = 0; k < zi.size() / kZoneIntegers; ++k) {
      const std::int64_t* i = zi.data() + k * kZoneIntegers;
      const double* r = zr.data() + k * kZoneReals;
      contact::ZoneState z;
      z.zone.fibre_i = to_int(c, i[0], "integers/zone_integers");
      z.zone.fibre_j = to_int(c, i[1], "integers/zone_integers");
      z.zone.image = Eigen::Vector3i(to_int(c, i[2], "integers/zone_integers"),
                                     to_int(c, i[3], "integers/zone_integers"),
                                     to_int(c, i[4], "integers/zone_integers"));
      z.active = (i[5] & 1) != 0;
      z.zone.patched = (i[5] & 2) != 0;
      z.zone.a_i = r[0];
      z.zone.b_i = r[1];
      z.zone.a_j = r[2];
      z.zone.b_j = r[3];
      z.zone.min_distance = r[4];
      z.penalty = r[5];
      z.max_penetration = r[6];
      set.zones.push_back(z);
    }
    // Each zone's slide at the committed state (ZoneState::slide); absent in the checkpoints
    // of earlier versions: unknown, so that no zone keeps its elements at the first increment.
    if (c.reals.count("zone_slides")) {
      const auto& slides = reals(c, "zone_slides", set.zones.size());
      for (std::size_t k = 0; k < set.zones.size(); ++k) {
        if (!(slides[k] >= 0.0))
          bad(c, fmt::format("reals/zone_slides: {} at zone {}, expected >= 0", slides[k], k));
        set.zones[k].slide = slides[k];
      }
    }
    if (!has_images)
      for (auto& a : set.contacts)
        if (a.geometry.zone >= 0 && static_cast<std::size_t>(a.geometry.zone) < set.zones.size())
          a.geometry.image = set.zones[static_cast<std::size_t>(a.geometry.zone)].zone.image;
    const auto& statistics = integers(c, "contact_statistics", 2);
    set.active_contacts = to_int(c, statistics[0], "integers/contact_statistics");
    set.active_zones = to_int(c, statistics[1], "integers/contact_statistics");
    set.max_penetration = c.scalar("contact_max_penetration");
    set.dissipation = c.scalar("contact_dissipation");
    p.contact = std::move(set);
  }

  if (c.reals.count("compression")) {
    const auto& v = c.real_array("compression");
    if (v.size() != 3 && v.size() != 7)
      bad(c, fmt::format("reals/compression: {} values, expected 3 or 7", v.size()));
    run.compression = v;
  }
  run.fibres_pvd = get_pvd(c, "fibres");
  run.contacts_pvd = get_pvd(c, "contacts");
  run.box_pvd = get_pvd(c, "box");
  return run;
}

std::optional<std::string> case_difference(const YAML::Node& checkpoint_case,
                                           const YAML::Node& case_now) {
  return difference(checkpoint_case, case_now, "");
}

} // namespace entangle::simulation

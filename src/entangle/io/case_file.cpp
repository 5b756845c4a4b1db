#include "entangle/io/case_file.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <limits>
#include <map>
#include <set>

#include "entangle/core/error.hpp"
#include "entangle/io/sample_file.hpp"

namespace entangle::io {

namespace {

const std::array<std::string_view, kDofsPerNode> kComponentNames{"x",   "y",   "z",   "g1x", "g1y",
                                                                 "g1z", "g2x", "g2y", "g2z"};

/// Unknowns named by one `fix` token.
std::vector<int> fix_token_components(const CheckedNode& token_node) {
  const std::string token = token_node.as_choice(
      {"all", "position", "section", "x", "y", "z", "g1x", "g1y", "g1z", "g2x", "g2y", "g2z"});
  if (token == "all") return {0, 1, 2, 3, 4, 5, 6, 7, 8};
  if (token == "position") return {0, 1, 2};
  if (token == "section") return {3, 4, 5, 6, 7, 8};
  for (int k = 0; k < kDofsPerNode; ++k)
    if (kComponentNames[static_cast<std::size_t>(k)] == token) return {k};
  return {};
}

Vec3 as_vec3(const CheckedNode& node) {
  const auto a = node.as_array<3>();
  return Vec3(a[0], a[1], a[2]);
}

sample::Interval parse_interval(const CheckedNode& node, const Range& range) {
  const auto v = node.as_array<2>();
  for (std::size_t k = 0; k < 2; ++k)
    if (!range.contains(v[k]))
      node[k].fail("must be " + range.describe() + fmt::format(", got {}", v[k]));
  if (v[0] > v[1])
    node.fail(fmt::format("expected [min, max] with min <= max, got [{}, {}]", v[0], v[1]));
  return {v[0], v[1]};
}

void parse_sample(const CheckedNode& node, CaseSpec& spec) {
  SampleSpec s;
  sample::SampleParameters& p = s.parameters;
  if (node.has("file")) {
    node.expect_keys({"file", "element_length", "near_distance"});
    s.file = node.at("file").as_string();
    std::filesystem::path path(s.file);
    if (path.is_relative()) path = std::filesystem::path(spec.file).parent_path() / path;
    s.resolved_file = path.string();
    p.element_length = node.get_double("element_length", p.element_length, Range::positive());
    p.near_distance = node.get_double("near_distance", p.near_distance, Range::non_negative());
    try {
      s.sample = read_sample_file(s.resolved_file, p.element_length);
    } catch (const InputError& e) {
      node.at("file").fail(e.what());
    }
  } else {
    node.expect_keys({"box", "radius", "volume_fraction", "segment_length", "torsion_angle_deg",
                      "bending_angle_deg", "seed", "element_length", "clearance",
                      "min_curvature_radius", "min_fibre_length", "max_attempts", "near_distance"});
    if (auto box = node.find("box")) {
      const auto b = box->as_array<3>();
      for (std::size_t k = 0; k < 3; ++k)
        if (!(b[k] > 0.0)) (*box)[k].fail(fmt::format("must be > 0, got {}", b[k]));
      p.box = Vec3(b[0], b[1], b[2]);
    }
    p.radius = node.get_double("radius", p.radius, Range::positive());
    p.volume_fraction =
        node.get_double("volume_fraction", p.volume_fraction, Range{0.0, 0.3, false, true});
    if (auto v = node.find("segment_length"))
      p.segment_length = parse_interval(*v, Range::positive());
    if (auto v = node.find("torsion_angle_deg"))
      p.torsion_angle_deg = parse_interval(*v, Range::closed(-360, 360));
    if (auto v = node.find("bending_angle_deg"))
      p.bending_angle_deg = parse_interval(*v, Range::closed(0, 180));
    p.seed = static_cast<std::uint64_t>(
        node.get_int("seed", static_cast<long long>(p.seed), Range::closed(0, 9007199254740992.0)));
    p.element_length = node.get_double("element_length", p.element_length, Range::positive());
    p.clearance = node.get_double("clearance", p.clearance, Range::positive());
    p.min_curvature_radius =
        node.get_double("min_curvature_radius", p.min_curvature_radius, Range::non_negative());
    p.min_fibre_length =
        node.get_double("min_fibre_length", p.min_fibre_length, Range::non_negative());
    p.max_attempts =
        static_cast<int>(node.get_int("max_attempts", p.max_attempts, Range::closed(1, 1e6)));
    p.near_distance = node.get_double("near_distance", p.near_distance, Range::non_negative());
    // The periodic search needs room for the nearest image only.
    const auto where = [&](std::string_view key) { return node.has(key) ? node.at(key) : node; };
    const double reach = 2.0 * ((2.0 + p.clearance) * p.radius + 0.5 * p.radius);
    for (int k = 0; k < 3; ++k)
      if (!(p.box(k) > reach))
        where("box").fail(
            fmt::format("the box must be wider than {:.4g} (a few radii) along every axis", reach));
    if (p.segment_length.max > 0.5 * p.box.minCoeff())
      where("segment_length")
          .fail(fmt::format(
              "segments (up to {}) must be shorter than half the box (sample.segment_length)",
              p.segment_length.max));
    try {
      s.sample = sample::generate_sample(p);
    } catch (const std::runtime_error& e) {
      node.fail(e.what());
    }
  }
  spec.fibres = sample::fibre_geometries(s.sample);
  spec.sample = std::move(s);
}

void parse_fibres(const CheckedNode& node, CaseSpec& spec) {
  node.expect_keys({"radius", "list"});
  spec.default_radius = node.get_double("radius", 0.0, Range::non_negative());
  const CheckedNode list = node.at("list");
  if (!list.is_sequence() || list.size() == 0) list.fail("expected a non-empty list of fibres");
  for (std::size_t i = 0; i < list.size(); ++i) {
    const CheckedNode f = list[i];
    f.expect_keys({"points", "elements", "radius"});
    model::FibreGeometry g;
    const CheckedNode points = f.at("points");
    if (!points.is_sequence() || points.size() < 2)
      points.fail("expected a list of at least 2 points [x, y, z]");
    for (std::size_t k = 0; k < points.size(); ++k) {
      g.points.push_back(as_vec3(points[k]));
      if (k > 0 && (g.points[k] - g.points[k - 1]).norm() == 0.0)
        points[k].fail("repeats the previous point (a fibre segment must have a length)");
    }
    g.radius = f.has("radius") ? f.get_double("radius", Range::positive()) : spec.default_radius;
    if (!(g.radius > 0.0))
      f.fail("no radius: give fibres.radius (the default for every fibre) or a radius here");
    double length = 0.0;
    for (std::size_t k = 1; k < g.points.size(); ++k)
      length += (g.points[k] - g.points[k - 1]).norm();
    // Default mesh: elements about 3 radii long, as the samples use.
    const long long default_elements = std::max(1LL, std::llround(length / (3.0 * g.radius)));
    g.elements = static_cast<int>(f.get_int("elements", default_elements, Range::closed(1, 1e7)));
    // Meshing checks what the reader cannot see point by point (a centreline that turns back
    // on itself has no tangent there).
    try {
      const model::FibreModel mesh({g}, spec.material);
    } catch (const std::invalid_argument&) {
      points.fail("the centreline turns back on itself (two consecutive segments are opposite)");
    }
    spec.fibres.push_back(std::move(g));
  }
}

BoundaryEntry parse_boundary_entry(const CheckedNode& e, const CaseSpec& spec,
                                   const std::vector<int>& first_node) {
  e.expect_keys({"fibre", "end", "node", "fix", "displacement", "rotation", "force", "ramp"});
  BoundaryEntry b;
  const int n_fibres = static_cast<int>(spec.fibres.size());
  if (e.has("fibre")) {
    const long long fibre = e.at("fibre").as_int();
    if (fibre < 0 || fibre >= n_fibres)
      e.at("fibre").fail(fmt::format("fibre {} does not exist (the case has {} fibre{}: 0..{})",
                                     fibre, n_fibres, n_fibres == 1 ? "" : "s", n_fibres - 1));
    b.fibre = static_cast<int>(fibre);
  } else if (n_fibres > 1) {
    e.fail("missing required key 'fibre' (the case has several fibres)");
  }
  const int n_nodes = spec.fibres[static_cast<std::size_t>(b.fibre)].elements + 1;
  if (e.has("end") == e.has("node"))
    e.fail("give exactly one of 'end' (start|end) or 'node' (an index)");
  if (e.has("end")) {
    b.end = e.at("end").as_choice({"start", "end"});
    b.node_in_fibre = b.end == "start" ? 0 : n_nodes - 1;
  } else {
    const long long k = e.at("node").as_int();
    if (k < 0 || k >= n_nodes)
      e.at("node").fail(
          fmt::format("node {} does not exist: fibre {} has nodes 0..{}", k, b.fibre, n_nodes - 1));
    b.node_in_fibre = static_cast<int>(k);
  }
  model::NodeCondition& c = b.condition;
  c.node = first_node[static_cast<std::size_t>(b.fibre)] + b.node_in_fibre;
  std::array<bool, kDofsPerNode> fixed{};
  bool has_fix = false;
  if (auto fix = e.find("fix")) {
    has_fix = true;
    std::vector<CheckedNode> tokens;
    if (fix->is_sequence()) {
      if (fix->size() == 0) fix->fail("expected 'all' or a non-empty list of components");
      for (std::size_t i = 0; i < fix->size(); ++i) tokens.push_back((*fix)[i]);
    } else {
      tokens.push_back(*fix);
    }
    for (const auto& t : tokens) {
      b.fix.push_back(t.as_string());
      for (int k : fix_token_components(t)) fixed[static_cast<std::size_t>(k)] = true;
    }
  }
  if (auto d = e.find("displacement")) {
    b.has_displacement = true;
    c.displacement = as_vec3(*d);
    if (!has_fix) {
      fixed[0] = fixed[1] = fixed[2] = true;
    } else {
      for (int k = 0; k < 3; ++k)
        if (c.displacement(k) != 0.0 && !fixed[static_cast<std::size_t>(k)])
          d->fail(fmt::format(
              "component {} is {} but '{}' is not in fix (a prescribed displacement applies "
              "to fixed components only)",
              kComponentNames[static_cast<std::size_t>(k)], c.displacement(k),
              kComponentNames[static_cast<std::size_t>(k)]));
    }
  }
  if (auto r = e.find("rotation")) {
    b.has_rotation = true;
    c.rotation = as_vec3(*r);
    if (!has_fix) {
      for (int k = 3; k < 9; ++k) fixed[static_cast<std::size_t>(k)] = true;
    } else {
      bool any_director = false;
      for (int k = 3; k < 9; ++k) any_director = any_director || fixed[static_cast<std::size_t>(k)];
      if (!any_director)
        r->fail("a rotation prescribes the section directors, but fix holds none of them");
    }
  }
  if (auto f = e.find("force")) {
    b.has_force = true;
    c.force = as_vec3(*f);
    for (int k = 0; k < 3; ++k)
      if (c.force(k) != 0.0 && fixed[static_cast<std::size_t>(k)])
        f->fail(fmt::format("component {} of the force acts on a held component",
                            kComponentNames[static_cast<std::size_t>(k)]));
  }
  if (auto ramp = e.find("ramp")) {
    const auto r = ramp->as_array<2>();
    if (!(r[0] >= 0.0 && r[0] < r[1] && r[1] <= 1.0))
      ramp->fail(fmt::format("expected [start, end] with 0 <= start < end <= 1, got [{}, {}]", r[0],
                             r[1]));
    c.ramp_start = r[0];
    c.ramp_end = r[1];
    b.has_ramp = true;
  }
  if (!has_fix && !b.has_displacement && !b.has_rotation && !b.has_force)
    e.fail("the entry does nothing: give fix, displacement, rotation or force");
  c.prescribed = fixed;
  return b;
}

/// `compression_penalty` > 0: a compression test's defaults (kCompressionPenalty,
/// kCompressionRegularization), where the block does not give them.
void parse_contact(const CheckedNode& node, contact::ContactParameters& c,
                   double compression_penalty) {
  node.expect_keys(
      {"enabled",           "friction",          "max_penetration",    "penalty",
       "regularization",    "reversible_slip",   "adapt_penalty",      "follow_slip",
       "max_slide",         "predict_elements",  "proximity",          "point_spacing",
       "min_points",        "self_exclusion",    "parallel_angle_deg", "crossing_angle_deg",
       "closest_tolerance", "crossing_patch",    "lateral_reach",      "follow_normal",
       "max_penalty_raise", "ceiling_keep_slide"});
  c.enabled = node.get_bool("enabled", true);
  c.friction = node.get_double("friction", c.friction, Range::non_negative());
  c.max_penetration = node.get_double("max_penetration", c.max_penetration, Range::open(0.0, 1.0));
  if (compression_penalty > 0.0) {
    c.penalty = compression_penalty;
    c.regularization = std::min(kCompressionRegularization, 0.8 * c.max_penetration);
  }
  c.penalty = node.get_double("penalty", c.penalty, Range::non_negative());
  c.regularization = node.get_double("regularization", c.regularization, Range::positive());
  c.reversible_slip = node.get_double("reversible_slip", c.reversible_slip, Range::positive());
  c.adapt_penalty = node.get_bool("adapt_penalty", c.adapt_penalty);
  c.max_penalty_raise =
      node.get_double("max_penalty_raise", c.max_penalty_raise, Range::closed(1.0, 1e12));
  c.follow_slip = node.get_double("follow_slip", c.follow_slip, Range::non_negative());
  c.ceiling_keep_slide =
      node.get_double("ceiling_keep_slide", c.ceiling_keep_slide, Range::closed(0.0, 10.0));
  c.max_slide = node.get_double("max_slide", c.max_slide, Range::non_negative());
  c.predict_elements = node.get_bool("predict_elements", c.predict_elements);
  auto& d = c.detection;
  d.proximity = node.get_double("proximity", d.proximity, Range::positive());
  d.point_spacing = node.get_double("point_spacing", d.point_spacing, Range::positive());
  d.min_points = static_cast<int>(node.get_int("min_points", d.min_points, Range::closed(1, 1000)));
  d.self_exclusion = node.get_double("self_exclusion", d.self_exclusion, Range::non_negative());
  d.parallel_angle_deg =
      node.get_double("parallel_angle_deg", d.parallel_angle_deg, Range::closed(0, 90));
  d.crossing_angle_deg =
      node.get_double("crossing_angle_deg", d.crossing_angle_deg, Range::closed(0, 90));
  d.closest_tolerance =
      node.get_double("closest_tolerance", d.closest_tolerance, Range::non_negative());
  d.crossing_patch =
      static_cast<int>(node.get_int("crossing_patch", d.crossing_patch, Range::closed(0, 10)));
  d.lateral_reach = node.get_double("lateral_reach", d.lateral_reach, Range::closed(0, 100));
  d.follow_normal = node.get_bool("follow_normal", d.follow_normal);
  if (d.crossing_angle_deg <= d.parallel_angle_deg)
    node.fail(fmt::format("crossing_angle_deg ({}) must be larger than parallel_angle_deg ({})",
                          d.crossing_angle_deg, d.parallel_angle_deg));
  if (c.regularization >= c.max_penetration)
    node.fail(fmt::format("regularization ({}) must be smaller than max_penetration ({})",
                          c.regularization, c.max_penetration));
}

void parse_loading(const CheckedNode& node, solver::SolverSettings& s) {
  node.expect_keys({"increments",
                    "min_step",
                    "max_iterations",
                    "stall_iterations",
                    "residual_tolerance",
                    "energy_tolerance",
                    "line_search",
                    "line_search_on_failure",
                    "line_search_step",
                    "keep_line_search",
                    "last_resort_iterations",
                    "easy_iterations",
                    "growth",
                    "steady_increments",
                    "steady_iterations",
                    "steady_rule",
                    "step_recovery",
                    "linear_solver",
                    "lu",
                    "direct_memory_limit",
                    "direct_operations_limit",
                    "linear_forcing",
                    "rebuild_near"});
  s.increments = static_cast<int>(node.get_int("increments", s.increments, Range::closed(1, 1e8)));
  s.min_step = node.get_double("min_step", s.min_step, Range::open(0.0, 1.0));
  s.max_iterations =
      static_cast<int>(node.get_int("max_iterations", s.max_iterations, Range::closed(1, 1000)));
  s.stall_iterations = static_cast<int>(
      node.get_int("stall_iterations", s.stall_iterations, Range::closed(0, 1000)));
  s.residual_tolerance =
      node.get_double("residual_tolerance", s.residual_tolerance, Range::open(0.0, 1.0));
  s.energy_tolerance =
      node.get_double("energy_tolerance", s.energy_tolerance, Range::half_open(0.0, 1.0));
  s.line_search = node.get_bool("line_search", s.line_search);
  s.line_search_on_failure = node.get_bool("line_search_on_failure", s.line_search_on_failure);
  s.line_search_step =
      node.get_double("line_search_step", s.line_search_step, Range::half_open(0.0, 1.0));
  s.keep_line_search = node.get_bool("keep_line_search", s.keep_line_search);
  s.last_resort_iterations = static_cast<int>(
      node.get_int("last_resort_iterations", s.last_resort_iterations, Range::closed(0, 100000)));
  s.easy_iterations =
      static_cast<int>(node.get_int("easy_iterations", s.easy_iterations, Range::closed(1, 1000)));
  s.growth = node.get_double("growth", s.growth, Range::closed(1.0, 10.0));
  s.steady_increments = static_cast<int>(
      node.get_int("steady_increments", s.steady_increments, Range::closed(0, 1000000)));
  s.steady_iterations = static_cast<int>(
      node.get_int("steady_iterations", s.steady_iterations, Range::closed(1, 1000)));
  s.steady_rule = node.get_choice("steady_rule", solver::to_string(s.steady_rule),
                                  {"in_a_row", "mean"}) == "mean"
                      ? solver::SolverSettings::SteadyRule::mean
                      : solver::SolverSettings::SteadyRule::in_a_row;
  s.step_recovery =
      static_cast<int>(node.get_int("step_recovery", s.step_recovery, Range::closed(0, 1000000)));
  s.linear_solver = node.get_choice("linear_solver", s.linear_solver,
                                    {"auto", "symmetric_part", "direct", "reuse", "iterative"});
  s.lu = node.get_choice("lu", s.lu, {"umfpack", "mumps"});
  s.direct_memory_limit =
      node.get_double("direct_memory_limit", s.direct_memory_limit, Range::closed(1e-3, 1e6));
  s.direct_operations_limit = node.get_double("direct_operations_limit", s.direct_operations_limit,
                                              Range::closed(1.0, 1e15));
  s.linear_forcing = node.get_double("linear_forcing", s.linear_forcing, Range::closed(0.0, 0.5));
  s.rebuild_near = node.get_double("rebuild_near", s.rebuild_near, Range::closed(0.0, 1e3));
}

void parse_compression(const CheckedNode& node, CaseSpec& spec, bool loading_has_increments) {
  node.expect_keys({"axis", "strain", "lateral", "increments", "stabilization", "max_energy_loss",
                    "energy_check_min_step"});
  if (!spec.sample)
    node.fail("a compression test needs a periodic sample: give a sample: block (generated or "
              "from a file)");
  CompressionSpec c;
  c.axis = node.get_choice("axis", "z", {"x", "y", "z"})[0] - 'x';
  c.strain = node.get_double("strain", c.strain, Range::open(0.0, 1.0));
  c.lateral = node.get_choice("lateral", c.lateral, {"confined", "free"});
  if (node.has("increments")) {
    if (loading_has_increments)
      node.at("increments")
          .fail("give the number of increments once: here or in "
                "loading.increments");
    spec.loading.increments =
        static_cast<int>(node.get_int("increments", 200, Range::closed(1, 1e8)));
  } else if (!loading_has_increments) {
    spec.loading.increments = 200;
  }
  c.stabilization = node.get_double("stabilization", c.stabilization, Range::non_negative());
  // Without a viscous term a shorter step cannot take the energy an instability releases:
  // the energy check's default is then off (a case may still ask for it).
  c.max_energy_loss =
      node.get_double("max_energy_loss", c.stabilization > 0.0 ? c.max_energy_loss : 0.0,
                      Range::half_open(0.0, 1.0));
  c.energy_check_min_step =
      node.get_double("energy_check_min_step", c.energy_check_min_step, Range::half_open(0.0, 1.0));
  spec.compression = c;
}

} // namespace

CaseSpec parse_case(const YAML::Node& root_node, std::shared_ptr<const YamlSource> source) {
  const CheckedNode root(root_node, source, "");
  if (root.is_null()) root.fail("the case file is empty");
  root.expect_keys({"material", "fibres", "sample", "boundary", "contact", "compression", "loading",
                    "output", "checkpoint"});
  CaseSpec spec;
  spec.file = source->file;
  if (auto m = root.find("material")) {
    m->expect_keys({"young_modulus", "poisson_ratio"});
    spec.material.young_modulus =
        m->get_double("young_modulus", spec.material.young_modulus, Range::positive());
    spec.material.poisson_ratio =
        m->get_double("poisson_ratio", spec.material.poisson_ratio, Range::half_open(0.0, 0.5));
  }
  if (auto sample_node = root.find("sample")) {
    if (root.has("fibres"))
      root.at("fibres").fail("give either fibres (explicit fibres) or sample (a sample), not both");
    parse_sample(*sample_node, spec);
  } else {
    parse_fibres(root.at("fibres"), spec);
  }
  std::vector<int> first_node;
  int nodes = 0;
  for (const auto& f : spec.fibres) {
    first_node.push_back(nodes);
    nodes += f.elements + 1;
  }
  if (auto b = root.find("boundary")) {
    if (!b->is_sequence()) b->fail("expected a list of boundary entries");
    std::map<int, std::string> taken; // global unknown -> path of the entry that holds it
    for (std::size_t i = 0; i < b->size(); ++i) {
      BoundaryEntry entry = parse_boundary_entry((*b)[i], spec, first_node);
      for (int k = 0; k < kDofsPerNode; ++k) {
        if (!entry.condition.prescribed[static_cast<std::size_t>(k)]) continue;
        const int d = model::dof_index(entry.condition.node, k);
        if (auto it = taken.find(d); it != taken.end())
          (*b)[i].fail(fmt::format("component {} of this node is already held by {}",
                                   kComponentNames[static_cast<std::size_t>(k)], it->second));
        taken[d] = (*b)[i].path();
      }
      spec.boundary.push_back(std::move(entry));
    }
  }
  if (auto c = root.find("contact")) {
    double compression_penalty = 0.0;
    if (root.has("compression")) {
      double r_min = std::numeric_limits<double>::infinity();
      for (const auto& f : spec.fibres) r_min = std::min(r_min, f.radius);
      if (std::isfinite(r_min))
        compression_penalty = kCompressionPenalty * spec.material.young_modulus * r_min;
    }
    parse_contact(*c, spec.contact, compression_penalty);
  }
  if (auto l = root.find("loading")) parse_loading(*l, spec.loading);
  if (auto c = root.find("compression")) {
    const auto l = root.find("loading");
    parse_compression(*c, spec, l && l->has("increments"));
    if (!(l && l->has("stall_iterations")))
      spec.loading.stall_iterations = kCompressionStallIterations;
    if (!(l && l->has("step_recovery"))) spec.loading.step_recovery = kCompressionStepRecovery;
    if (!(l && l->has("line_search"))) spec.loading.line_search = kCompressionLineSearch;
    if (!(l && l->has("residual_tolerance")))
      spec.loading.residual_tolerance = kCompressionResidualTolerance;
    if (!(l && l->has("rebuild_near"))) spec.loading.rebuild_near = kCompressionRebuildNear;
  }
  if (spec.sample) {
    // Ends paired across the box are tied to their partners: no boundary entry may hold them.
    for (const auto& p : spec.sample->sample.pairs)
      for (const auto& end : {p.a, p.b})
        for (std::size_t i = 0; i < spec.boundary.size(); ++i) {
          const BoundaryEntry& b = spec.boundary[i];
          const int last = spec.fibres[static_cast<std::size_t>(b.fibre)].elements;
          if (b.fibre == end.fibre && b.node_in_fibre == (end.end ? last : 0))
            root.at("boundary")[i].fail(
                "this fibre end is paired across the periodic box (it follows its partner): it "
                "cannot be held too");
        }
  }
  if (auto o = root.find("output")) {
    o->expect_keys({"directory", "every"});
    spec.output.directory = o->get_string("directory", spec.output.directory);
    if (spec.output.directory.empty()) o->at("directory").fail("must not be empty");
    spec.output.every =
        static_cast<int>(o->get_int("every", spec.output.every, Range::closed(1, 1e9)));
  }
  if (auto c = root.find("checkpoint")) {
    c->expect_keys({"every", "keep"});
    spec.checkpoint.every =
        static_cast<int>(c->get_int("every", spec.checkpoint.every, Range::closed(0, 1e9)));
    spec.checkpoint.keep =
        static_cast<int>(c->get_int("keep", spec.checkpoint.keep, Range::closed(1, 1000)));
  }
  return spec;
}

CaseSpec load_case(const std::string& file, const std::vector<std::string>& overrides) {
  auto source = std::make_shared<YamlSource>();
  YAML::Node root = load_yaml_file(file, *source);
  for (const auto& o : overrides) apply_override(root, o, *source);
  return parse_case(root, source);
}

YAML::Node to_yaml(const CaseSpec& spec) {
  // Shortest text that reads back to the same double (yaml-cpp would print 17 digits).
  const auto number = [](double v) { return YAML::Node(fmt::format("{}", v)); };
  YAML::Node root;
  root["material"]["young_modulus"] = number(spec.material.young_modulus);
  root["material"]["poisson_ratio"] = number(spec.material.poisson_ratio);
  if (spec.sample) {
    const sample::SampleParameters& p = spec.sample->parameters;
    YAML::Node s;
    auto pair = [&number](const sample::Interval& i) {
      YAML::Node n;
      n.SetStyle(YAML::EmitterStyle::Flow);
      n.push_back(number(i.min));
      n.push_back(number(i.max));
      return n;
    };
    if (!spec.sample->file.empty()) {
      s["file"] = std::filesystem::absolute(spec.sample->resolved_file).string();
    } else {
      YAML::Node box;
      box.SetStyle(YAML::EmitterStyle::Flow);
      for (int k = 0; k < 3; ++k) box.push_back(number(p.box(k)));
      s["box"] = box;
      s["radius"] = number(p.radius);
      s["volume_fraction"] = number(p.volume_fraction);
      s["segment_length"] = pair(p.segment_length);
      s["torsion_angle_deg"] = pair(p.torsion_angle_deg);
      s["bending_angle_deg"] = pair(p.bending_angle_deg);
      s["seed"] = p.seed;
      s["clearance"] = number(p.clearance);
      s["min_curvature_radius"] = number(p.min_curvature_radius);
      s["min_fibre_length"] = number(p.min_fibre_length);
      s["max_attempts"] = p.max_attempts;
    }
    s["element_length"] = number(p.element_length);
    s["near_distance"] = number(p.near_distance);
    root["sample"] = s;
  }
  if (!spec.sample) root["fibres"]["radius"] = number(spec.default_radius);
  for (const auto& f : spec.fibres) {
    if (spec.sample) break;
    YAML::Node fibre;
    for (const auto& p : f.points) {
      YAML::Node point;
      point.SetStyle(YAML::EmitterStyle::Flow);
      for (int k = 0; k < 3; ++k) point.push_back(number(p(k)));
      fibre["points"].push_back(point);
    }
    fibre["elements"] = f.elements;
    fibre["radius"] = number(f.radius);
    root["fibres"]["list"].push_back(fibre);
  }
  auto vec = [&number](const Vec3& v) {
    YAML::Node n;
    n.SetStyle(YAML::EmitterStyle::Flow);
    for (int k = 0; k < 3; ++k) n.push_back(number(v(k)));
    return n;
  };
  for (const auto& b : spec.boundary) {
    YAML::Node e;
    e.SetStyle(YAML::EmitterStyle::Flow);
    e["fibre"] = b.fibre;
    if (!b.end.empty()) {
      e["end"] = b.end;
    } else {
      e["node"] = b.node_in_fibre;
    }
    if (!b.fix.empty()) {
      YAML::Node fix;
      fix.SetStyle(YAML::EmitterStyle::Flow);
      for (const auto& t : b.fix) fix.push_back(t);
      e["fix"] = fix;
    }
    if (b.has_displacement) e["displacement"] = vec(b.condition.displacement);
    if (b.has_rotation) e["rotation"] = vec(b.condition.rotation);
    if (b.has_force) e["force"] = vec(b.condition.force);
    if (b.has_ramp) {
      YAML::Node ramp;
      ramp.SetStyle(YAML::EmitterStyle::Flow);
      ramp.push_back(number(b.condition.ramp_start));
      ramp.push_back(number(b.condition.ramp_end));
      e["ramp"] = ramp;
    }
    root["boundary"].push_back(e);
  }
  if (spec.boundary.empty()) root["boundary"] = YAML::Node(YAML::NodeType::Sequence);
  const auto& s = spec.loading;
  root["loading"]["increments"] = s.increments;
  root["loading"]["min_step"] = number(s.min_step);
  root["loading"]["max_iterations"] = s.max_iterations;
  root["loading"]["stall_iterations"] = s.stall_iterations;
  root["loading"]["residual_tolerance"] = number(s.residual_tolerance);
  root["loading"]["energy_tolerance"] = number(s.energy_tolerance);
  root["loading"]["line_search"] = s.line_search;
  root["loading"]["line_search_on_failure"] = s.line_search_on_failure;
  root["loading"]["line_search_step"] = number(s.line_search_step);
  root["loading"]["keep_line_search"] = s.keep_line_search;
  root["loading"]["last_resort_iterations"] = s.last_resort_iterations;
  root["loading"]["easy_iterations"] = s.easy_iterations;
  root["loading"]["growth"] = number(s.growth);
  root["loading"]["steady_increments"] = s.steady_increments;
  root["loading"]["steady_iterations"] = s.steady_iterations;
  root["loading"]["steady_rule"] = solver::to_string(s.steady_rule);
  root["loading"]["step_recovery"] = s.step_recovery;
  root["loading"]["linear_solver"] = s.linear_solver;
  root["loading"]["lu"] = s.lu;
  root["loading"]["direct_memory_limit"] = number(s.direct_memory_limit);
  root["loading"]["direct_operations_limit"] = number(s.direct_operations_limit);
  root["loading"]["linear_forcing"] = number(s.linear_forcing);
  root["loading"]["rebuild_near"] = number(s.rebuild_near);
  root["output"]["directory"] = spec.output.directory;
  root["output"]["every"] = spec.output.every;
  root["checkpoint"]["every"] = spec.checkpoint.every;
  root["checkpoint"]["keep"] = spec.checkpoint.keep;
  if (spec.compression) {
    const auto& c = *spec.compression;
    YAML::Node n;
    n["axis"] = std::string(1, static_cast<char>('x' + c.axis));
    n["strain"] = number(c.strain);
    n["lateral"] = c.lateral;
    n["stabilization"] = number(c.stabilization);
    n["max_energy_loss"] = number(c.max_energy_loss);
    n["energy_check_min_step"] = number(c.energy_check_min_step);
    root["compression"] = n;
  }
  if (spec.contact.enabled) {
    const auto& c = spec.contact;
    YAML::Node n;
    n["enabled"] = true;
    n["friction"] = number(c.friction);
    n["max_penetration"] = number(c.max_penetration);
    n["penalty"] = number(c.penalty);
    n["regularization"] = number(c.regularization);
    n["reversible_slip"] = number(c.reversible_slip);
    n["adapt_penalty"] = c.adapt_penalty;
    n["max_penalty_raise"] = number(c.max_penalty_raise);
    n["follow_slip"] = number(c.follow_slip);
    n["ceiling_keep_slide"] = number(c.ceiling_keep_slide);
    n["max_slide"] = number(c.max_slide);
    n["predict_elements"] = c.predict_elements;
    n["proximity"] = number(c.detection.proximity);
    n["point_spacing"] = number(c.detection.point_spacing);
    n["min_points"] = c.detection.min_points;
    n["self_exclusion"] = number(c.detection.self_exclusion);
    n["parallel_angle_deg"] = number(c.detection.parallel_angle_deg);
    n["crossing_angle_deg"] = number(c.detection.crossing_angle_deg);
    n["closest_tolerance"] = number(c.detection.closest_tolerance);
    n["crossing_patch"] = c.detection.crossing_patch;
    n["lateral_reach"] = number(c.detection.lateral_reach);
    n["follow_normal"] = c.detection.follow_normal;
    root["contact"] = n;
  }
  return root;
}

std::vector<model::NodeCondition> node_conditions(const CaseSpec& spec) {
  std::vector<model::NodeCondition> out;
  for (const auto& b : spec.boundary) out.push_back(b.condition);
  return out;
}

} // namespace entangle::io

#include "entangle/io/sample_file.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <sstream>

#include "entangle/core/error.hpp"
#include "entangle/core/version.hpp"
#include "entangle/io/fibre_output.hpp"
#include "entangle/io/vtk_writer.hpp"

namespace entangle::io {

namespace {

const char* const kAxes[3] = {"x", "y", "z"};

nlohmann::json vec(const Vec3& v) {
  return nlohmann::json::array({v.x(), v.y(), v.z()});
}

nlohmann::json end_json(const sample::FibreEnd& e) {
  return {{"fibre", e.fibre}, {"end", e.end ? "end" : "start"}};
}

} // namespace

nlohmann::json sample_to_json(const sample::Sample& s) {
  nlohmann::json j;
  j["format"] = "entangle-sample";
  j["format_version"] = 1;
  j["generator"] = {{"program", "entangle"}, {"version", version()}, {"git_commit", git_commit()}};
  j["box"] = vec(s.box.lengths);
  if (s.parameters) {
    const auto& p = *s.parameters;
    j["seed"] = p.seed;
    j["parameters"] = {{"box", vec(p.box)},
                       {"radius", p.radius},
                       {"volume_fraction", p.volume_fraction},
                       {"segment_length", {p.segment_length.min, p.segment_length.max}},
                       {"torsion_angle_deg", {p.torsion_angle_deg.min, p.torsion_angle_deg.max}},
                       {"bending_angle_deg", {p.bending_angle_deg.min, p.bending_angle_deg.max}},
                       {"seed", p.seed},
                       {"element_length", p.element_length},
                       {"clearance", p.clearance},
                       {"min_curvature_radius", p.min_curvature_radius},
                       {"min_fibre_length", p.min_fibre_length},
                       {"max_attempts", p.max_attempts}};
  } else {
    j["seed"] = nullptr;
  }
  nlohmann::json fibres = nlohmann::json::array();
  for (std::size_t i = 0; i < s.fibres.size(); ++i) {
    const auto& f = s.fibres[i];
    nlohmann::json points = nlohmann::json::array();
    for (const Vec3& x : f.points) points.push_back(vec(x));
    nlohmann::json fibre = {
        {"id", i}, {"radius", f.radius}, {"elements", f.elements}, {"points", points}};
    if (f.line_start >= 0.0) fibre["line_start"] = f.line_start;
    fibres.push_back(fibre);
  }
  j["fibres"] = fibres;
  nlohmann::json pairs = nlohmann::json::array();
  for (const auto& p : s.pairs)
    pairs.push_back({{"axis", kAxes[p.axis]}, {"a", end_json(p.a)}, {"b", end_json(p.b)}});
  j["pairs"] = pairs;
  return j;
}

sample::Sample read_sample_file(const std::string& path, double element_length_radii) {
  std::ifstream in(path);
  if (!in) throw InputError(path + ": cannot open file");
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(in);
  } catch (const nlohmann::json::parse_error& e) {
    throw InputError(fmt::format("{}: not valid JSON (byte {}): {}", path, e.byte, e.what()));
  }
  auto fail = [&](const std::string& where, const std::string& what) -> void {
    throw InputError(path + ": " + where + ": " + what);
  };
  auto number = [&](const nlohmann::json& v, const std::string& where) {
    if (!v.is_number()) fail(where, "expected a number");
    const double x = v.get<double>();
    if (!std::isfinite(x)) fail(where, "expected a finite number");
    return x;
  };
  auto vec3 = [&](const nlohmann::json& v, const std::string& where) {
    if (!v.is_array() || v.size() != 3) fail(where, "expected [x, y, z]");
    return Vec3(number(v[0], where), number(v[1], where), number(v[2], where));
  };
  if (!j.is_object()) fail("(top)", "expected an object with box, fibres and pairs");
  for (const auto& item : j.items()) {
    static const std::vector<std::string> known{"format", "format_version", "generator",
                                                "box",    "seed",           "parameters",
                                                "fibres", "pairs",          "radius"};
    if (std::find(known.begin(), known.end(), item.key()) == known.end())
      fail(item.key(),
           "unknown key (allowed: box, fibres, pairs, radius, seed, parameters, format, "
           "format_version, generator)");
  }
  if (j.contains("format") && j["format"] != "entangle-sample")
    fail("format", "expected \"entangle-sample\"");
  sample::Sample s;
  if (!j.contains("box")) fail("box", "missing (the box lengths [Lx, Ly, Lz])");
  s.box.lengths = vec3(j["box"], "box");
  for (int k = 0; k < 3; ++k)
    if (!(s.box.lengths(k) > 0.0)) fail("box", "lengths must be > 0");
  double default_radius = 0.0;
  if (j.contains("radius")) default_radius = number(j["radius"], "radius");
  if (!j.contains("fibres") || !j["fibres"].is_array() || j["fibres"].empty())
    fail("fibres", "expected a non-empty list of fibres");
  const double tolerance = 1e-9 * s.box.lengths.maxCoeff();
  for (std::size_t i = 0; i < j["fibres"].size(); ++i) {
    const auto& f = j["fibres"][i];
    const std::string where = fmt::format("fibres[{}]", i);
    if (!f.is_object()) fail(where, "expected an object with points and radius");
    sample::SampleFibre fibre;
    fibre.radius = f.contains("radius") ? number(f["radius"], where + ".radius") : default_radius;
    if (!(fibre.radius > 0.0))
      fail(where + ".radius", "must be > 0 (give it here or as the top-level radius)");
    if (!f.contains("points") || !f["points"].is_array() || f["points"].size() < 2)
      fail(where + ".points", "expected at least 2 points [x, y, z]");
    for (std::size_t k = 0; k < f["points"].size(); ++k) {
      const Vec3 x = vec3(f["points"][k], fmt::format("{}.points[{}]", where, k));
      for (int c = 0; c < 3; ++c)
        if (x(c) < -tolerance || x(c) > s.box.lengths(c) + tolerance)
          fail(fmt::format("{}.points[{}]", where, k),
               fmt::format("{} = {} is outside the box [0, {}]", kAxes[c], x(c), s.box.lengths(c)));
      if (k > 0 && (x - fibre.points.back()).norm() == 0.0)
        fail(fmt::format("{}.points[{}]", where, k), "repeats the previous point");
      fibre.points.push_back(x);
    }
    if (f.contains("elements")) {
      const auto& e = f["elements"];
      if (!e.is_number_integer() || e.get<long long>() < 1)
        fail(where + ".elements", "must be an integer >= 1");
      fibre.elements = e.get<int>();
    } else {
      fibre.elements =
          sample::elements_for(fibre.points, element_length_radii * fibre.radius, INFINITY);
    }
    if (f.contains("line_start")) fibre.line_start = number(f["line_start"], where + ".line_start");
    try {
      const model::FibreModel mesh({{fibre.points, fibre.elements, fibre.radius}},
                                   beam::Material{});
    } catch (const std::invalid_argument&) {
      fail(where + ".points", "the centreline turns back on itself");
    }
    s.fibres.push_back(std::move(fibre));
  }
  if (j.contains("pairs")) {
    if (!j["pairs"].is_array()) fail("pairs", "expected a list");
    const int n = static_cast<int>(s.fibres.size());
    std::vector<int> used(2 * s.fibres.size(), 0);
    for (std::size_t i = 0; i < j["pairs"].size(); ++i) {
      const auto& p = j["pairs"][i];
      const std::string where = fmt::format("pairs[{}]", i);
      sample::EndPair pair;
      if (!p.is_object() || !p.contains("axis") || !p.contains("a") || !p.contains("b"))
        fail(where, "expected {axis: x|y|z, a: {fibre, end}, b: {fibre, end}}");
      const std::string axis = p["axis"].is_string() ? p["axis"].get<std::string>() : "";
      if (axis != "x" && axis != "y" && axis != "z") fail(where + ".axis", "must be x, y or z");
      pair.axis = axis[0] - 'x';
      for (const char* side : {"a", "b"}) {
        const auto& e = p[side];
        sample::FibreEnd end;
        if (!e.is_object() || !e.contains("fibre") || !e.contains("end") ||
            !e["fibre"].is_number_integer())
          fail(where + "." + side, "expected {fibre: index, end: start|end}");
        end.fibre = e["fibre"].get<int>();
        if (end.fibre < 0 || end.fibre >= n)
          fail(where + "." + side + ".fibre",
               fmt::format("fibre {} does not exist (0..{})", end.fibre, n - 1));
        if (e["end"] != "start" && e["end"] != "end")
          fail(where + "." + side + ".end", "must be start or end");
        end.end = e["end"] == "end" ? 1 : 0;
        if (used[static_cast<std::size_t>(2 * end.fibre + end.end)]++)
          fail(where + "." + side, "this end is already paired");
        (side[0] == 'a' ? pair.a : pair.b) = end;
      }
      if (pair.a.end == pair.b.end)
        fail(where, "a pair joins the end of one fibre to the start of another (the line goes on "
                    "through the face); here both are " +
                        std::string(pair.a.end ? "ends" : "starts"));
      auto position = [&](const sample::FibreEnd& e) {
        const auto& pts = s.fibres[static_cast<std::size_t>(e.fibre)].points;
        return e.end ? pts.back() : pts.front();
      };
      const Vec3 xa = position(pair.a), xb = position(pair.b);
      if (std::abs(xa(pair.axis) - s.box.lengths(pair.axis)) > tolerance ||
          std::abs(xb(pair.axis)) > tolerance)
        fail(where, fmt::format("end a must lie on the face {0} = {1} and end b on {0} = 0", axis,
                                s.box.lengths(pair.axis)));
      Vec3 d = xa - xb;
      d(pair.axis) = 0.0;
      if (d.norm() > 1e3 * tolerance)
        fail(where, "the two ends are not at the same place on opposite faces");
      s.pairs.push_back(pair);
    }
  }
  return s;
}

nlohmann::json stats_to_json(const sample::Sample& s, const sample::SampleStats& st) {
  nlohmann::json j;
  j["fibres"] = st.fibres;
  j["elements"] = st.elements;
  j["volume_fraction"] = st.volume_fraction;
  if (s.parameters) j["volume_fraction_target"] = s.parameters->volume_fraction;
  j["fibre_length"] = {{"mean", st.length_mean},
                       {"min", st.length_min},
                       {"max", st.length_max},
                       {"std", st.length_std}};
  j["crimp"] = {{"definition", "contour length / end-to-end distance, per fibre"},
                {"mean", st.crimp_mean},
                {"std", st.crimp_std},
                {"min", st.crimp_min},
                {"max", st.crimp_max}};
  nlohmann::json tensor = nlohmann::json::array();
  for (int r = 0; r < 3; ++r)
    tensor.push_back({st.orientation(r, 0), st.orientation(r, 1), st.orientation(r, 2)});
  j["orientation_tensor"] = tensor;
  j["orientation_eigenvalues"] = vec(st.orientation_eigenvalues);
  j["min_surface_distance"] = std::isfinite(st.min_surface_distance)
                                  ? nlohmann::json(st.min_surface_distance)
                                  : nlohmann::json(nullptr);
  j["near_distance"] = st.near_distance;
  j["near_pairs"] = st.near_pairs;
  j["paired_ends"] = st.paired_ends;
  j["unpaired_ends"] = st.unpaired_ends;
  if (s.parameters) {
    const auto& r = s.report;
    j["generation"] = {{"seed", s.parameters->seed},
                       {"segments", r.spans},
                       {"redraws", r.redraws},
                       {"redraws_too_close", r.too_close},
                       {"redraws_too_curved", r.too_curved},
                       {"redraws_too_short", r.too_short},
                       {"backtracks", r.backtracks},
                       {"refined_fibres", r.refined_fibres},
                       {"line_length", r.line_length},
                       {"target_length", r.target_length}};
  }
  return j;
}

sample::SampleStats write_sample_outputs(const std::string& directory, const sample::Sample& sample,
                                         double near_distance_radii) {
  const std::filesystem::path dir(directory);
  double r_max = 0.0;
  for (const auto& f : sample.fibres) r_max = std::max(r_max, f.radius);
  const sample::SampleStats stats = sample::compute_stats(sample, near_distance_radii * r_max);
  write_text_atomically((dir / "sample.json").string(), sample_to_json(sample).dump(1) + "\n");
  write_text_atomically((dir / "sample_stats.json").string(),
                        stats_to_json(sample, stats).dump(2) + "\n");
  const model::FibreModel mesh(sample::fibre_geometries(sample), beam::Material{});
  write_vtp((dir / "sample.vtp").string(), fibre_poly_data(mesh, mesh.reference()));
  return stats;
}

std::string stats_summary(const sample::Sample& s, const sample::SampleStats& st) {
  std::ostringstream out;
  out << fmt::format("{} fibres, {} elements, volume fraction {:.5f}", st.fibres, st.elements,
                     st.volume_fraction);
  if (s.parameters) out << fmt::format(" (target {:.5f})", s.parameters->volume_fraction);
  out << fmt::format("\nfibre length: mean {:.4g}, min {:.4g}, max {:.4g}", st.length_mean,
                     st.length_min, st.length_max);
  out << fmt::format("\ncrimp (contour / end-to-end): mean {:.4f}, std {:.4f}", st.crimp_mean,
                     st.crimp_std);
  out << fmt::format("\norientation tensor eigenvalues: {:.3f} {:.3f} {:.3f}",
                     st.orientation_eigenvalues(0), st.orientation_eigenvalues(1),
                     st.orientation_eigenvalues(2));
  out << fmt::format(
      "\nsmallest gap between fibre surfaces: {:.4g}; fibre pairs closer than {:.4g}: {}",
      st.min_surface_distance, st.near_distance, st.near_pairs);
  out << fmt::format("\nends: {} paired, {} unpaired", st.paired_ends, st.unpaired_ends);
  return out.str();
}

} // namespace entangle::io

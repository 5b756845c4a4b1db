// Benchmarks of contact detection and contact assembly on the paper's material (radius
// 0.015, volume fraction 2%, bending amplitude 90 degrees) in boxes holding 50 to 5000 fibres.
// Detection runs on the stress-free sample with a proximity of 5 radii, so that the zones are
// as many as in a moderately compressed sample.
#include <benchmark/benchmark.h>

#include <cmath>
#include <map>
#include <memory>

#include "entangle/contact/contact_set.hpp"
#include "entangle/contact/detection.hpp"
#include "entangle/sample/sample.hpp"

namespace {

using namespace entangle;

struct Fixture {
  sample::Sample sample;
  std::unique_ptr<model::FibreModel> model;
};

/// One sample per size, generated once.
const Fixture& fixture(int fibres) {
  static std::map<int, std::unique_ptr<Fixture>> cache;
  auto& slot = cache[fibres];
  if (!slot) {
    sample::SampleParameters p;
    // The paper's box holds about 47 fibres. The number of fibres (pieces of the line between
    // two faces) grows as the box's face area at a fixed volume fraction: the line's length
    // grows as the volume, the length of a piece as the side.
    const double side = std::sqrt(fibres / 47.0);
    p.box = Vec3::Constant(side);
    p.seed = 1;
    slot = std::make_unique<Fixture>();
    slot->sample = sample::generate_sample(p);
    slot->model = std::make_unique<model::FibreModel>(sample::fibre_geometries(slot->sample),
                                                      beam::Material{1e4, 0.3});
  }
  return *slot;
}

contact::DetectionSettings wide(double proximity = 5.0) {
  contact::DetectionSettings s;
  s.proximity = proximity;
  return s;
}

/// Arguments: fibres, proximity in radii.
void BM_Detection(benchmark::State& state) {
  const Fixture& f = fixture(static_cast<int>(state.range(0)));
  const auto settings = wide(static_cast<double>(state.range(1)));
  std::size_t zones = 0, elements = 0;
  for (auto _ : state) {
    const auto d = contact::detect_contacts(*f.model, f.model->reference(), f.sample.box, settings);
    zones = d.zones.size();
    elements = d.elements.size();
    benchmark::DoNotOptimize(d.elements.data());
  }
  state.counters["fibres"] = static_cast<double>(f.sample.fibres.size());
  state.counters["segments"] = static_cast<double>(f.model->elements().size());
  state.counters["zones"] = static_cast<double>(zones);
  state.counters["contact_elements"] = static_cast<double>(elements);
  state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(f.model->elements().size()));
}
BENCHMARK(BM_Detection)
    ->ArgsProduct({{50, 200, 1000, 5000}, {1, 5}})
    ->ArgNames({"fibres", "proximity"})
    ->Unit(benchmark::kMillisecond);

void BM_ContactKernels(benchmark::State& state) {
  const Fixture& f = fixture(static_cast<int>(state.range(0)));
  contact::ContactParameters parameters;
  parameters.enabled = true;
  parameters.detection = wide();
  contact::ContactSet set(parameters, 150.0);
  set.rebuild(*f.model, f.model->reference(), f.sample.box);
  const VecX& x = f.model->reference();
  const auto& elements = f.model->elements();
  for (auto _ : state) {
    double sum = 0.0;
    for (std::size_t k = 0; k < set.contacts().size(); ++k) {
      contact::ContactVector q;
      const auto& g = set.contacts()[k].geometry;
      for (int side = 0; side < 2; ++side) {
        const auto& e = elements[static_cast<std::size_t>(side == 0 ? g.element_i : g.element_j)];
        for (int m = 0; m < 9; ++m) {
          q(18 * side + m) = x(model::dof_index(e.node_a, m));
          q(18 * side + 9 + m) = x(model::dof_index(e.node_b, m));
        }
      }
      // Pressed by a tenth of a radius, so that every element computes force and tangent.
      contact::ContactInput in =
          set.input(static_cast<int>(k), q, q, f.sample.box.lengths, f.sample.box.lengths);
      in.offset_j += 0.1 * 0.015 * in.normal;
      const auto out = contact::contact_element(in, true);
      sum += out.stiffness(0, 0);
    }
    benchmark::DoNotOptimize(sum);
  }
  state.counters["contact_elements"] = static_cast<double>(set.contacts().size());
  state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(set.contacts().size()));
}
BENCHMARK(BM_ContactKernels)->Arg(50)->Arg(1000)->Unit(benchmark::kMillisecond);

/// A contact set built again from the elements and zones it holds, as at every increment: the
/// detection, each new zone matched to its former self (penalty, normals) and each new element
/// to the nearest former one of its zone (friction history). On the sample as a run has it,
/// its fibres tied across the box faces into one line. Argument: fibres.
void BM_ContactSetBuild(benchmark::State& state) {
  const int fibres = static_cast<int>(state.range(0));
  static std::map<int, std::unique_ptr<model::FibreModel>> linked;
  const Fixture& f = fixture(fibres);
  auto& model = linked[fibres];
  if (!model)
    model = std::make_unique<model::FibreModel>(sample::fibre_geometries(f.sample),
                                                beam::Material{1e4, 0.3},
                                                sample::fibre_links(f.sample));
  contact::ContactParameters parameters;
  parameters.enabled = true;
  parameters.detection = wide();
  contact::ContactSet set(parameters, 150.0);
  set.build(*model, model->reference(), f.sample.box);
  for (auto _ : state) set.build(*model, model->reference(), f.sample.box);
  state.counters["zones"] = static_cast<double>(set.zones().size());
  state.counters["contact_elements"] = static_cast<double>(set.contacts().size());
}
BENCHMARK(BM_ContactSetBuild)->Arg(50)->Arg(1000)->Arg(5000)->Unit(benchmark::kMillisecond);

} // namespace

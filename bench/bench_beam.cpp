// Benchmarks of the beam element kernel, of the assembly of the residual and tangent, and of
// one Newton iteration (assembly + CHOLMOD factorization + solve) on 10^5 elements.
// What each one measures and the figures: docs/performance.md. Rerun: bash bench/run_benchmarks.sh
#include <benchmark/benchmark.h>
#include <omp.h>

#include <chrono>
#include <cmath>
#include <fstream>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "entangle/beam/beam_element.hpp"
#include "entangle/core/version.hpp"
#include "entangle/geometry/rotation.hpp"
#include "entangle/model/boundary.hpp"
#include "entangle/model/fibre_model.hpp"
#include "entangle/model/fibre_problem.hpp"
#include "entangle/solver/linear_solver.hpp"

namespace {

using namespace entangle;

// ---------------------------------------------------------------------------------------------
// (a) The element kernel on one deformed, curved and twisted element.

/// A curved, twisted reference element (as in the unit tests): nodes off a straight line,
/// directors perpendicular to the node tangents, a small reference twist.
beam::ElementVector curved_reference(double length) {
  beam::ElementVector q;
  const Vec3 xa(0.0, 0.0, 0.0);
  const Vec3 xb(length, 0.2 * length, 0.05 * length);
  const Vec3 ta = Vec3(1.0, 0.1, 0.0).normalized();
  const Vec3 tb = Vec3(1.0, 0.3, 0.1).normalized();
  const Vec3 g1a = geometry::any_perpendicular(ta);
  const Vec3 g1b = geometry::parallel_transport(g1a, ta, tb);
  const Vec3 twist_b = geometry::rotation_matrix(0.05 * tb) * g1b;
  q << xa, g1a, ta.cross(g1a), xb, twist_b, tb.cross(twist_b);
  return q;
}

/// A fixed large deformation of `ref`: a rotation and perturbations of every unknown
/// (stretch, bending, section stretch and shear).
beam::ElementVector deformed_element(const beam::ElementVector& ref) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  beam::ElementVector q = ref;
  const Mat3 rot = geometry::rotation_matrix(Vec3(0.4, -0.7, 0.3));
  for (int a = 0; a < 6; ++a) q.segment<3>(3 * a) = rot * q.segment<3>(3 * a);
  const double length = (ref.segment<3>(9) - ref.segment<3>(0)).norm();
  for (int i = 0; i < 18; ++i) q(i) += 0.05 * u(rng) * ((i % 9) < 3 ? length : 1.0);
  return q;
}

void BM_ElementKernel(benchmark::State& state, beam::Need need) {
  const beam::ElementVector ref = curved_reference(0.1);
  const beam::ElementVector q = deformed_element(ref);
  const beam::Material material{2.0e5, 0.3};
  const std::vector<beam::SectionPoint>& rule = beam::default_section_rule();
  for (auto _ : state) {
    beam::ElementOutput out = beam::beam_element(ref, q, 0.02, material, need, rule);
    benchmark::DoNotOptimize(out);
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations()); // items = elements
}
BENCHMARK_CAPTURE(BM_ElementKernel, force, beam::Need::force)->MinTime(1.0);
BENCHMARK_CAPTURE(BM_ElementKernel, tangent, beam::Need::tangent)->MinTime(1.0);

/// The kernel as the assembly calls it: the reference part computed once (with the material's
/// elasticity, or without: `cached`), the output kept from one call to the next.
void BM_ElementKernelFromReference(benchmark::State& state, beam::Need need, bool cached) {
  const beam::ElementVector ref = curved_reference(0.1);
  const beam::ElementVector q = deformed_element(ref);
  const beam::Material material{2.0e5, 0.3};
  const beam::ElementReference reference =
      cached ? beam::element_reference(ref, 0.02, material) : beam::element_reference(ref, 0.02);
  beam::ElementOutput out;
  for (auto _ : state) {
    beam::beam_element(reference, q, material, need, out);
    benchmark::DoNotOptimize(out);
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations()); // items = elements
}
BENCHMARK_CAPTURE(BM_ElementKernelFromReference, force, beam::Need::force, false)->MinTime(1.0);
BENCHMARK_CAPTURE(BM_ElementKernelFromReference, force_cached, beam::Need::force, true)
    ->MinTime(1.0);
BENCHMARK_CAPTURE(BM_ElementKernelFromReference, tangent, beam::Need::tangent, false)->MinTime(1.0);
BENCHMARK_CAPTURE(BM_ElementKernelFromReference, tangent_cached, beam::Need::tangent, true)
    ->MinTime(1.0);

// ---------------------------------------------------------------------------------------------
// The 10^5-element model: 1000 gently curved fibres of 100 elements, each clamped at its first
// node, in a deformed state (stretched, bent and twisted off the reference) so that the
// forces are non-zero and the tangent carries its geometric part.

constexpr int kFibres = 1000;
constexpr int kElementsPerFibre = 100;
constexpr int kElements = kFibres * kElementsPerFibre;
constexpr double kFibreLength = 1.0;
constexpr double kFibreRadius = 0.005;

/// Planar arcs of radius 2 L (angle 0.5 rad) on a 40 x 25 grid in the (y, z) plane.
std::vector<model::FibreGeometry> fibre_geometries() {
  std::vector<model::FibreGeometry> fibres;
  fibres.reserve(kFibres);
  const double arc_radius = 2.0 * kFibreLength;
  for (int i = 0; i < kFibres; ++i) {
    model::FibreGeometry f;
    f.elements = kElementsPerFibre;
    f.radius = kFibreRadius;
    const Vec3 origin(0.0, 0.05 * (i % 40), 0.05 * (i / 40));
    for (int k = 0; k <= kElementsPerFibre; ++k) {
      const double angle = (kFibreLength / arc_radius) * k / kElementsPerFibre;
      f.points.push_back(origin + arc_radius * Vec3(std::sin(angle), 1.0 - std::cos(angle), 0.0));
    }
    fibres.push_back(std::move(f));
  }
  return fibres;
}

/// Every unknown of the first node of each fibre held at its reference value.
std::vector<model::NodeCondition> clamps(const model::FibreModel& model) {
  std::vector<model::NodeCondition> conditions;
  for (const model::Fibre& f : model.fibres()) {
    model::NodeCondition c;
    c.node = f.first_node;
    c.prescribed.fill(true);
    conditions.push_back(c);
  }
  return conditions;
}

/// Free unknowns of a deformed state: about the clamped node, node k of a fibre is rotated by
/// R(s) = exp(s / L omega) (bending about two axes and twist) and its offset stretched by 1 %.
/// Tension dominates so that the tangent stays positive definite and CHOLMOD factorizes it (a
/// bent state off equilibrium with less stretch gives an indefinite tangent, and the solver
/// then falls back to UMFPACK LU, which these benchmarks do not measure).
VecX deformed_unknowns(const model::FibreModel& model, const model::BoundaryConditions& boundary) {
  VecX x = model.reference();
  const VecX& ref = model.reference();
  for (std::size_t fi = 0; fi < model.fibres().size(); ++fi) {
    const model::Fibre& f = model.fibres()[fi];
    const Vec3 omega = (1.0 + 0.1 * static_cast<double>(fi % 7)) * Vec3(0.005, 0.01, 0.002);
    const Vec3 x0 = ref.segment<3>(model::dof_index(f.first_node, 0));
    for (int k = 0; k < f.n_nodes; ++k) {
      const int node = f.first_node + k;
      const double s = f.arc_length[static_cast<std::size_t>(k)] / f.arc_length.back();
      const Mat3 rot = geometry::rotation_matrix(s * omega);
      const int d = model::dof_index(node, 0);
      x.segment<3>(d) = x0 + 1.01 * (rot * (ref.segment<3>(d) - x0));
      x.segment<3>(d + 3) = rot * ref.segment<3>(d + 3);
      x.segment<3>(d + 6) = rot * ref.segment<3>(d + 6);
    }
  }
  VecX u(boundary.n_free());
  for (int d = 0; d < model.n_dofs(); ++d) {
    const int f = boundary.free_index()[static_cast<std::size_t>(d)];
    if (f >= 0) u(f) = x(d);
  }
  return u;
}

/// The model, its problem, the deformed state and (on first use) its tangent and residual.
struct Assembly {
  model::FibreModel model{fibre_geometries(), beam::Material{}};
  model::BoundaryConditions boundary{model, clamps(model)};
  model::FibreProblem problem{model, boundary};
  VecX u = deformed_unknowns(model, boundary);
  solver::SparseMatrix tangent;
  VecX residual;

  Assembly() {
    const solver::Evaluation ev =
        problem.evaluate(u, 1.0, solver::EvaluationRequest{true, nullptr});
    tangent = *ev.tangent;
    residual = ev.residual;
  }
};

Assembly& assembly() {
  static const std::unique_ptr<Assembly> instance = std::make_unique<Assembly>();
  return *instance;
}

void add_model_counters(benchmark::State& state, const Assembly& a) {
  state.counters["elements"] = static_cast<double>(a.model.elements().size());
  state.counters["unknowns"] = static_cast<double>(a.problem.size());
  state.counters["nnz"] = static_cast<double>(a.tangent.nonZeros());
}

/// Sets the OpenMP thread count for the life of a benchmark, then restores it.
class ThreadScope {
public:
  explicit ThreadScope(int threads) : previous_(omp_get_max_threads()) {
    omp_set_num_threads(threads);
  }
  ~ThreadScope() { omp_set_num_threads(previous_); }
  ThreadScope(const ThreadScope&) = delete;
  ThreadScope& operator=(const ThreadScope&) = delete;

private:
  int previous_;
};

// ---------------------------------------------------------------------------------------------
// (b) Assembly: FibreProblem::evaluate (kernels in parallel, ordered serial scatter) with or
// without the tangent, on 1 and 2 threads.

void BM_Assembly(benchmark::State& state) {
  Assembly& a = assembly();
  const ThreadScope threads(static_cast<int>(state.range(0)));
  const solver::EvaluationRequest request{state.range(1) != 0, nullptr};
  for (auto _ : state) {
    solver::Evaluation ev = a.problem.evaluate(a.u, 1.0, request);
    benchmark::DoNotOptimize(ev.residual.data());
    benchmark::DoNotOptimize(ev.tangent);
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * kElements); // items = elements
  add_model_counters(state, a);
}
BENCHMARK(BM_Assembly)
    ->ArgNames({"threads", "tangent"})
    ->Args({1, 0})
    ->Args({2, 0})
    ->Args({1, 1})
    ->Args({2, 1})
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond)
    ->MinTime(3.0);

// ---------------------------------------------------------------------------------------------
// (c) The linear algebra of a Newton iteration on the assembled tangent, and a whole iteration.

/// Fails the benchmark when CHOLMOD rejected the tangent (UMFPACK fallback): the figures would
/// then not be those of the Cholesky path.
bool check_cholesky(benchmark::State& state, bool ok, const solver::LinearSolver& linear) {
  if (!ok || linear.last_method() != "cholmod-supernodal") {
    state.SkipWithError(("tangent not factorized by CHOLMOD: " + linear.last_method()).c_str());
    return false;
  }
  return true;
}

/// First factorization: a new solver each time, so symbolic analysis (ordering, supernodes) +
/// numeric factorization.
void BM_FactorizeFirst(benchmark::State& state) {
  Assembly& a = assembly();
  std::unique_ptr<solver::LinearSolver> linear;
  for (auto _ : state) {
    state.PauseTiming();
    linear.reset(); // frees the previous factor outside the timing
    linear = solver::make_direct_solver();
    state.ResumeTiming();
    const bool ok = linear->factorize(a.tangent);
    if (!check_cholesky(state, ok, *linear)) break;
  }
  add_model_counters(state, a);
}
BENCHMARK(BM_FactorizeFirst)->UseRealTime()->Unit(benchmark::kMillisecond)->Iterations(4);

/// Refactorization with the same pattern: numeric factorization only (plus the library's
/// pattern-signature check).
void BM_Refactorize(benchmark::State& state) {
  Assembly& a = assembly();
  const std::unique_ptr<solver::LinearSolver> linear = solver::make_direct_solver();
  if (!check_cholesky(state, linear->factorize(a.tangent), *linear)) return;
  for (auto _ : state) {
    const bool ok = linear->factorize(a.tangent);
    if (!check_cholesky(state, ok, *linear)) break;
  }
  add_model_counters(state, a);
}
BENCHMARK(BM_Refactorize)->UseRealTime()->Unit(benchmark::kMillisecond)->MinTime(2.0);

/// Forward and back substitution with the factor.
void BM_Solve(benchmark::State& state) {
  Assembly& a = assembly();
  const std::unique_ptr<solver::LinearSolver> linear = solver::make_direct_solver();
  if (!check_cholesky(state, linear->factorize(a.tangent), *linear)) return;
  const VecX rhs = -a.residual;
  for (auto _ : state) {
    VecX du = linear->solve(rhs);
    benchmark::DoNotOptimize(du.data());
    benchmark::ClobberMemory();
  }
  add_model_counters(state, a);
}
BENCHMARK(BM_Solve)->UseRealTime()->Unit(benchmark::kMillisecond)->MinTime(1.0);

/// One Newton iteration as the driver does it: evaluate residual + tangent, factorize, solve
/// for the correction, update the unknowns (from the same state every time). Arg first = 1: a
/// new solver each iteration (the first iteration of a run: symbolic + numeric); first = 0:
/// the pattern is known (every later iteration: numeric only). Threads: OpenMP threads of the
/// assembly. Counters: milliseconds per iteration in each phase.
void BM_NewtonIteration(benchmark::State& state) {
  using clock = std::chrono::steady_clock;
  Assembly& a = assembly();
  const ThreadScope threads(static_cast<int>(state.range(1)));
  const bool first = state.range(0) != 0;
  std::unique_ptr<solver::LinearSolver> linear = solver::make_direct_solver();
  if (!first && !check_cholesky(state, linear->factorize(a.tangent), *linear)) return;
  const solver::EvaluationRequest request{true, nullptr};
  double assemble_s = 0.0;
  double factorize_s = 0.0;
  double solve_s = 0.0;
  VecX u_next;
  for (auto _ : state) {
    if (first) {
      state.PauseTiming();
      linear.reset();
      linear = solver::make_direct_solver();
      state.ResumeTiming();
    }
    const auto t0 = clock::now();
    const solver::Evaluation ev = a.problem.evaluate(a.u, 1.0, request);
    const auto t1 = clock::now();
    const bool ok = linear->factorize(*ev.tangent);
    const auto t2 = clock::now();
    if (!check_cholesky(state, ok, *linear)) break;
    u_next = a.u + linear->solve(-ev.residual);
    const auto t3 = clock::now();
    benchmark::DoNotOptimize(u_next.data());
    benchmark::ClobberMemory();
    assemble_s += std::chrono::duration<double>(t1 - t0).count();
    factorize_s += std::chrono::duration<double>(t2 - t1).count();
    solve_s += std::chrono::duration<double>(t3 - t2).count();
  }
  state.counters["assemble_ms"] =
      benchmark::Counter(1e3 * assemble_s, benchmark::Counter::kAvgIterations);
  state.counters["factorize_ms"] =
      benchmark::Counter(1e3 * factorize_s, benchmark::Counter::kAvgIterations);
  state.counters["solve_ms"] =
      benchmark::Counter(1e3 * solve_s, benchmark::Counter::kAvgIterations);
  add_model_counters(state, a);
}
BENCHMARK(BM_NewtonIteration)
    ->ArgNames({"first", "threads"})
    ->Args({1, 1})
    ->Args({0, 1})
    ->Args({1, 2})
    ->Args({0, 2})
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond)
    ->Iterations(6);

/// The "model name" line of /proc/cpuinfo (empty where there is none).
std::string cpu_model() {
  std::ifstream in("/proc/cpuinfo");
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("model name", 0) == 0) {
      const std::size_t colon = line.find(':');
      return colon == std::string::npos ? line : line.substr(colon + 2);
    }
  }
  return {};
}

} // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::AddCustomContext("entangle_version", entangle::version());
  benchmark::AddCustomContext("entangle_commit", entangle::git_commit());
#ifdef ENTANGLE_BUILD_TYPE
  benchmark::AddCustomContext("entangle_build_type", ENTANGLE_BUILD_TYPE);
#endif
  benchmark::AddCustomContext("compiler", __VERSION__);
  benchmark::AddCustomContext("cpu_model", cpu_model());
  benchmark::AddCustomContext("omp_max_threads", std::to_string(omp_get_max_threads()));
  benchmark::AddCustomContext("model", std::to_string(kFibres) + " fibres x " +
                                           std::to_string(kElementsPerFibre) +
                                           " elements, clamped at one end, deformed");
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}

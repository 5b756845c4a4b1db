// Unit tests of the fibre assembly: meshing, reference frames, boundary conditions, and the
// bitwise independence of the assembled residual and tangent from the thread count.
#include <gtest/gtest.h>
#include <omp.h>
#include <spdlog/sinks/ostream_sink.h>
#include <spdlog/spdlog.h>

#include <cmath>
#include <random>
#include <sstream>

#include "entangle/model/boundary.hpp"
#include "entangle/model/fibre_model.hpp"
#include "entangle/model/fibre_problem.hpp"

namespace entangle::model {
namespace {

TEST(FibreModel, MeshesPolylinesWithOrthonormalTwistFreeFrames) {
  const std::vector<Vec3> polyline{{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {1, 1, 2}};
  const FibreModel model({{polyline, 8, 0.05}, {{{0, 0, 1}, {0, 2, 1}}, 3, 0.02}},
                         beam::Material{});
  ASSERT_EQ(model.n_nodes(), 9 + 4);
  ASSERT_EQ(model.elements().size(), 8u + 3u);
  const Fibre& f = model.fibres()[0];
  EXPECT_NEAR(f.arc_length.back(), 4.0, 1e-14);
  const VecX& ref = model.reference();
  for (int node = 0; node < model.n_nodes(); ++node) {
    const Vec3 g1 = ref.segment<3>(dof_index(node, 3));
    const Vec3 g2 = ref.segment<3>(dof_index(node, 6));
    EXPECT_NEAR(g1.norm(), 1.0, 1e-14);
    EXPECT_NEAR(g2.norm(), 1.0, 1e-14);
    EXPECT_NEAR(g1.dot(g2), 0.0, 1e-14);
  }
  // Nodes equally spaced in arc length: node 2 of fibre 0 is at the first corner.
  EXPECT_LT((ref.segment<3>(dof_index(2, 0)) - Vec3(1, 0, 0)).norm(), 1e-14);
  // The second fibre starts at node 9 with g1 = x (the axis least aligned with y).
  EXPECT_LT((ref.segment<3>(dof_index(9, 3)) - Vec3(1, 0, 0)).norm(), 1e-14);
  EXPECT_EQ(model.fibre_of_node(9), 1);
}

TEST(BoundaryConditions, PrescribedValuesAndFreeNumbering) {
  const FibreModel model({{{{0, 0, 0}, {1, 0, 0}}, 2, 0.01}}, beam::Material{});
  NodeCondition clamp;
  clamp.node = 0;
  clamp.prescribed.fill(true);
  NodeCondition end;
  end.node = 2;
  end.prescribed[1] = true; // y
  end.displacement = Vec3(0, 0.5, 0);
  for (int k = 3; k < 9; ++k) end.prescribed[static_cast<std::size_t>(k)] = true;
  end.rotation = Vec3(0.5 * 3.141592653589793, 0, 0);
  const BoundaryConditions bc(model, {clamp, end});
  EXPECT_EQ(bc.n_free(), 27 - 9 - 7);
  VecX x = model.reference();
  bc.apply_prescribed(0.5, model.reference(), x);
  EXPECT_DOUBLE_EQ(x(dof_index(2, 1)), 0.25);
  // Half of a quarter turn about x: g1 = y turns towards z by 45 degrees.
  EXPECT_NEAR(x(dof_index(2, 4)), std::sqrt(0.5), 1e-15);
  EXPECT_NEAR(x(dof_index(2, 5)), std::sqrt(0.5), 1e-15);
  EXPECT_THROW(BoundaryConditions(model, {clamp, clamp}), std::invalid_argument);
}

TEST(BoundaryConditions, RampsSequenceTheLoads) {
  const FibreModel model({{{{0, 0, 0}, {1, 0, 0}}, 2, 0.01}}, beam::Material{});
  NodeCondition c;
  c.node = 2;
  c.prescribed[0] = true;
  c.displacement = Vec3(0.4, 0, 0);
  c.ramp_start = 0.25;
  c.ramp_end = 0.75;
  NodeCondition f;
  f.node = 1;
  f.force = Vec3(0, 0, -2);
  f.ramp_end = 0.5;
  const BoundaryConditions bc(model, {c, f});
  VecX x = model.reference();
  bc.apply_prescribed(0.2, model.reference(), x);
  EXPECT_EQ(x(dof_index(2, 0)), 1.0); // not started
  bc.apply_prescribed(0.5, model.reference(), x);
  EXPECT_DOUBLE_EQ(x(dof_index(2, 0)), 1.2); // half way
  bc.apply_prescribed(0.9, model.reference(), x);
  EXPECT_DOUBLE_EQ(x(dof_index(2, 0)), 1.4); // done, held
  EXPECT_DOUBLE_EQ(bc.external_force(0.25, model.n_dofs())(dof_index(1, 2)), -1.0);
  EXPECT_DOUBLE_EQ(bc.external_force(0.8, model.n_dofs())(dof_index(1, 2)), -2.0);
}

TEST(FibreProblem, AssemblyIsBitwiseIndependentOfThreads) {
  // 1500 elements: more than one block of parallel kernels.
  std::vector<FibreGeometry> fibres;
  for (int f = 0; f < 15; ++f)
    fibres.push_back({{Vec3(0, 0.1 * f, 0), Vec3(1, 0.1 * f, 0.2)}, 100, 0.01});
  const FibreModel model(fibres, beam::Material{1e4, 0.3});
  std::vector<NodeCondition> conditions;
  for (const auto& f : model.fibres()) {
    NodeCondition c;
    c.node = f.first_node;
    c.prescribed.fill(true);
    conditions.push_back(c);
  }
  const BoundaryConditions bc(model, conditions);
  FibreProblem problem(model, bc);
  std::mt19937 rng(1);
  std::normal_distribution<double> noise(0.0, 1e-3);
  VecX u = problem.initial_unknowns();
  for (int i = 0; i < u.size(); ++i) u(i) += noise(rng);
  const int saved = omp_get_max_threads();
  omp_set_num_threads(1);
  const solver::Evaluation one = problem.evaluate(u, 1.0, {true, nullptr});
  const solver::SparseMatrix tangent_one = *one.tangent;
  omp_set_num_threads(2);
  const solver::Evaluation two = problem.evaluate(u, 1.0, {true, nullptr});
  omp_set_num_threads(saved);
  ASSERT_GT(one.residual.norm(), 0.0);
  EXPECT_EQ((one.residual - two.residual).cwiseAbs().maxCoeff(), 0.0);
  ASSERT_EQ(tangent_one.nonZeros(), two.tangent->nonZeros());
  for (Eigen::Index k = 0; k < tangent_one.nonZeros(); ++k)
    ASSERT_EQ(tangent_one.valuePtr()[k], two.tangent->valuePtr()[k]) << "entry " << k;
}

// What the iterative solver is given: the beam pattern is the tangent's pattern without
// contacts (the diagonal included); the coarse basis has three columns a fibre, each free
// centroid unknown in exactly one of them (its fibre's, its axis), none on the directors.
TEST(FibreProblem, BeamPatternAndCoarseBasisForTheIterativeSolver) {
  std::vector<FibreGeometry> fibres;
  for (int f = 0; f < 4; ++f)
    fibres.push_back({{Vec3(0, 0.1 * f, 0), Vec3(1, 0.1 * f, 0.2)}, 6, 0.01});
  const FibreModel model(fibres, beam::Material{1e4, 0.3});
  std::vector<NodeCondition> conditions;
  NodeCondition c; // fibre 0 clamped at its start
  c.node = model.fibres()[0].first_node;
  c.prescribed.fill(true);
  conditions.push_back(c);
  NodeCondition x_held; // fibre 1: x held all along
  for (int a = 0; a < model.fibres()[1].n_nodes; ++a) {
    x_held.node = model.fibres()[1].first_node + a;
    x_held.prescribed = {};
    x_held.prescribed[0] = true;
    conditions.push_back(x_held);
  }
  const BoundaryConditions bc(model, conditions);
  FibreProblem problem(model, bc);
  const solver::Evaluation ev = problem.evaluate(problem.initial_unknowns(), 1.0, {true, nullptr});
  const solver::SparseMatrix pattern = problem.beam_pattern();
  ASSERT_EQ(pattern.rows(), ev.tangent->rows());
  ASSERT_EQ(pattern.nonZeros(), ev.tangent->nonZeros());
  for (Eigen::Index j = 0; j < pattern.outerSize(); ++j)
    for (int k = pattern.outerIndexPtr()[j]; k < pattern.outerIndexPtr()[j + 1]; ++k)
      ASSERT_EQ(pattern.innerIndexPtr()[k], ev.tangent->innerIndexPtr()[k]) << "column " << j;

  const solver::SparseMatrix basis = problem.coarse_basis();
  EXPECT_EQ(basis.cols(), 3 + 2 + 3 + 3); // fibre 1 has no free x
  VecX count = VecX::Zero(basis.rows());
  for (Eigen::Index j = 0; j < basis.outerSize(); ++j) {
    EXPECT_GT(basis.outerIndexPtr()[j + 1] - basis.outerIndexPtr()[j], 0) << "column " << j;
    for (solver::SparseMatrix::InnerIterator it(basis, j); it; ++it) {
      EXPECT_EQ(it.value(), 1.0);
      count(it.row()) += 1.0;
    }
  }
  const std::vector<int>& dofs = bc.free_dofs();
  for (int i = 0; i < basis.rows(); ++i)
    EXPECT_EQ(count(i), dofs[static_cast<std::size_t>(i)] % kDofsPerNode < 3 ? 1.0 : 0.0)
        << "free unknown " << i;
}

/// Two straight fibres of radius r crossing at right angles with an overlap of a fifth of a
/// radius, their end nodes held.
struct CrossingFibres {
  static constexpr double r = 0.05;
  static std::vector<NodeCondition> held_ends(const FibreModel& model) {
    std::vector<NodeCondition> conditions;
    for (const auto& f : model.fibres())
      for (int node : {f.first_node, f.first_node + f.n_nodes - 1}) {
        NodeCondition c;
        c.node = node;
        c.prescribed.fill(true);
        conditions.push_back(c);
      }
    return conditions;
  }
  const FibreModel model{{{{Vec3(0, 0.5, 0.5), Vec3(1, 0.5, 0.5)}, 10, r},
                          {{Vec3(0.5, 0, 0.5 + 1.8 * r), Vec3(0.5, 1, 0.5 + 1.8 * r)}, 10, r}},
                         beam::Material{1e4, 0.3}};
  const BoundaryConditions bc{model, held_ends(model)};
  /// Contact without friction, its penalty never adapted.
  static contact::ContactParameters frictionless_fixed_penalty() {
    contact::ContactParameters parameters;
    parameters.enabled = true;
    parameters.friction = 0.0;
    parameters.adapt_penalty = false;
    return parameters;
  }
};

// The contact energy that the contact elements' changes add at a fixed configuration
// (FibreProblem::contact_rebuild_energy). Two straight fibres crossing with an overlap of a
// fifth of a radius, held at their ends and never moved: no force does work, so all their
// contact energy is what the elements' changes made. Built at the first increment's start
// (an attempt given up and begun again counts once), stiffened once by the adaptive penalty
// (the overlap is beyond max_penetration), committed: the rebuild energy is the contact
// energy. The next increment's elements, built again at the same state, are the same: it
// stays.
TEST(FibreProblem, CountsTheContactEnergyItsElementsChangesAdd) {
  const CrossingFibres crossing;
  const FibreModel& model = crossing.model;
  const BoundaryConditions& bc = crossing.bc;
  contact::ContactParameters parameters;
  parameters.enabled = true;
  parameters.friction = 0.0;
  FibreProblem problem(model, bc, parameters);
  const VecX u = problem.initial_unknowns();
  problem.begin_increment(u, 0.0, nullptr, 0.5);
  problem.begin_increment(u, 0.0, nullptr, 0.5); // a cut-back: the same increment again
  EXPECT_EQ(problem.adapt(u, 0.5), solver::IncrementalProblem::Verdict::redo)
      << "the penalty raised where the overlap exceeds max_penetration";
  problem.commit(u, 0.5);
  const double contact_energy = problem.elastic_energy() - problem.beam_energy();
  ASSERT_GT(contact_energy, 0.0);
  EXPECT_NEAR(problem.contact_rebuild_energy(), contact_energy, 1e-12 * contact_energy);
  problem.begin_increment(u, 0.5, nullptr, 1.0);
  problem.commit(u, 1.0);
  EXPECT_NEAR(problem.contact_rebuild_energy(), contact_energy, 1e-12 * contact_energy);
  EXPECT_NEAR(problem.elastic_energy() - problem.beam_energy(), contact_energy,
              1e-12 * contact_energy);
}

/// The free unknowns of `crossing` with the second fibre's free nodes moved 0.3 radius along
/// the first.
VecX second_fibre_slid(const CrossingFibres& crossing) {
  VecX x = crossing.model.reference();
  const auto& second = crossing.model.fibres()[1];
  for (int node = second.first_node + 1; node < second.first_node + second.n_nodes - 1; ++node)
    x(dof_index(node, 0)) += 0.3 * CrossingFibres::r;
  return crossing.bc.free_values(x);
}

// contact.max_slide: a converged increment whose elements in contact the fibres slid past by
// more than it is cut back (reject, saying why), except at steps no longer than the problem's
// smallest checked one; within it the elements are built again and the increment solved again
// (contact.follow_slip). The second fibre's free nodes moved 0.3 radius along the first.
TEST(FibreProblem, CutsBackAnIncrementWhoseFibresSlidFarPastTheirContactElements) {
  const CrossingFibres crossing;
  const FibreModel& model = crossing.model;
  const BoundaryConditions& bc = crossing.bc;
  const VecX u0 = bc.free_values(model.reference());
  const VecX u1 = second_fibre_slid(crossing);
  using Verdict = solver::IncrementalProblem::Verdict;
  struct Case {
    double max_slide, min_step;
    Verdict verdict;
  };
  for (const Case& c : {Case{0.2, 0.0, Verdict::reject}, Case{0.5, 0.0, Verdict::redo},
                        Case{0.0, 0.0, Verdict::redo}, Case{0.2, 0.5, Verdict::redo}}) {
    contact::ContactParameters parameters;
    parameters.enabled = true;
    parameters.friction = 0.0;
    parameters.adapt_penalty = false;
    parameters.max_slide = c.max_slide;
    FibreProblem problem(model, bc, parameters);
    problem.set_slide_check(c.min_step);
    problem.begin_increment(u0, 0.0, nullptr, 0.5);
    EXPECT_EQ(problem.adapt(u0, 0.5), Verdict::accept) << "nothing slid";
    EXPECT_EQ(problem.adapt(u1, 0.5), c.verdict)
        << "max_slide " << c.max_slide << ", smallest checked step " << c.min_step;
    if (c.verdict == Verdict::reject) {
      EXPECT_NE(problem.rejection().find("contact.max_slide"), std::string::npos)
          << problem.rejection();
    }
  }
}

// With `-v` (the debug log) a rebuild of the contact elements names the pair of fibres (and
// image) whose contact energy it changed most: where a run's rebuilds add energy, the log
// says where. The second fibre slid 0.3 radius along the first: the rebuild after it.
TEST(FibreProblem, RebuildLogNamesThePairWhoseEnergyChangedMost) {
  const CrossingFibres crossing;
  const FibreModel& model = crossing.model;
  const BoundaryConditions& bc = crossing.bc;
  const VecX u0 = bc.free_values(model.reference());
  const VecX u1 = second_fibre_slid(crossing);
  const contact::ContactParameters parameters = CrossingFibres::frictionless_fixed_penalty();
  FibreProblem problem(model, bc, parameters);
  std::ostringstream log;
  const auto previous = spdlog::default_logger();
  auto logger = std::make_shared<spdlog::logger>(
      "test", std::make_shared<spdlog::sinks::ostream_sink_mt>(log));
  logger->set_level(spdlog::level::debug);
  spdlog::set_default_logger(logger);
  problem.begin_increment(u0, 0.0, nullptr, 0.5);
  const auto verdict = problem.adapt(u1, 0.5);
  spdlog::set_default_logger(previous);
  EXPECT_EQ(verdict, solver::IncrementalProblem::Verdict::redo);
  EXPECT_NE(log.str().find("redo: contact elements built again, fibres slid"), std::string::npos)
      << log.str();
  EXPECT_NE(log.str().find("the contact energy changed most between fibres 0 and 1 (image 0 0 0)"),
            std::string::npos)
      << log.str();
}

// hold_parameters: the contact elements of the last converged increment through the next
// attempts, until the next commit. The second fibre's free nodes moved 0.3 radius along the
// first: held, the increment's start keeps the elements built before the move and a converged
// state there is accepted (follow_slip 0.1 would build them again: redo); after the commit the
// next start builds them where the fibres are.
TEST(FibreProblem, HeldContactElementsStayAsTheyConverged) {
  const CrossingFibres crossing;
  const FibreModel& model = crossing.model;
  const BoundaryConditions& bc = crossing.bc;
  const VecX u0 = bc.free_values(model.reference());
  const VecX u1 = second_fibre_slid(crossing);
  using Verdict = solver::IncrementalProblem::Verdict;
  const contact::ContactParameters parameters = CrossingFibres::frictionless_fixed_penalty();
  FibreProblem problem(model, bc, parameters);
  auto abscissae = [&] {
    std::vector<double> a;
    for (const auto& c : problem.contact()->contacts()) a.push_back(c.geometry.abscissa_j);
    return a;
  };
  problem.begin_increment(u0, 0.0, nullptr, 0.5);
  ASSERT_EQ(problem.adapt(u0, 0.5), Verdict::accept);
  problem.commit(u0, 0.5);
  const std::vector<double> built = abscissae();
  ASSERT_FALSE(built.empty());
  // Not held: the elements follow the slide.
  problem.begin_increment(u0, 0.5, nullptr, 1.0);
  EXPECT_EQ(problem.adapt(u1, 1.0), Verdict::redo);
  EXPECT_NE(abscissae(), built);
  // Held: the committed elements, kept through the slide.
  ASSERT_TRUE(problem.hold_parameters());
  problem.begin_increment(u1, 0.5, nullptr, 1.0);
  EXPECT_EQ(abscissae(), built);
  EXPECT_EQ(problem.adapt(u1, 1.0), Verdict::accept);
  EXPECT_EQ(abscissae(), built);
  problem.commit(u1, 1.0);
  // The hold ends with the commit.
  problem.begin_increment(u1, 1.0, nullptr, 1.0);
  EXPECT_NE(abscissae(), built);
}

} // namespace
} // namespace entangle::model

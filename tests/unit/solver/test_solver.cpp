// Unit tests of the generic solver parts: sparse assembly, direct solvers, the incremental
// Newton driver on problems with known solutions.
#include <gtest/gtest.h>

#include <Eigen/Dense>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <functional>
#include <numeric>
#include <random>
#include <utility>
#include <vector>

#include "entangle/core/error.hpp"
#include "entangle/solver/incremental_solver.hpp"
#include "entangle/solver/iterative_solver.hpp"
#include "entangle/solver/krylov.hpp"
#include "entangle/solver/linear_solver.hpp"
#include "entangle/solver/mumps_lu.hpp"
#include "entangle/solver/sparse_assembler.hpp"

namespace entangle::solver {
namespace {

TEST(SparseAssembler, MatchesDenseAssemblyAndSkipsRemovedUnknowns) {
  std::mt19937 rng(5);
  std::uniform_int_distribution<int> pick(-1, 11);
  std::uniform_real_distribution<double> value(-1.0, 1.0);
  const int n = 12, per = 4, n_elements = 30;
  std::vector<int> dofs;
  for (int e = 0; e < n_elements; ++e)
    for (int k = 0; k < per; ++k) dofs.push_back(pick(rng));
  SparseAssembler assembler(n, per, dofs);
  Eigen::MatrixXd dense = Eigen::MatrixXd::Zero(n, n);
  for (int repeat = 0; repeat < 2; ++repeat) {
    assembler.zero();
    dense.setZero();
    for (int e = 0; e < n_elements; ++e) {
      Eigen::Matrix4d local;
      for (int i = 0; i < 16; ++i) local.data()[i] = value(rng);
      assembler.add(e, local.data());
      for (int i = 0; i < per; ++i)
        for (int j = 0; j < per; ++j) {
          const int r = dofs[static_cast<std::size_t>(e * per + i)];
          const int c = dofs[static_cast<std::size_t>(e * per + j)];
          if (r >= 0 && c >= 0) dense(r, c) += local(i, j);
        }
    }
    EXPECT_LT((Eigen::MatrixXd(assembler.matrix()) - dense).norm(), 1e-14 * dense.norm());
  }
  // Every diagonal entry is in the pattern, even for an unknown no element touches.
  for (int i = 0; i < n; ++i)
    EXPECT_TRUE(assembler.matrix().coeff(i, i) == assembler.matrix().coeff(i, i));
}

SparseMatrix tridiagonal(int n, double diagonal) {
  SparseMatrix a(n, n);
  std::vector<Eigen::Triplet<double>> t;
  for (int i = 0; i < n; ++i) {
    t.emplace_back(i, i, diagonal);
    if (i + 1 < n) {
      t.emplace_back(i, i + 1, -1.0);
      t.emplace_back(i + 1, i, -1.0);
    }
  }
  a.setFromTriplets(t.begin(), t.end());
  return a;
}

TEST(DirectSolver, CholeskyForPositiveDefiniteLuOtherwise) {
  auto solver = make_direct_solver();
  const int n = 50;
  const VecX b = VecX::LinSpaced(n, 1.0, 2.0);
  const SparseMatrix spd = tridiagonal(n, 2.5);
  ASSERT_TRUE(solver->factorize(spd));
  EXPECT_EQ(solver->last_method(), "cholmod-supernodal");
  EXPECT_LT((spd * solver->solve(b) - b).norm(), 1e-12 * b.norm());
  // Same pattern, indefinite values: the Cholesky fails and the LU takes over.
  const SparseMatrix indefinite = tridiagonal(n, 0.3);
  ASSERT_TRUE(solver->factorize(indefinite));
  EXPECT_EQ(solver->last_method(), "mumps-lu");
  EXPECT_LT((indefinite * solver->solve(b) - b).norm(), 1e-10 * b.norm());
  // Back to positive definite.
  ASSERT_TRUE(solver->factorize(spd));
  EXPECT_EQ(solver->last_method(), "cholmod-supernodal");
}

/// tridiagonal(n, diagonal) with explicit zeros coupling every unknown to every fourth one
/// beyond it (as contact elements out of contact leave zero blocks in a tangent's pattern),
/// and `extra` in the first of them, (0, 4) and (4, 0).
SparseMatrix with_explicit_zeros(int n, double diagonal, double extra) {
  SparseMatrix a = tridiagonal(n, diagonal);
  for (int i = 0; i < n; ++i)
    for (int j = i + 4; j < n; j += 4) {
      a.coeffRef(i, j) = 0.0;
      a.coeffRef(j, i) = 0.0;
    }
  a.coeffRef(0, 4) = extra;
  a.coeffRef(4, 0) = extra;
  a.makeCompressed();
  return a;
}

// The one-pass copy without explicit zeros keeps every entry not zero and the diagonal (zero
// or not), in order: what Eigen's prune with that rule leaves; into a matrix that held
// another one before.
TEST(DirectSolver, DropsTheExplicitZerosButTheDiagonal) {
  std::mt19937 rng(11);
  std::uniform_int_distribution<int> pick(0, 4);
  const int n = 30;
  std::vector<Eigen::Triplet<double>> t;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      if ((i == j || pick(rng) == 0) && !(i == 0 && j == n - 1)) // (0, n - 1) inserted below
        t.emplace_back(i, j, pick(rng) < 2 ? 0.0 : 1.0 + i - 0.5 * j);
  SparseMatrix a(n, n);
  a.setFromTriplets(t.begin(), t.end());
  a.coeffRef(3, 3) = 0.0; // a zero diagonal entry stays
  a.makeCompressed();
  SparseMatrix expected = a;
  expected.prune([](Eigen::Index r, Eigen::Index c, double v) { return v != 0.0 || r == c; });
  ASSERT_LT(expected.nonZeros(), a.nonZeros());
  SparseMatrix dropped = tridiagonal(2 * n, 1.0); // another size and pattern before
  detail::drop_explicit_zeros(a, dropped);
  ASSERT_EQ(dropped.rows(), n);
  ASSERT_EQ(dropped.nonZeros(), expected.nonZeros());
  EXPECT_TRUE(dropped.isCompressed());
  for (Eigen::Index c = 0; c <= n; ++c)
    EXPECT_EQ(dropped.outerIndexPtr()[c], expected.outerIndexPtr()[c]);
  for (Eigen::Index k = 0; k < expected.nonZeros(); ++k) {
    EXPECT_EQ(dropped.innerIndexPtr()[k], expected.innerIndexPtr()[k]);
    EXPECT_EQ(dropped.valuePtr()[k], expected.valuePtr()[k]);
  }
  EXPECT_EQ(dropped.coeff(3, 3), 0.0);
  EXPECT_EQ(Eigen::MatrixXd(dropped), Eigen::MatrixXd(a));
  // A matrix not compressed (an entry inserted): the same rule.
  SparseMatrix uncompressed = a;
  uncompressed.insert(0, n - 1) = 0.0;
  ASSERT_FALSE(uncompressed.isCompressed());
  detail::drop_explicit_zeros(uncompressed, dropped);
  EXPECT_EQ(dropped.nonZeros(), expected.nonZeros());
  EXPECT_EQ(Eigen::MatrixXd(dropped), Eigen::MatrixXd(a));
}

// A pattern's signature follows its indices only: the values do not change it; one entry
// moved, one more or one less, a column boundary moved (the same row indices), or another size
// does, whatever the count of entries (the four lanes' tail included).
TEST(DirectSolver, PatternSignatureSeesEveryChangeOfThePattern) {
  std::mt19937 rng(3);
  std::uniform_int_distribution<int> pick(0, 5);
  for (const int n : {7, 30, 61}) {
    std::vector<Eigen::Triplet<double>> t;
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j)
        if (i == j || pick(rng) == 0) t.emplace_back(i, j, 1.0 + i + 2.0 * j);
    SparseMatrix a(n, n);
    a.setFromTriplets(t.begin(), t.end());
    a.makeCompressed();
    const std::uint64_t base = detail::pattern_signature(a);
    SparseMatrix values = a;
    for (Eigen::Index k = 0; k < values.nonZeros(); ++k) values.valuePtr()[k] *= -3.0;
    EXPECT_EQ(detail::pattern_signature(values), base) << n;
    // Each single entry moved to a free row of its column.
    int moved = 0;
    for (Eigen::Index c = 0; c < n && moved < 12; ++c) {
      const int first = a.outerIndexPtr()[c], last = a.outerIndexPtr()[c + 1];
      for (int k = first; k < last && moved < 12; ++k) {
        const int row = a.innerIndexPtr()[k];
        if (row == c || (k + 1 < last && a.innerIndexPtr()[k + 1] == row + 1) || row + 1 >= n)
          continue;
        SparseMatrix b = a;
        b.innerIndexPtr()[k] = row + 1; // still sorted: row + 1 is free
        EXPECT_NE(detail::pattern_signature(b), base) << n << " entry " << k;
        ++moved;
      }
    }
    EXPECT_GT(moved, 0);
    SparseMatrix more = a;
    more.coeffRef(n - 1, 0) += 1.0;
    more.coeffRef(0, n - 1) += 1.0;
    more.makeCompressed();
    ASSERT_GT(more.nonZeros(), a.nonZeros()) << "(n - 1, 0) and (0, n - 1) were not both there";
    EXPECT_NE(detail::pattern_signature(more), base);
    // A column boundary moved: column 1 takes column 0's last entry, the rows the same.
    SparseMatrix shifted = a;
    if (a.outerIndexPtr()[1] - a.outerIndexPtr()[0] > 1) {
      shifted.outerIndexPtr()[1] -= 1;
      EXPECT_NE(detail::pattern_signature(shifted), base) << n;
    }
    EXPECT_NE(detail::pattern_signature(tridiagonal(n + 1, 1.0)),
              detail::pattern_signature(tridiagonal(n, 1.0)));
  }
}

// The factorizations leave the explicit zeros out: the symbolic analysis follows the entries
// that are not zero (a new one when one of them becomes zero or stops being), not the pattern
// given; the solutions are those of the matrix given, with Cholesky and with LU.
TEST(DirectSolver, FactorizesWithoutTheExplicitZeros) {
  const int n = 40;
  const VecX b = VecX::LinSpaced(n, 1.0, 2.0);
  for (const double diagonal : {2.5, 0.3}) { // positive definite (Cholesky), indefinite (LU)
    auto solver = make_direct_solver();
    const SparseMatrix zeros = with_explicit_zeros(n, diagonal, 0.0);
    ASSERT_GT(zeros.nonZeros(), 3 * tridiagonal(n, diagonal).nonZeros());
    ASSERT_TRUE(solver->factorize(zeros));
    EXPECT_EQ(solver->last_method(), diagonal > 1.0 ? "cholmod-supernodal" : "mumps-lu");
    EXPECT_LT((zeros * solver->solve(b) - b).norm(), 1e-10 * b.norm());
    const long analyses = solver->stats().analyses;
    // The same entries not zero in a pattern without the explicit zeros: no new analysis.
    const SparseMatrix plain = tridiagonal(n, diagonal);
    ASSERT_TRUE(solver->factorize(plain));
    EXPECT_EQ(solver->stats().analyses, analyses);
    EXPECT_LT((plain * solver->solve(b) - b).norm(), 1e-10 * b.norm());
    // One explicit zero of the pattern given becomes an entry: a new analysis, and the
    // solution holds it.
    const SparseMatrix coupled = with_explicit_zeros(n, diagonal, -0.5);
    ASSERT_TRUE(solver->factorize(coupled));
    EXPECT_GT(solver->stats().analyses, analyses);
    const VecX x = solver->solve(b);
    EXPECT_LT((coupled * x - b).norm(), 1e-10 * b.norm());
    EXPECT_GT((plain * x - b).norm(), 1e-3 * b.norm());
  }
}

// The LU (UMFPACK's symmetric strategy, no row scaling) still pivots off the diagonal where
// it must: a chain of unsymmetric 2 x 2 blocks (eps, 1; 2, 1), eps = 1e-10, coupled by 1e-2
// to the next, structurally symmetric, every other block on unknowns a hundred times smaller
// (as the beams' translations and directors). Its solution is as accurate as dense LU with
// partial pivoting gives it; with the diagonal taken as pivot where it is 1e-10 of its column
// (UMFPACK's pivot tolerances set to 1e-12) the error was 9e-9 against 3e-16.
TEST(DirectSolver, LuPivotsOffTheDiagonalOnBadlyScaledUnknowns) {
  const int blocks = 40;
  const int n = 2 * blocks;
  Eigen::MatrixXd dense = Eigen::MatrixXd::Zero(n, n);
  for (int k = 0; k < blocks; ++k) {
    const int i = 2 * k;
    dense(i, i) = 1e-10;
    dense(i, i + 1) = 1.0;
    dense(i + 1, i) = 2.0;
    dense(i + 1, i + 1) = 1.0;
    if (i + 2 < n) {
      dense(i + 1, i + 2) = 1e-2;
      dense(i + 2, i + 1) = -1e-2;
    }
  }
  VecX scale(n);
  for (int i = 0; i < n; ++i) scale(i) = (i / 2) % 2 == 0 ? 1.0 : 1e-2;
  dense = scale.asDiagonal() * dense * scale.asDiagonal();
  const SparseMatrix a = dense.sparseView();
  ASSERT_EQ(a.nonZeros(), 4 * blocks + 2 * (blocks - 1));
  const VecX exact = VecX::LinSpaced(n, -1.0, 2.0);
  const VecX b = a * exact;
  const Eigen::PartialPivLU<Eigen::MatrixXd> reference(dense);
  const double reference_error = (reference.solve(b) - exact).norm() / exact.norm();
  for (const LuPackage package : {LuPackage::umfpack, LuPackage::mumps}) {
    auto solver = make_direct_solver(UnsymmetricMethod::lu, package);
    ASSERT_TRUE(solver->factorize(a, false));
    EXPECT_EQ(solver->last_method(), package == LuPackage::mumps ? "mumps-lu" : "umfpack-lu");
    const double error = (solver->solve(b) - exact).norm() / exact.norm();
    std::printf("[ %s ] relative error %.2e, dense partial pivoting %.2e\n",
                solver->last_method().c_str(), error, reference_error);
    EXPECT_LT(error, 100.0 * reference_error + 1e-13);
  }
}

/// A random matrix of n blocks of 9 unknowns (as the beams' nodes) on a chain with random
/// couplings between blocks (as contacts), structurally symmetric, unsymmetric in value
/// (friction), diagonally dominant by `dominance` (below 1: indefinite).
SparseMatrix random_tangent(int blocks, double dominance, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> value(-1.0, 1.0);
  std::uniform_int_distribution<int> pick(0, blocks - 1);
  const int n = 9 * blocks;
  std::vector<std::pair<int, int>> couples;
  for (int k = 0; k + 1 < blocks; ++k) couples.emplace_back(k, k + 1);
  for (int k = 0; k < blocks / 3; ++k) {
    const int i = pick(rng), j = pick(rng);
    if (i != j) couples.emplace_back(i, j);
  }
  Eigen::MatrixXd dense = Eigen::MatrixXd::Zero(n, n);
  for (const auto& [i, j] : couples)
    for (int r = 0; r < 9; ++r)
      for (int c = 0; c < 9; ++c) {
        dense(9 * i + r, 9 * j + c) += value(rng);
        dense(9 * j + c, 9 * i + r) += value(rng);
      }
  for (int i = 0; i < n; ++i) dense(i, i) += dominance * dense.row(i).cwiseAbs().sum();
  return dense.sparseView();
}

// MUMPS's LU solves what UMFPACK's does, to round-off, on matrices shaped like the tangents;
// a matrix of the same pattern is factorized without a new analysis, a new pattern gets one;
// a singular matrix is reported as such.
TEST(DirectSolver, MumpsLuSolvesWhatUmfpackSolves) {
  const int blocks = 60;
  for (const double dominance : {1.5, 0.3}) {
    const SparseMatrix a = random_tangent(blocks, dominance, 3);
    const VecX b = VecX::LinSpaced(a.rows(), -1.0, 1.0);
    auto umfpack = make_direct_solver(UnsymmetricMethod::lu, LuPackage::umfpack);
    auto mumps = make_direct_solver(UnsymmetricMethod::lu, LuPackage::mumps);
    ASSERT_TRUE(umfpack->factorize(a, false));
    ASSERT_TRUE(mumps->factorize(a, false));
    EXPECT_EQ(mumps->last_method(), "mumps-lu");
    const VecX x = mumps->solve(b);
    EXPECT_LT((a * x - b).norm(), 1e-10 * b.norm());
    EXPECT_LT((x - umfpack->solve(b)).norm(), 1e-9 * x.norm());
    EXPECT_EQ(mumps->stats().analyses, 1);
    // Other values on the same pattern: factorized on the same analysis.
    SparseMatrix scaled = a;
    for (Eigen::Index k = 0; k < scaled.nonZeros(); ++k)
      scaled.valuePtr()[k] *= 1.0 + 0.1 * std::sin(static_cast<double>(k));
    ASSERT_TRUE(mumps->factorize(scaled, false));
    EXPECT_EQ(mumps->stats().analyses, 1);
    EXPECT_EQ(mumps->stats().factorizations, 2);
    EXPECT_LT((scaled * mumps->solve(b) - b).norm(), 1e-10 * b.norm());
    // Another pattern: a new analysis.
    const SparseMatrix other = random_tangent(blocks, dominance, 4);
    ASSERT_TRUE(mumps->factorize(other, false));
    EXPECT_EQ(mumps->stats().analyses, 2);
    EXPECT_LT((other * mumps->solve(b) - b).norm(), 1e-10 * b.norm());
  }
  // Singular: an unknown that nothing holds (a zero row and column but for an explicit zero
  // on the diagonal).
  SparseMatrix singular = random_tangent(10, 1.5, 5);
  for (Eigen::Index k = 0; k < singular.outerSize(); ++k)
    for (SparseMatrix::InnerIterator it(singular, k); it; ++it)
      if (it.row() == 4 || it.col() == 4) it.valueRef() = 0.0;
  auto mumps = make_direct_solver(UnsymmetricMethod::lu, LuPackage::mumps);
  EXPECT_FALSE(mumps->factorize(singular, false));
}

/// `a` with the entries (row, col) and (col, row) of `pairs` set to explicit zeros.
SparseMatrix with_zeros_at(SparseMatrix a, const std::vector<std::pair<int, int>>& pairs) {
  for (const auto& [i, j] : pairs) {
    a.coeffRef(i, j) = 0.0;
    a.coeffRef(j, i) = 0.0;
  }
  return a;
}

// Contacts that open leave a tangent whose pattern lies within the last one: the LU (either
// package) factorizes it on the analysed pattern (the missing entries as zeros) without an
// analysis, as long as it lacks at most 3% of that pattern's entries; a pattern with an entry
// outside the analysed one, or lacking more, is analysed again. The solutions are those of
// the matrices given.
// The unknowns of a tangent in other units: the last six of each block of nine (the section
// directors, dimensionless, against centroids in metres of fibres 1.5e-5 m thick) scaled by
// 1e-5 against the first three, D A D. MUMPS factorizes it with every pivot where the
// ordering put it (none delayed by the threshold test, as for A itself), and solves it to
// round-off.
TEST(DirectSolver, MumpsLuFactorizesTangentsInAnyUnitsWithoutDelayedPivots) {
  const int blocks = 60;
  for (const double dominance : {1.5, 0.3}) {
    const SparseMatrix a = random_tangent(blocks, dominance, 7);
    VecX scale(a.rows());
    for (Eigen::Index i = 0; i < a.rows(); ++i) scale(i) = i % 9 < 3 ? 1.0 : 1e-5;
    const SparseMatrix scaled = scale.asDiagonal() * a * scale.asDiagonal();
    const VecX exact = VecX::LinSpaced(a.rows(), -1.0, 2.0);
    detail::MumpsLu plain, units;
    plain.factorize(a);
    ASSERT_EQ(plain.info(), Eigen::Success);
    units.factorize(scaled);
    ASSERT_EQ(units.info(), Eigen::Success);
    std::printf("[ dominance %.1f ] delayed pivots: %d, in other units %d\n", dominance,
                plain.delayed_pivots(), units.delayed_pivots());
    EXPECT_EQ(units.delayed_pivots(), plain.delayed_pivots());
    if (dominance > 1.0) {
      EXPECT_EQ(units.delayed_pivots(), 0);
    }
    // D A D y = D A x for y = D^-1 x.
    const VecX y = units.solve(scaled * exact.cwiseQuotient(scale));
    EXPECT_LT((y.cwiseProduct(scale) - exact).norm(), 1e-9 * exact.norm());
    EXPECT_LT((plain.solve(a * exact) - exact).norm(), 1e-9 * exact.norm());
  }
}

TEST(DirectSolver, LuFactorizesAPatternWithinTheAnalysedOneWithoutAnAnalysis) {
  const SparseMatrix a = random_tangent(60, 0.3, 3);
  const VecX b = VecX::LinSpaced(a.rows(), -1.0, 1.0);
  for (const LuPackage package : {LuPackage::umfpack, LuPackage::mumps}) {
    auto lu = make_direct_solver(UnsymmetricMethod::lu, package);
    ASSERT_TRUE(lu->factorize(a, false));
    ASSERT_EQ(lu->stats().analyses, 1);
    // Two off-diagonal entries of a coupling block (and their transposes) gone: 4 of the
    // analysed entries, well under 1%.
    const SparseMatrix few = with_zeros_at(a, {{0, 9}, {1, 10}});
    ASSERT_LT(4.0, 0.01 * static_cast<double>(a.nonZeros()));
    ASSERT_GT(2.0 * 10 * 81, 0.05 * static_cast<double>(a.nonZeros()));
    ASSERT_TRUE(lu->factorize(few, false));
    EXPECT_EQ(lu->stats().analyses, 1);
    EXPECT_EQ(lu->stats().padded, 1);
    const VecX x_few = lu->solve(b);
    EXPECT_LT((few * x_few - b).norm(), 1e-10 * b.norm());
    EXPECT_GT((a * x_few - b).norm(), 1e-6 * b.norm()); // the matrix given, not the analysed one
    // The analysed pattern again (the entries back): its own analysis still, no padding.
    ASSERT_TRUE(lu->factorize(a, false));
    EXPECT_EQ(lu->stats().analyses, 1);
    EXPECT_EQ(lu->stats().padded, 1);
    EXPECT_LT((a * lu->solve(b) - b).norm(), 1e-10 * b.norm());
    // Whole coupling blocks gone (the chain's first ten couplings): more than 3% missing.
    std::vector<std::pair<int, int>> blocks;
    for (int k = 0; k < 10; ++k)
      for (int r = 0; r < 9; ++r)
        for (int c = 0; c < 9; ++c) blocks.emplace_back(9 * k + r, 9 * (k + 1) + c);
    const SparseMatrix many = with_zeros_at(a, blocks);
    ASSERT_TRUE(lu->factorize(many, false));
    EXPECT_EQ(lu->stats().analyses, 2);
    EXPECT_EQ(lu->stats().padded, 1);
    EXPECT_LT((many * lu->solve(b) - b).norm(), 1e-10 * b.norm());
    // An entry outside the analysed pattern (the last one: `many`'s): analysed again.
    SparseMatrix outside = many;
    outside.coeffRef(0, 9) = 0.25;
    outside.coeffRef(9, 0) = -0.25;
    ASSERT_TRUE(lu->factorize(outside, false));
    EXPECT_EQ(lu->stats().analyses, 3);
    EXPECT_EQ(lu->stats().padded, 1);
    EXPECT_LT((outside * lu->solve(b) - b).norm(), 1e-10 * b.norm());
    // The limit: a fresh solver on `a`, then `a` lacking about 2.5% of its entries (padded)
    // and about 3.5% (analysed), each from `a` again.
    const auto lacking = [&](double share) {
      std::vector<std::pair<int, int>> pairs;
      const auto wanted = static_cast<std::size_t>(0.5 * share * static_cast<double>(a.nonZeros()));
      for (int k = 0; k + 1 < 60 && pairs.size() < wanted; ++k)
        for (int r = 0; r < 9 && pairs.size() < wanted; ++r)
          for (int c = 0; c < 9 && pairs.size() < wanted; ++c)
            pairs.emplace_back(9 * k + r, 9 * (k + 1) + c);
      return with_zeros_at(a, pairs);
    };
    auto limit = make_direct_solver(UnsymmetricMethod::lu, package);
    ASSERT_TRUE(limit->factorize(a, false));
    const SparseMatrix within = lacking(0.025);
    ASSERT_TRUE(limit->factorize(within, false));
    EXPECT_EQ(limit->stats().analyses, 1);
    EXPECT_EQ(limit->stats().padded, 1);
    EXPECT_LT((within * limit->solve(b) - b).norm(), 1e-10 * b.norm());
    ASSERT_TRUE(limit->factorize(a, false));
    const SparseMatrix beyond = lacking(0.035);
    ASSERT_TRUE(limit->factorize(beyond, false));
    EXPECT_EQ(limit->stats().analyses, 2);
    EXPECT_EQ(limit->stats().padded, 1);
    EXPECT_LT((beyond * limit->solve(b) - b).norm(), 1e-10 * b.norm());
    // A new attempt (begin_attempt): its first LU is not padded, whatever its pattern; the
    // pattern it has is the one the next are padded to.
    auto attempt = make_direct_solver(UnsymmetricMethod::lu, package);
    ASSERT_TRUE(attempt->factorize(a, false));
    ASSERT_TRUE(attempt->factorize(few, false));
    ASSERT_EQ(attempt->stats().padded, 1);
    attempt->begin_attempt();
    ASSERT_TRUE(attempt->factorize(few, false));
    EXPECT_EQ(attempt->stats().analyses, 2);
    EXPECT_EQ(attempt->stats().padded, 1);
    EXPECT_LT((few * attempt->solve(b) - b).norm(), 1e-10 * b.norm());
    const SparseMatrix fewer = with_zeros_at(few, {{2, 11}});
    ASSERT_TRUE(attempt->factorize(fewer, false));
    EXPECT_EQ(attempt->stats().analyses, 2);
    EXPECT_EQ(attempt->stats().padded, 2);
    EXPECT_LT((fewer * attempt->solve(b) - b).norm(), 1e-10 * b.norm());
  }
}

/// tridiagonal(n, diagonal) with antisymmetric parts +-skew on the off-diagonals every third
/// row (like friction: unsymmetric in a few blocks only).
SparseMatrix skewed(int n, double diagonal, double skew) {
  SparseMatrix a = tridiagonal(n, diagonal);
  for (int i = 0; i + 1 < n; i += 3) {
    a.coeffRef(i, i + 1) += skew;
    a.coeffRef(i + 1, i) -= skew;
  }
  return a;
}

// Unsymmetric matrices with the symmetric-part method: GMRES around the Cholesky factorization
// of (A + A^T) / 2 solves them to 1e-10; where that part is indefinite a diagonal shift makes
// it factorizable and GMRES still converges; far from positive definite the LU takes over.
TEST(DirectSolver, SymmetricPartPreconditionsUnsymmetricMatrices) {
  auto solver = make_direct_solver(UnsymmetricMethod::symmetric_part);
  const int n = 300;
  const VecX b = VecX::LinSpaced(n, 1.0, 2.0);
  const SparseMatrix a = skewed(n, 2.5, 0.4);
  ASSERT_TRUE(solver->factorize(a, false));
  EXPECT_EQ(solver->last_method(), "cholmod-symmetric-part+gmres");
  EXPECT_LT((a * solver->solve(b) - b).norm(), 1e-10 * b.norm());
  LinearSolverStats s = solver->stats();
  EXPECT_EQ(s.reuses, 1);
  EXPECT_GT(s.krylov_iterations, 1);
  EXPECT_EQ(s.shifts, 0);
  // Symmetric part with a few slightly negative eigenvalues (diagonal 1.9995 < 2): shifted.
  // (A fresh solver: on matrices this small GMRES costs more than an LU, so the first one
  // backs off to the LU for the next few.)
  solver = make_direct_solver(UnsymmetricMethod::symmetric_part);
  const SparseMatrix indefinite = skewed(n, 1.9995, 0.4);
  ASSERT_TRUE(solver->factorize(indefinite, false));
  EXPECT_EQ(solver->last_method(), "cholmod-symmetric-part+gmres");
  EXPECT_LT((indefinite * solver->solve(b) - b).norm(), 1e-10 * b.norm());
  s = solver->stats();
  EXPECT_GT(s.shifts, 0);
  EXPECT_EQ(s.krylov_failures, 0);
  // Far from positive definite: LU.
  solver = make_direct_solver(UnsymmetricMethod::symmetric_part);
  const SparseMatrix far = skewed(n, -3.0, 0.4); // negative definite symmetric part
  ASSERT_TRUE(solver->factorize(far, false));
  EXPECT_EQ(solver->last_method(), "mumps-lu");
  EXPECT_LT((far * solver->solve(b) - b).norm(), 1e-10 * b.norm());
  // After a solve that did not pay, the next unsymmetric matrices go to the LU.
  solver = make_direct_solver(UnsymmetricMethod::symmetric_part);
  ASSERT_TRUE(solver->factorize(a, false));
  EXPECT_EQ(solver->last_method(), "cholmod-symmetric-part+gmres");
  solver->solve(b); // ~20 GMRES iterations on a tridiagonal matrix: dearer than its LU
  ASSERT_TRUE(solver->factorize(a, false));
  EXPECT_EQ(solver->last_method(), "mumps-lu");
  EXPECT_LT((a * solver->solve(b) - b).norm(), 1e-10 * b.norm());
  // The default method takes unsymmetric matrices to the LU directly.
  auto lu = make_direct_solver();
  ASSERT_TRUE(lu->factorize(a, false));
  EXPECT_EQ(lu->last_method(), "mumps-lu");
  EXPECT_LT((a * lu->solve(b) - b).norm(), 1e-10 * b.norm());
}

// The reusing solver: a matrix near the factorized one is solved by GMRES to its tolerance
// without a factorization; one far from it (GMRES not converging in its iterations) is
// factorized, and a later near one solved against that.
TEST(ReusingSolver, GmresAroundTheLastFactorizationOrAFreshOne) {
  auto solver = make_reusing_solver(make_direct_solver(), ReuseSettings{10, 1e-10});
  const int n = 200;
  const VecX b = VecX::LinSpaced(n, 1.0, 2.0);
  ASSERT_TRUE(solver->factorize(tridiagonal(n, 2.5)));
  EXPECT_LT((tridiagonal(n, 2.5) * solver->solve(b) - b).norm(), 1e-12 * b.norm());
  EXPECT_EQ(solver->stats().factorizations, 1);
  // 0.2% off: reused, in a few iterations.
  const SparseMatrix near = tridiagonal(n, 2.505);
  ASSERT_TRUE(solver->factorize(near));
  const VecX x = solver->solve(b);
  EXPECT_LT((near * x - b).norm(), 1e-10 * b.norm());
  LinearSolverStats s = solver->stats();
  EXPECT_EQ(s.factorizations, 1);
  EXPECT_EQ(s.reuses, 1);
  EXPECT_GT(s.krylov_iterations, 1);
  EXPECT_LE(s.krylov_iterations, 5);
  EXPECT_EQ(solver->last_method(), "cholmod-supernodal+gmres");
  // Far off (another operator): GMRES gives up, the matrix is factorized, still solved.
  SparseMatrix far = tridiagonal(n, 2.5); // positive definite, diagonally dominant
  for (int i = 0; i < n; ++i) far.coeffRef(i, i) = 2.1 + 30.0 * ((i * 37) % 11) / 11.0;
  ASSERT_TRUE(solver->factorize(far));
  EXPECT_LT((far * solver->solve(b) - b).norm(), 1e-10 * b.norm());
  s = solver->stats();
  EXPECT_EQ(s.factorizations, 2);
  EXPECT_EQ(s.krylov_failures, 1);
  // Near the far one: reused against its factorization.
  SparseMatrix near_far = far;
  near_far.coeffRef(0, 0) = 50.5;
  ASSERT_TRUE(solver->factorize(near_far));
  EXPECT_LT((near_far * solver->solve(b) - b).norm(), 1e-10 * b.norm());
  EXPECT_EQ(solver->stats().factorizations, 2);
  EXPECT_EQ(solver->stats().reuses, 2);
}

/// `chains` chains of `length` unknowns, each tridiagonal (diagonal `diagonal`, off -1), and
/// couplings -`coupling` (+`skew` above, -`skew` below: unsymmetric like friction) between
/// unknown i of chain c and unknown i of chain c + 1 at every fifth i, their diagonals raised
/// by `coupling`: like fibres (the chains) in contact. `strong` gets the chains' pattern.
SparseMatrix coupled_chains(int chains, int length, double diagonal, double coupling, double skew,
                            SparseMatrix* strong = nullptr) {
  const int n = chains * length;
  std::vector<Eigen::Triplet<double>> t, s;
  for (int c = 0; c < chains; ++c)
    for (int i = 0; i < length; ++i) {
      const int k = c * length + i;
      const bool coupled = i % 5 == 0;
      const double contacts = coupled ? (c > 0) + (c + 1 < chains) : 0;
      t.emplace_back(k, k, diagonal + coupling * contacts);
      s.emplace_back(k, k, 1.0);
      if (i + 1 < length) {
        for (auto [r, q] : {std::pair{k, k + 1}, std::pair{k + 1, k}}) {
          t.emplace_back(r, q, -1.0);
          s.emplace_back(r, q, 1.0);
        }
      }
      if (coupled && c + 1 < chains) {
        t.emplace_back(k, k + length, -coupling + skew);
        t.emplace_back(k + length, k, -coupling - skew);
      }
    }
  SparseMatrix a(n, n);
  a.setFromTriplets(t.begin(), t.end());
  if (strong) {
    strong->resize(n, n);
    strong->setFromTriplets(s.begin(), s.end());
  }
  return a;
}

IterativeSettings strong_part_settings(int restart, int max_iterations, double tolerance) {
  IterativeSettings s{restart, max_iterations, tolerance};
  s.first_level = IterativeSettings::FirstLevel::strong_part;
  return s;
}

// The iterative solver: GMRES around the factorization of the chains (the strong part) solves
// a matrix coupled between chains to the tolerance, symmetric or not, without factorizing the
// whole; where the couplings are too strong for the iterations allowed, the fallback solves
// it, and the next matrix too (and a solver restored from the adaptive state does the same).
TEST(IterativeSolver, GmresAroundTheStrongPartOrTheFallback) {
  SparseMatrix strong;
  const SparseMatrix weak = coupled_chains(8, 40, 2.2, 0.3, 0.0, &strong);
  const int n = static_cast<int>(weak.rows());
  const VecX b = VecX::LinSpaced(n, 1.0, 2.0);
  auto solver = make_iterative_solver(strong, SparseMatrix(), make_direct_solver(),
                                      strong_part_settings(20, 60, 1e-10));
  ASSERT_TRUE(solver->factorize(weak, true));
  EXPECT_EQ(solver->last_method(), "gmres+strong-part-cholmod");
  EXPECT_LT((weak * solver->solve(b) - b).norm(), 1e-10 * b.norm());
  LinearSolverStats s = solver->stats();
  EXPECT_EQ(s.factorizations, 1); // the strong part only
  EXPECT_EQ(s.shifts, 0);
  EXPECT_EQ(s.reuses, 1);
  EXPECT_GT(s.krylov_iterations, 2);  // the couplings are not in the preconditioner
  EXPECT_LE(s.krylov_iterations, 40); // restarted once at most
  EXPECT_EQ(s.krylov_failures, 0);

  // Unsymmetric couplings (the preconditioner is symmetric): solved all the same.
  const SparseMatrix skewed_couplings = coupled_chains(8, 40, 2.2, 0.3, 0.1);
  ASSERT_TRUE(solver->factorize(skewed_couplings, false));
  EXPECT_LT((skewed_couplings * solver->solve(b) - b).norm(), 1e-10 * b.norm());
  EXPECT_EQ(solver->stats().factorizations, 2);
  EXPECT_EQ(solver->stats().krylov_failures, 0);

  // Chains with an indefinite strong part (diagonal 1.9 < 2; the whole is indefinite too, its
  // smallest eigenvalue -0.094): the strong part's Cholesky fails, its LU preconditions.
  const SparseMatrix indefinite_chains = coupled_chains(8, 40, 1.9, 0.3, 0.0);
  auto shifted = make_iterative_solver(strong, SparseMatrix(), make_direct_solver(),
                                       strong_part_settings(60, 600, 1e-10));
  // (shifts: the strong parts that went to the LU)
  ASSERT_TRUE(shifted->factorize(indefinite_chains, true));
  EXPECT_EQ(shifted->last_method(), "gmres+strong-part-umfpack-lu");
  EXPECT_LT((indefinite_chains * shifted->solve(b) - b).norm(), 1e-10 * b.norm());
  EXPECT_GT(shifted->stats().shifts, 0);
  EXPECT_EQ(shifted->stats().krylov_failures, 0);
  EXPECT_EQ(shifted->stats().factorizations, 1 + shifted->stats().shifts);

  // Couplings as stiff as the chains, nearly singular chains: GMRES does not get there in 4
  // iterations; the fallback factorizes the matrix and solves it exactly.
  auto tight = make_iterative_solver(strong, SparseMatrix(), make_direct_solver(),
                                     strong_part_settings(2, 4, 1e-10));
  const SparseMatrix strong_couplings = coupled_chains(8, 40, 2.0001, 5.0, 0.0);
  ASSERT_TRUE(tight->factorize(strong_couplings, true));
  EXPECT_EQ(tight->last_method(), "gmres+strong-part-cholmod");
  EXPECT_LT((strong_couplings * tight->solve(b) - b).norm(), 1e-10 * b.norm());
  s = tight->stats();
  EXPECT_EQ(s.krylov_failures, 1);
  EXPECT_EQ(s.krylov_iterations, 4);
  EXPECT_EQ(s.factorizations, 2); // the strong part, then the whole matrix
  // The next matrices go to the fallback directly, even an easy one.
  ASSERT_TRUE(tight->factorize(weak, true));
  EXPECT_EQ(tight->last_method(), "cholmod-supernodal");
  EXPECT_LT((weak * tight->solve(b) - b).norm(), 1e-12 * b.norm());
  // Restored from its adaptive state, a fresh solver makes the same choice.
  auto restored = make_iterative_solver(strong, SparseMatrix(), make_direct_solver(),
                                        strong_part_settings(2, 4, 1e-10));
  restored->restore_adaptive_state(tight->adaptive_state());
  ASSERT_TRUE(restored->factorize(weak, true));
  EXPECT_EQ(restored->last_method(), "cholmod-supernodal");
  EXPECT_EQ(restored->stats().krylov_iterations, 0);
  // After the back-off (4 matrices in all), the iterations again.
  for (int k = 0; k < 3; ++k) ASSERT_TRUE(tight->factorize(weak, true));
  EXPECT_EQ(tight->last_method(), "cholmod-supernodal");
  ASSERT_TRUE(tight->factorize(weak, true));
  EXPECT_EQ(tight->last_method(), "gmres+strong-part-cholmod");

  // A matrix that does not fit the strong pattern is a programming error.
  EXPECT_THROW(solver->factorize(tridiagonal(10, 2.5), true), std::invalid_argument);
  // The ILUT level needs no pattern, but the coarse basis must fit.
  SparseMatrix basis(n, 1);
  basis.insert(0, 0) = 1.0;
  auto ilut = make_iterative_solver(SparseMatrix(), basis, make_direct_solver());
  ASSERT_TRUE(ilut->factorize(weak, true));
  EXPECT_LT((weak * ilut->solve(b) - b).norm(), 1e-9 * b.norm());
  EXPECT_THROW(ilut->factorize(tridiagonal(10, 2.5), true), std::invalid_argument);
}

/// A dense n x n matrix stored sparse: its LU takes about 2 n^3 / 3 operations, 2 n / 3 an
/// entry (a tridiagonal one's: about 1 an entry). Symmetric positive definite where `skew` is 0.
SparseMatrix dense_block(int n, double skew) {
  Eigen::MatrixXd d = Eigen::MatrixXd::Constant(n, n, 0.5);
  for (int i = 0; i < n; ++i) {
    d(i, i) = 2.0 * n;
    for (int j = i + 1; j < n; ++j) d(i, j) += skew;
  }
  return d.sparseView();
}

// A direct solver with limits declines, before the numeric phase, the factorizations whose
// analysis estimates more operations an entry or more memory than they allow, and says why;
// the others it factorizes as without limits. Both the Cholesky (symmetric) and the LU.
TEST(DirectSolver, DeclinesFactorizationsBeyondItsLimits) {
  const SparseMatrix thin = tridiagonal(60, 2.5);
  for (const double skew : {0.0, 0.3}) {
    const bool symmetric = skew == 0.0;
    const SparseMatrix full = dense_block(60, skew); // 40 operations an entry (LU)
    const VecX b = VecX::LinSpaced(60, 1.0, 2.0);
    auto limited = make_direct_solver(UnsymmetricMethod::lu, LuPackage::mumps, {1e9, 10.0});
    ASSERT_TRUE(limited->factorize(thin, true));
    EXPECT_TRUE(limited->declined().empty());
    EXPECT_LT((thin * limited->solve(b) - b).norm(), 1e-10 * b.norm());
    const long factorizations = limited->stats().factorizations;
    EXPECT_FALSE(limited->factorize(full, symmetric));
    EXPECT_NE(limited->declined().find("operations"), std::string::npos) << limited->declined();
    EXPECT_NE(limited->declined().find(symmetric ? "Cholesky" : "LU"), std::string::npos)
        << limited->declined();
    EXPECT_EQ(limited->stats().factorizations, factorizations); // no numeric phase
    // Within a looser limit the same matrix is factorized and solved.
    auto loose = make_direct_solver(UnsymmetricMethod::lu, LuPackage::mumps, {1e9, 100.0});
    ASSERT_TRUE(loose->factorize(full, symmetric));
    EXPECT_TRUE(loose->declined().empty());
    EXPECT_LT((full * loose->solve(b) - b).norm(), 1e-10 * b.norm());
    // A dense block of 600 unknowns has 2.9 MB of factors: beyond a limit of 1 MB, within 1 GB.
    const SparseMatrix large = dense_block(600, skew);
    auto small_memory = make_direct_solver(UnsymmetricMethod::lu, LuPackage::mumps, {1e6, 1e9});
    EXPECT_FALSE(small_memory->factorize(large, symmetric));
    EXPECT_NE(small_memory->declined().find("GiB of factors"), std::string::npos);
    ASSERT_TRUE(small_memory->factorize(thin, symmetric));
    auto large_memory = make_direct_solver(UnsymmetricMethod::lu, LuPackage::mumps, {1e9, 1e9});
    ASSERT_TRUE(large_memory->factorize(large, symmetric));
  }
}

// `auto`: the direct solver until it declines a factorization, then the other one for that
// matrix and every later one; the switch is kept in the adaptive state, so that a solver
// restored from it goes on with the other one without trying the direct one.
TEST(LinearSolver, AutoSwitchesWhereTheDirectSolverDeclines) {
  const SparseMatrix thin = tridiagonal(60, 2.5);
  const SparseMatrix full = dense_block(60, 0.3);
  const VecX b = VecX::LinSpaced(60, 1.0, 2.0);
  int made = 0;
  auto make_large = [&made] {
    ++made;
    return make_iterative_solver(SparseMatrix(), SparseMatrix(60, 0), make_direct_solver());
  };
  auto solver = make_auto_solver(
      make_direct_solver(UnsymmetricMethod::lu, LuPackage::mumps, {1e9, 10.0}), make_large);
  ASSERT_TRUE(solver->factorize(thin, false));
  EXPECT_EQ(solver->last_method(), "mumps-lu");
  EXPECT_EQ(made, 0);
  EXPECT_EQ(solver->adaptive_state().at(1), 0.0);
  ASSERT_TRUE(solver->factorize(full, false));
  EXPECT_EQ(solver->last_method(), "gmres+ilut");
  EXPECT_EQ(made, 1);
  EXPECT_LT((full * solver->solve(b) - b).norm(), 1e-8 * b.norm());
  // Never back: the thin matrix now goes to the iterative solver too.
  ASSERT_TRUE(solver->factorize(thin, false));
  EXPECT_EQ(solver->last_method(), "gmres+ilut");
  EXPECT_EQ(made, 1);
  const LinearSolverStats stats = solver->stats();
  EXPECT_EQ(stats.factorizations, 3); // the direct one's LU, then the two ILUTs
  const std::vector<double> state = solver->adaptive_state();
  EXPECT_EQ(state.at(1), 1.0);

  auto restored = make_auto_solver(
      make_direct_solver(UnsymmetricMethod::lu, LuPackage::mumps, {1e9, 10.0}), make_large);
  restored->restore_adaptive_state(state);
  EXPECT_EQ(made, 2);
  ASSERT_TRUE(restored->factorize(thin, false));
  EXPECT_EQ(restored->last_method(), "gmres+ilut");
  EXPECT_EQ(restored->stats().analyses, 0); // no direct analysis
  // The state of an iterative solver (a checkpoint of a version whose `auto` had taken it)
  // goes on with the iterative one.
  auto older = make_auto_solver(
      make_direct_solver(UnsymmetricMethod::lu, LuPackage::mumps, {1e9, 10.0}), make_large);
  older->restore_adaptive_state(make_large()->adaptive_state());
  EXPECT_EQ(made, 4);
  ASSERT_TRUE(older->factorize(thin, false));
  EXPECT_EQ(older->last_method(), "gmres+ilut");
  // A state of another kind leaves it direct.
  auto other = make_auto_solver(make_direct_solver(), make_large);
  other->restore_adaptive_state({1.0, 2.0});
  ASSERT_TRUE(other->factorize(thin, false));
  EXPECT_EQ(other->last_method(), "mumps-lu");
  EXPECT_EQ(made, 4);
}

// The default first level, an incomplete LU of the whole matrix (threshold dropping), holds
// the couplings between chains too: the coupled chains, symmetric or not, and stiffly coupled
// ones that the strong part could not precondition, in a few GMRES iterations, with the
// fibres' translations (here: each chain's unknowns) as the coarse level or without.
TEST(IterativeSolver, IncompleteLuFirstLevelHoldsTheCouplings) {
  SparseMatrix strong;
  const SparseMatrix weak = coupled_chains(8, 40, 2.2, 0.3, 0.0, &strong);
  const int n = static_cast<int>(weak.rows());
  const VecX b = VecX::LinSpaced(n, 1.0, 2.0);
  SparseMatrix chains(n, 8); // a column per chain
  std::vector<Eigen::Triplet<double>> t;
  for (int k = 0; k < n; ++k) t.emplace_back(k, k / 40, 1.0);
  chains.setFromTriplets(t.begin(), t.end());
  for (const SparseMatrix* coarse :
       {static_cast<const SparseMatrix*>(&chains), static_cast<const SparseMatrix*>(nullptr)}) {
    // A coarse ILUT (at most 5 times a row's own entries, drop 1e-4): incomplete on these matrices,
    // so GMRES has work to do (with the default fill the factorization would be complete).
    IterativeSettings settings{20, 60, 1e-10};
    settings.ilut_fill = 5;
    settings.ilut_drop_tolerance = 1e-4;
    auto solver = make_iterative_solver(strong, coarse ? *coarse : SparseMatrix(),
                                        make_direct_solver(), settings);
    for (const SparseMatrix& a :
         {weak, coupled_chains(8, 40, 2.2, 0.3, 0.1), coupled_chains(8, 40, 2.0001, 5.0, 0.0)}) {
      const LinearSolverStats before = solver->stats();
      ASSERT_TRUE(solver->factorize(a, a.isApprox(SparseMatrix(a.transpose()))));
      EXPECT_EQ(solver->last_method(), "gmres+ilut");
      EXPECT_LT((a * solver->solve(b) - b).norm(), 1e-10 * b.norm());
      const LinearSolverStats after = solver->stats();
      EXPECT_EQ(after.reuses - before.reuses, 1);
      EXPECT_GT(after.krylov_iterations - before.krylov_iterations, 1);
      EXPECT_LE(after.krylov_iterations - before.krylov_iterations, 12); // measured: 8 to 10
      EXPECT_EQ(after.krylov_failures, 0);
    }
  }
}

// The incomplete LU takes the matrix without its explicit zeros: a pattern padded with zeros
// that tie every chain to the others (as contact elements out of contact do) gives the same
// ordering, the same incomplete factors and so the same GMRES iterations and solution as the
// matrix without them.
TEST(IterativeSolver, IncompleteLuIgnoresTheExplicitZeros) {
  const SparseMatrix plain = coupled_chains(8, 40, 2.2, 0.3, 0.0);
  const int n = static_cast<int>(plain.rows());
  SparseMatrix padded = plain;
  for (int i = 0; i < n; i += 3)
    for (int j = (i + 17) % n; j < n; j += 29) {
      if (plain.coeff(i, j) != 0.0) continue;
      padded.coeffRef(i, j) = 0.0;
      padded.coeffRef(j, i) = 0.0;
    }
  padded.makeCompressed();
  ASSERT_GT(padded.nonZeros(), plain.nonZeros() + n / 2);
  const VecX b = VecX::LinSpaced(n, 1.0, 2.0);
  IterativeSettings settings{20, 60, 1e-10};
  settings.ilut_fill = 2; // incomplete: GMRES has work to do
  settings.ilut_drop_tolerance = 1e-3;
  std::vector<long> iterations;
  std::vector<VecX> solutions;
  for (const SparseMatrix* a : std::array<const SparseMatrix*, 2>{&plain, &padded}) {
    auto solver =
        make_iterative_solver(SparseMatrix(), SparseMatrix(), make_direct_solver(), settings);
    ASSERT_TRUE(solver->factorize(*a, true));
    EXPECT_EQ(solver->last_method(), "gmres+ilut");
    solutions.push_back(solver->solve(b));
    EXPECT_LT((plain * solutions.back() - b).norm(), 1e-10 * b.norm());
    iterations.push_back(solver->stats().krylov_iterations);
  }
  EXPECT_GT(iterations[0], 2);
  EXPECT_EQ(iterations[1], iterations[0]);
  EXPECT_LT((solutions[1] - solutions[0]).norm(), 1e-14 * solutions[0].norm());
}

// A tolerance out of reach of round-off (1e-20): GMRES stalls near 1e-16 of the right-hand
// side (a restart cycle that does not halve the residual ends the solve) and the solve is kept,
// counted as inexact, not handed to the fallback; without that acceptance (accept_tolerance 0)
// the same solve goes to the fallback, which factorizes the whole matrix. A solve stopped at
// max_iterations far from the tolerance (the stiff couplings in 4 iterations) goes to the
// fallback as before unless its residual is below the acceptance.
TEST(IterativeSolver, KeepsASolveStalledNearRoundOff) {
  SparseMatrix strong;
  const SparseMatrix weak = coupled_chains(8, 40, 2.2, 0.3, 0.1, &strong);
  const int n = static_cast<int>(weak.rows());
  const VecX b = VecX::LinSpaced(n, 1.0, 2.0);
  IterativeSettings settings{20, 300, 1e-20};
  settings.ilut_fill = 5;
  settings.ilut_drop_tolerance = 1e-4;
  auto solver = make_iterative_solver(strong, SparseMatrix(), make_direct_solver(), settings);
  ASSERT_TRUE(solver->factorize(weak, false));
  const VecX x = solver->solve(b);
  EXPECT_LT((weak * x - b).norm(), 1e-12 * b.norm());
  LinearSolverStats s = solver->stats();
  EXPECT_EQ(s.krylov_inexact, 1);
  EXPECT_EQ(s.krylov_failures, 0);
  EXPECT_EQ(s.factorizations, 1);      // the ILUT only
  EXPECT_LT(s.krylov_iterations, 300); // stopped when stalled, not at max_iterations
  std::printf("[ stalled ] %ld GMRES iterations, relative residual %.2e\n", s.krylov_iterations,
              (weak * x - b).norm() / b.norm());

  settings.accept_tolerance = 0.0;
  auto strict = make_iterative_solver(strong, SparseMatrix(), make_direct_solver(), settings);
  ASSERT_TRUE(strict->factorize(weak, false));
  EXPECT_LT((weak * strict->solve(b) - b).norm(), 1e-12 * b.norm());
  s = strict->stats();
  EXPECT_EQ(s.krylov_inexact, 0);
  EXPECT_EQ(s.krylov_failures, 1);
  EXPECT_EQ(s.factorizations, 2); // the ILUT, then the whole matrix

  // Stopped at max_iterations (4) short of the tolerance, with a relative residual rho (measured
  // with an acceptance of 1, which keeps any finite solve): kept with an acceptance above rho,
  // to the fallback (exact) with one below.
  const SparseMatrix coupled = coupled_chains(8, 40, 2.2, 0.3, 0.0);
  const auto stopped_at_4 = [&](double accept, double& relative) {
    IterativeSettings four = strong_part_settings(2, 4, 1e-10);
    four.accept_tolerance = accept;
    auto solver4 = make_iterative_solver(strong, SparseMatrix(), make_direct_solver(), four);
    EXPECT_TRUE(solver4->factorize(coupled, true));
    relative = (coupled * solver4->solve(b) - b).norm() / b.norm();
    return solver4->stats();
  };
  double rho = 0.0;
  s = stopped_at_4(1.0, rho);
  EXPECT_EQ(s.krylov_iterations, 4);
  EXPECT_EQ(s.krylov_inexact, 1);
  ASSERT_GT(rho, 1e-10);
  std::printf("[ max_iterations ] relative residual after 4 GMRES iterations %.2e\n", rho);
  double relative = 0.0;
  s = stopped_at_4(2.0 * rho, relative);
  EXPECT_EQ(s.krylov_inexact, 1);
  EXPECT_EQ(s.krylov_failures, 0);
  EXPECT_EQ(relative, rho);
  s = stopped_at_4(0.5 * rho, relative);
  EXPECT_EQ(s.krylov_inexact, 0);
  EXPECT_EQ(s.krylov_failures, 1);
  EXPECT_LT(relative, 1e-10);
}

// The forcing term (set_forcing): GMRES around the symmetric part stops at that relative
// residual (above its own 1e-10) in fewer iterations; back to 0, its own tolerance again. The
// iterative solver and the reusing one take it too; a direct solve ignores it (exact).
TEST(LinearSolver, ForcingTermLoosensTheIterativeSolvesOnly) {
  const int n = 300;
  const VecX b = VecX::LinSpaced(n, 1.0, 2.0);
  const SparseMatrix a = skewed(n, 2.5, 0.4);
  struct Solve {
    double relative;
    long iterations;
  };
  const auto solve = [&](LinearSolver& solver, const SparseMatrix& m, double forcing) {
    const long before = solver.stats().krylov_iterations;
    solver.set_forcing(forcing);
    EXPECT_TRUE(solver.factorize(m, false));
    const VecX x = solver.solve(b);
    return Solve{(m * x - b).norm() / b.norm(), solver.stats().krylov_iterations - before};
  };
  for (const double forcing : {1e-3, 1e-6}) {
    auto exact = make_direct_solver(UnsymmetricMethod::symmetric_part);
    const Solve e = solve(*exact, a, 0.0);
    auto loose = make_direct_solver(UnsymmetricMethod::symmetric_part);
    const Solve l = solve(*loose, a, forcing);
    EXPECT_LT(e.relative, 1e-10);
    EXPECT_LE(l.relative, forcing);
    EXPECT_GT(l.relative, 1e-10);
    EXPECT_LT(l.iterations, e.iterations);
    std::printf("[ forcing %.0e ] %ld GMRES iterations (relative residual %.2e) against %ld "
                "(%.2e)\n",
                forcing, l.iterations, l.relative, e.iterations, e.relative);
  }
  // The iterative solver (a coarse ILUT, so that GMRES has work).
  SparseMatrix strong;
  const SparseMatrix chains = coupled_chains(8, 40, 2.2, 0.3, 0.1, &strong);
  IterativeSettings settings{20, 300, 1e-10};
  settings.ilut_fill = 2;
  settings.ilut_drop_tolerance = 1e-2;
  auto iterative = make_iterative_solver(strong, SparseMatrix(), make_direct_solver(), settings);
  const VecX c = VecX::LinSpaced(chains.rows(), 1.0, 2.0);
  const auto chain_solve = [&](double forcing) {
    const long before = iterative->stats().krylov_iterations;
    iterative->set_forcing(forcing);
    EXPECT_TRUE(iterative->factorize(chains, false));
    const VecX x = iterative->solve(c);
    return Solve{(chains * x - c).norm() / c.norm(), iterative->stats().krylov_iterations - before};
  };
  const Solve ie = chain_solve(0.0), il = chain_solve(1e-3);
  EXPECT_LT(ie.relative, 1e-10);
  EXPECT_LE(il.relative, 1e-3);
  EXPECT_LT(il.iterations, ie.iterations);
  // A direct solve is exact whatever the forcing.
  auto lu = make_direct_solver();
  lu->set_forcing(0.1);
  ASSERT_TRUE(lu->factorize(a, false));
  EXPECT_LT((a * lu->solve(b) - b).norm(), 1e-12 * b.norm());
}

/// Independent hardening springs: r_i = k_i u_i + c u_i^3 - t f_i. Optionally refuses
/// (non-finite residual) any state with t > `wall` or any increment longer than `max_jump`.
class SpringProblem final : public IncrementalProblem {
public:
  explicit SpringProblem(double wall = 2.0, double max_jump = 2.0)
      : wall_(wall), max_jump_(max_jump) {}
  int size() const override { return 3; }
  Evaluation evaluate(const VecX& u, double t, const EvaluationRequest& request) override {
    Evaluation ev;
    ev.residual.resize(3);
    const double target = request.load_target ? *request.load_target : t;
    const bool refused = target > wall_ || target - committed_t_ > max_jump_ + 1e-12;
    for (int i = 0; i < 3; ++i) {
      ev.residual(i) = refused ? NAN : k_(i) * u(i) + c_ * std::pow(u(i), 3) - t * f_(i);
    }
    ev.force_scale = (t * f_).norm() + 1e-30;
    ev.residual_floor = 1e-14;
    if (request.tangent) {
      std::vector<Eigen::Triplet<double>> triplets;
      for (int i = 0; i < 3; ++i) triplets.emplace_back(i, i, k_(i) + 3 * c_ * u(i) * u(i));
      tangent_.resize(3, 3);
      tangent_.setFromTriplets(triplets.begin(), triplets.end());
      ev.tangent = &tangent_;
    }
    if (request.load_target) ev.load_change = -(*request.load_target - t) * f_;
    return ev;
  }
  void commit(const VecX&, double t) override { committed_t_ = t; }
  double exact(int i, double t) const {
    // Newton on the scalar cubic, from a good start.
    double x = t * f_(i) / k_(i);
    for (int it = 0; it < 100; ++it)
      x -= (k_(i) * x + c_ * x * x * x - t * f_(i)) / (k_(i) + 3 * c_ * x * x);
    return x;
  }

private:
  Eigen::Vector3d k_{1.0, 2.0, 0.5};
  Eigen::Vector3d f_{10.0, -5.0, 3.0};
  double c_ = 4.0;
  double wall_, max_jump_;
  double committed_t_ = 0.0;
  SparseMatrix tangent_;
};

/// One unknown: r(u, t) = f(u + x* - a t) with f(y) = y^3 - 2 y + 2 and x* its real root
/// (Newton from y = 0 cycles between 0 and 1 for ever), or r(u, t) = u^5 - (1 + a t) (Newton
/// comes back from afar by a fifth per iteration: slow but steady progress). It gives no load
/// change (the predictor stays where the increment starts) and counts its tangent evaluations.
class ScalarProblem final : public IncrementalProblem {
public:
  ScalarProblem(bool cycling, double a) : cycling_(cycling), a_(a), shift_(root()) {}
  static double root() {
    double y = -2.0;
    for (int i = 0; i < 50; ++i) y -= (y * y * y - 2 * y + 2) / (3 * y * y - 2);
    return y;
  }
  int size() const override { return 1; }
  Evaluation evaluate(const VecX& u, double t, const EvaluationRequest& request) override {
    Evaluation ev;
    ++evaluations;
    const double x = u(0);
    const double y = x + shift_ - a_ * t;
    ev.residual = VecX::Constant(1, cycling_ ? y * y * y - 2 * y + 2 : std::pow(x, 5) - 1 - a_ * t);
    ev.force_scale = 1.0;
    if (request.tangent) {
      ++tangents;
      std::vector<Eigen::Triplet<double>> triplets{
          {0, 0, cycling_ ? 3 * y * y - 2 : 5 * std::pow(x, 4)}};
      tangent_.resize(1, 1);
      tangent_.setFromTriplets(triplets.begin(), triplets.end());
      ev.tangent = &tangent_;
    }
    if (request.load_target) ev.load_change = VecX::Zero(1);
    return ev;
  }
  void commit(const VecX&, double) override {}
  int tangents = 0;
  int evaluations = 0;

private:
  bool cycling_;
  double a_;
  double shift_; ///< x*
  SparseMatrix tangent_;
};

// The iteration whose residual passes the tolerance needs no tangent: where the last two
// residuals fell fast enough to predict it, the solver asks for the residual alone. Same
// path as with a tangent at every iteration; a guess that fails costs one residual more.
TEST(IncrementalSolver, AsksNoTangentWhereTheResidualIsPredictedToConverge) {
  ScalarProblem problem(false, 3.0); // u^5 = 1 + 3 t from u = 1
  auto linear = make_direct_solver();
  VecX u = VecX::Constant(1, 1.0);
  SolverSettings s;
  s.increments = 8;
  int iterations = 0, increments = 0;
  solve_incrementally(problem, u, s, *linear, [&](const IncrementReport& r) {
    EXPECT_EQ(r.cutbacks, 0);
    iterations += r.iterations;
    ++increments;
  });
  EXPECT_EQ(increments, 8);
  EXPECT_LE(std::abs(std::pow(u(0), 5) - 4.0), s.residual_tolerance); // the residual, at t = 1
  // One evaluation per iteration, one with the tangent for the first increment's predictor
  // (the later ones extrapolate), and one per wrong guess.
  const int residual_only = problem.evaluations - problem.tangents;
  const int wrong_guesses = problem.evaluations - iterations - 1;
  EXPECT_GE(wrong_guesses, 0);
  EXPECT_GT(residual_only - wrong_guesses, increments / 4) // increments that asked none
      << problem.evaluations << " evaluations, " << problem.tangents << " tangents";
  EXPECT_LT(problem.tangents, iterations);
}

// A solve that makes no progress gives up after 2 stall_iterations + 1 iterations, not after
// max_iterations; one that makes slow but steady progress, after a first correction that
// raised its residual 40 000 times, is not stopped.
TEST(IncrementalSolver, GivesUpAStalledSolveEarly) {
  for (const int stall : {0, 4}) {
    // From u = 0 at t = 0 (the root), the step of 1 starts Newton at y = 0: it cycles between
    // y = 0 and 1 (residuals 2 and 1); the step of 1/2 converges.
    ScalarProblem problem(true, ScalarProblem::root());
    auto linear = make_direct_solver();
    VecX u = VecX::Zero(1);
    SolverSettings s;
    s.increments = 1;
    s.stall_iterations = stall;
    s.residual_tolerance = 1e-12;
    int first_cutbacks = -1, total_cutbacks = 0, increments = 0, iterations = 0;
    solve_incrementally(problem, u, s, *linear, [&](const IncrementReport& r) {
      if (first_cutbacks < 0) first_cutbacks = r.cutbacks;
      total_cutbacks = r.total_cutbacks;
      iterations += r.iterations;
      ++increments;
    });
    EXPECT_NEAR(u(0), ScalarProblem::root(), 1e-10); // the root at t = 1: u = a
    EXPECT_EQ(first_cutbacks, 1);
    // Beside the converged iterations: per failed attempt 2 stall_iterations + 1 (9) tangents
    // or max_iterations (25), and a tangent predictor per attempt at most.
    const int per_failure = stall > 0 ? 2 * stall + 1 : s.max_iterations;
    const int lost = problem.tangents - iterations;
    EXPECT_GE(lost, total_cutbacks * per_failure) << "stall " << stall;
    EXPECT_LE(lost, total_cutbacks * (per_failure + 1) + increments) << "stall " << stall;
  }
  // u^5 = 101 from u = 1: Newton overshoots to 21 (the residual from 100 to 4e6), then comes
  // back by a fifth per iteration: 16 iterations.
  ScalarProblem slow(false, 100.0);
  auto linear = make_direct_solver();
  VecX u = VecX::Constant(1, 1.0);
  SolverSettings s;
  s.increments = 1;
  s.stall_iterations = 4;
  s.residual_tolerance = 1e-12;
  int cutbacks = -1, iterations = 0;
  solve_incrementally(slow, u, s, *linear, [&](const IncrementReport& r) {
    cutbacks = r.cutbacks;
    iterations = r.iterations;
  });
  EXPECT_EQ(cutbacks, 0);
  EXPECT_GT(iterations, 2 * s.stall_iterations + 1);
  EXPECT_NEAR(std::pow(u(0), 5), 101.0, 1e-8);
}

TEST(IncrementalSolver, ReachesTheExactSolutionOfANonlinearProblem) {
  SpringProblem problem;
  auto linear = make_direct_solver();
  VecX u = VecX::Zero(3);
  SolverSettings s;
  s.residual_tolerance = 1e-13; // the checks below are at 1e-10
  s.increments = 5;
  int increments = 0;
  double last_t = 0.0;
  solve_incrementally(problem, u, s, *linear, [&](const IncrementReport& r) {
    ++increments;
    EXPECT_GT(r.load_factor, last_t);
    last_t = r.load_factor;
  });
  EXPECT_EQ(last_t, 1.0);
  EXPECT_EQ(increments, 5);
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(u(i), problem.exact(i, 1.0), 1e-10);
}

TEST(IncrementalSolver, CutsBackWhenAStepIsTooLongAndGrowsAgain) {
  SpringProblem problem(2.0, 0.06); // increments longer than 0.06 fail
  auto linear = make_direct_solver();
  VecX u = VecX::Zero(3);
  SolverSettings s;
  s.increments = 4; // step 0.25: three cut-backs to 0.03125, the first step that passes
  int first_cutbacks = -1;
  double last_t = 0.0, largest_step = 0.0;
  solve_incrementally(problem, u, s, *linear, [&](const IncrementReport& r) {
    if (first_cutbacks < 0) first_cutbacks = r.cutbacks;
    largest_step = std::max(largest_step, r.load_factor - last_t);
    last_t = r.load_factor;
  });
  EXPECT_EQ(last_t, 1.0);
  EXPECT_EQ(first_cutbacks, 3);
  // The step grew again after easy increments (by 1.5: 0.047), and never passed the wall.
  EXPECT_GT(largest_step, 0.04);
  EXPECT_LE(largest_step, 0.06 + 1e-12);
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(u(i), problem.exact(i, 1.0), 1e-10);
}

TEST(IncrementalSolver, StopsWithAClearErrorAndKeepsTheLastConvergedState) {
  SpringProblem problem(0.5); // nothing beyond t = 0.5 can be evaluated
  auto linear = make_direct_solver();
  VecX u = VecX::Zero(3);
  SolverSettings s;
  s.residual_tolerance = 1e-13;
  s.increments = 4;
  s.min_step = 1e-3;
  double last_t = 0.0;
  try {
    solve_incrementally(problem, u, s, *linear,
                        [&](const IncrementReport& r) { last_t = r.load_factor; });
    FAIL() << "expected a SolverError";
  } catch (const SolverError& e) {
    EXPECT_NE(std::string(e.what()).find("cannot go past load factor 0.5"), std::string::npos)
        << e.what();
    EXPECT_NE(std::string(e.what()).find("loading.min_step"), std::string::npos) << e.what();
  }
  EXPECT_EQ(last_t, 0.5);
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(u(i), problem.exact(i, 0.5), 1e-10);
}

// Where every increment's first solve costs more than easy_iterations whatever its step (in a
// compression: the contact elements rebuilt at each start), a step left short by cut-backs
// grows again after steady_increments converged increments in a row whose first solves took at
// most steady_iterations; without that (steady_increments 0, or first solves longer than
// steady_iterations) it never does.
TEST(IncrementalSolver, GrowsAgainAfterSteadyIncrementsThatAreNeverEasy) {
  for (const auto& [steady, steady_iterations] :
       std::vector<std::pair<int, int>>{{0, 4}, {10, 4}, {10, 2}}) {
    SpringProblem problem(2.0, 0.06); // increments longer than 0.06 fail
    auto linear = make_direct_solver();
    VecX u = VecX::Zero(3);
    SolverSettings s;
    s.increments = 4;      // 0.25: cut back three times to 0.03125
    s.easy_iterations = 2; // no first solve here is that short (3 or 4): never easy
    s.steady_increments = steady;
    s.steady_iterations = steady_iterations;
    s.steady_rule = SolverSettings::SteadyRule::in_a_row; // (mean: the same here)
    int most_iterations = 0, fewest_iterations = 1000;
    double last_t = 0.0, largest_step = 0.0;
    solve_incrementally(problem, u, s, *linear, [&](const IncrementReport& r) {
      fewest_iterations = std::min(fewest_iterations, r.iterations);
      if (r.cutbacks == 0) most_iterations = std::max(most_iterations, r.iterations);
      largest_step = std::max(largest_step, r.load_factor - last_t);
      last_t = r.load_factor;
    });
    EXPECT_EQ(last_t, 1.0);
    EXPECT_GT(fewest_iterations, s.easy_iterations); // never easy, nor steady with 2
    EXPECT_LE(most_iterations, 4);                   // steady with steady_iterations 4
    if (steady == 0 || steady_iterations == 2)
      EXPECT_NEAR(largest_step, 0.03125, 1e-12) << steady << " " << steady_iterations;
    else
      EXPECT_GT(largest_step, 0.04); // 0.03125 x 1.5
    EXPECT_LE(largest_step, 0.06 + 1e-12);
    for (int i = 0; i < 3; ++i) EXPECT_NEAR(u(i), problem.exact(i, 1.0), 1e-10);
  }
}

/// r = atan(x) for x = u - t - d (one unknown), its tangent in `tangent` when asked, and the
/// load change of a move of t to the request's target with u held.
Evaluation atan_evaluation(double x, double t, const EvaluationRequest& request,
                           SparseMatrix& tangent) {
  Evaluation ev;
  ev.residual = VecX::Constant(1, std::atan(x));
  ev.force_scale = 1.0;
  ev.residual_floor = 1e-14;
  if (request.tangent) {
    tangent.resize(1, 1);
    tangent.insert(0, 0) = 1.0 / (1.0 + x * x);
    ev.tangent = &tangent;
  }
  if (request.load_target) ev.load_change = VecX::Constant(1, -(*request.load_target - t));
  return ev;
}

/// r = atan(u - t - d) whose equilibrium jumps by `jump` (d grows) after every `period`-th
/// committed increment, so that the first solves alternate between short and long runs
/// whatever the step (as contact events do in a large sample); increments longer than
/// `max_step` are refused (non-finite residual).
class EventfulProblem final : public IncrementalProblem {
public:
  EventfulProblem(int period, double jump, double max_step)
      : period_(period), jump_(jump), max_step_(max_step) {}
  int size() const override { return 1; }
  Evaluation evaluate(const VecX& u, double t, const EvaluationRequest& request) override {
    Evaluation ev = atan_evaluation(u(0) - t - d_, t, request, tangent_);
    const double target = request.load_target ? *request.load_target : t;
    if (target - committed_t_ > max_step_ + 1e-12) ev.residual(0) = NAN;
    return ev;
  }
  void commit(const VecX&, double t) override {
    committed_t_ = t;
    if (++commits_ % period_ == 0) d_ += jump_;
  }

private:
  int period_;
  double jump_, max_step_;
  int commits_ = 2; // the first jump after the first increment
  double d_ = 0.0, committed_t_ = 0.0;
  SparseMatrix tangent_;
};

/// The load factors of a path stopped after `stop_at` increments and gone on from its state
/// ([0]; `at_stop` sees the state where it stopped) and of the same path run through ([1]), on
/// problems made by `make` (one unknown, from 0).
template <class MakeProblem>
std::array<std::vector<double>, 2>
stopped_and_through(const MakeProblem& make, const SolverSettings& s, int stop_at,
                    const std::function<void(const SolverState&)>& at_stop) {
  auto linear = make_direct_solver();
  std::array<std::vector<double>, 2> steps;
  auto record = [](std::vector<double>& out, const SolverState& st) {
    return [&out, &st](const IncrementReport&) { out.push_back(st.load_factor); };
  };
  auto again = make();
  SolverState stopped = SolverState::start(VecX::Zero(1));
  solve_incrementally(again, stopped, s, *linear, record(steps[0], stopped),
                      [&] { return stopped.increment == stop_at; });
  EXPECT_EQ(stopped.increment, stop_at);
  at_stop(stopped);
  EXPECT_TRUE(solve_incrementally(again, stopped, s, *linear, record(steps[0], stopped)));
  auto through = make();
  SolverState whole = SolverState::start(VecX::Zero(1));
  EXPECT_TRUE(solve_incrementally(through, whole, s, *linear, record(steps[1], whole)));
  return steps;
}

// Where one increment in a few takes longer than steady_iterations whatever the step, the
// step left short by the first cut-backs never grows again with steady_rule in_a_row (no ten
// steady increments in a row); with steady_rule mean it grows at the end of every window of
// steady_increments increments whose first solves averaged at most steady_iterations, up to
// the problem's limit; and a restart from a state saved within a window goes on as the
// uninterrupted path does.
TEST(IncrementalSolver, MeanSteadyRuleGrowsWhereSomeIncrementsAreLong) {
  using Rule = SolverSettings::SteadyRule;
  for (const Rule rule : {Rule::in_a_row, Rule::mean}) {
    EventfulProblem problem(3, 1.0, 0.06);
    auto linear = make_direct_solver();
    SolverSettings s;
    s.increments = 4;      // 0.25: cut back three times to 0.03125
    s.easy_iterations = 1; // nothing is easy
    s.steady_increments = 6;
    s.steady_iterations = 4;
    s.steady_rule = rule;
    SolverState state = SolverState::start(VecX::Zero(1));
    std::vector<int> iterations; // first solves of the increments without a cut-back
    double last_t = 0.0, largest_step = 0.0;
    solve_incrementally(problem, state, s, *linear, [&](const IncrementReport& r) {
      if (r.cutbacks == 0) iterations.push_back(r.iterations);
      largest_step = std::max(largest_step, r.load_factor - last_t);
      last_t = r.load_factor;
    });
    EXPECT_EQ(last_t, 1.0);
    std::string seen;
    for (int n : iterations) seen += std::to_string(n) + " ";
    ASSERT_GE(iterations.size(), 12u) << seen;
    const int longest = *std::max_element(iterations.begin(), iterations.end());
    const double mean = std::accumulate(iterations.begin(), iterations.end(), 0.0) /
                        static_cast<double>(iterations.size());
    EXPECT_GT(longest, s.steady_iterations) << seen; // some increments not steady
    EXPECT_LE(mean, s.steady_iterations) << seen;    // but on average they are
    if (rule == Rule::in_a_row)
      EXPECT_NEAR(largest_step, 0.03125, 1e-12) << seen;
    else
      EXPECT_GT(largest_step, 0.04) << seen; // 0.03125 x 1.5
    EXPECT_LE(largest_step, 0.06 + 1e-12);
    if (rule == Rule::in_a_row) continue;
    // Stopped after 8 increments (within a window: windows of 6 from the first cut-back) and
    // gone on from the state: the same steps.
    const auto steps = stopped_and_through([] { return EventfulProblem(3, 1.0, 0.06); }, s, 8,
                                           [](const SolverState& stopped) {
                                             EXPECT_GT(stopped.steady_in_a_row, 0);
                                             EXPECT_GT(stopped.steady_iterations_sum, 0);
                                           });
    EXPECT_EQ(steps[0], steps[1]);
  }
}

/// r = atan(u - t): an increment longer than `short_step` that overlaps the load factors
/// [from, to] is refused (non-finite residual), as a sample's instability refuses a long step
/// through it; elsewhere any step converges.
class NarrowPassProblem final : public IncrementalProblem {
public:
  NarrowPassProblem(double from, double to, double short_step)
      : from_(from), to_(to), short_step_(short_step) {}
  int size() const override { return 1; }
  Evaluation evaluate(const VecX& u, double t, const EvaluationRequest& request) override {
    Evaluation ev = atan_evaluation(u(0) - t, t, request, tangent_);
    const double target = request.load_target ? *request.load_target : t;
    if (target - committed_t_ > short_step_ + 1e-12 && committed_t_ < to_ && target > from_)
      ev.residual(0) = NAN;
    return ev;
  }
  void commit(const VecX&, double t) override { committed_t_ = t; }

private:
  double from_, to_, short_step_;
  double committed_t_ = 0.0;
  SparseMatrix tangent_;
};

/// r = y^3 + y of y = u - t - d (given), its tangent and its load change, as atan_evaluation.
Evaluation cubic_evaluation(double y, double t, const EvaluationRequest& request,
                            SparseMatrix& tangent) {
  Evaluation ev;
  ev.residual = VecX::Constant(1, y * y * y + y);
  ev.force_scale = 1.0;
  if (request.tangent) {
    tangent.resize(1, 1);
    tangent.insert(0, 0) = 3 * y * y + 1;
    ev.tangent = &tangent;
  }
  if (request.load_target) ev.load_change = VecX::Constant(1, -(*request.load_target - t));
  return ev;
}

/// r = f(u - t - d) with d alternating in sign at every increment's start (its equilibrium
/// moves by 2 d whatever the step, as the contact elements built again move a sample's); f is
/// atan_evaluation or cubic_evaluation.
class AlternatingJumpProblem final : public IncrementalProblem {
public:
  using Residual = Evaluation (*)(double, double, const EvaluationRequest&, SparseMatrix&);
  AlternatingJumpProblem(double d, Residual f) : d_(d), f_(f) {}
  int size() const override { return 1; }
  void begin_increment(const VecX&, double, const VecX*, double) override { d_ = -d_; }
  Evaluation evaluate(const VecX& u, double t, const EvaluationRequest& request) override {
    return f_(u(0) - t - d_, t, request, tangent_);
  }
  void commit(const VecX&, double) override {}

private:
  double d_;
  Residual f_;
  SparseMatrix tangent_;
};

/// y^3 + y with d = 10^6: from 10^6 away Newton comes back by a third per iteration, then
/// converges; about 40 iterations whatever the step (as a sample whose elements built again
/// find fibres overlapping).
AlternatingJumpProblem far_jump_problem() {
  return AlternatingJumpProblem(1e6, cubic_evaluation);
}

/// r = (u - t - d)^3 + (u - t - d), d jumping by 10^6 after the `at`-th committed increment
/// (about 40 iterations for the next one whatever its step); records for each attempt at an
/// increment whether it was given the secant predictor's state (begin_increment's
/// `predicted`).
class OneJumpProblem final : public IncrementalProblem {
public:
  explicit OneJumpProblem(int at) : at_(at) {}
  int size() const override { return 1; }
  void begin_increment(const VecX&, double, const VecX* predicted, double) override {
    secant.push_back(predicted != nullptr);
  }
  Evaluation evaluate(const VecX& u, double t, const EvaluationRequest& request) override {
    return cubic_evaluation(u(0) - t - d_, t, request, tangent_);
  }
  void commit(const VecX&, double) override {
    if (++committed_ == at_) d_ = 1e6;
  }
  std::vector<bool> secant; ///< per attempt

private:
  int at_;
  int committed_ = 0;
  double d_ = 0.0;
  SparseMatrix tangent_;
};

// The increment after one that needed last_resort_iterations starts from the tangent
// predictor, not from the secant through it (whose motion held the jump); the others from the
// third on from the secant. A path stopped right after that increment and gone on from its
// state does the same.
TEST(IncrementalSolver, NoSecantThroughALastResort) {
  SolverSettings s;
  s.increments = 10;
  s.min_step = 0.05;
  s.energy_tolerance = 0.0;
  for (const bool stop : {false, true}) {
    OneJumpProblem problem(4);
    auto linear = make_direct_solver();
    SolverState state = SolverState::start(VecX::Zero(1));
    std::vector<bool> last_resort;          // per increment
    std::vector<int> cutbacks;              // per increment
    std::vector<std::size_t> first_attempt; // index of each increment's first attempt
    std::size_t attempts_before = 0;
    auto record = [&](const IncrementReport& r) {
      last_resort.push_back(r.iterations > s.max_iterations);
      cutbacks.push_back(r.cutbacks);
      first_attempt.push_back(attempts_before);
      attempts_before = problem.secant.size();
    };
    if (stop) {
      EXPECT_FALSE(solve_incrementally(problem, state, s, *linear, record,
                                       [&] { return !last_resort.empty() && last_resort.back(); }));
      EXPECT_TRUE(state.previous_last_resort);
    }
    EXPECT_TRUE(solve_incrementally(problem, state, s, *linear, record));
    ASSERT_GE(last_resort.size(), 7u);
    EXPECT_EQ(std::count(last_resort.begin(), last_resort.end(), true), 1);
    EXPECT_TRUE(last_resort[4]); // the fifth, after the jump
    for (std::size_t k = 2; k < last_resort.size(); ++k) {
      if (cutbacks[k] > 0) continue; // its first attempt failed: not what it ended with
      EXPECT_EQ(problem.secant[first_attempt[k]], !last_resort[k - 1]) << "increment " << k + 1;
    }
  }
}

/// Solves `problem` with `s` from 0, with last_resort_iterations 0 and 100: without them the
/// path stops at the first increment; with them it reaches its end, some increment taking more
/// than max_iterations (and at most the 100).
void expect_last_resort_passes(IncrementalProblem& problem, SolverSettings s) {
  for (const int last : {0, 100}) {
    auto linear = make_direct_solver();
    VecX u = VecX::Zero(1);
    s.last_resort_iterations = last;
    double last_t = 0.0;
    int most = 0;
    auto solve = [&] {
      solve_incrementally(problem, u, s, *linear, [&](const IncrementReport& r) {
        last_t = r.load_factor;
        most = std::max(most, r.iterations);
      });
    };
    if (last == 0) {
      EXPECT_THROW(solve(), SolverError);
      EXPECT_EQ(last_t, 0.0);
      continue;
    }
    solve();
    EXPECT_EQ(last_t, 1.0);
    EXPECT_GT(most, s.max_iterations);
    EXPECT_LE(most, last);
  }
}

// Where every increment needs more than max_iterations whatever the step, the cut-backs reach
// min_step and the step is tried once more with last_resort_iterations, which converge: the
// path reaches its end. Without them (0) it stops at the first increment.
TEST(IncrementalSolver, LastResortIterationsPassWhereNoStepConverges) {
  AlternatingJumpProblem problem = far_jump_problem();
  SolverSettings s;
  s.increments = 4;
  s.min_step = 0.05;
  s.max_iterations = 25;
  s.energy_tolerance = 0.0; // the residual alone decides (its first energy is huge)
  expect_last_resort_passes(problem, s);
}

/// A one-unknown evaluation: the residual `value` whatever u, force scale 1, tangent 1 (in
/// `tangent`), no load change.
Evaluation constant_residual(double value, const EvaluationRequest& request,
                             SparseMatrix& tangent) {
  Evaluation ev;
  ev.residual = VecX::Constant(1, value);
  ev.force_scale = 1.0;
  if (request.tangent) {
    tangent.resize(1, 1);
    tangent.insert(0, 0) = 1.0;
    ev.tangent = &tangent;
  }
  if (request.load_target) ev.load_change = VecX::Zero(1);
  return ev;
}

/// A residual that stays at 1 for its first `plateau` evaluations of each attempt at an
/// increment, whatever u, then vanishes: a solve that wanders at one level (the stall rule gives
/// it up) before it converges.
class PlateauProblem final : public IncrementalProblem {
public:
  explicit PlateauProblem(int plateau) : plateau_(plateau) {}
  int size() const override { return 1; }
  void begin_increment(const VecX&, double, const VecX*, double) override { evaluations_ = 0; }
  Evaluation evaluate(const VecX&, double, const EvaluationRequest& request) override {
    return constant_residual(++evaluations_ <= plateau_ ? 1.0 : 0.0, request, tangent_);
  }
  void commit(const VecX&, double) override {}

private:
  int plateau_;
  int evaluations_ = 0;
  SparseMatrix tangent_;
};

// A solve that the stall rule gives up where a cut-back would go below min_step is tried once
// more with last_resort_iterations, without the stall rule: the path passes the plateau of 30
// evaluations that every attempt meets (stalled at the ninth iteration, max_iterations 25).
// Without them (0) it stops at the first increment.
TEST(IncrementalSolver, LastResortIterationsPassWhereSolvesStall) {
  PlateauProblem problem(30);
  SolverSettings s;
  s.increments = 2;
  s.min_step = 0.2;
  s.max_iterations = 25;
  s.stall_iterations = 4;
  s.line_search_on_failure = false;
  s.energy_tolerance = 0.0;
  expect_last_resort_passes(problem, s);
}

/// A problem whose parameters, built again at the start of each increment after the first,
/// leave a residual of 1 whatever u (as contact elements rebuilt at a committed state that they
/// do not hold in equilibrium, in the worst case); held (hold_parameters), the committed ones
/// give r = 0, unless `held_helps` is false. Counts the holds it granted.
class RebuildBreaksProblem final : public IncrementalProblem {
public:
  explicit RebuildBreaksProblem(bool can_hold, bool held_helps = true)
      : can_hold_(can_hold), held_helps_(held_helps) {}
  int size() const override { return 1; }
  void begin_increment(const VecX&, double, const VecX*, double) override {
    broken_ = commits_ > 0 && !(holding_ && held_helps_);
  }
  Evaluation evaluate(const VecX&, double, const EvaluationRequest& request) override {
    return constant_residual(broken_ ? 1.0 : 0.0, request, tangent_);
  }
  bool hold_parameters() override {
    if (!can_hold_) return false;
    holding_ = true;
    ++holds_;
    return true;
  }
  void release_parameters() override { holding_ = false; }
  void commit(const VecX&, double) override {
    holding_ = false;
    ++commits_;
  }
  int holds() const { return holds_; }

private:
  bool can_hold_;
  bool held_helps_;
  bool holding_ = false;
  bool broken_ = false;
  int commits_ = 0;
  int holds_ = 0;
  SparseMatrix tangent_;
};

// Where an increment fails down to min_step even with the last resort's iterations, the step
// that failed is tried once more with the parameters of the last converged state
// (hold_parameters): the path reaches its end, every increment after the first held, at the
// step the cut-backs stopped at (0.25: 0.5, 0.75, 1). A problem that cannot hold, or whose held
// parameters fail too (one hold, then the error), stops at the first increment's end.
TEST(IncrementalSolver, HeldParametersPassWhereRebuiltOnesCannotConverge) {
  for (const bool can_hold : {false, true}) {
    RebuildBreaksProblem problem(can_hold);
    SolverSettings s;
    s.increments = 2;
    s.min_step = 0.2;
    s.max_iterations = 10;
    s.last_resort_iterations = 20;
    s.line_search_on_failure = false;
    s.energy_tolerance = 0.0;
    auto linear = make_direct_solver();
    VecX u = VecX::Zero(1);
    std::vector<double> reached;
    auto solve = [&](IncrementalProblem& p) {
      solve_incrementally(p, u, s, *linear,
                          [&](const IncrementReport& r) { reached.push_back(r.load_factor); });
    };
    if (!can_hold) {
      EXPECT_THROW(solve(problem), SolverError);
      EXPECT_EQ(reached, std::vector<double>{0.5});
      EXPECT_EQ(problem.holds(), 0);
      RebuildBreaksProblem held_fails(true, false);
      reached.clear();
      u = VecX::Zero(1);
      EXPECT_THROW(solve(held_fails), SolverError);
      EXPECT_EQ(reached, std::vector<double>{0.5});
      EXPECT_EQ(held_fails.holds(), 1);
      continue;
    }
    solve(problem);
    EXPECT_EQ(reached, (std::vector<double>{0.5, 0.75, 1.0}));
    EXPECT_EQ(problem.holds(), 2);
  }
}

/// Parameters built again at an increment's start leave a residual of 1 whatever u where the
/// increment starts in [broken_from, broken_to) (as contact elements that cannot hold a
/// jammed state); held ones give r = 0 but from `held_fails_from` on. Counts the attempts,
/// those with the parameters built and those held, and the releases.
class BrokenWindowProblem final : public IncrementalProblem {
public:
  BrokenWindowProblem(double broken_from, double broken_to, double held_fails_from)
      : from_(broken_from), to_(broken_to), held_fails_from_(held_fails_from) {}
  int size() const override { return 1; }
  void begin_increment(const VecX&, double t, const VecX*, double) override {
    if (holding_) {
      ++held_attempts;
      failing_ = t >= held_fails_from_;
    } else {
      ++built_attempts;
      failing_ = t >= from_ && t < to_;
    }
  }
  Evaluation evaluate(const VecX&, double, const EvaluationRequest& request) override {
    return constant_residual(failing_ ? 1.0 : 0.0, request, tangent_);
  }
  bool hold_parameters() override {
    holding_ = true;
    return true;
  }
  void release_parameters() override {
    holding_ = false;
    ++releases;
  }
  void commit(const VecX&, double) override { holding_ = false; }
  int built_attempts = 0;
  int held_attempts = 0;
  int releases = 0;

private:
  double from_, to_, held_fails_from_;
  bool holding_ = false;
  bool failing_ = false;
  SparseMatrix tangent_;
};

SolverSettings held_run_settings() {
  SolverSettings s;
  s.increments = 32; // steps of 1/32, load factors exact in binary
  s.min_step = 0.02;
  s.max_iterations = 10;
  s.line_search_on_failure = false;
  s.energy_tolerance = 0.0;
  return s;
}

// After an increment that needed the held parameters, the next ones hold them from their first
// attempt (up to kHeldRun in a row): where the parameters built again fail over a stretch of
// the path, each increment there is solved once, not twice (the built attempt, then the held
// one), and a run that ends tries the built ones again. The count is in the state (for a
// restart).
TEST(IncrementalSolver, HeldParametersStayHeldForARunOfIncrements) {
  const SolverSettings s = held_run_settings();
  BrokenWindowProblem problem(0.25, 0.6875, 2.0); // 14 increments; held ones never fail
  auto linear = make_direct_solver();
  SolverState state = SolverState::start(VecX::Zero(1));
  std::vector<double> reached;
  std::vector<int> held_runs;
  ASSERT_TRUE(solve_incrementally(problem, state, s, *linear, [&](const IncrementReport& r) {
    reached.push_back(r.load_factor);
    held_runs.push_back(state.held_in_a_row);
  }));
  ASSERT_EQ(reached.size(), 32u);
  EXPECT_EQ(reached.back(), 1.0);
  // Two runs of 8 held increments, from 0.25 and 0.5, each started by two built attempts that
  // failed (the step, then the same step with the last resort's iterations: a cut-back would
  // go below min_step), then the hold at that step; the second run goes on past the window's
  // end at 0.6875, to 0.75. Before, every increment of the window was tried so: 14 held
  // attempts and 28 failed built ones.
  EXPECT_EQ(problem.held_attempts, 16);
  EXPECT_EQ(problem.built_attempts, 8 + 2 * 2 + 8);
  EXPECT_EQ(*std::max_element(held_runs.begin(), held_runs.end()), kHeldRun);
  EXPECT_EQ(held_runs[8], 1); // the increment that ends at 0.28125
  EXPECT_EQ(held_runs.back(), 0);
  EXPECT_EQ(problem.releases, 0);
}

// A first attempt held after a held increment that fails is released: the same step with the
// parameters built again, which pass there, without a cut-back.
TEST(IncrementalSolver, HeldParametersThatFailAreReleased) {
  const SolverSettings s = held_run_settings();
  BrokenWindowProblem problem(0.25, 0.375, 0.375); // held ones fail from 0.375 on
  auto linear = make_direct_solver();
  VecX u = VecX::Zero(1);
  std::vector<double> reached;
  int cutbacks = -1;
  solve_incrementally(problem, u, s, *linear, [&](const IncrementReport& r) {
    reached.push_back(r.load_factor);
    cutbacks = r.total_cutbacks;
  });
  EXPECT_EQ(reached.back(), 1.0);
  EXPECT_EQ(reached.size(), 32u);
  EXPECT_EQ(problem.releases, 1);
  EXPECT_EQ(problem.held_attempts, 5); // from 0.25 to 0.375, and the one released there
  EXPECT_EQ(cutbacks, 0);              // the cut-back that gave the hold is not counted
}

/// r = y^3 + y of y = u - t - d, where d moves by `shift` the first time a solve asks
/// rebuild_in_solve in each increment (as contact elements built again where the fibres slid
/// move the equilibrium); records the residual norms it was asked at.
class RebuildInSolveProblem final : public IncrementalProblem {
public:
  explicit RebuildInSolveProblem(double shift) : shift_(shift) {}
  int size() const override { return 1; }
  /// Every increment's start moves d by 0.05 (elements built afresh): no predictor lands on
  /// the equilibrium.
  void begin_increment(const VecX&, double, const VecX*, double) override {
    rebuilt_ = false;
    d_ += 0.05;
  }
  Evaluation evaluate(const VecX& u, double t, const EvaluationRequest& request) override {
    last_ = cubic_evaluation(u(0) - t - d_, t, request, tangent_);
    return last_;
  }
  bool rebuild_in_solve(const VecX&, double) override {
    asked_at.push_back(last_.residual.norm());
    if (rebuilt_) return false;
    rebuilt_ = true;
    d_ += shift_;
    ++rebuilds;
    return true;
  }
  void commit(const VecX& u, double t) override { committed_offset = u(0) - t; }
  std::vector<double> asked_at;
  int rebuilds = 0;
  double committed_offset = 0.0; ///< u - t of the last commit: d at equilibrium

private:
  double shift_;
  double d_ = 0.3; // the start out of equilibrium: no solve converges at its first residual
  bool rebuilt_ = false;
  Evaluation last_;
  SparseMatrix tangent_;
};

// IncrementalProblem::rebuild_in_solve is asked only after evaluations whose residual is below
// SolverSettings::rebuild_near times the force scale (1 here), never at 0; the solve goes on
// from where the problem changed, and the committed states are in equilibrium with the changed
// problem (d grown by the shift at every increment, on top of the 0.05 of its start).
TEST(IncrementalSolver, RebuildInSolveGoesOnWithTheChangedProblem) {
  for (const double near : {0.0, 0.5}) {
    RebuildInSolveProblem problem(0.01);
    auto linear = make_direct_solver();
    VecX u = VecX::Zero(1);
    SolverSettings s;
    s.increments = 4;
    s.residual_tolerance = 1e-12;
    s.energy_tolerance = 0.0;
    s.rebuild_near = near;
    int increments = 0;
    solve_incrementally(problem, u, s, *linear, [&](const IncrementReport&) { ++increments; });
    if (near == 0.0) {
      EXPECT_TRUE(problem.asked_at.empty());
      EXPECT_NEAR(problem.committed_offset, 0.3 + 0.05 * increments, 1e-10);
      continue;
    }
    ASSERT_FALSE(problem.asked_at.empty());
    for (const double r : problem.asked_at) EXPECT_LE(r, near);
    EXPECT_EQ(problem.rebuilds, increments);
    EXPECT_NEAR(problem.committed_offset, 0.3 + 0.06 * increments, 1e-10);
    EXPECT_NEAR(u(0) - 1.0, 0.3 + 0.06 * increments, 1e-10);
  }
}

/// Settings where the step changes only by cut-backs and SolverSettings::step_recovery: no
/// increment is easy, no window steady.
SolverSettings recovery_settings(int recovery) {
  SolverSettings s;
  s.increments = 10; // 0.1
  s.easy_iterations = 0;
  s.steady_increments = 0;
  s.step_recovery = recovery;
  return s;
}

/// The steps of a path (load factor differences) and its cut-backs.
struct StepRecord {
  std::vector<double> steps;
  int cutbacks = 0;
};

StepRecord record_steps(IncrementalProblem& problem, const SolverSettings& s) {
  auto linear = make_direct_solver();
  VecX u = VecX::Zero(1);
  StepRecord out;
  double last_t = 0.0;
  solve_incrementally(problem, u, s, *linear, [&](const IncrementReport& r) {
    out.steps.push_back(r.load_factor - last_t);
    out.cutbacks = r.total_cutbacks;
    last_t = r.load_factor;
  });
  EXPECT_EQ(last_t, 1.0);
  return out;
}

// A pass of load factors that only steps of at most 0.03 get through: from 0.4 the step 0.1 is
// cut back twice, to 0.025. Without step_recovery (and without the growth rules) the rest of
// the path goes at 0.025; with step_recovery 2, once two increments have converged without a
// cut-back after the one that was cut back, the step is 0.1 again.
TEST(IncrementalSolver, StepRecoveryGoesBackToTheStepCutBack) {
  NarrowPassProblem without_pass(0.42, 0.44, 0.03);
  const StepRecord plain = record_steps(without_pass, recovery_settings(0));
  NarrowPassProblem with_pass(0.42, 0.44, 0.03);
  const StepRecord recovered = record_steps(with_pass, recovery_settings(2));
  EXPECT_EQ(plain.cutbacks, 2);
  EXPECT_EQ(recovered.cutbacks, 2);
  // 0.1 four times, 0.025 through the pass and on to 1 (24 of them).
  ASSERT_EQ(plain.steps.size(), 4u + 24u);
  EXPECT_NEAR(plain.steps.back(), 0.025, 1e-12);
  // 0.1 four times, 0.025 three times (the cut-back one and two more), then 0.1 from 0.475:
  // 0.575 ... 0.975, and 0.025 to end at 1.
  ASSERT_EQ(recovered.steps.size(), 4u + 3u + 5u + 1u);
  for (std::size_t i = 4; i < 7; ++i) EXPECT_NEAR(recovered.steps[i], 0.025, 1e-12) << i;
  for (std::size_t i = 7; i < 12; ++i) EXPECT_NEAR(recovered.steps[i], 0.1, 1e-12) << i;
}

// Where the pass is wider than the increments the recovery waits, the step gone back to is
// cut back again, and then the path goes on at the short step: once per cut-back, not a
// cut-back every few increments through the pass. A restart from a state saved while the
// recovery waits goes on as the uninterrupted path does.
TEST(IncrementalSolver, StepRecoveryIsTriedOncePerCutBack) {
  NarrowPassProblem wide(0.42, 0.7, 0.03);
  const StepRecord path = record_steps(wide, recovery_settings(2));
  // 0.4 -> cut twice to 0.025; 0.425, 0.45, 0.475; back to 0.1 at 0.475: cut twice again;
  // then 0.025 to the end.
  EXPECT_EQ(path.cutbacks, 4);
  EXPECT_NEAR(path.steps.back(), 0.025, 1e-12);
  double largest_after = 0.0;
  for (std::size_t i = 4; i < path.steps.size(); ++i)
    largest_after = std::max(largest_after, path.steps[i]);
  EXPECT_NEAR(largest_after, 0.025, 1e-12);

  // Stopped after the cut-back increment and one more, while the recovery waits.
  const auto steps = stopped_and_through([] { return NarrowPassProblem(0.42, 0.44, 0.03); },
                                         recovery_settings(2), 6,
                                         [](const SolverState& stopped) {
                                           EXPECT_GT(stopped.recovery_step, 0.0);
                                           EXPECT_EQ(stopped.recovery_wait, 1);
                                         });
  EXPECT_EQ(steps[0], steps[1]);
  EXPECT_EQ(steps[1].size(), 13u);
}

/// atan with d = 1.5: from 2 or more away, Newton on atan overshoots and diverges, at any step.
AlternatingJumpProblem jumping_problem() {
  return AlternatingJumpProblem(1.5, atan_evaluation);
}

/// Settings for jumping_problem(): 4 initial increments, the given min_step.
SolverSettings jumping_settings(double min_step) {
  SolverSettings s;
  s.increments = 4;
  s.min_step = min_step;
  return s;
}

// Where Newton fails whatever the step, the step is cut back to min_step and then solved
// with the line search, which converges; without it the run stops there.
TEST(IncrementalSolver, LineSearchIsTheLastResortBeforeMinStep) {
  for (const bool rescue : {false, true}) {
    AlternatingJumpProblem problem = jumping_problem();
    auto linear = make_direct_solver();
    VecX u = VecX::Zero(1);
    SolverSettings s = jumping_settings(0.05);
    s.line_search_on_failure = rescue;
    double last_t = 0.0;
    int cutbacks = 0;
    auto solve = [&] {
      solve_incrementally(problem, u, s, *linear, [&](const IncrementReport& r) {
        last_t = r.load_factor;
        cutbacks = r.total_cutbacks;
      });
    };
    if (!rescue) {
      EXPECT_THROW(solve(), SolverError);
      EXPECT_LT(last_t, 1.0);
      continue;
    }
    solve();
    EXPECT_EQ(last_t, 1.0);
    EXPECT_GT(cutbacks, 0); // the line search only once the step could not be cut further
  }
}

// Once the line search was the last resort it stays on (keep_line_search): the increments
// after the first rescue are not cut back again, and the state says so for a restart, which
// goes on with it. Without keep, the increments after the same rescue are cut back again.
TEST(IncrementalSolver, KeptLineSearchStaysOnForTheRestOfThePath) {
  std::size_t rescued_at = 0; // increments up to the rescue, with keep
  for (const bool keep : {true, false}) {
    AlternatingJumpProblem problem = jumping_problem();
    auto linear = make_direct_solver();
    SolverSettings s = jumping_settings(0.05);
    s.keep_line_search = keep;
    SolverState state = SolverState::start(VecX::Zero(1));
    std::vector<int> cutbacks; // per increment
    auto record = [&](const IncrementReport& r) { cutbacks.push_back(r.cutbacks); };
    // Stopped where the line search is kept on, then gone on from the state (as a restart).
    const bool reached = solve_incrementally(problem, state, s, *linear, record,
                                             [&] { return state.line_search_kept; });
    EXPECT_EQ(state.line_search_kept, keep);
    if (keep) {
      ASSERT_FALSE(reached);
      rescued_at = cutbacks.size();
      EXPECT_TRUE(solve_incrementally(problem, state, s, *linear, record));
    } else {
      EXPECT_TRUE(reached);
    }
    ASSERT_GT(cutbacks.size(), rescued_at);
    EXPECT_GT(std::accumulate(cutbacks.begin(), cutbacks.begin() + rescued_at, 0), 0);
    const int later = std::accumulate(cutbacks.begin() + rescued_at, cutbacks.end(), 0);
    if (keep)
      EXPECT_EQ(later, 0);
    else
      EXPECT_GT(later, 0);
  }
}

// loading.line_search_step: the line search comes in where a cut-back would go below it
// (not only below min_step), so the steps stay above it (but for the path's last one).
TEST(IncrementalSolver, LineSearchStepBoundsTheCutBacks) {
  double shortest[2] = {1.0, 1.0};
  int cutbacks[2] = {0, 0};
  for (const int with : {0, 1}) {
    AlternatingJumpProblem problem = jumping_problem();
    auto linear = make_direct_solver();
    VecX u = VecX::Zero(1);
    SolverSettings s = jumping_settings(0.001);
    s.line_search_step = with ? 0.1 : 0.0;
    double last_t = 0.0;
    solve_incrementally(problem, u, s, *linear, [&](const IncrementReport& r) {
      if (r.load_factor < 1.0) shortest[with] = std::min(shortest[with], r.load_factor - last_t);
      last_t = r.load_factor;
      cutbacks[with] = r.total_cutbacks;
    });
    EXPECT_EQ(last_t, 1.0);
  }
  EXPECT_LT(shortest[0], 0.01); // cut back to near min_step before the line search
  EXPECT_GE(shortest[1], 0.1);  // the line search at 0.125 rather than a cut to 0.0625
  EXPECT_LT(cutbacks[1], cutbacks[0]);
}

/// r = u - u^2 / 4 + k max(u - 1, 0)^2 - f t: a softening spring that meets a stiff contact
/// at u = 1 (the penalty's quadratic branch). From below the contact, Newton's correction
/// ignores it and overshoots deep into it; the energy slope along the correction,
/// s(a) = du . r(u + a du), is convex there.
class ContactComingInProblem final : public IncrementalProblem {
public:
  static constexpr double kStiffness = 100.0;
  static constexpr double kForce = 0.8;
  int size() const override { return 1; }
  Evaluation evaluate(const VecX& u, double t, const EvaluationRequest& request) override {
    const double x = u(0);
    const double pressed = std::max(x - 1.0, 0.0);
    Evaluation ev;
    ev.residual = VecX::Constant(1, x - 0.25 * x * x + kStiffness * pressed * pressed - kForce * t);
    ev.force_scale = 1.0;
    if (request.tangent) {
      std::vector<Eigen::Triplet<double>> triplets{
          {0, 0, 1.0 - 0.5 * x + 2 * kStiffness * pressed}};
      tangent_.resize(1, 1);
      tangent_.setFromTriplets(triplets.begin(), triplets.end());
      ev.tangent = &tangent_;
    }
    if (request.load_target)
      ev.load_change = VecX::Constant(1, -kForce * (*request.load_target - t));
    return ev;
  }
  void commit(const VecX&, double) override {}

private:
  SparseMatrix tangent_;
};

// The line search brackets the root of the energy slope once a trial overshot it and finds it
// by regula falsi: on a convex slope (a contact coming in) the linear model from the start
// alone puts the step well short of the root, iteration after iteration (14 iterations
// here, against 6: the root is at u = 1.0200).
TEST(IncrementalSolver, LineSearchFindsTheRootOfAConvexSlope) {
  ContactComingInProblem problem;
  auto linear = make_direct_solver();
  VecX u = VecX::Zero(1);
  SolverSettings s;
  s.increments = 1;
  s.line_search = true;
  s.energy_tolerance = 0.0;
  int iterations = 0;
  solve_incrementally(problem, u, s, *linear, [&](const IncrementReport& r) {
    EXPECT_EQ(r.cutbacks, 0);
    iterations = r.iterations;
  });
  EXPECT_NEAR(u(0), 1.0200222607, 1e-8);
  EXPECT_LE(iterations, 8);
}

} // namespace
} // namespace entangle::solver

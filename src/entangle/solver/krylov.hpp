#pragma once
/// @file
/// Flexible GMRES and pattern and factorization helpers, shared by the linear solvers (an
/// implementation detail of solver/).

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "entangle/core/timer.hpp"
#include "entangle/core/types.hpp"
#include "entangle/solver/linear_solver.hpp"
#include "entangle/solver/sparse_assembler.hpp"

namespace entangle::solver::detail {

/// A cheap fingerprint of a sparsity pattern (sizes and a hash of the indices): four
/// FNV-1a-style lanes over pairs of indices, folded at the end. With one lane over single
/// indices, its chain of multiplications (one an entry) was about 1% of the paper's sample's
/// run (docs/performance.md, "Session 36").
inline std::uint64_t pattern_signature(const SparseMatrix& a) {
  constexpr std::uint64_t kPrime = 1099511628211ull;
  std::uint64_t lane[4] = {1469598103934665603ull ^ static_cast<std::uint64_t>(a.rows()),
                           0x9e3779b97f4a7c15ull ^ static_cast<std::uint64_t>(a.nonZeros()),
                           0xc2b2ae3d27d4eb4full, 0x165667b19e3779f9ull};
  // Two indices in one word, its high half folded into the low one so that a change of the
  // second index reaches every bit of the lane.
  const auto pair = [](const int* p) {
    const std::uint64_t v = static_cast<std::uint64_t>(static_cast<std::uint32_t>(p[0])) |
                            (static_cast<std::uint64_t>(static_cast<std::uint32_t>(p[1])) << 32);
    return v ^ (v >> 29);
  };
  const auto mix = [&lane, &pair](const int* p, std::size_t n) {
    std::size_t k = 0;
    for (; k + 8 <= n; k += 8)
      for (int l = 0; l < 4; ++l) lane[l] = (lane[l] ^ pair(p + k + 2 * l)) * kPrime;
    for (; k < n; ++k)
      lane[0] = (lane[0] ^ static_cast<std::uint64_t>(static_cast<std::uint32_t>(p[k]))) * kPrime;
  };
  mix(a.outerIndexPtr(), static_cast<std::size_t>(a.outerSize() + 1));
  lane[1] = (lane[1] ^ 0xffull) * kPrime; // the outer and inner indices kept apart
  mix(a.innerIndexPtr(), static_cast<std::size_t>(a.nonZeros()));
  std::uint64_t h = lane[0];
  for (int l = 1; l < 4; ++l)
    h = (h ^ (lane[l] + 0x9e3779b97f4a7c15ull + (h << 6) + (h >> 2))) * kPrime;
  return h;
}

/// `to` = `from` without its explicit zeros off the diagonal, in one pass (the diagonal is
/// kept, zero or not): the matrix the factorizations take (DirectSolver, the iterative
/// solver's incomplete LU).
inline void drop_explicit_zeros(const SparseMatrix& from, SparseMatrix& to) {
  if (!from.isCompressed()) { // not what the assembler gives: a copy and Eigen's two passes
    to = from;
    to.prune([](Eigen::Index r, Eigen::Index c, double v) { return v != 0.0 || r == c; });
    return;
  }
  const Eigen::Index n = from.outerSize();
  const int* outer = from.outerIndexPtr();
  const int* inner = from.innerIndexPtr();
  const double* value = from.valuePtr();
  to.resize(from.rows(), from.cols());
  to.resizeNonZeros(from.nonZeros());
  int* to_outer = to.outerIndexPtr();
  int* to_inner = to.innerIndexPtr();
  double* to_value = to.valuePtr();
  int kept = 0;
  to_outer[0] = 0;
  for (Eigen::Index c = 0; c < n; ++c) {
    for (int k = outer[c]; k < outer[c + 1]; ++k) {
      if (value[k] == 0.0 && inner[k] != c) continue;
      to_inner[kept] = inner[k];
      to_value[kept] = value[k];
      ++kept;
    }
    to_outer[c + 1] = kept;
  }
  to.resizeNonZeros(kept);
}

/// Flexible GMRES (Saad 1993) for A x = b with the right preconditioner M^-1 = `precondition`,
/// from x = 0, at most `max_iterations` iterations (no restart): modified Gram-Schmidt Arnoldi,
/// Givens rotations. Returns the iterations taken and sets `x`, or returns -1 when the
/// relative residual `tolerance` is not reached (x untouched; with `keep_partial`, x is then
/// the iterate of least residual after `max_iterations`, for a restart).
template <class Precondition>
int fgmres(const SparseMatrix& a, const VecX& b, const Precondition& precondition,
           int max_iterations, double tolerance, VecX& x, bool keep_partial = false) {
  const double beta = b.norm();
  if (!(beta > 0.0)) {
    x = VecX::Zero(b.size());
    return 0;
  }
  const int m = max_iterations;
  std::vector<VecX> v(static_cast<std::size_t>(m + 1)), z(static_cast<std::size_t>(m));
  Eigen::MatrixXd h = Eigen::MatrixXd::Zero(m + 1, m);
  VecX cs = VecX::Zero(m), sn = VecX::Zero(m), g = VecX::Zero(m + 1);
  g(0) = beta;
  v[0] = b / beta;
  for (int j = 0; j < m; ++j) {
    const auto uj = static_cast<std::size_t>(j);
    z[uj] = precondition(v[uj]);
    VecX w = a * z[uj];
    for (int i = 0; i <= j; ++i) {
      h(i, j) = w.dot(v[static_cast<std::size_t>(i)]);
      w -= h(i, j) * v[static_cast<std::size_t>(i)];
    }
    const double w_norm = w.norm();
    h(j + 1, j) = w_norm;
    if (!std::isfinite(w_norm)) return -1;
    for (int i = 0; i < j; ++i) {
      const double t = cs(i) * h(i, j) + sn(i) * h(i + 1, j);
      h(i + 1, j) = -sn(i) * h(i, j) + cs(i) * h(i + 1, j);
      h(i, j) = t;
    }
    const double r = std::hypot(h(j, j), h(j + 1, j));
    if (!(r > 0.0)) return -1;
    cs(j) = h(j, j) / r;
    sn(j) = h(j + 1, j) / r;
    h(j, j) = r;
    h(j + 1, j) = 0.0;
    g(j + 1) = -sn(j) * g(j);
    g(j) = cs(j) * g(j);
    const bool done = std::abs(g(j + 1)) <= tolerance * beta;
    if (done || j + 1 == m) {
      if (!done && !keep_partial) return -1;
      const VecX y =
          h.topLeftCorner(j + 1, j + 1).triangularView<Eigen::Upper>().solve(g.head(j + 1));
      x = VecX::Zero(b.size());
      for (int i = 0; i <= j; ++i) x += y(i) * z[static_cast<std::size_t>(i)];
      return done ? j + 1 : -1;
    }
    if (!(w_norm > 0.0)) return -1; // breakdown short of the tolerance
    v[uj + 1] = w / w_norm;
  }
  return -1;
}

/// Where `a`'s pattern lies within `pattern`'s (both compressed, their columns' indices
/// sorted) and lacks at most `max_missing` (a fraction) of its entries, `pattern`'s values
/// become `a`'s (zero where `a` has no entry) and true; false otherwise, `pattern` untouched.
/// A factorization analysed on `pattern` then takes `a` without a new analysis.
inline bool pad_to_pattern(const SparseMatrix& a, SparseMatrix& pattern, double max_missing) {
  if (a.rows() != pattern.rows() || a.cols() != pattern.cols() || !a.isCompressed() ||
      !pattern.isCompressed())
    return false;
  if (static_cast<double>(a.nonZeros()) <
      (1.0 - max_missing) * static_cast<double>(pattern.nonZeros()))
    return false;
  const int* outer = a.outerIndexPtr();
  const int* inner = a.innerIndexPtr();
  const int* p_outer = pattern.outerIndexPtr();
  const int* p_inner = pattern.innerIndexPtr();
  for (Eigen::Index c = 0; c < a.outerSize(); ++c) {
    int k = p_outer[c];
    for (int q = outer[c]; q < outer[c + 1]; ++q) {
      while (k < p_outer[c + 1] && p_inner[k] < inner[q]) ++k;
      if (k == p_outer[c + 1] || p_inner[k] != inner[q]) return false;
      ++k;
    }
  }
  const double* value = a.valuePtr();
  double* p_value = pattern.valuePtr();
  for (Eigen::Index c = 0; c < a.outerSize(); ++c) {
    int q = outer[c];
    for (int k = p_outer[c]; k < p_outer[c + 1]; ++k)
      p_value[k] = (q < outer[c + 1] && inner[q] == p_inner[k]) ? value[q++] : 0.0;
  }
  return true;
}

/// Where entry k of a compressed column-major matrix has its transpose: index of (j, i) for
/// the entry (i, j), or empty when the pattern is not structurally symmetric (or a column's
/// indices are not sorted).
inline std::vector<Eigen::Index> transpose_map(const SparseMatrix& a) {
  const auto* outer = a.outerIndexPtr();
  const auto* inner = a.innerIndexPtr();
  for (Eigen::Index j = 0; j < a.outerSize(); ++j)
    if (!std::is_sorted(inner + outer[j], inner + outer[j + 1])) return {};
  std::vector<Eigen::Index> map(static_cast<std::size_t>(a.nonZeros()));
  for (Eigen::Index j = 0; j < a.outerSize(); ++j) {
    for (auto k = outer[j]; k < outer[j + 1]; ++k) {
      const auto i = inner[k];
      const auto* first = inner + outer[i];
      const auto* last = inner + outer[i + 1];
      const auto* hit = std::lower_bound(first, last, static_cast<int>(j));
      if (hit == last || *hit != j) return {};
      map[static_cast<std::size_t>(k)] = hit - inner;
    }
  }
  return map;
}

/// The symbolic analysis of `a` by `factorization` when its pattern is not `analysed`'s (then
/// it is; 0 where the analysis failed, so that nothing is kept of it), and the numeric
/// factorization, timed and counted in `stats`; whether it succeeded.
/// With `fits`: called after the analysis (or with the analysis kept), the numeric
/// factorization only where it returns true (false returned otherwise, nothing counted).
template <class Factorization, class Fits>
bool analyse_and_factorize(Factorization& factorization, std::uint64_t& analysed,
                           const SparseMatrix& a, std::uint64_t signature, LinearSolverStats& stats,
                           Fits&& fits) {
  if (signature != analysed) {
    const ScopedTimer timer(stats.analysis_seconds);
    ++stats.analyses;
    factorization.analyzePattern(a);
    analysed = factorization.info() == Eigen::Success ? signature : 0;
  }
  if (analysed != 0 && !fits()) return false;
  const ScopedTimer timer(stats.factorization_seconds);
  ++stats.factorizations;
  factorization.factorize(a);
  return factorization.info() == Eigen::Success;
}

template <class Factorization>
bool analyse_and_factorize(Factorization& factorization, std::uint64_t& analysed,
                           const SparseMatrix& a, std::uint64_t signature,
                           LinearSolverStats& stats) {
  return analyse_and_factorize(factorization, analysed, a, signature, stats, [] { return true; });
}

} // namespace entangle::solver::detail

#include "entangle/solver/mumps_lu.hpp"

#include <dmumps_c.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <new>

namespace entangle::solver::detail {

namespace {
constexpr int kUseCommWorld = -987654; ///< MUMPS's value for "the default communicator"
constexpr int kJobInit = -1;
constexpr int kJobEnd = -2;
constexpr int kJobAnalyse = 1;
constexpr int kJobFactorize = 2;
constexpr int kJobSolve = 3;
/// MUMPS's error codes (INFOG(1)) for a matrix found singular.
constexpr int kSingular = -10;
/// Where the workspace estimated at the analysis was too small: the factorization is retried
/// with the relaxation ICNTL(14) doubled, a few times.
bool workspace_too_small(int code) {
  return code == -8 || code == -9 || code == -14 || code == -15 || code == -17 || code == -20;
}
constexpr int kWorkspaceRetries = 6;
/// MUMPS could not allocate memory.
bool out_of_memory(int code) {
  return code == -13 || code == -19;
}

/// A diagonal below this share of its column's largest entry scales by that entry instead.
constexpr double kSmallDiagonal = 1e-8;

/// ICNTL(i) of the documentation (1-based).
int& icntl(DMUMPS_STRUC_C& id, int i) {
  return id.icntl[i - 1];
}
} // namespace

struct MumpsLu::Instance {
  DMUMPS_STRUC_C id{};
};

MumpsLu::MumpsLu() = default;

void MumpsLu::start() {
  if (mumps_) return;
  mumps_ = std::make_unique<Instance>();
  DMUMPS_STRUC_C& id = mumps_->id;
  id.par = 1; // the host works
  id.sym = 0; // unsymmetric
  id.comm_fortran = kUseCommWorld;
  call(kJobInit);
  icntl(id, 1) = -1; // no error messages (error() and info() report them)
  icntl(id, 2) = -1; // no diagnostics
  icntl(id, 3) = -1; // no global information
  icntl(id, 4) = 0;
  icntl(id, 6) = 0;  // no column permutation: the tangents have their whole diagonal
  icntl(id, 7) = 2;  // approximate minimum fill ordering of A + A^T
  icntl(id, 8) = 0;  // no scaling of MUMPS's own: the factorized matrix is scaled (scale())
  icntl(id, 10) = 0; // no iterative refinement: Newton's next iteration corrects round-off
}

MumpsLu::~MumpsLu() {
  if (!mumps_) return;
  mumps_->id.job = kJobEnd;
  dmumps_c(&mumps_->id);
}

void MumpsLu::call(int job) {
  DMUMPS_STRUC_C& id = mumps_->id;
  id.job = job;
  dmumps_c(&id);
  error_ = id.infog[0] < 0 ? id.infog[0] : 0;
}

void MumpsLu::analyzePattern(const SparseMatrix& a) {
  factorized_ = false;
  analysed_ = false;
  error_ = 0;
  estimated_bytes_ = estimated_flops_ = 0.0;
  info_ = Eigen::InvalidInput;
  if (a.rows() != a.cols() || !a.isCompressed()) return;
  start();
  const auto n = static_cast<int>(a.rows());
  const auto nnz = static_cast<std::size_t>(a.nonZeros());
  rows_.resize(nnz);
  columns_.resize(nnz);
  values_.assign(a.valuePtr(), a.valuePtr() + nnz);
  diagonal_.assign(static_cast<std::size_t>(n), -1);
  column_start_.assign(a.outerIndexPtr(), a.outerIndexPtr() + n + 1);
  for (int c = 0; c < n; ++c)
    for (int k = a.outerIndexPtr()[c]; k < a.outerIndexPtr()[c + 1]; ++k) {
      rows_[static_cast<std::size_t>(k)] = a.innerIndexPtr()[k] + 1;
      columns_[static_cast<std::size_t>(k)] = c + 1;
      if (a.innerIndexPtr()[k] == c) diagonal_[static_cast<std::size_t>(c)] = k;
    }
  DMUMPS_STRUC_C& id = mumps_->id;
  id.n = n;
  id.nnz = static_cast<MUMPS_INT8>(nnz);
  id.irn = rows_.data();
  id.jcn = columns_.data();
  id.a = values_.data();
  call(kJobAnalyse);
  if (out_of_memory(error_)) throw std::bad_alloc();
  analysed_ = error_ == 0;
  // INFOG(3): the factors' entries (negative: in millions), which the workspace's relaxation
  // ICNTL(14), raised after a retry (factorize), does not change.
  const double factor_entries =
      id.infog[2] < 0 ? -1e6 * static_cast<double>(id.infog[2]) : static_cast<double>(id.infog[2]);
  estimated_bytes_ = analysed_ ? 8.0 * factor_entries : 0.0;
  estimated_flops_ = analysed_ ? static_cast<double>(id.rinfog[0]) : 0.0;
  if (analysed_) info_ = Eigen::Success; // as Eigen's: info() reports the last step
}

void MumpsLu::factorize(const SparseMatrix& a) {
  factorized_ = false;
  info_ = Eigen::InvalidInput;
  // Where the last analysis failed, or was of another pattern's size, analysed again (the
  // caller's pattern signature does not know of a failed analysis).
  if (!analysed_ || static_cast<std::size_t>(a.nonZeros()) != values_.size()) analyzePattern(a);
  if (!analysed_) return;
  std::copy(a.valuePtr(), a.valuePtr() + a.nonZeros(), values_.begin());
  scale();
  DMUMPS_STRUC_C& id = mumps_->id;
  id.a = values_.data();
  for (int attempt = 0;; ++attempt) {
    call(kJobFactorize);
    if (!workspace_too_small(error_) || attempt == kWorkspaceRetries) break;
    icntl(id, 14) = 2 * std::max(icntl(id, 14), 20);
  }
  if (out_of_memory(error_)) throw std::bad_alloc();
  if (error_ == kSingular) {
    info_ = Eigen::NumericalIssue;
    return;
  }
  if (error_ != 0) return;
  factorized_ = true;
  info_ = Eigen::Success;
}

VecX MumpsLu::solve(const VecX& b) {
  if (!factorized_ || !mumps_ || b.size() != mumps_->id.n)
    return VecX::Constant(b.size(), std::numeric_limits<double>::quiet_NaN());
  // A x = b is D A D y = D b with x = D y.
  VecX x = b.cwiseProduct(scale_);
  DMUMPS_STRUC_C& id = mumps_->id;
  id.rhs = x.data();
  id.nrhs = 1;
  id.lrhs = id.n;
  call(kJobSolve);
  id.rhs = nullptr;
  if (error_ != 0) return VecX::Constant(b.size(), std::numeric_limits<double>::quiet_NaN());
  return x.cwiseProduct(scale_);
}

int MumpsLu::delayed_pivots() const {
  return mumps_ ? mumps_->id.infog[12] : 0;
}

void MumpsLu::scale() {
  // values_ is in column order (analyzePattern): each column's entries are one run, from
  // column_start_.
  const std::size_t n = diagonal_.size();
  scale_.resize(static_cast<Eigen::Index>(n));
  for (std::size_t c = 0; c < n; ++c) {
    double largest = 0.0;
    for (std::size_t k = column_start_[c]; k < column_start_[c + 1]; ++k)
      largest = std::max(largest, std::abs(values_[k]));
    const double d =
        diagonal_[c] >= 0 ? std::abs(values_[static_cast<std::size_t>(diagonal_[c])]) : 0.0;
    const double w = d >= kSmallDiagonal * largest ? d : largest;
    scale_(static_cast<Eigen::Index>(c)) = w > 0.0 && std::isfinite(w) ? 1.0 / std::sqrt(w) : 1.0;
  }
  const double* s = scale_.data();
  for (std::size_t c = 0; c < n; ++c) {
    const double sc = s[c];
    for (std::size_t k = column_start_[c]; k < column_start_[c + 1]; ++k)
      values_[k] *= s[rows_[k] - 1] * sc;
  }
}

} // namespace entangle::solver::detail

#pragma once
/// @file
/// Wall-clock timing of code sections (the time split of docs/performance.md).

#include <chrono>

namespace entangle {

/// Wall-clock seconds since its construction.
class Stopwatch {
public:
  double seconds() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  }

private:
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
};

/// Adds the wall-clock seconds of its scope to `seconds`.
class ScopedTimer {
public:
  explicit ScopedTimer(double& seconds) : seconds_(seconds) {}
  ScopedTimer(const ScopedTimer&) = delete;
  ScopedTimer& operator=(const ScopedTimer&) = delete;
  ~ScopedTimer() { seconds_ += clock_.seconds(); }

private:
  double& seconds_;
  Stopwatch clock_;
};

} // namespace entangle

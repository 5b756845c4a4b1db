#pragma once
/// @file
/// Wall-clock timing of code sections (the time split of docs/performance.md).

#include <chrono>

namespace entangle {

/// Adds the wall-clock seconds of its scope to `seconds`.
class ScopedTimer {
public:
  explicit ScopedTimer(double& seconds) : seconds_(seconds) {}
  ScopedTimer(const ScopedTimer&) = delete;
  ScopedTimer& operator=(const ScopedTimer&) = delete;
  ~ScopedTimer() {
    seconds_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  }

private:
  double& seconds_;
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
};

} // namespace entangle

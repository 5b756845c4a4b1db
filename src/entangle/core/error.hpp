#pragma once
/// @file
/// Error types and check macros used throughout entangle.
///
/// Two kinds of checks: `ENTANGLE_CHECK` is always on and guards user input and I/O;
/// `ENTANGLE_ASSERT` guards internal invariants and is compiled only in debug builds.

#include <stdexcept>
#include <string>

namespace entangle {

/// A problem with what the user gave (case file, command line, sample file).
/// The message is complete and printable as one line, e.g.
/// `case.yaml:14: contact.penalty: -3 must be > 0`. The program exits with code 2.
class InputError : public std::runtime_error {
public:
  explicit InputError(const std::string& message) : std::runtime_error(message) {}
};

/// A computation that cannot go on (no convergence below the minimum increment, a singular
/// tangent that no fallback can factorize). The program saves what it has and exits with 3.
class SolverError : public std::runtime_error {
public:
  explicit SolverError(const std::string& message) : std::runtime_error(message) {}
};

/// A broken internal invariant: a bug in entangle, never the user's fault.
class InternalError : public std::logic_error {
public:
  explicit InternalError(const std::string& message) : std::logic_error(message) {}
};

} // namespace entangle

/// Always-on check: throws `ExceptionType(message)` when `condition` is false.
#define ENTANGLE_CHECK(condition, ExceptionType, message)                                          \
  do {                                                                                             \
    if (!(condition)) throw ExceptionType(message);                                                \
  } while (false)

#ifndef NDEBUG
/// Debug-only invariant check: throws InternalError naming the file and line.
#define ENTANGLE_ASSERT(condition)                                                                 \
  do {                                                                                             \
    if (!(condition))                                                                              \
      throw ::entangle::InternalError(std::string(__FILE__) + ":" + std::to_string(__LINE__) +     \
                                      ": assertion failed: " #condition);                          \
  } while (false)
#else
#define ENTANGLE_ASSERT(condition)                                                                 \
  do {                                                                                             \
  } while (false)
#endif

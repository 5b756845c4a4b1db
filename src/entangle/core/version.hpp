#pragma once
/// @file
/// Version and build identification, recorded in every output folder.

#include <string>

namespace entangle {

/// Semantic version of entangle, e.g. "0.1.0".
std::string version();
/// Short git commit the build was configured from ("unknown" outside a git checkout).
std::string git_commit();

} // namespace entangle

#pragma once
/// @file
/// What the factorizations depend on in the process: the allocator's treatment of their
/// large, short-lived blocks, and the BLAS library they run on.

#include <string>

namespace entangle::solver {

/// Keeps freed blocks of up to 256 MiB in the process for the next allocation instead of
/// giving them back to the system (glibc: a fixed mmap threshold of 256 MiB, a trim threshold
/// of 1 GiB; elsewhere nothing). Every UMFPACK and CHOLMOD factorization allocates its
/// workspace and factors afresh and frees them at the next; with glibc's defaults those blocks
/// are mapped and unmapped each time, and the fresh pages' faults and zeroing took about 60%
/// of the factorizations' time on the paper's sample (docs/performance.md, "Session 12").
/// Results are unchanged: only where the memory comes from. Called once by the solver
/// factories; calling it again does nothing.
void keep_freed_memory_for_reuse();

/// The file of the BLAS library that the factorizations call (`dgemm_` resolved in the
/// process, its real path: Debian's alternatives choose it, e.g.
/// /usr/lib/x86_64-linux-gnu/atlas/libblas.so.3.10.3), recorded in every run's metadata.json
/// because the round-off of the factorizations, and so the path of a compression through its
/// instabilities, depends on it; "unknown" where it cannot be found.
std::string blas_library();

} // namespace entangle::solver

#pragma once
/// @file
/// How the process's allocator treats the factorizations' large, short-lived blocks.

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

} // namespace entangle::solver

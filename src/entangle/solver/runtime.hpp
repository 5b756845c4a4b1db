#pragma once
/// @file
/// What the factorizations depend on in the process: the allocator's treatment of their
/// large, short-lived blocks, and the BLAS library they run on.

#include <string>

namespace entangle::solver {

/// Keeps freed blocks of up to 1 GiB in the process for the next allocation instead of
/// giving them back to the system (glibc: a fixed mmap threshold of 1 GiB, a trim threshold
/// of 2 GiB; elsewhere nothing; 256 MiB and 1 GiB until session 37, when MUMPS's workspace of
/// about 0.6 GB at each factorization of a 1000-fibre box was mapped afresh each time). Every UMFPACK and CHOLMOD factorization allocates its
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

/// The OpenBLAS kernels that every run of entangle takes on a CPU with AVX2 and FMA: OpenBLAS's
/// name of them (OPENBLAS_CORETYPE).
inline constexpr const char* kOpenBlasKernels = "Haswell";

/// Makes OpenBLAS, where it is the BLAS of the process, take the same kernels on every machine
/// that can run them. Debian's OpenBLAS chooses its kernels for the CPU when it is loaded
/// (before main), so on two machines the same build could round off differently, and a
/// compression path through its instabilities, which depends on round-off, be another. So
/// where OpenBLAS is loaded, OPENBLAS_CORETYPE is not set and the CPU has AVX2 and FMA, this
/// sets OPENBLAS_CORETYPE to kOpenBlasKernels and starts the program again (execv of
/// /proc/self/exe with `argv`); it returns where there is nothing to do (another BLAS, the
/// variable already set by the user, a CPU without AVX2: OpenBLAS's own choice) or where the
/// program cannot be started again. Call it first in main(), before anything is written.
void pin_blas_kernels(char** argv);

/// The kernels OpenBLAS runs on (its core name, e.g. "Haswell"); "" for another BLAS.
std::string blas_kernels();

} // namespace entangle::solver

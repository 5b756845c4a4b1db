#include "entangle/solver/runtime.hpp"

#include <dlfcn.h>
#include <unistd.h>

#include <cstdlib>

#include <filesystem>
#include <mutex>
#include <system_error>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace entangle::solver {

void keep_freed_memory_for_reuse() {
  static std::once_flag once;
  std::call_once(once, [] {
#if defined(__GLIBC__)
    constexpr int kMmapThreshold = 1 << 30; // bytes
    constexpr int kTrimThreshold = 2147483647;
    mallopt(M_MMAP_THRESHOLD, kMmapThreshold);
    mallopt(M_TRIM_THRESHOLD, kTrimThreshold);
#endif
  });
}

std::string blas_library() {
  void* symbol = dlsym(RTLD_DEFAULT, "dgemm_");
  Dl_info info{};
  if (symbol == nullptr || dladdr(symbol, &info) == 0 || info.dli_fname == nullptr)
    return "unknown";
  std::error_code error;
  const std::filesystem::path file = std::filesystem::canonical(info.dli_fname, error);
  return error ? std::string(info.dli_fname) : file.string();
}

namespace {
/// OpenBLAS's char* openblas_get_corename(void), where OpenBLAS is loaded.
using CoreName = char* (*)();
CoreName openblas_core_name() {
  return reinterpret_cast<CoreName>(dlsym(RTLD_DEFAULT, "openblas_get_corename"));
}
} // namespace

void pin_blas_kernels(char** argv) {
  if (openblas_core_name() == nullptr || std::getenv("OPENBLAS_CORETYPE") != nullptr) return;
#if defined(__x86_64__)
  __builtin_cpu_init();
  if (!__builtin_cpu_supports("avx2") || !__builtin_cpu_supports("fma")) return;
  if (setenv("OPENBLAS_CORETYPE", kOpenBlasKernels, 1) != 0) return;
  execv("/proc/self/exe", argv);
  // Not started again: OpenBLAS's own kernels, and the variable not passed on.
  unsetenv("OPENBLAS_CORETYPE");
#else
  (void)argv;
#endif
}

std::string blas_kernels() {
  const CoreName name = openblas_core_name();
  if (name == nullptr) return "";
  const char* core = name();
  return core != nullptr ? std::string(core) : std::string();
}

} // namespace entangle::solver

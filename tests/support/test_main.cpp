// The main() of every test executable: GoogleTest's, after the BLAS kernels are pinned as the
// program pins them (solver::pin_blas_kernels), so that the tests take the same paths on every
// machine with AVX2 and FMA, as entangle's runs do.
#include <gtest/gtest.h>

#include "entangle/solver/runtime.hpp"

int main(int argc, char** argv) {
  entangle::solver::pin_blas_kernels(argv);
  testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}

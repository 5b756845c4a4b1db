#!/usr/bin/env bash
# Builds the release preset and runs the benchmarks (docs/performance.md); the JSON results go
# to bench/results/beam.json, the console table to stdout. Extra arguments go to entangle_bench,
# e.g. `bash bench/run_benchmarks.sh --benchmark_filter=ElementKernel`.
# Run it on an otherwise idle machine: the 2-thread figures mean nothing when other jobs run.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

cmake --preset release
cmake --build build/release -j"${JOBS:-2}" --target entangle_bench

mkdir -p bench/results
build/release/bench/entangle_bench \
  --benchmark_out=bench/results/beam.json --benchmark_out_format=json "$@"
echo "results written to bench/results/beam.json"

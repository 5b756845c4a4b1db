#!/usr/bin/env bash
# Installs the dependencies (Debian packages), builds entangle (release preset) and runs the
# main job: the paper's study (seed section 6), the embedded default of `entangle study`:
# 3 bending amplitudes (60, 90, 120 degrees) x 3 seeds, each sample compressed by 90%,
# then the analysis (out/study/analysis/: fits.json, the figures, report.md and report.html)
# and the table of exponents against the paper's, printed at the end.
#
# It takes hours on 2 cores (README, "The study"). It can be stopped at any time (Ctrl-C):
# run this script again and the study goes on where it stopped (finished samples are not run
# again, stopped ones continue from their checkpoints).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
jobs=$(nproc 2>/dev/null || echo 2)
cmake --preset release
cmake --build --preset release -j "$jobs" --target entangle
./build/release/apps/entangle/entangle study -o out/study --jobs "$jobs"
echo "report: out/study/analysis/report.html; ParaView: out/study/samples/*/fibres.pvd"

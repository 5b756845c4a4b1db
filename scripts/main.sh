#!/usr/bin/env bash
# Installs the dependencies (Debian packages), builds entangle (release preset) and runs the
# main job. For now: the large-deflection cantilever example (examples/cantilever.yaml),
# written to out/cantilever/ (open out/cantilever/fibres.pvd in ParaView).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
jobs=$(nproc 2>/dev/null || echo 2)
cmake --preset release
cmake --build --preset release -j "$jobs" --target entangle
./build/release/apps/entangle/entangle run examples/cantilever.yaml -o out/cantilever
# The tip against the exact elastica at lambda = 5 (VALIDATION.md B1: u/L = 0.38763,
# w/L = 0.71379).
tail -n 1 out/cantilever/nodes.csv | awk -F, '{printf "tip: u/L = %.5f (elastica 0.38763), w/L = %.5f (elastica 0.71379)\n", 1 - $4, -$5}'
echo "ParaView: out/cantilever/fibres.pvd (Tube filter, vary radius by 'radius')"

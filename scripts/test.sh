#!/usr/bin/env bash
# Installs the dependencies (Debian packages), builds entangle with the developer preset
# (-Werror, _GLIBCXX_ASSERTIONS) and runs the whole test suite except the tests labelled
# `slow`. This is the command CI runs (.ci/run).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
jobs=$(nproc 2>/dev/null || echo 2)
cmake --preset developer
cmake --build --preset developer -j "$jobs"
ctest --preset developer -j "$jobs"

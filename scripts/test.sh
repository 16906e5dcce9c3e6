#!/usr/bin/env bash
# Installs what is missing, builds certreg and runs its whole test suite.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install_deps.sh
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release -DCERTREG_BUILD_TESTS=ON -DCERTREG_BUILD_APPS=ON
cmake --build build
ctest --test-dir build --output-on-failure --no-tests=error -j2

#!/usr/bin/env bash
# Installs what is missing, builds certreg and registers the demo problem in data/.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install_deps.sh
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release -DCERTREG_BUILD_TESTS=OFF
cmake --build build --target certreg_app
head -n 3 data/demo.txt
./build/apps/certreg solve data/demo.txt

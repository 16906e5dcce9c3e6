#!/usr/bin/env bash
# Installs what is missing, builds certreg and registers the demo scans in data/ (made by
# `certreg scene -o data/scene`) with PCL's ICP and the certified step, beside the known pose.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install_deps.sh
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release
cmake --build build --target certreg_app
./build/apps/certreg icp data/scene_source.pcd data/scene_target.pcd --metric plane \
  --max-distance 0.5 --truth data/scene_pose.txt

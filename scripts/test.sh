#!/usr/bin/env bash
# Installs what is missing, builds certreg and runs its whole test suite, the Python package's
# included (pip install . into a fresh virtual environment; its build tools from PyPI).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install_deps.sh
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release -DCERTREG_BUILD_TESTS=ON -DCERTREG_BUILD_APPS=ON \
  -DCMAKE_EXPORT_COMPILE_COMMANDS=ON
cmake --build build
ctest --test-dir build --output-on-failure --no-tests=error -j2
# The Python package, as a user installs it, and its tests against the CLI's answers.
rm -rf build/venv
/usr/bin/python3 -m venv build/venv
build/venv/bin/pip install --quiet ".[test]"
(cd build && CERTREG_CLI="$PWD/apps/certreg" venv/bin/python -m pytest -q ../python/tests)
# The installed package: find_package(certreg) from a separate project, built and run.
cmake --install build --prefix build/install > /dev/null
cmake -S examples -B build/examples -G Ninja -DCMAKE_BUILD_TYPE=Release \
  -DCMAKE_PREFIX_PATH="$PWD/build/install"
cmake --build build/examples
build/examples/solve_example
build/examples/icp_example
build/examples/posegraph_example

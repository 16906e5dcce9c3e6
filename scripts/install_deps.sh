#!/usr/bin/env bash
# Installs the Debian 12 packages certreg builds and tests with (run as root); skips what is there.
# (The Python package's build tools, scikit-build-core and pybind11, come from PyPI through pip.)
# With --hardening, also what scripts/check.sh needs (clang, libFuzzer, clang-tidy, clang-format);
# with --benchmarks, Google Benchmark and the SDPA peer (docs/benchmarks.md).
set -euo pipefail
packages=(build-essential cmake ninja-build libeigen3-dev libgtest-dev libcli11-dev
          nlohmann-json3-dev libpcl-dev libcliquer-dev libsuitesparse-dev libspectra-dev
          python3-dev python3-venv)
for option in "$@"; do
  case "$option" in
    --hardening) packages+=(clang libclang-rt-14-dev clang-tidy clang-format) ;;
    --benchmarks) packages+=(libbenchmark-dev libsdpa-dev python3-matplotlib) ;;
    *) echo "install_deps.sh: unknown option $option" >&2; exit 2 ;;
  esac
done
missing=()
for package in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$package" 2>/dev/null | grep -q "install ok installed" ||
    missing+=("$package")
done
if [ ${#missing[@]} -gt 0 ]; then
  export DEBIAN_FRONTEND=noninteractive
  apt-get update
  apt-get install -y --no-install-recommends "${missing[@]}"
fi

#!/usr/bin/env bash
# The hardening checks, after scripts/test.sh: formatting, clang-tidy, the whole test suite
# under AddressSanitizer and UndefinedBehaviorSanitizer, short fuzz runs and a short soak.
# Installs what is missing (apt-get, as root). FUZZ_SECONDS and SOAK_PROBLEMS shorten or
# lengthen the last two.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install_deps.sh --hardening
stage() { echo "== $1 ($(date +%T))"; }

stage "format"
bash scripts/format.sh --check

stage "clang-tidy"
bash scripts/tidy.sh

stage "sanitizers: build"
cmake -S . -B build-asan -G Ninja -DCMAKE_BUILD_TYPE=Debug -DCMAKE_CXX_FLAGS_DEBUG=-O1 \
  -DCERTREG_SANITIZE=ON > /dev/null
cmake --build build-asan
stage "sanitizers: tests"
ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1 \
  ctest --test-dir build-asan --output-on-failure --no-tests=error -j2

stage "fuzz"
bash scripts/fuzz.sh "${FUZZ_SECONDS:-60}"

stage "soak"
build/apps/certreg soak --problems "${SOAK_PROBLEMS:-10000}"
stage "done"

#!/usr/bin/env bash
# Builds the libFuzzer targets with clang (ASan + UBSan) and runs each for SECONDS (default 60),
# starting from the seed corpus in fuzz/corpus (copied: the repository's corpus is not changed).
# Longer runs: scripts/fuzz.sh 3600. Crashes are written to build-fuzz/artifacts.
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:-60}
CC=clang CXX=clang++ cmake -S . -B build-fuzz -G Ninja -DCMAKE_BUILD_TYPE=Debug \
  -DCMAKE_CXX_FLAGS_DEBUG="-O1 -g" -DCERTREG_BUILD_FUZZERS=ON -DCERTREG_SANITIZE=ON \
  -DCERTREG_BUILD_PCL=OFF -DCERTREG_BUILD_TESTS=OFF -DCERTREG_BUILD_APPS=OFF > /dev/null
cmake --build build-fuzz
mkdir -p build-fuzz/artifacts
for target in parser solve; do
  corpus=build-fuzz/corpus/$target
  mkdir -p "$corpus"
  cp -n fuzz/corpus/$target/* "$corpus"/
  log=build-fuzz/fuzz_$target.log
  echo "fuzz_$target: ${seconds} s"
  # libFuzzer exits non-zero on a crash, a leak, a timeout or a sanitizer report.
  if ! build-fuzz/fuzz/fuzz_$target -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 \
      -print_final_stats=1 -artifact_prefix=build-fuzz/artifacts/$target- "$corpus" > "$log" 2>&1
  then
    tail -n 60 "$log"
    echo "fuzz_$target FAILED; the input is in build-fuzz/artifacts" >&2
    exit 1
  fi
  grep -E "^(Done|stat::number_of_executed_units|stat::peak_rss_mb)" "$log" || true
done

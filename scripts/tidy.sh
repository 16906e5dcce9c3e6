#!/usr/bin/env bash
# Runs clang-tidy (.clang-tidy: warnings are errors) on our translation units, with the compile
# commands of build/ (scripts/test.sh exports them).
set -euo pipefail
cd "$(dirname "$0")/.."
test -f build/compile_commands.json || {
  echo "build/compile_commands.json missing: run scripts/test.sh first" >&2
  exit 2
}
mapfile -t files < <(git ls-files 'src/*.cpp' 'apps/*.cpp' 'tests/*.cpp' 'check/*.cpp')
# GCC 12 defaults to C++17 and CMake then passes no -std flag; clang 14 would assume C++14.
if ! run-clang-tidy -quiet -p build -j "$(nproc)" -extra-arg=-std=c++17 "${files[@]}" \
    > build/clang-tidy.log 2>&1; then
  grep -E "(error|warning): " build/clang-tidy.log | sed 's/\x1b\[[0-9;]*m//g' | sort -u
  echo "clang-tidy: findings above (full log: build/clang-tidy.log)" >&2
  exit 1
fi
echo "clang-tidy: ${#files[@]} files clean"

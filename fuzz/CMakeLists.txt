# libFuzzer targets (configure with clang and -DCERTREG_BUILD_FUZZERS=ON -DCERTREG_SANITIZE=ON):
# the correspondence-file parser and the solve API. scripts/fuzz.sh runs them.
foreach(name parser solve)
  add_executable(fuzz_${name} fuzz_${name}.cpp)
  target_link_libraries(fuzz_${name} PRIVATE certreg::tools certreg_warnings)
  target_compile_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
endforeach()

cmake_minimum_required(VERSION 3.16)
# C is declared because Debian's VTK (pulled in by PCL) asks for MPI's C target.
project(certreg VERSION 0.1.0 LANGUAGES C CXX)

option(CERTREG_BUILD_TESTS "Build the GoogleTest suite" ON)
option(CERTREG_BUILD_APPS "Build the certreg command line tool" ON)
option(CERTREG_BUILD_PCL "Build certreg::pcl, the PCL adapter, and certreg icp (needs PCL)" ON)
option(CERTREG_SANITIZE "Build our targets with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(CERTREG_BUILD_FUZZERS "Build the libFuzzer targets (clang only)" OFF)
option(CERTREG_BUILD_BENCHMARKS "Build certreg_bench (Google Benchmark; SDPA peer when found)" OFF)
option(CERTREG_BUILD_PYTHON "Build the Python module certreg._core (pip install . sets it)" OFF)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

include(GNUInstallDirs)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
# Cliquer (GPL-2+) finds the robust solver's maximum cliques; without it that pruning is off and
# the core's dependencies are Eigen's alone (BSD-compatible).
option(CERTREG_WITH_CLIQUER "Maximum-clique pruning in RobustRegistration (links Cliquer, GPL-2+)"
  ON)
if(CERTREG_WITH_CLIQUER)
  find_package(Cliquer REQUIRED)
endif()

# Warnings for our own targets only.
add_library(certreg_warnings INTERFACE)
target_compile_options(certreg_warnings INTERFACE
  $<$<CXX_COMPILER_ID:GNU,Clang>:-Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion>)

# Sanitizers, when asked for, on our own targets (they reach them through certreg_warnings).
add_library(certreg_sanitizers INTERFACE)
if(CERTREG_SANITIZE)
  target_compile_options(certreg_sanitizers INTERFACE -fsanitize=address,undefined
    -fno-sanitize-recover=all -fno-omit-frame-pointer)
  target_link_options(certreg_sanitizers INTERFACE -fsanitize=address,undefined)
  # Under AddressSanitizer Eigen stores its own alignment offset before each heap block, while
  # the PCL libraries (built without it) allocate with plain malloc: blocks of one freed by the
  # other (an FPFH's histograms) would be misread. Both the same: glibc's and the sanitizer's
  # malloc align to 16 bytes on 64-bit targets, all Eigen asks for without AVX.
  target_compile_definitions(certreg_sanitizers INTERFACE EIGEN_MALLOC_ALREADY_ALIGNED=1)
endif()
if(CERTREG_BUILD_FUZZERS)
  # Coverage feedback for libFuzzer in the library too.
  target_compile_options(certreg_sanitizers INTERFACE -fsanitize=fuzzer-no-link)
endif()
target_link_libraries(certreg_warnings INTERFACE certreg_sanitizers)

add_library(certreg
  src/correspondence.cpp
  src/quadratic_form.cpp
  src/correspondence_batches.cpp
  src/marginalization.cpp
  src/relaxation.cpp
  src/sdp_solver.cpp
  src/sdp_kernels.cpp
  src/accumulation_kernels.cpp
  src/so3.cpp
  src/registration.cpp
  src/robust_registration.cpp
  src/consistency_graph.cpp
  src/pruning.cpp
  src/certificate.cpp
  src/dual_bound.cpp
  src/recovery.cpp
  src/pose_recovery.cpp
)
add_library(certreg::certreg ALIAS certreg)
target_compile_features(certreg PUBLIC cxx_std_17)
configure_file(cmake/version.hpp.in ${CMAKE_CURRENT_BINARY_DIR}/include/certreg/version.hpp @ONLY)
target_include_directories(certreg PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<BUILD_INTERFACE:${CMAKE_CURRENT_BINARY_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
# The internal headers (src/sdp/ and the stages'), for the library's own sources only.
target_include_directories(certreg PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(certreg PUBLIC Eigen3::Eigen PRIVATE $<BUILD_INTERFACE:certreg_warnings>)
if(CERTREG_WITH_CLIQUER)
  target_sources(certreg PRIVATE src/maximum_clique.c)
  target_link_libraries(certreg PRIVATE Cliquer::Cliquer)
  target_compile_definitions(certreg PRIVATE CERTREG_HAVE_CLIQUER)
endif()
set_target_properties(certreg PROPERTIES POSITION_INDEPENDENT_CODE ON EXPORT_NAME certreg)

# The tools around the solver: correspondence files, the synthetic generator, scenes and the
# independent certificate check, for the CLI, the tests and the fuzzers.
add_library(certreg_tools
  src/tools/correspondence_file.cpp
  src/tools/synthetic.cpp
  src/tools/scene.cpp
  src/tools/verify.cpp)
add_library(certreg::tools ALIAS certreg_tools)
target_link_libraries(certreg_tools PUBLIC certreg PRIVATE $<BUILD_INTERFACE:certreg_warnings>)
set_target_properties(certreg_tools PROPERTIES POSITION_INDEPENDENT_CODE ON EXPORT_NAME tools)

# Pose graphs (multi-view registration): the graph, its certified solve, g2o files, and edges
# from pairwise registrations. Large graphs are factored by CHOLMOD (SuiteSparse) and their
# staircase escapes by Lanczos (Spectra, header-only, so not a dependency of the installed
# library); the core does not need either.
find_package(CHOLMOD REQUIRED)
find_package(spectra 1.0 REQUIRED)
add_library(certreg_posegraph
  src/posegraph/pose_graph.cpp
  src/posegraph/g2o_file.cpp
  src/posegraph/dense_rotation_problem.cpp
  src/posegraph/sparse_rotation_problem.cpp
  src/posegraph/sparse_cholesky.cpp
  src/posegraph/staircase.cpp
  src/posegraph/pose_graph_bound.cpp
  src/posegraph/pose_graph_solver.cpp
  src/posegraph/pairwise_edges.cpp)
add_library(certreg::posegraph ALIAS certreg_posegraph)
target_include_directories(certreg_posegraph PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(certreg_posegraph PUBLIC certreg
  PRIVATE CHOLMOD::CHOLMOD $<BUILD_INTERFACE:Spectra::Spectra> $<BUILD_INTERFACE:certreg_warnings>)
set_target_properties(certreg_posegraph PROPERTIES POSITION_INDEPENDENT_CODE ON
  EXPORT_NAME posegraph)

# The PCL adapter: a TransformationEstimation and primitive classification, instantiated here
# for the common point types.
if(CERTREG_BUILD_PCL)
  set(CERTREG_PCL_COMPONENTS common kdtree search registration features filters)
  find_package(PCL 1.10 REQUIRED COMPONENTS ${CERTREG_PCL_COMPONENTS})
  add_library(certreg_pcl
    src/pcl/transformation_estimation_certified.cpp
    src/pcl/primitives.cpp
    src/pcl/correspondence_estimation_by_primitive.cpp
    src/pcl/feature_registration.cpp
    src/pcl/cloud_alignment.cpp
    src/pcl/multiview_registration.cpp)
  add_library(certreg::pcl ALIAS certreg_pcl)
  # GCC 12 reports false array-bounds positives in Eigen's SSE loads inside PCL's SVD estimator
  # (ICP's default, instantiated with the refinement).
  set_source_files_properties(src/pcl/feature_registration.cpp PROPERTIES
    COMPILE_OPTIONS $<$<CXX_COMPILER_ID:GNU>:-Wno-array-bounds>)
  target_link_libraries(certreg_pcl PUBLIC certreg certreg_posegraph pcl_common pcl_kdtree pcl_search
    pcl_registration PRIVATE pcl_features pcl_filters $<BUILD_INTERFACE:certreg_warnings>)
  set_target_properties(certreg_pcl PROPERTIES POSITION_INDEPENDENT_CODE ON EXPORT_NAME pcl)
endif()

if(CERTREG_BUILD_APPS OR CERTREG_BUILD_TESTS)
  add_subdirectory(check)
endif()

if(CERTREG_BUILD_APPS)
  add_subdirectory(apps)
endif()

if(CERTREG_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

if(CERTREG_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()

if(CERTREG_BUILD_FUZZERS)
  add_subdirectory(fuzz)
endif()

if(CERTREG_BUILD_PYTHON)
  add_subdirectory(python)
endif()

include(CMakePackageConfigHelpers)
set(CERTREG_INSTALLED_TARGETS certreg certreg_tools certreg_posegraph)
if(CERTREG_BUILD_PCL)
  list(APPEND CERTREG_INSTALLED_TARGETS certreg_pcl)
endif()
install(TARGETS ${CERTREG_INSTALLED_TARGETS} EXPORT certregTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY include/certreg DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/include/certreg/version.hpp
  DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/certreg)
install(EXPORT certregTargets NAMESPACE certreg::
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/certreg)
configure_package_config_file(cmake/certregConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/certregConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/certreg)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/certregConfigVersion.cmake
  COMPATIBILITY SameMajorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/certregConfig.cmake
  ${CMAKE_CURRENT_BINARY_DIR}/certregConfigVersion.cmake cmake/FindCliquer.cmake
  cmake/FindCHOLMOD.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/certreg)

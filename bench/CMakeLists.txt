find_package(benchmark REQUIRED)

add_executable(certreg_bench certreg_bench.cpp)
target_link_libraries(certreg_bench PRIVATE certreg::tools benchmark::benchmark certreg_warnings)
target_compile_definitions(certreg_bench PRIVATE
  CERTREG_SHARED_DATA_DIR="${PROJECT_SOURCE_DIR}/../shared/data")

# SDPA (Debian's libsdpa-dev), the peer of the SDP benchmark: used here only, skipped when absent.
find_path(SDPA_INCLUDE_DIR sdpa_call.h)
find_library(SDPA_LIBRARY sdpa)
find_library(SDPA_MUMPS_LIBRARY dmumps_seq)
find_library(SDPA_MUMPS_COMMON_LIBRARY mumps_common_seq)
find_library(SDPA_LAPACK_LIBRARY lapack)
find_library(SDPA_BLAS_LIBRARY blas)
if(SDPA_INCLUDE_DIR AND SDPA_LIBRARY AND SDPA_MUMPS_LIBRARY AND SDPA_MUMPS_COMMON_LIBRARY
   AND SDPA_LAPACK_LIBRARY AND SDPA_BLAS_LIBRARY)
  message(STATUS "certreg_bench: SDPA found, comparing against it")
  target_include_directories(certreg_bench SYSTEM PRIVATE ${SDPA_INCLUDE_DIR})
  target_link_libraries(certreg_bench PRIVATE ${SDPA_LIBRARY} ${SDPA_MUMPS_LIBRARY}
    ${SDPA_MUMPS_COMMON_LIBRARY} ${SDPA_LAPACK_LIBRARY} ${SDPA_BLAS_LIBRARY} gfortran pthread)
  target_compile_definitions(certreg_bench PRIVATE CERTREG_HAVE_SDPA)
else()
  message(STATUS "certreg_bench: SDPA not found, its benchmark is skipped")
endif()

# Robust registration on the bunny outlier benchmark; TEASER++ is its peer when found
# (find_package(teaserpp), e.g. -Dteaserpp_DIR=.../lib/cmake/teaserpp; built outside the project).
add_executable(certreg_robust_bench robust_bench.cpp)
target_link_libraries(certreg_robust_bench PRIVATE certreg::tools benchmark::benchmark
  certreg_warnings)
target_compile_definitions(certreg_robust_bench PRIVATE
  CERTREG_SHARED_DATA_DIR="${PROJECT_SOURCE_DIR}/../shared/data")
find_package(teaserpp QUIET)
if(teaserpp_FOUND)
  message(STATUS "certreg_robust_bench: TEASER++ found, comparing against it")
  target_link_libraries(certreg_robust_bench PRIVATE teaserpp::teaser_registration)
  target_compile_definitions(certreg_robust_bench PRIVATE CERTREG_HAVE_TEASER)
else()
  message(STATUS "certreg_robust_bench: TEASER++ not found, its benchmark is skipped")
endif()

# The PCL peers: one registration step and whole ICP runs against PCL's own estimators.
if(CERTREG_BUILD_PCL)
  find_package(PCL 1.10 REQUIRED COMPONENTS features)
  add_executable(certreg_pcl_bench pcl_bench.cpp)
  target_link_libraries(certreg_pcl_bench PRIVATE certreg::pcl certreg::tools pcl_features benchmark::benchmark
    certreg_warnings)
  # GCC 12 reports false array-bounds positives in Eigen's SSE loads inside PCL's SVD estimator.
  target_compile_options(certreg_pcl_bench PRIVATE $<$<CXX_COMPILER_ID:GNU>:-Wno-array-bounds>)
endif()

# Global registration of realistic pairs made from the shared bunny mesh and scans: certreg align
# (the whole process) against PCL's SampleConsensusPrerejective; bench/open3d_align.py runs
# Open3D on the pairs it writes.
if(CERTREG_BUILD_PCL AND CERTREG_BUILD_APPS)
  find_package(PCL 1.10 REQUIRED COMPONENTS io features filters registration)
  add_executable(certreg_align_bench align_bench.cpp)
  target_link_libraries(certreg_align_bench PRIVATE certreg::tools benchmark::benchmark pcl_io
    pcl_features pcl_filters pcl_registration certreg_warnings)
  target_compile_definitions(certreg_align_bench PRIVATE
    CERTREG_SHARED_DATA_DIR="${PROJECT_SOURCE_DIR}/../shared/data"
    CERTREG_CLI="$<TARGET_FILE:certreg_app>")
  # GCC 12 reports false array-bounds positives in Eigen's SSE loads inside PCL's SVD estimator.
  target_compile_options(certreg_align_bench PRIVATE
    $<$<CXX_COMPILER_ID:GNU>:-Wno-array-bounds>)
  add_dependencies(certreg_align_bench certreg_app)
endif()

# Certified pose graphs on the g2o benchmarks; SE-Sync is the peer when its C++ folder, built in
# its build/ folder, is given (-DCERTREG_SESYNC_DIR=.../SE-Sync/C++; docs/posegraph.md).
add_executable(certreg_posegraph_bench posegraph_bench.cpp)
target_link_libraries(certreg_posegraph_bench PRIVATE certreg::posegraph benchmark::benchmark
  certreg_warnings)
target_compile_definitions(certreg_posegraph_bench PRIVATE
  CERTREG_SHARED_DATA_DIR="${PROJECT_SOURCE_DIR}/../shared/data")
set(CERTREG_SESYNC_DIR "" CACHE PATH "SE-Sync's C++ folder, built in build/ (benchmark peer)")
if(CERTREG_SESYNC_DIR)
  find_library(SESYNC_LIBRARY SESync PATHS ${CERTREG_SESYNC_DIR}/build/lib NO_DEFAULT_PATH)
  find_library(SESYNC_ILDL_LIBRARY ILDL PATHS ${CERTREG_SESYNC_DIR}/build/lib NO_DEFAULT_PATH)
  find_library(SESYNC_LSCHOL_LIBRARY LSChol PATHS ${CERTREG_SESYNC_DIR}/build/lib NO_DEFAULT_PATH)
  if(NOT (SESYNC_LIBRARY AND SESYNC_ILDL_LIBRARY AND SESYNC_LSCHOL_LIBRARY))
    message(FATAL_ERROR "CERTREG_SESYNC_DIR: no built SE-Sync in ${CERTREG_SESYNC_DIR}/build/lib")
  endif()
  message(STATUS "certreg_posegraph_bench: SE-Sync found, comparing against it")
  target_include_directories(certreg_posegraph_bench SYSTEM PRIVATE
    ${CERTREG_SESYNC_DIR}/SE-Sync/include ${CERTREG_SESYNC_DIR}/Optimization/include
    ${CERTREG_SESYNC_DIR}/Preconditioners/Preconditioners/include
    ${CERTREG_SESYNC_DIR}/Preconditioners/SymILDL ${CHOLMOD_INCLUDE_DIR})
  target_link_libraries(certreg_posegraph_bench PRIVATE ${SESYNC_LIBRARY} ${SESYNC_ILDL_LIBRARY}
    ${SESYNC_LSCHOL_LIBRARY})
  target_compile_definitions(certreg_posegraph_bench PRIVATE CERTREG_HAVE_SESYNC)
else()
  message(STATUS "certreg_posegraph_bench: SE-Sync not given, its benchmarks are skipped")
endif()

find_package(GTest REQUIRED)
include(GoogleTest)

add_executable(certreg_tests
  test_quadratic_form.cpp
  test_relaxation.cpp
  test_sdp_solver.cpp
  test_sdp_rank_one_polish.cpp
  test_registration.cpp
  test_random_problems.cpp
  test_bad_input.cpp
  test_correspondence_file.cpp
  test_certificate.cpp
  test_robust_registration.cpp
  test_warm_start.cpp
  test_pose_graph.cpp
  test_pose_graph_solver.cpp)
target_link_libraries(certreg_tests PRIVATE certreg::tools certreg::posegraph certreg_oracle
  GTest::gtest_main
  certreg_warnings)
# The accumulation kernels are tested one by one through their internal header.
target_include_directories(certreg_tests PRIVATE ${PROJECT_SOURCE_DIR}/src)
target_compile_definitions(certreg_tests PRIVATE
  CERTREG_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data"
  CERTREG_SHARED_DATA_DIR="${PROJECT_SOURCE_DIR}/../shared/data")
gtest_discover_tests(certreg_tests DISCOVERY_TIMEOUT 60)

if(CERTREG_BUILD_APPS)
  add_executable(certreg_cli_tests test_cli.cpp)
  target_link_libraries(certreg_cli_tests PRIVATE GTest::gtest_main certreg_warnings)
  find_package(nlohmann_json 3 REQUIRED)
  target_link_libraries(certreg_cli_tests PRIVATE nlohmann_json::nlohmann_json certreg::certreg)
  target_compile_definitions(certreg_cli_tests PRIVATE
    CERTREG_CLI="$<TARGET_FILE:certreg_app>"
    CERTREG_PROJECT_DATA_DIR="${PROJECT_SOURCE_DIR}/data"
    $<$<BOOL:${CERTREG_BUILD_PCL}>:CERTREG_CLI_HAS_ICP>
    CERTREG_SHARED_DATA_DIR="${PROJECT_SOURCE_DIR}/../shared/data")
  add_dependencies(certreg_cli_tests certreg_app)
  gtest_discover_tests(certreg_cli_tests DISCOVERY_TIMEOUT 60)

  add_executable(certreg_eval_tests test_evaluation.cpp)
  target_link_libraries(certreg_eval_tests PRIVATE certreg_evaluation GTest::gtest_main
    certreg_warnings)
  gtest_discover_tests(certreg_eval_tests DISCOVERY_TIMEOUT 60)
endif()

if(CERTREG_BUILD_PCL)
  find_package(PCL 1.10 REQUIRED COMPONENTS io features)
  add_executable(certreg_pcl_tests test_pcl.cpp test_pcl_multiview.cpp)
  target_link_libraries(certreg_pcl_tests PRIVATE certreg::pcl certreg::tools pcl_io pcl_features
    GTest::gtest_main certreg_warnings)
  # GCC 12 reports false array-bounds positives in Eigen's SSE loads inside PCL's SVD estimator.
  target_compile_options(certreg_pcl_tests PRIVATE $<$<CXX_COMPILER_ID:GNU>:-Wno-array-bounds>)
  target_compile_definitions(certreg_pcl_tests PRIVATE
    CERTREG_SHARED_DATA_DIR="${PROJECT_SOURCE_DIR}/../shared/data")
  gtest_discover_tests(certreg_pcl_tests DISCOVERY_TIMEOUT 60)

  add_executable(certreg_pcl_matching_tests test_pcl_matching.cpp)
  target_link_libraries(certreg_pcl_matching_tests PRIVATE certreg::pcl GTest::gtest_main
    certreg_warnings)
  target_compile_options(certreg_pcl_matching_tests PRIVATE
    $<$<CXX_COMPILER_ID:GNU>:-Wno-array-bounds>)
  gtest_discover_tests(certreg_pcl_matching_tests DISCOVERY_TIMEOUT 60)
endif()

find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(Threads REQUIRED)

# The experiment runner behind `certreg eval` and `certreg soak`, a library so that the tests
# can check it.
add_library(certreg_evaluation STATIC certreg/evaluation.cpp certreg/soak.cpp)
target_include_directories(certreg_evaluation PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/certreg)
target_link_libraries(certreg_evaluation PUBLIC certreg::tools certreg_oracle Threads::Threads
  PRIVATE certreg_warnings)

# What both executables share: parsing into a command and running it.
add_library(certreg_cli STATIC certreg/cli_main.cpp)
target_include_directories(certreg_cli PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/certreg)
target_link_libraries(certreg_cli PUBLIC CLI11::CLI11 PRIVATE certreg::certreg certreg_warnings)

add_executable(certreg_app certreg/main.cpp certreg/solve_command.cpp
  certreg/generate_command.cpp certreg/eval_command.cpp certreg/soak_command.cpp
  certreg/certificate_json.cpp certreg/posegraph_command.cpp)
set_target_properties(certreg_app PROPERTIES OUTPUT_NAME certreg)
target_link_libraries(certreg_app PRIVATE certreg::tools certreg::posegraph certreg_evaluation
  certreg_cli
  nlohmann_json::nlohmann_json certreg_warnings)
set(certreg_executables certreg_app)
if(CERTREG_BUILD_PCL)
  # certreg icp, align and scene run in certreg-pcl (commands.hpp), so that the other commands
  # start without loading PCL and VTK.
  find_package(PCL 1.10 REQUIRED COMPONENTS io features filters)
  add_executable(certreg_pcl_app certreg/pcl_main.cpp certreg/icp_command.cpp
    certreg/align_command.cpp certreg/multiview_command.cpp
    certreg/scene_command.cpp certreg/cloud_io.cpp certreg/certificate_json.cpp)
  set_target_properties(certreg_pcl_app PROPERTIES OUTPUT_NAME certreg-pcl)
  target_link_libraries(certreg_pcl_app PRIVATE certreg::pcl certreg::tools certreg_cli
    nlohmann_json::nlohmann_json pcl_io pcl_features pcl_filters certreg_warnings)
  # GCC 12 reports false array-bounds positives in Eigen's SSE loads inside PCL's SVD estimator.
  target_compile_options(certreg_pcl_app PRIVATE $<$<CXX_COMPILER_ID:GNU>:-Wno-array-bounds>)
  target_compile_definitions(certreg_app PRIVATE CERTREG_HAVE_PCL)
  add_dependencies(certreg_app certreg_pcl_app)
  list(APPEND certreg_executables certreg_pcl_app)
endif()
install(TARGETS ${certreg_executables} RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

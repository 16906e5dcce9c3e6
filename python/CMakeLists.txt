# certreg._core, the Python package's compiled module (pip install . builds it through
# scikit-build-core; pyproject.toml). Installed in the "python" component alone. With
# CERTREG_BUILD_PCL, certreg.icp and certreg.align too, and certreg._io, PCL's PCD and PLY readers
# (certreg.read_cloud), in a module of its own because they load VTK.
find_package(Python 3.9 REQUIRED COMPONENTS Interpreter Development.Module)
find_package(pybind11 2.10 CONFIG REQUIRED)
pybind11_add_module(certreg_python MODULE src/module.cpp src/arrays.cpp)
set_target_properties(certreg_python PROPERTIES OUTPUT_NAME _core)
target_link_libraries(certreg_python PRIVATE certreg::certreg certreg::tools certreg_warnings)
if(CERTREG_BUILD_PCL)
  find_package(PCL 1.10 REQUIRED COMPONENTS features io)
  target_sources(certreg_python PRIVATE src/icp.cpp src/align.cpp src/clouds.cpp)
  # GCC 12 reports false array-bounds positives in Eigen's SSE loads inside PCL's SVD estimator
  # (ICP's default).
  set_source_files_properties(src/icp.cpp PROPERTIES
    COMPILE_OPTIONS $<$<CXX_COMPILER_ID:GNU>:-Wno-array-bounds>)
  target_link_libraries(certreg_python PRIVATE certreg::pcl pcl_features)
  target_compile_definitions(certreg_python PRIVATE CERTREG_PYTHON_WITH_PCL)
  pybind11_add_module(certreg_python_io MODULE src/io_module.cpp
    ${PROJECT_SOURCE_DIR}/apps/certreg/cloud_io.cpp)
  set_target_properties(certreg_python_io PROPERTIES OUTPUT_NAME _io)
  target_include_directories(certreg_python_io PRIVATE ${PROJECT_SOURCE_DIR}/apps/certreg)
  target_link_libraries(certreg_python_io PRIVATE certreg::certreg pcl_io certreg_warnings)
  install(TARGETS certreg_python_io LIBRARY DESTINATION certreg COMPONENT python)
endif()
install(TARGETS certreg_python LIBRARY DESTINATION certreg COMPONENT python)

cmake_minimum_required(VERSION 3.16)
# C is declared because Debian's VTK (pulled in by PCL) asks for MPI's C target.
project(certreg VERSION 0.1.0 LANGUAGES C CXX)

option(CERTREG_BUILD_TESTS "Build the GoogleTest suite" ON)
option(CERTREG_BUILD_APPS "Build the certreg command line tool" ON)
option(CERTREG_BUILD_BENCHMARKS "Build certreg_bench (Google Benchmark; SDPA peer when found)" OFF)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

include(GNUInstallDirs)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)

# Warnings for our own targets only.
add_library(certreg_warnings INTERFACE)
target_compile_options(certreg_warnings INTERFACE
  $<$<CXX_COMPILER_ID:GNU,Clang>:-Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion>)

add_library(certreg
  src/correspondence.cpp
  src/quadratic_form.cpp
  src/relaxation.cpp
  src/sdp_solver.cpp
  src/so3.cpp
  src/registration.cpp
  src/correspondence_file.cpp
  src/synthetic.cpp)
add_library(certreg::certreg ALIAS certreg)
target_compile_features(certreg PUBLIC cxx_std_17)
target_include_directories(certreg PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(certreg PUBLIC Eigen3::Eigen PRIVATE $<BUILD_INTERFACE:certreg_warnings>)
set_target_properties(certreg PROPERTIES POSITION_INDEPENDENT_CODE ON EXPORT_NAME certreg)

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

include(CMakePackageConfigHelpers)
install(TARGETS certreg EXPORT certregTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY include/certreg DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT certregTargets NAMESPACE certreg::
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/certreg)
configure_package_config_file(cmake/certregConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/certregConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/certreg)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/certregConfigVersion.cmake
  COMPATIBILITY SameMajorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/certregConfig.cmake
  ${CMAKE_CURRENT_BINARY_DIR}/certregConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/certreg)

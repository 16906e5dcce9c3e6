# Built against an installed certreg: cmake -S examples -B build-examples
#   -DCMAKE_PREFIX_PATH=<certreg install prefix>
cmake_minimum_required(VERSION 3.16)
# C is declared because Debian's VTK (pulled in by PCL) asks for MPI's C target.
project(certreg_examples LANGUAGES C CXX)

find_package(certreg 0.1 REQUIRED)

add_executable(solve_example solve_example.cpp)
target_link_libraries(solve_example PRIVATE certreg::certreg)

add_executable(icp_example icp_example.cpp)
target_link_libraries(icp_example PRIVATE certreg::pcl)

add_executable(posegraph_example posegraph_example.cpp)
target_link_libraries(posegraph_example PRIVATE certreg::posegraph)

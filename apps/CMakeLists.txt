find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)

add_executable(certreg_app certreg/main.cpp certreg/solve_command.cpp certreg/generate_command.cpp)
set_target_properties(certreg_app PROPERTIES OUTPUT_NAME certreg)
target_link_libraries(certreg_app PRIVATE certreg::certreg CLI11::CLI11 nlohmann_json::nlohmann_json
  certreg_warnings)
install(TARGETS certreg_app RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

# Finds Cliquer (Niskanen and Ostergard; Debian's libcliquer-dev), which ships neither a CMake
# package nor a pkg-config file. Defines Cliquer_FOUND and the imported target Cliquer::Cliquer.
find_path(Cliquer_INCLUDE_DIR cliquer/cliquer.h)
find_library(Cliquer_LIBRARY cliquer)
include(FindPackageHandleStandardArgs)
find_package_handle_standard_args(Cliquer REQUIRED_VARS Cliquer_LIBRARY Cliquer_INCLUDE_DIR)
if(Cliquer_FOUND AND NOT TARGET Cliquer::Cliquer)
  add_library(Cliquer::Cliquer UNKNOWN IMPORTED)
  set_target_properties(Cliquer::Cliquer PROPERTIES
    IMPORTED_LOCATION "${Cliquer_LIBRARY}"
    INTERFACE_INCLUDE_DIRECTORIES "${Cliquer_INCLUDE_DIR}")
endif()
mark_as_advanced(Cliquer_INCLUDE_DIR Cliquer_LIBRARY)

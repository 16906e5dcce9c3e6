# certreg._core, the Python package's compiled module (pip install . builds it through
# scikit-build-core; pyproject.toml). Installed in the "python" component alone.
find_package(Python 3.9 REQUIRED COMPONENTS Interpreter Development.Module)
find_package(pybind11 2.10 CONFIG REQUIRED)
pybind11_add_module(certreg_python MODULE src/module.cpp src/arrays.cpp)
set_target_properties(certreg_python PROPERTIES OUTPUT_NAME _core)
target_link_libraries(certreg_python PRIVATE certreg::certreg certreg::tools certreg_warnings)
install(TARGETS certreg_python LIBRARY DESTINATION certreg COMPONENT python)

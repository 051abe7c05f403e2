# The Python module `sphcut` (docs/python.md): a thin pybind11 layer over the static library
# (built position-independent for this), one source file per concept.
#
# Debian's python3 (/usr/bin/python3) by default: Debian's python3-numpy, python3-pytest and
# python3-matplotlib are installed for it, while a python3 first on PATH (pyenv, a venv) may
# lack them. Pass -DPython_EXECUTABLE=... to build for another interpreter.
if(NOT DEFINED Python_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "Python interpreter the module is built for")
endif()
find_package(Python 3 REQUIRED COMPONENTS Interpreter Development.Module)
find_package(pybind11 2.10 REQUIRED CONFIG)

# NO_EXTRAS: no link-time optimisation and no stripping (pybind11's defaults for Release);
# the library it links is built without LTO, and 2 cores build faster without it.
pybind11_add_module(sphcut_python MODULE NO_EXTRAS
  sphcut_module.cpp
  errors.cpp
  scene.cpp
  model_state.cpp
  solver.cpp
  cutting.cpp
  surface.cpp
  io.cpp
  driver.cpp
  instruments.cpp)
set_target_properties(sphcut_python PROPERTIES OUTPUT_NAME sphcut
                                               LIBRARY_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
target_link_libraries(sphcut_python PRIVATE sphcut sphcut_warnings)

# Installed where Debian's python3 looks under the prefix: /usr/local/lib/python3.11/
# dist-packages for the default prefix /usr/local (and /usr/lib/python3.11/dist-packages
# for /usr).
set(SPHCUT_PYTHON_INSTALL_DIR lib/python${Python_VERSION_MAJOR}.${Python_VERSION_MINOR}/dist-packages
    CACHE STRING "Where cmake --install puts the Python module (relative to the prefix)")
install(TARGETS sphcut_python LIBRARY DESTINATION ${SPHCUT_PYTHON_INSTALL_DIR})

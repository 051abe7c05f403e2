cmake_minimum_required(VERSION 3.25)
project(sphcut VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(SPHCUT_BUILD_TESTS "Build the test suite" ON)
option(SPHCUT_BUILD_BENCHMARKS "Build the benchmarks" ON)
option(SPHCUT_WARNINGS_AS_ERRORS "Treat warnings as errors" OFF)
option(SPHCUT_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(SPHCUT_BUILD_VIEWER "Build sphcut view and sphcut render (GLFW, OpenGL, Dear ImGui)" ON)
option(SPHCUT_FUZZ "Build the libFuzzer targets in fuzz/ (Clang only; implies ASan and UBSan)" OFF)
# The Python module `sphcut` (pybind11, python/). The sanitized and fuzz builds turn it off:
# an ASan-instrumented extension cannot be loaded by a plain python3 (docs/python.md).
option(SPHCUT_BUILD_PYTHON "Build the Python module sphcut (pybind11 + NumPy)" ON)

# Sanitizers and fuzzing instrument every target of this tree (library, CLI, tests, fuzz
# targets), so they are set before any target exists. They are directory options, not usage
# requirements: the installed package does not carry them. See docs/reliability.md.
set(SPHCUT_SANITIZER_FLAGS -fsanitize=address,undefined -fno-omit-frame-pointer
                           -fno-sanitize-recover=all)
if(SPHCUT_SANITIZE)
  add_compile_options(${SPHCUT_SANITIZER_FLAGS})
  add_link_options(${SPHCUT_SANITIZER_FLAGS})
endif()
if(SPHCUT_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "SPHCUT_FUZZ needs Clang's libFuzzer: configure with "
                        "-DCMAKE_CXX_COMPILER=clang++-14 (scripts/fuzz.sh does)")
  endif()
  # Coverage instrumentation everywhere (Eigen's internals excepted, see the list); only
  # the fuzz targets link libFuzzer's main.
  add_compile_options(-fsanitize=fuzzer-no-link ${SPHCUT_SANITIZER_FLAGS}
                      -fsanitize-coverage-ignorelist=${CMAKE_CURRENT_SOURCE_DIR}/fuzz/coverage.ignorelist)
  add_link_options(${SPHCUT_SANITIZER_FLAGS})
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(OpenMP REQUIRED COMPONENTS CXX)
# OBJ import (src/io/obj_reader.cpp), the double-precision build.
find_package(tinyobjloader REQUIRED)

# Warnings through an interface target, so that no flag leaks into consumers.
add_library(sphcut_warnings INTERFACE)
target_compile_options(sphcut_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow -Wconversion
                                                 -Wno-sign-conversion)
if(SPHCUT_WARNINGS_AS_ERRORS)
  target_compile_options(sphcut_warnings INTERFACE -Werror)
endif()

# Embed the default scene so that `sphcut run` works without any file.
set(SPHCUT_DEFAULT_SCENE scenes/thesis_vertical_cut.json)
file(READ ${CMAKE_CURRENT_SOURCE_DIR}/${SPHCUT_DEFAULT_SCENE} SPHCUT_DEFAULT_SCENE_JSON)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${SPHCUT_DEFAULT_SCENE})
configure_file(cmake/default_scene.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/generated/default_scene.cpp @ONLY)

file(GLOB_RECURSE SPHCUT_SOURCES CONFIGURE_DEPENDS src/*.cpp)
add_library(sphcut STATIC ${SPHCUT_SOURCES} ${CMAKE_CURRENT_BINARY_DIR}/generated/default_scene.cpp)
add_library(sphcut::sphcut ALIAS sphcut)
target_include_directories(sphcut PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
                                         $<INSTALL_INTERFACE:include>)
target_compile_features(sphcut PUBLIC cxx_std_20)
target_link_libraries(sphcut PUBLIC Eigen3::Eigen OpenMP::OpenMP_CXX
                             PRIVATE nlohmann_json::nlohmann_json tinyobjloader::tinyobjloader_double
                                     $<BUILD_INTERFACE:sphcut_warnings>)
set_target_properties(sphcut PROPERTIES POSITION_INDEPENDENT_CODE ON)
# The run kernel's and the density cone's AVX2 and AVX-512 variants must round every
# product and sum as the baseline does (src/core/compiled_operator.cpp,
# src/surface/density_field.cpp): never contract a * b + c into an FMA.
set_source_files_properties(src/core/compiled_operator.cpp src/surface/density_field.cpp
                            PROPERTIES COMPILE_OPTIONS -ffp-contract=off)

add_executable(sphcut_cli apps/cli/main.cpp)
set_target_properties(sphcut_cli PROPERTIES OUTPUT_NAME sphcut)
target_link_libraries(sphcut_cli PRIVATE sphcut CLI11::CLI11 nlohmann_json::nlohmann_json sphcut_warnings)

# The viewer (`sphcut view`, `sphcut render`): built when its Debian packages are there
# (scripts/setup.sh installs them), skipped with a message otherwise; the CLI then says
# that these commands are not built in.
set(SPHCUT_HAVE_VIEWER OFF)
if(SPHCUT_BUILD_VIEWER)
  find_package(PkgConfig QUIET)
  if(PkgConfig_FOUND)
    pkg_check_modules(SPHCUT_GL QUIET IMPORTED_TARGET glfw3 epoxy egl imgui)
  endif()
  find_path(SPHCUT_IMGUI_BACKENDS imgui_impl_glfw.cpp
            PATHS /usr/share/doc/libimgui-dev/examples/backends NO_DEFAULT_PATH)
  find_path(SPHCUT_IMGUI_BACKENDS_INCLUDE imgui_impl_glfw.h PATH_SUFFIXES imgui/backends)
  find_path(SPHCUT_STB_INCLUDE stb/stb_image_write.h)
  if(SPHCUT_GL_FOUND AND SPHCUT_IMGUI_BACKENDS AND SPHCUT_IMGUI_BACKENDS_INCLUDE AND SPHCUT_STB_INCLUDE)
    set(SPHCUT_HAVE_VIEWER ON)
    add_subdirectory(apps/viewer)
    target_link_libraries(sphcut_cli PRIVATE sphcut_render)
    target_compile_definitions(sphcut_cli PRIVATE SPHCUT_HAVE_VIEWER=1)
  else()
    message(STATUS "sphcut: the viewer (sphcut view, sphcut render) is skipped: it needs "
                   "libglfw3-dev, libepoxy-dev, libegl-dev, libimgui-dev and libstb-dev "
                   "(scripts/setup.sh installs them)")
  endif()
endif()

# The generator of the shipped organ mesh (scenes/meshes/liver.obj, docs/shapes.md).
add_executable(sphcut_organ_mesh apps/organ_mesh/main.cpp)
set_target_properties(sphcut_organ_mesh PROPERTIES OUTPUT_NAME sphcut-organ-mesh)
target_link_libraries(sphcut_organ_mesh PRIVATE sphcut sphcut_warnings)

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
install(TARGETS sphcut EXPORT sphcutTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(TARGETS sphcut_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY include/sphcut DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY scenes DESTINATION ${CMAKE_INSTALL_DATADIR}/sphcut)
install(EXPORT sphcutTargets NAMESPACE sphcut:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/sphcut)
configure_package_config_file(cmake/sphcutConfig.cmake.in ${CMAKE_CURRENT_BINARY_DIR}/sphcutConfig.cmake
                              INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/sphcut)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/sphcutConfigVersion.cmake
                                 COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/sphcutConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/sphcutConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/sphcut)

if(SPHCUT_BUILD_PYTHON)
  add_subdirectory(python)
endif()
if(SPHCUT_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(SPHCUT_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
if(SPHCUT_FUZZ)
  add_subdirectory(fuzz)
endif()

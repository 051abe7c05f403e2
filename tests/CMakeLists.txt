find_package(GTest REQUIRED)
include(GoogleTest)
file(GLOB_RECURSE SPHCUT_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
# The viewer's tests need a display and OpenGL: their own executable (viewer/), run under
# xvfb-run, built only with the viewer.
list(FILTER SPHCUT_TEST_SOURCES EXCLUDE REGEX "/viewer/")
add_executable(sphcut_tests ${SPHCUT_TEST_SOURCES})
target_include_directories(sphcut_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(sphcut_tests PRIVATE sphcut GTest::gtest GTest::gtest_main nlohmann_json::nlohmann_json sphcut_warnings)
target_compile_definitions(sphcut_tests PRIVATE SPHCUT_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                                SPHCUT_CLI="$<TARGET_FILE:sphcut_cli>")
# Each build tree gets its own temporary directory (the tests write under
# temp_directory_path(), which follows TMPDIR), so that two builds testing at once, e.g.
# the Release and the sanitized tree, never share an output directory.
set(SPHCUT_TEST_TMPDIR ${CMAKE_CURRENT_BINARY_DIR}/tmp)
file(MAKE_DIRECTORY ${SPHCUT_TEST_TMPDIR})
gtest_discover_tests(sphcut_tests DISCOVERY_TIMEOUT 60
                     PROPERTIES TIMEOUT 600 ENVIRONMENT "TMPDIR=${SPHCUT_TEST_TMPDIR}")
add_subdirectory(install)
if(TARGET sphcut_python)
  add_subdirectory(python)
endif()
if(SPHCUT_HAVE_VIEWER)
  add_subdirectory(viewer)
endif()

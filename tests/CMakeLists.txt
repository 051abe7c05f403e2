find_package(GTest REQUIRED)
include(GoogleTest)
file(GLOB_RECURSE SPHCUT_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
# The viewer's tests need a display and OpenGL: their own executable (viewer/), run under
# xvfb-run, built only with the viewer.
list(FILTER SPHCUT_TEST_SOURCES EXCLUDE REGEX "/viewer/")
add_executable(sphcut_tests ${SPHCUT_TEST_SOURCES})
target_link_libraries(sphcut_tests PRIVATE sphcut GTest::gtest GTest::gtest_main nlohmann_json::nlohmann_json sphcut_warnings)
target_compile_definitions(sphcut_tests PRIVATE SPHCUT_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                                SPHCUT_CLI="$<TARGET_FILE:sphcut_cli>")
gtest_discover_tests(sphcut_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
add_subdirectory(install)
if(SPHCUT_HAVE_VIEWER)
  add_subdirectory(viewer)
endif()

# The viewer's tests: the CLI's `view` and `render` run as a user runs them, under Xvfb
# with Mesa's software OpenGL (llvmpipe), or with no display at all. Each test is its own
# CTest entry wrapped in `xvfb-run -a` (a private X server on a free display number), and
# labelled "gl" so that a run can leave them out (ctest -LE gl).
# The viewer without its window: the blade's and the splats' geometry, the panel's and the
# keys' actions on a running simulation (viewer_session.hpp). Plain C++, no GL, no display.
set(SPHCUT_VIEWER_DIR ${PROJECT_SOURCE_DIR}/apps/viewer)
add_executable(sphcut_viewer_headless_tests blade_mesh_test.cpp surfel_splats_test.cpp
               viewer_session_test.cpp ${SPHCUT_VIEWER_DIR}/lit_mesh.cpp
               ${SPHCUT_VIEWER_DIR}/blade_mesh.cpp ${SPHCUT_VIEWER_DIR}/surfel_splats.cpp
               ${SPHCUT_VIEWER_DIR}/viewer_session.cpp ${SPHCUT_VIEWER_DIR}/load_source.cpp)
target_include_directories(sphcut_viewer_headless_tests PRIVATE ${SPHCUT_VIEWER_DIR})
target_link_libraries(sphcut_viewer_headless_tests PRIVATE sphcut GTest::gtest GTest::gtest_main
                                                           sphcut_warnings)
target_compile_definitions(sphcut_viewer_headless_tests PRIVATE SPHCUT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(sphcut_viewer_headless_tests DISCOVERY_TIMEOUT 60
                     PROPERTIES TIMEOUT 300 ENVIRONMENT "TMPDIR=${SPHCUT_TEST_TMPDIR}")
find_program(SPHCUT_XVFB_RUN xvfb-run)
if(NOT SPHCUT_XVFB_RUN)
  message(STATUS "sphcut: the viewer's tests are skipped: xvfb-run is missing (package xvfb)")
  return()
endif()
add_executable(sphcut_viewer_tests viewer_test.cpp render_test.cpp)
target_include_directories(sphcut_viewer_tests SYSTEM PRIVATE ${SPHCUT_STB_INCLUDE})
target_link_libraries(sphcut_viewer_tests PRIVATE sphcut GTest::gtest GTest::gtest_main sphcut_warnings)
target_compile_definitions(sphcut_viewer_tests PRIVATE SPHCUT_CLI="$<TARGET_FILE:sphcut_cli>"
                                                       SPHCUT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(sphcut_viewer_tests sphcut_cli)
foreach(test IN ITEMS
        Viewer.PlaysAReplayToItsEndAndItsScreenshotShowsTheOrganCutInTwo
        Viewer.ItsRecordingRunsHeadlessBitIdentically
        Viewer.MouseDragsTheBladeThroughTheBody
        Viewer.KeysStepScreenshotRecordAndQuit
        Viewer.WithoutADisplayItExitsWithAMessage
        Viewer.WithoutOpenGL33ItExitsWithAMessage
        Render.WritesFramesOffscreenWithoutADisplay
        Render.UnderXvfbAndWithSplatsAndParticles
        Render.Mp4WritesTheFramesAsAMovie
        Render.Mp4WithoutFfmpegSaysSoAndKeepsTheFrames
        Render.RefusesABadReplayNamingTheField)
  add_test(NAME ${test} COMMAND ${SPHCUT_XVFB_RUN} -a -s "-screen 0 1280x1024x24"
                                $<TARGET_FILE:sphcut_viewer_tests> --gtest_filter=${test})
  # xvfb-run -a takes the first display number without a lock file, so two started at
  # once (ctest -j2) can both take :99: one server fails and its test then finds the other
  # test's display gone (seen once in a CI run: "Failed to open display :99"). The tests
  # under Xvfb take turns.
  set_tests_properties(${test} PROPERTIES LABELS gl TIMEOUT 300 RESOURCE_LOCK xvfb_display
                                          ENVIRONMENT "TMPDIR=${SPHCUT_TEST_TMPDIR}")
endforeach()
# Under the sanitizers (scripts/test-sanitized.sh runs these too), the three tests that render
# on EGL without a display go without LeakSanitizer: there eglTerminate dlcloses Mesa's driver
# (swrast_dri.so), whose globals still point to 112 bytes of its own heap, so LSan sees them
# as lost; with the driver kept loaded (LD_PRELOAD) nothing leaks. The renderer's own code
# stays under LSan through Render.UnderXvfbAndWithSplatsAndParticles and the viewer tests.
if(SPHCUT_SANITIZE)
  set_tests_properties(Render.WritesFramesOffscreenWithoutADisplay Render.Mp4WritesTheFramesAsAMovie
                       Render.Mp4WithoutFfmpegSaysSoAndKeepsTheFrames PROPERTIES ENVIRONMENT
    "TMPDIR=${SPHCUT_TEST_TMPDIR};ASAN_OPTIONS=detect_leaks=0:abort_on_error=1")
endif()
# The two tests that type and drag with xdotool are timed against a viewer drawing at tens of
# frames per second; they are labelled "interactive" so that the sanitized run, where the
# viewer draws a frame every few seconds, can leave them out (scripts/test-sanitized.sh).
set_tests_properties(Viewer.MouseDragsTheBladeThroughTheBody Viewer.KeysStepScreenshotRecordAndQuit
                     PROPERTIES LABELS "gl;interactive")

# Install test: `cmake --install` the build tree into a prefix under the build directory,
# configure and build the consumer in tests/install/consumer against that prefix with
# find_package(sphcut), and run it.
#
# This file has two roles. Included from tests/CMakeLists.txt it registers the CTest test;
# run as a script (`cmake -P`, which the test does) it performs the steps above.

if(NOT CMAKE_SCRIPT_MODE_FILE)
  set(work_dir ${CMAKE_CURRENT_BINARY_DIR})
  add_test(
    NAME install.find_package_consumer
    COMMAND
      ${CMAKE_COMMAND} -DSPHCUT_BUILD_DIR=${PROJECT_BINARY_DIR}
      -DCONSUMER_SOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR}/consumer -DPREFIX=${work_dir}/prefix
      -DCONSUMER_BUILD_DIR=${work_dir}/consumer-build -DGENERATOR=${CMAKE_GENERATOR}
      -DMAKE_PROGRAM=${CMAKE_MAKE_PROGRAM} -DCXX_COMPILER=${CMAKE_CXX_COMPILER}
      -DCONFIG=$<CONFIG> -P ${CMAKE_CURRENT_LIST_FILE})
  # Installing and building the consumer compiles a few Eigen-heavy headers: be generous.
  set_tests_properties(install.find_package_consumer PROPERTIES TIMEOUT 300 LABELS install)
  return()
endif()

# ---- Script mode -------------------------------------------------------------------------

foreach(var SPHCUT_BUILD_DIR CONSUMER_SOURCE_DIR PREFIX CONSUMER_BUILD_DIR GENERATOR CXX_COMPILER)
  if(NOT DEFINED ${var} OR "${${var}}" STREQUAL "")
    message(FATAL_ERROR "install test: ${var} is not set")
  endif()
endforeach()
if("${CONFIG}" STREQUAL "")
  set(CONFIG Release)
endif()

function(run step)
  list(JOIN ARGN " " command_line)
  message(STATUS "install test: ${step}: ${command_line}")
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE result)
  if(NOT result EQUAL 0)
    message(FATAL_ERROR "install test: ${step} failed (${result})")
  endif()
endfunction()

# Fresh prefix and consumer tree every time, so that nothing stale can make it pass.
file(REMOVE_RECURSE ${PREFIX} ${CONSUMER_BUILD_DIR})

run(install ${CMAKE_COMMAND} --install ${SPHCUT_BUILD_DIR} --prefix ${PREFIX} --config ${CONFIG})

set(configure_args -S ${CONSUMER_SOURCE_DIR} -B ${CONSUMER_BUILD_DIR} -G ${GENERATOR}
                   -DCMAKE_PREFIX_PATH=${PREFIX} -DCMAKE_CXX_COMPILER=${CXX_COMPILER}
                   -DCMAKE_BUILD_TYPE=${CONFIG})
if(NOT "${MAKE_PROGRAM}" STREQUAL "")
  list(APPEND configure_args -DCMAKE_MAKE_PROGRAM=${MAKE_PROGRAM})
endif()
run(configure ${CMAKE_COMMAND} ${configure_args})

# The package must come from the install tree, not from the build tree or elsewhere.
file(STRINGS ${CONSUMER_BUILD_DIR}/CMakeCache.txt sphcut_dir_line REGEX "^sphcut_DIR:")
string(REGEX REPLACE "^sphcut_DIR:[A-Z]+=" "" sphcut_dir "${sphcut_dir_line}")
file(REAL_PATH "${PREFIX}" real_prefix)
file(REAL_PATH "${sphcut_dir}" real_sphcut_dir)
string(FIND "${real_sphcut_dir}/" "${real_prefix}/" position)
if(NOT position EQUAL 0)
  message(FATAL_ERROR "install test: sphcut was found in '${sphcut_dir}', not under '${PREFIX}'")
endif()

run(build ${CMAKE_COMMAND} --build ${CONSUMER_BUILD_DIR} --config ${CONFIG})

# Single-config generators put the executable at the top of the tree, multi-config ones
# in a directory per configuration.
set(consumer "")
foreach(candidate ${CONSUMER_BUILD_DIR}/sphcut_consumer ${CONSUMER_BUILD_DIR}/${CONFIG}/sphcut_consumer)
  if(EXISTS ${candidate})
    set(consumer ${candidate})
    break()
  endif()
endforeach()
if(consumer STREQUAL "")
  message(FATAL_ERROR "install test: sphcut_consumer was not built in ${CONSUMER_BUILD_DIR}")
endif()
run(run ${consumer})
message(STATUS "install test: passed")

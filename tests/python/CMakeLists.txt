# The pytest suite of the Python module (docs/python.md), one CTest test per test file so
# that ctest -j runs them in parallel. Each runs Debian's python3 with the module's build
# directory first on PYTHONPATH; the tests find the CLI and the source tree through the
# environment. No bytecode is written into the source tree.
file(GLOB SPHCUT_PYTEST_FILES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.py)
foreach(file ${SPHCUT_PYTEST_FILES})
  get_filename_component(name ${file} NAME_WE)
  add_test(NAME python.${name}
           COMMAND ${Python_EXECUTABLE} -m pytest -q -p no:cacheprovider ${file}
           WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  set_tests_properties(
    python.${name}
    PROPERTIES LABELS python TIMEOUT 300
               ENVIRONMENT "PYTHONPATH=$<TARGET_FILE_DIR:sphcut_python>;PYTHONDONTWRITEBYTECODE=1;SPHCUT_CLI=$<TARGET_FILE:sphcut_cli>;SPHCUT_SOURCE_DIR=${PROJECT_SOURCE_DIR};MPLBACKEND=Agg")
endforeach()

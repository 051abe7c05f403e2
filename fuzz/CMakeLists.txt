# libFuzzer targets, configured only with -DSPHCUT_FUZZ=ON and Clang (scripts/fuzz.sh does
# that in build-fuzz/). See docs/reliability.md, "Fuzzing".
#
# Adding a target is one line in the list below, sphcut_add_fuzzer(NAME [DICT FILE]): it
# builds NAME_fuzzer from NAME_fuzzer.cpp, seeds it from corpus/NAME/ (required), and gives
# it the optional libFuzzer dictionary FILE. scripts/fuzz.sh runs every target that
# build-fuzz/fuzz/fuzzers.txt lists; put crash inputs into regressions/NAME/ and replay them
# in a test (tests/io/fuzz_regression_test.cpp does that for the scene parser).

add_custom_target(sphcut_fuzzers)
set_property(GLOBAL PROPERTY SPHCUT_FUZZERS "")

function(sphcut_add_fuzzer name)
  cmake_parse_arguments(PARSE_ARGV 1 arg "" "DICT" "")
  set(target ${name}_fuzzer)
  set(corpus ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name})
  if(NOT IS_DIRECTORY ${corpus})
    message(FATAL_ERROR "fuzz target ${name}: the seed corpus ${corpus} is missing")
  endif()
  set(dict "")
  if(arg_DICT)
    set(dict ${CMAKE_CURRENT_SOURCE_DIR}/${arg_DICT})
  endif()
  add_executable(${target} ${target}.cpp)
  target_link_libraries(${target} PRIVATE sphcut sphcut_warnings)
  target_link_options(${target} PRIVATE -fsanitize=fuzzer)
  add_dependencies(sphcut_fuzzers ${target})
  set_property(GLOBAL APPEND_STRING PROPERTY SPHCUT_FUZZERS
                                             "${name}|$<TARGET_FILE:${target}>|${corpus}|${dict}\n")
endfunction()

# ---- Targets -------------------------------------------------------------------------------
sphcut_add_fuzzer(scene_parser DICT scene.dict)
sphcut_add_fuzzer(replay DICT replay.dict)
sphcut_add_fuzzer(stl_reader DICT stl.dict)
sphcut_add_fuzzer(obj_reader DICT obj.dict)
sphcut_add_fuzzer(ply_reader DICT ply.dict)

# ---- Manifest for scripts/fuzz.sh: one "name|executable|corpus|dictionary" line per target -
get_property(manifest GLOBAL PROPERTY SPHCUT_FUZZERS)
file(GENERATE OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/fuzzers.txt CONTENT "${manifest}")

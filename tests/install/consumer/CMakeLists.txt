# A downstream project that uses an installed sphcut through its CMake package.
cmake_minimum_required(VERSION 3.25)
project(sphcut_consumer LANGUAGES CXX)

# No CMAKE_CXX_STANDARD here on purpose: whatever language level the installed headers
# need must come with the sphcut::sphcut target (target_compile_features), as it would for
# any downstream project.

find_package(sphcut REQUIRED)
message(STATUS "sphcut ${sphcut_VERSION} from ${sphcut_DIR}")

add_executable(sphcut_consumer main.cpp)
target_link_libraries(sphcut_consumer PRIVATE sphcut::sphcut)

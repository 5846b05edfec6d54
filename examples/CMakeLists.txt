# flexloc example plugins: a project of its own, built against an INSTALLED flexloc SDK:
#   cmake -S examples -B build-examples -DCMAKE_PREFIX_PATH=<flexloc prefix>
#   cmake --build build-examples && ctest --test-dir build-examples
# (docs/writing-plugins.md walks through it). Nothing here refers to the flexloc source tree.
cmake_minimum_required(VERSION 3.25)
project(flexloc_examples LANGUAGES CXX)

find_package(flexloc 3 REQUIRED)
message(STATUS "flexloc SDK ${flexloc_SDK_VERSION} from ${flexloc_DIR}; CLI ${flexloc_EXECUTABLE}")

enable_testing()
# Both plugins go to one directory: FLEXLOC_PLUGIN_PATH points the flexloc CLI there.
set(FLEXLOC_PLUGIN_OUTPUT_DIR ${CMAKE_BINARY_DIR}/plugins)

add_subdirectory(cantilever_beam)
add_subdirectory(rate_feedback)

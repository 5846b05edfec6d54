cmake_minimum_required(VERSION 3.25)
project(flexloc VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(FLEXLOC_BUILD_TESTS "Build the test suite" ON)
option(FLEXLOC_BUILD_BENCH "Build the benchmarks (Google Benchmark)" ON)
# The config fuzz target (tests/fuzz, scripts/fuzz.sh): clang only; every target is instrumented
# for libFuzzer coverage and UndefinedBehaviorSanitizer (aborting on a report), so it has a build
# directory of its own. Not AddressSanitizer: its shadow memory rules out the address-space limit
# under which the fuzz target runs (tests/fuzz/fuzz_config.cpp).
option(FLEXLOC_FUZZ "Build the libFuzzer target tests/fuzz (needs clang)" OFF)
if(FLEXLOC_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "FLEXLOC_FUZZ needs clang (configure with -DCMAKE_CXX_COMPILER=clang++-14, or use scripts/fuzz.sh)")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=undefined)
endif()

# Output layout: build/bin/flexloc, build/lib/libflexloc_core.so, build/lib/flexloc/plugins/*.so
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib/static)
set(FLEXLOC_PLUGIN_OUTPUT_DIR ${CMAKE_BINARY_DIR}/lib/flexloc/plugins)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

# The plugin SDK's version (framework/include/flexloc/, libflexloc_core.so.<major>, the CMake
# package flexloc). Major: an incompatible change of the SDK types or interfaces (a plugin must be
# rebuilt); minor: additions. Part of the ABI tag (docs/design.md, "Plugin ABI").
set(FLEXLOC_SDK_VERSION_MAJOR 3)
set(FLEXLOC_SDK_VERSION_MINOR 5)
set(FLEXLOC_SDK_VERSION ${FLEXLOC_SDK_VERSION_MAJOR}.${FLEXLOC_SDK_VERSION_MINOR})
# Install layout (fixed: the flexloc binary finds its plugins at <bin>/../lib/flexloc/plugins).
set(FLEXLOC_INSTALL_BINDIR bin)
set(FLEXLOC_INSTALL_LIBDIR lib)
set(FLEXLOC_INSTALL_INCLUDEDIR include)
set(FLEXLOC_INSTALL_PLUGINDIR lib/flexloc/plugins)
set(FLEXLOC_INSTALL_DATADIR share/flexloc)
set(FLEXLOC_INSTALL_CMAKEDIR lib/cmake/flexloc)

# --- dependencies: Debian 12 packages only (DESIGN.md §4) -------------------------------------
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(fmt REQUIRED)
find_package(tomlplusplus REQUIRED)
find_package(nlohmann_json 3.11 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Boost 1.74 REQUIRED COMPONENTS filesystem)
find_package(LAPACK REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(IPOPT IMPORTED_TARGET ipopt)
find_package(NLopt CONFIG)
find_library(SLICOT_LIBRARY NAMES slicot REQUIRED)
find_library(GFORTRAN_LIBRARY NAMES gfortran libgfortran.so.5 REQUIRED
             HINTS /usr/lib/gcc/x86_64-linux-gnu/12 /usr/lib/x86_64-linux-gnu)

# flexloc's xerbla_ (a bad SLICOT/LAPACK argument becomes a NumericalError, never an exit) lives in
# its own library listed first, so it precedes SLICOT/LAPACK in every link line and load order.
add_library(flexloc_xerbla SHARED framework/src/slicot_errors/xerbla.cpp)
target_include_directories(flexloc_xerbla PRIVATE framework/include framework/src)
target_link_libraries(flexloc_xerbla PRIVATE fmt::fmt)
set_target_properties(flexloc_xerbla PROPERTIES VERSION ${FLEXLOC_SDK_VERSION}.0 SOVERSION ${FLEXLOC_SDK_VERSION_MAJOR})
add_library(flexloc_slicot INTERFACE)
target_link_libraries(flexloc_slicot INTERFACE flexloc_xerbla ${SLICOT_LIBRARY} ${LAPACK_LIBRARIES} ${GFORTRAN_LIBRARY})

include(cmake/Flexloc.cmake)
flexloc_warnings(flexloc_xerbla)

if(FLEXLOC_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
endif()

add_subdirectory(framework)

# Every plugin folder with a CMakeLists.txt is one plugin.
foreach(kind structures weightings controllers optimizers constraints)
  file(GLOB plugin_dirs LIST_DIRECTORIES true ${CMAKE_SOURCE_DIR}/plugins/${kind}/*)
  foreach(dir ${plugin_dirs})
    if(EXISTS ${dir}/CMakeLists.txt)
      add_subdirectory(${dir})
    endif()
  endforeach()
endforeach()

if(FLEXLOC_BUILD_TESTS)
  add_subdirectory(tests)
endif()
if(FLEXLOC_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
include(cmake/FlexlocInstall.cmake)
if(FLEXLOC_BUILD_BENCH)
  find_package(benchmark)
  if(benchmark_FOUND)
    add_subdirectory(bench)
  endif()
endif()

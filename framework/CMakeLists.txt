add_custom_target(flexloc_plugins)

# flexloc_core: the SDK implementation plugins link against (parameters, control numerics,
# weights, generalized plant, block diagonalization).
file(GLOB core_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/core/*.cpp)
add_library(flexloc_core SHARED ${core_sources})
# Error-free transformations (TwoSum, TwoProduct by FMA): no compiler-contracted a * b + c.
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/src/core/double_double.cpp PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
# The generated flexloc/sdk_abi.hpp: SDK version and the hash of the SDK headers (ABI tag).
set(FLEXLOC_GENERATED_INCLUDE_DIR ${CMAKE_BINARY_DIR}/generated/include)
flexloc_write_sdk_abi_header(${CMAKE_CURRENT_SOURCE_DIR}/include ${FLEXLOC_GENERATED_INCLUDE_DIR})
set(FLEXLOC_SDK_HEADERS_HASH ${FLEXLOC_SDK_HEADERS_HASH} PARENT_SCOPE)
target_include_directories(flexloc_core PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
                                               $<BUILD_INTERFACE:${FLEXLOC_GENERATED_INCLUDE_DIR}>
                                               $<INSTALL_INTERFACE:${FLEXLOC_INSTALL_INCLUDEDIR}>
                                        PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_compile_features(flexloc_core PUBLIC cxx_std_20)
target_link_libraries(flexloc_core PUBLIC Eigen3::Eigen fmt::fmt PRIVATE flexloc_slicot)
# Eigen aligns what it allocates to its widest vector (16 bytes with SSE2, 32 with AVX, 64 with
# AVX-512) and frees accordingly, so a matrix allocated in a unit built with one instruction set
# and freed in one built with another corrupts the heap. Pinned for every unit that sees the SDK:
# the host, the plugins and out-of-tree plugins whatever their -march (vector loads go unaligned).
target_compile_definitions(flexloc_core PUBLIC EIGEN_MAX_ALIGN_BYTES=16)
# libflexloc_core.so.<SDK major>: a plugin records the SDK generation it was linked against.
set_target_properties(flexloc_core PROPERTIES BUILD_RPATH "$ORIGIN" INSTALL_RPATH "$ORIGIN"
                      VERSION ${FLEXLOC_SDK_VERSION}.0 SOVERSION ${FLEXLOC_SDK_VERSION_MAJOR} EXPORT_NAME core)
add_library(flexloc::core ALIAS flexloc_core)
flexloc_warnings(flexloc_core)

# flexloc_engine: the host (config, plugin host, pipeline, run recording). Not part of the SDK.
file(GLOB engine_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/engine/*.cpp)
add_library(flexloc_engine STATIC ${engine_sources})
target_include_directories(flexloc_engine PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(flexloc_engine PUBLIC flexloc_core tomlplusplus::tomlplusplus
                      nlohmann_json::nlohmann_json Boost::filesystem ${CMAKE_DL_LIBS})
flexloc_warnings(flexloc_engine)
# Provenance (engine/build_info.cpp): the project version, and the commit of the source tree
# written at every build by cmake/build_commit.cmake (rewritten only when it changes).
set(flexloc_generated_dir ${CMAKE_CURRENT_BINARY_DIR}/generated)
add_custom_target(flexloc_build_commit
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${CMAKE_SOURCE_DIR} -DOUTPUT=${flexloc_generated_dir}/build_commit.hpp
          -P ${CMAKE_SOURCE_DIR}/cmake/build_commit.cmake
  BYPRODUCTS ${flexloc_generated_dir}/build_commit.hpp
  COMMENT "flexloc: commit of the source tree")
add_dependencies(flexloc_engine flexloc_build_commit)
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/src/engine/build_info.cpp PROPERTIES
  INCLUDE_DIRECTORIES ${flexloc_generated_dir} COMPILE_DEFINITIONS FLEXLOC_VERSION="${PROJECT_VERSION}")
# matio is optional: without it `flexloc export` and run's start/optimum files are JSON only.
pkg_check_modules(MATIO IMPORTED_TARGET matio)
if(MATIO_FOUND)
  target_link_libraries(flexloc_engine PUBLIC PkgConfig::MATIO)
  target_compile_definitions(flexloc_engine PRIVATE FLEXLOC_HAVE_MATIO)
  message(STATUS "flexloc: matio found, exports as MAT files")
else()
  message(STATUS "flexloc: matio (libmatio-dev) not found, exports as JSON only")
endif()
# MPI is optional: without it sweeps, studies and multi-starts run on the threads of one process.
find_package(MPI COMPONENTS C)
if(MPI_C_FOUND)
  target_link_libraries(flexloc_engine PUBLIC MPI::MPI_C)
  target_compile_definitions(flexloc_engine PRIVATE FLEXLOC_HAVE_MPI)
  message(STATUS "flexloc: MPI found, distributed sweeps enabled")
else()
  message(STATUS "flexloc: MPI not found, sweeps run on threads only")
endif()

file(GLOB cli_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/cli/*.cpp)
add_executable(flexloc ${cli_sources})
target_link_libraries(flexloc PRIVATE flexloc_engine CLI11::CLI11)
# Where the plot scripts live (scripts/plots/ of this source tree), see cli/cmd_plot.cpp.
target_compile_definitions(flexloc PRIVATE FLEXLOC_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
set_target_properties(flexloc PROPERTIES BUILD_RPATH "$ORIGIN/../lib" INSTALL_RPATH "$ORIGIN/../lib")
add_dependencies(flexloc flexloc_plugins)
flexloc_warnings(flexloc)

# The Python module (framework/python/), when pybind11 and the Python headers are there.
add_subdirectory(python)

# One test executable per unit: framework/tests/test_<unit>.cpp
file(GLOB test_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tests/test_*.cpp)
foreach(src ${test_sources})
  get_filename_component(name ${src} NAME_WE)
  flexloc_add_test(framework_${name} SOURCES ${src} LIBS flexloc_engine flexloc_slicot flexloc_test_support)
endforeach()

# Test helpers other units' tests may use (synthetic plants with exact derivatives).
add_library(flexloc_test_support INTERFACE)
target_include_directories(flexloc_test_support INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/tests/support)
target_link_libraries(flexloc_test_support INTERFACE flexloc_core)

# Fixture plugin libraries for the plugin host test (kept out of the real plugin directory).
if(FLEXLOC_BUILD_TESTS)
  add_subdirectory(tests/fixtures)
  foreach(fixture_user framework_test_plugin_host framework_test_elf_file)
    if(TARGET ${fixture_user})
      add_dependencies(${fixture_user} flexloc_test_fixtures)
    endif()
  endforeach()
endif()

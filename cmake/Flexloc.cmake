# Helpers of the main build. flexloc_warnings and flexloc_add_plugin are in FlexlocPlugin.cmake
# (installed with the SDK for plugins built outside this tree).
include(${CMAKE_CURRENT_LIST_DIR}/FlexlocPlugin.cmake)
include(${CMAKE_CURRENT_LIST_DIR}/FlexlocAbi.cmake)

# flexloc_gcc12_restrict_false_positive(<files...>): GCC 12 reports a bogus -Wrestrict inside
# libstdc++ when a one-character literal is assigned to a std::string at -O2 (GCC bug 105329).
# Silenced for exactly the listed files and only on the GCC versions that have the bug.
function(flexloc_gcc12_restrict_false_positive)
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_GREATER_EQUAL 12
     AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
    set_source_files_properties(${ARGN} DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR} PROPERTIES COMPILE_OPTIONS -Wno-restrict)
  endif()
endfunction()

# flexloc_add_test(<name> SOURCES <files...> [LIBS <targets...>] [LABELS <labels>])
# One GoogleTest executable per unit, run by CTest from the source directory.
function(flexloc_add_test name)
  if(NOT FLEXLOC_BUILD_TESTS)
    return()
  endif()
  cmake_parse_arguments(T "" "" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest GTest::gtest_main)
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  target_compile_definitions(${name} PRIVATE
    FLEXLOC_SOURCE_DIR="${CMAKE_SOURCE_DIR}" FLEXLOC_BINARY_DIR="${CMAKE_BINARY_DIR}")
  flexloc_warnings(${name})
  add_test(NAME ${name} COMMAND ${name} WORKING_DIRECTORY ${CMAKE_SOURCE_DIR})
  if(T_LABELS)
    set_tests_properties(${name} PROPERTIES LABELS "${T_LABELS}")
  endif()
endfunction()

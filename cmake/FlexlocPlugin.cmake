# flexloc plugin helpers: used by the main build and installed with the SDK (included by
# flexlocConfig.cmake), so that a project outside this tree builds plugins the same way:
#
#   find_package(flexloc REQUIRED)
#   flexloc_add_plugin(my_beam SOURCES my_beam.cpp PLUGIN_SOURCES plugin.cpp)
#
# Needs the target flexloc::core (an alias of flexloc_core in the main build, the imported SDK
# library after find_package).

# Warnings for our own code only (dependencies are included as system headers).
function(flexloc_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra)
endfunction()

# flexloc_add_plugin(<name> [SOURCES <impl files...>] PLUGIN_SOURCES <file with FLEXLOC_PLUGIN>
#                    [LIBS <targets...>])
# Builds <name>_impl (a static library the plugin's tests link) and the loadable module <name>,
# libflexloc_<name>.so, in FLEXLOC_PLUGIN_OUTPUT_DIR (default <build>/plugins: point
# FLEXLOC_PLUGIN_PATH there). `cmake --install` puts it in <prefix>/lib/flexloc/plugins, where the
# flexloc binary of that prefix finds it.
function(flexloc_add_plugin name)
  cmake_parse_arguments(P "" "" "SOURCES;PLUGIN_SOURCES;LIBS" ${ARGN})
  if(NOT P_PLUGIN_SOURCES)
    message(FATAL_ERROR "flexloc_add_plugin(${name}): PLUGIN_SOURCES (the file with FLEXLOC_PLUGIN) is required")
  endif()
  if(NOT TARGET flexloc::core)
    message(FATAL_ERROR "flexloc_add_plugin(${name}): no target flexloc::core; call find_package(flexloc REQUIRED) first")
  endif()
  if(DEFINED FLEXLOC_PLUGIN_OUTPUT_DIR)
    set(output_dir ${FLEXLOC_PLUGIN_OUTPUT_DIR})
  else()
    set(output_dir ${CMAKE_BINARY_DIR}/plugins)
  endif()
  if(P_SOURCES)
    add_library(${name}_impl STATIC ${P_SOURCES})
    target_link_libraries(${name}_impl PUBLIC flexloc::core ${P_LIBS})
    target_include_directories(${name}_impl PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
    set_target_properties(${name}_impl PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON
                                                  POSITION_INDEPENDENT_CODE ON)
    flexloc_warnings(${name}_impl)
  else()
    # A plugin whose whole code is its plugin source: _impl only carries the dependencies.
    add_library(${name}_impl INTERFACE)
    target_link_libraries(${name}_impl INTERFACE flexloc::core ${P_LIBS})
    target_include_directories(${name}_impl INTERFACE ${CMAKE_CURRENT_SOURCE_DIR})
  endif()
  add_library(${name} MODULE ${P_PLUGIN_SOURCES})
  target_link_libraries(${name} PRIVATE ${name}_impl)
  # Installed next to <prefix>/lib/libflexloc_core.so: $ORIGIN/../.. is that lib directory.
  set(install_rpath "$ORIGIN/../..")
  if(DEFINED flexloc_LIBRARY_DIR)
    list(APPEND install_rpath ${flexloc_LIBRARY_DIR})  # an SDK installed in another prefix
  endif()
  set_target_properties(${name} PROPERTIES
    OUTPUT_NAME flexloc_${name}
    LIBRARY_OUTPUT_DIRECTORY ${output_dir}
    CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON
    INSTALL_RPATH "${install_rpath}")
  flexloc_warnings(${name})
  install(TARGETS ${name} LIBRARY DESTINATION lib/flexloc/plugins)
  if(TARGET flexloc_plugins)
    add_dependencies(flexloc_plugins ${name})
  endif()
endfunction()

# flexloc_add_case_tests(<name> <config.toml>)
# CTest tests of a case with the flexloc CLI, finding this project's plugins through
# FLEXLOC_PLUGIN_PATH: <name>.check_gradient (analytic dJ/dx against finite differences) and
# <name>.run (an optimization that must end converged). The CLI is flexloc_EXECUTABLE (set by
# find_package(flexloc)).
function(flexloc_add_case_tests name config)
  if(NOT flexloc_EXECUTABLE)
    message(FATAL_ERROR "flexloc_add_case_tests(${name}): flexloc_EXECUTABLE is not set (find_package(flexloc) sets it)")
  endif()
  if(DEFINED FLEXLOC_PLUGIN_OUTPUT_DIR)
    set(plugin_dir ${FLEXLOC_PLUGIN_OUTPUT_DIR})
  else()
    set(plugin_dir ${CMAKE_BINARY_DIR}/plugins)
  endif()
  add_test(NAME ${name}.check_gradient COMMAND ${flexloc_EXECUTABLE} check-gradient ${config})
  add_test(NAME ${name}.run COMMAND ${flexloc_EXECUTABLE} run ${config} --json -o ${CMAKE_CURRENT_BINARY_DIR}/${name}.run)
  set_tests_properties(${name}.run PROPERTIES PASS_REGULAR_EXPRESSION "\"converged\": true")
  set_tests_properties(${name}.check_gradient ${name}.run PROPERTIES ENVIRONMENT "FLEXLOC_PLUGIN_PATH=${plugin_dir}")
endfunction()

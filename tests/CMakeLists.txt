# End-to-end tests: the CLI on the thesis configs. They need the binary and every plugin.
file(GLOB e2e_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(src ${e2e_sources})
  get_filename_component(name ${src} NAME_WE)
  flexloc_add_test(e2e_${name} SOURCES ${src} LIBS flexloc_engine nlohmann_json::nlohmann_json flexloc_test_support LABELS e2e)
  add_dependencies(e2e_${name} flexloc)
  target_compile_definitions(e2e_${name} PRIVATE FLEXLOC_CLI="$<TARGET_FILE:flexloc>")
endforeach()
# The contract test loads the fixture controller of framework/tests/fixtures/contract.
if(TARGET e2e_test_plugin_contract)
  add_dependencies(e2e_test_plugin_contract flexloc_test_fixtures flexloc_plugins)
endif()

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

# The plugin READMEs' generated parameter sections must match `flexloc plugins --json`.
find_package(Python3 COMPONENTS Interpreter REQUIRED)
add_test(NAME plugin_readme_tables
         COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/scripts/plugin-readme-tables.py --check
                 --flexloc $<TARGET_FILE:flexloc> --root ${PROJECT_SOURCE_DIR})
set_tests_properties(plugin_readme_tables PROPERTIES LABELS e2e)
# ... their TOML snippets parse, and each section validates in a case of configs/ using the plugin.
add_test(NAME plugin_readme_snippets
         COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/scripts/plugin-readme-tables.py --snippets
                 --flexloc $<TARGET_FILE:flexloc> --root ${PROJECT_SOURCE_DIR})
set_tests_properties(plugin_readme_snippets PROPERTIES LABELS e2e)
# ... and the check fails when one drifts: a copy of the READMEs with one default changed by hand.
add_test(NAME plugin_readme_tables_detect_drift
         COMMAND sh -c "d=$(mktemp -d) && cp -r '${PROJECT_SOURCE_DIR}/plugins' \"$d/\" && sed -i 's/| 1.02 |/| 1.03 |/' \"$d/plugins/controllers/coprime_improved/README.md\" && '${Python3_EXECUTABLE}' '${PROJECT_SOURCE_DIR}/scripts/plugin-readme-tables.py' --check --flexloc '$<TARGET_FILE:flexloc>' --root \"$d\"; rc=$?; rm -rf \"$d\"; echo exit=$rc")
set_tests_properties(plugin_readme_tables_detect_drift PROPERTIES LABELS e2e
  PASS_REGULAR_EXPRESSION "coprime_improved/README.md differs.*exit=1")

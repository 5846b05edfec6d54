# The cantilever example plugin, built against an installed flexloc (examples/CMakeLists.txt did
# find_package(flexloc)).
flexloc_add_plugin(cantilever_beam SOURCES cantilever_beam.cpp PLUGIN_SOURCES plugin.cpp)

add_executable(test_cantilever_beam test_cantilever_beam.cpp)
target_link_libraries(test_cantilever_beam PRIVATE cantilever_beam_impl)
add_test(NAME cantilever_beam.unit COMMAND test_cantilever_beam)

# The installed flexloc CLI on this folder's case: check-gradient and a converging run.
flexloc_add_case_tests(cantilever_beam ${CMAKE_CURRENT_SOURCE_DIR}/cantilever.toml)

# The rate feedback example plugin, built against an installed flexloc.
flexloc_add_plugin(rate_feedback SOURCES rate_feedback.cpp PLUGIN_SOURCES plugin.cpp)

add_executable(test_rate_feedback test_rate_feedback.cpp)
target_link_libraries(test_rate_feedback PRIVATE rate_feedback_impl)
add_test(NAME rate_feedback.unit COMMAND test_rate_feedback)

# The installed flexloc CLI on the cantilever with this controller (both example plugins).
flexloc_add_case_tests(rate_feedback ${CMAKE_CURRENT_SOURCE_DIR}/rate_feedback.toml)

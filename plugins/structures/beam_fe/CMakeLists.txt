flexloc_add_plugin(beam_fe
  SOURCES src/beam_model.cpp src/beam_config.cpp
  PLUGIN_SOURCES src/beam_plugin.cpp
  LIBS fe_common)
flexloc_add_test(beam_fe_tests SOURCES tests/test_beam_fe.cpp LIBS beam_fe_impl)
# The config tests need ParameterSet's implementation in flexloc_core.
if(EXISTS ${CMAKE_SOURCE_DIR}/framework/src/core/parameters.cpp)
  flexloc_add_test(beam_fe_config_tests SOURCES tests/test_beam_fe_config.cpp LIBS beam_fe_impl flexloc_engine)
endif()

flexloc_add_plugin(mnrd SOURCES mnrd.cpp PLUGIN_SOURCES plugin.cpp LIBS flexloc_frequency_response)
flexloc_add_test(mnrd_test SOURCES test_mnrd.cpp LIBS mnrd_impl flexloc_hinf_common flexloc_engine flexloc_slicot flexloc_test_support)
if(TARGET mnrd_test)
  add_dependencies(mnrd_test flexloc_plugins)  # the thesis-beam test loads beam_modal
endif()

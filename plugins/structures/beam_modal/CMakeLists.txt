flexloc_add_plugin(beam_modal SOURCES beam_modal.cpp PLUGIN_SOURCES plugin.cpp)
flexloc_add_test(beam_modal_test SOURCES test_beam_modal.cpp LIBS beam_modal_impl flexloc_engine)

flexloc_add_plugin(transfer_function SOURCES channel_weights.cpp PLUGIN_SOURCES plugin.cpp)
flexloc_add_test(transfer_function_tests SOURCES tests/test_transfer_function.cpp
                 LIBS transfer_function_impl flexloc_test_support)

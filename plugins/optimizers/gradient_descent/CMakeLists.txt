flexloc_add_plugin(gradient_descent
  SOURCES gradient_descent.cpp
  PLUGIN_SOURCES plugin.cpp
  LIBS flexloc_optim_common)
flexloc_add_test(gradient_descent_tests SOURCES tests/test_gradient_descent.cpp LIBS gradient_descent_impl)

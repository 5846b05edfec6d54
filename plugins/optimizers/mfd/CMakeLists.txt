find_library(GLPK_LIBRARY NAMES glpk REQUIRED)
flexloc_add_plugin(mfd SOURCES mfd.cpp PLUGIN_SOURCES plugin.cpp LIBS flexloc_optim_common ${GLPK_LIBRARY})
flexloc_add_test(mfd_tests SOURCES tests/test_mfd.cpp LIBS mfd_impl flexloc_constraints_common flexloc_engine)

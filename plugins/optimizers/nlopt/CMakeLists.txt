if(NOT TARGET NLopt::nlopt)
  message(WARNING "NLopt not found (libnlopt-cxx-dev): the nlopt optimizer plugin is not built")
  return()
endif()
flexloc_add_plugin(nlopt SOURCES nlopt_optimizer.cpp PLUGIN_SOURCES plugin.cpp LIBS flexloc_optim_common NLopt::nlopt)
flexloc_add_test(nlopt_tests SOURCES tests/test_nlopt.cpp LIBS nlopt_impl)

# All optimizers on one constrained patch layout (needs every optimizer; nlopt comes last in the
# alphabetical plugin order, so the other targets exist here).
if(TARGET ipopt_impl AND TARGET mfd_impl AND TARGET gradient_descent_impl)
  flexloc_add_test(optimizers_compare_tests SOURCES tests/test_compare_on_patches.cpp
                   LIBS nlopt_impl ipopt_impl mfd_impl gradient_descent_impl flexloc_constraints_common flexloc_engine)
endif()

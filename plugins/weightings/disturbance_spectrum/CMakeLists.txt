flexloc_add_plugin(disturbance_spectrum SOURCES spectrum_fit.cpp spectrum_weighting.cpp PLUGIN_SOURCES plugin.cpp
                   LIBS transfer_function_impl)
flexloc_add_test(disturbance_spectrum_tests SOURCES tests/test_spectrum_fit.cpp tests/test_spectrum_weighting.cpp
                 LIBS disturbance_spectrum_impl flexloc_test_support)
flexloc_add_test(disturbance_spectrum_case_tests SOURCES tests/test_spectrum_case.cpp LIBS flexloc_engine)
if(TARGET disturbance_spectrum_case_tests)
  add_dependencies(disturbance_spectrum_case_tests flexloc_plugins)  # loads beam_modal, coprime_improved, the weightings
  # The whole case through the CLI: Ridders-extrapolated finite differences of J.
  add_test(NAME disturbance_spectrum.check_gradient
           COMMAND flexloc check-gradient ${CMAKE_SOURCE_DIR}/configs/disturbance_spectrum/beam_measured_psd.toml)
endif()

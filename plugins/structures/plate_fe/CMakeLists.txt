flexloc_add_plugin(plate_fe
  SOURCES src/plate_model.cpp src/plate_config.cpp
  PLUGIN_SOURCES src/plate_plugin.cpp
  LIBS fe_common)
flexloc_add_test(plate_fe_tests SOURCES tests/test_plate_fe.cpp LIBS plate_fe_impl)
flexloc_add_test(plate_fe_config_tests SOURCES tests/test_plate_fe_config.cpp LIBS plate_fe_impl flexloc_engine)

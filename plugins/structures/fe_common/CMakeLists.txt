# fe_common: finite-element meshing and modal analysis shared by the beam_fe and plate_fe plugins.
# A plain static library (not a plugin): the plugins link it into their own modules.
add_library(fe_common STATIC src/modal_analysis.cpp src/mesh1d.cpp src/model_size.cpp src/support.cpp)
target_include_directories(fe_common PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_include_directories(fe_common SYSTEM PUBLIC /usr/include/Spectra/..)
target_link_libraries(fe_common PUBLIC flexloc_core PRIVATE flexloc_slicot)
set_target_properties(fe_common PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
flexloc_warnings(fe_common)

flexloc_add_test(fe_common_tests SOURCES tests/test_fe_common.cpp LIBS fe_common)
flexloc_add_test(fe_common_model_size_tests SOURCES tests/test_model_size.cpp LIBS fe_common)

# Shared by low_authority_hinf and hinf_exact: scaling (4.78)-(4.82), diagonal or exact AREs
# (4.23)-(4.24) (hinf_are.cpp), gamma_min (hinf_gamma_min.cpp), central controller (4.25)/(4.85)
# with derivatives (hinf.cpp); not a plugin.
add_library(flexloc_hinf_common STATIC hinf.cpp hinf_are.cpp hinf_gamma_min.cpp)
target_include_directories(flexloc_hinf_common PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(flexloc_hinf_common PUBLIC flexloc_core PRIVATE flexloc_frequency_response)  # the ARE thresholds of gamma_min
set_target_properties(flexloc_hinf_common PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON POSITION_INDEPENDENT_CODE ON)
flexloc_warnings(flexloc_hinf_common)
flexloc_add_test(hinf_common_test SOURCES test_hinf.cpp LIBS flexloc_hinf_common flexloc_engine flexloc_slicot flexloc_test_support)
if(TARGET hinf_common_test)
  add_dependencies(hinf_common_test flexloc_plugins)  # the thesis-beam test loads beam_modal
endif()

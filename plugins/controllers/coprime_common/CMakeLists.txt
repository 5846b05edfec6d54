# Shared by coprime_improved, coprime_exact and coprime_hiramoto: the coprime controller of
# Sec. 4.1.1 / 4.2 with its derivatives (not a plugin itself).
add_library(flexloc_coprime_common STATIC coprime.cpp)
target_include_directories(flexloc_coprime_common PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(flexloc_coprime_common PUBLIC flexloc_core)
set_target_properties(flexloc_coprime_common PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
flexloc_warnings(flexloc_coprime_common)
flexloc_add_test(coprime_common_test SOURCES test_coprime.cpp LIBS flexloc_coprime_common flexloc_engine flexloc_slicot flexloc_test_support)
if(TARGET coprime_common_test)
  add_dependencies(coprime_common_test flexloc_plugins)  # the thesis-beam test loads beam_modal
endif()

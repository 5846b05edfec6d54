# Shared by mnrd and hinf_common: frequency responses of the generalized plant's parts that no
# controller can change (optimistic, full-information, full-control), their peak over frequency
# and singular values, with derivatives (not a plugin).
add_library(flexloc_frequency_response STATIC frequency_response.cpp)
target_include_directories(flexloc_frequency_response PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(flexloc_frequency_response PUBLIC flexloc_core)
set_target_properties(flexloc_frequency_response PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON POSITION_INDEPENDENT_CODE ON)
flexloc_warnings(flexloc_frequency_response)

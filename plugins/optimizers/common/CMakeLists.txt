# Not a plugin: helpers shared by the optimizer plugins (run bookkeeping, bound scale,
# feasibility checks) and, for their tests, small analytic Problems (test_problems.hpp).
add_library(flexloc_optim_common STATIC optimizer_support.cpp)
target_link_libraries(flexloc_optim_common PUBLIC flexloc_core)
target_include_directories(flexloc_optim_common PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
set_target_properties(flexloc_optim_common PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
flexloc_warnings(flexloc_optim_common)

# Google Benchmark programs, one per unit: bench/bench_<unit>.cpp -> build/bench/bench_<unit>.
file(GLOB bench_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
foreach(src ${bench_sources})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE flexloc_engine benchmark::benchmark)
  target_compile_definitions(${name} PRIVATE FLEXLOC_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bench)
  add_dependencies(${name} flexloc_plugins)
  flexloc_warnings(${name})
endforeach()
# bench_control times LAPACK's own DTRSYL against the quasi-triangular solvers.
target_link_libraries(bench_control PRIVATE flexloc_slicot)

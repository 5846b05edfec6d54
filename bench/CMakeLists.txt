# Google Benchmark executables, one per unit, in build/bench.
add_executable(bench_control bench_control.cpp)
target_link_libraries(bench_control PRIVATE flexloc_core benchmark::benchmark)
set_target_properties(bench_control PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bench
                                               BUILD_RPATH "${CMAKE_BINARY_DIR}/lib")
flexloc_warnings(bench_control)

# The libFuzzer target (tests/fuzz/fuzz_config.cpp); configured by -DFLEXLOC_FUZZ=ON with clang,
# which the top-level CMakeLists turns into instrumentation of every target (scripts/fuzz.sh).
add_executable(flexloc_fuzz_config fuzz_config.cpp)
target_link_libraries(flexloc_fuzz_config PRIVATE flexloc_engine)
target_link_options(flexloc_fuzz_config PRIVATE -fsanitize=fuzzer)
target_compile_definitions(flexloc_fuzz_config PRIVATE FLEXLOC_FUZZ_PLUGIN_DIR="${FLEXLOC_PLUGIN_OUTPUT_DIR}")
# The plugins loaded (the ones this target builds): every structure, the controller and the
# constraints most thesis configs use. The others would double the time of this second build of
# the code with clang; a config naming one of them ends in the host's "unknown plugin" error.
add_dependencies(flexloc_fuzz_config beam_modal beam_fe plate_fe coprime_improved patch_bounds patch_spacing
                 patch_overlap disturbance_clearance)

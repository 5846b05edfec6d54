# The libFuzzer target (tests/fuzz/fuzz_config.cpp); configured by -DFLEXLOC_FUZZ=ON with clang,
# which the top-level CMakeLists turns into instrumentation of every target (scripts/fuzz.sh).
add_executable(flexloc_fuzz_config fuzz_config.cpp)
target_link_libraries(flexloc_fuzz_config PRIVATE flexloc_engine)
target_link_options(flexloc_fuzz_config PRIVATE -fsanitize=fuzzer)
target_compile_definitions(flexloc_fuzz_config PRIVATE FLEXLOC_FUZZ_PLUGIN_DIR="${FLEXLOC_PLUGIN_OUTPUT_DIR}"
                           FLEXLOC_FUZZ_PROBE_CONFIG="${PROJECT_SOURCE_DIR}/configs/thesis/beam_6_1.toml")
# The plugins loaded (the ones this target builds): every structure, both weightings, and the
# controller, optimizer and constraints most thesis configs use. The others would double the time
# of this second build of the code with clang; a config naming one of them ends in the host's
# "unknown plugin" error. The target refuses to start when the probe config does not load with
# these, so a new plugin kind cannot silently cut the fuzzing down to the parser.
add_dependencies(flexloc_fuzz_config beam_modal beam_fe plate_fe transfer_function disturbance_spectrum
                 coprime_improved gradient_descent patch_bounds patch_spacing patch_overlap disturbance_clearance)

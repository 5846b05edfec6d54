#!/usr/bin/env bash
# Fuzzes the config parser and case loader (tests/fuzz/fuzz_config.cpp) with libFuzzer for a
# bounded time, the corpus seeded from configs/. Needs clang-14 and libclang-rt-14-dev (Debian 12,
# scripts/install-deps.sh). The build is of its own (clang, every target instrumented for coverage
# and UndefinedBehaviorSanitizer) in $FLEXLOC_FUZZ_BUILD (default build-fuzz).
#   scripts/fuzz.sh [SECONDS]     build if needed, then fuzz (default 60 s)
#   scripts/fuzz.sh --build-only  build only
# The build compiles the framework and the plugins the target loads (tests/fuzz/CMakeLists.txt)
# a second time, with clang; it is not part of scripts/test.sh (docs/reliability.md, "Fuzzing").
# A finding (crash, sanitizer report, an exception that is not a flexloc::Error, an input slower
# than 10 s or above 4 GB of memory) is saved as $FLEXLOC_FUZZ_BUILD/findings/crash-* (or timeout-*,
# oom-*) and the script exits non-zero.
set -euo pipefail
cd "$(dirname "$0")/.."
seconds="${1:-60}"
build="${FLEXLOC_FUZZ_BUILD:-build-fuzz}"
clangxx="$(command -v clang++-14 || command -v clang++ || true)"
clangc="$(command -v clang-14 || command -v clang || true)"
if [[ -z "$clangxx" || -z "$clangc" ]]; then
  echo "fuzz.sh: clang not found (scripts/install-deps.sh installs clang-14 and libclang-rt-14-dev)" >&2
  exit 1
fi
launcher=()
if command -v ccache > /dev/null; then
  launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache -DCMAKE_C_COMPILER_LAUNCHER=ccache)
  export CCACHE_BASEDIR="${CCACHE_BASEDIR:-$(pwd)}"
fi
# -O1 without NDEBUG: assertions (Eigen's index checks among them) stay on, and the build of
# every target with clang takes less time than at -O2.
opt="-O1"
mkdir -p "$build"
log="$build/build.log"
if ! { cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=Fuzz -DCMAKE_CXX_FLAGS_FUZZ="$opt" -DCMAKE_C_FLAGS_FUZZ="$opt" \
         -DCMAKE_CXX_COMPILER="$clangxx" \
         -DCMAKE_C_COMPILER="$clangc" -DFLEXLOC_FUZZ=ON -DFLEXLOC_BUILD_TESTS=OFF -DFLEXLOC_BUILD_BENCH=OFF \
         "${launcher[@]}" && cmake --build "$build" -j"$(nproc)" --target flexloc_fuzz_config; } > "$log" 2>&1; then
  tail -n 30 "$log" >&2
  echo "fuzz.sh: the fuzz build failed (log: $log)" >&2
  exit 1
fi
[[ "$seconds" == "--build-only" ]] && exit 0

corpus="$build/corpus"
findings="$build/findings"
rm -rf "$findings"
mkdir -p "$corpus" "$findings"
find configs -name '*.toml' -exec cp {} "$corpus"/ \;
status=0
"$build/bin/flexloc_fuzz_config" "$corpus" \
  -max_total_time="$seconds" -timeout=10 -rss_limit_mb=4096 -max_len=8192 \
  -artifact_prefix="$findings/" -print_final_stats=1 > "$build/fuzz.log" 2>&1 || status=$?
grep -E "^(#[0-9]+ +DONE|stat::number_of_executed_units|stat::new_units_added|stat::peak_rss_mb)" "$build/fuzz.log" || true
if [[ "$status" != 0 ]] || compgen -G "$findings/*" > /dev/null; then
  tail -n 40 "$build/fuzz.log" >&2
  echo "fuzz.sh: libFuzzer exited with $status; findings in $findings/, log in $build/fuzz.log" >&2
  exit 1
fi
echo "fuzz.sh: no finding in $seconds s (log: $build/fuzz.log)"

#!/usr/bin/env bash
# Quick start 2: set up, build, and run the whole test suite.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/build.sh
ctest --test-dir build --output-on-failure -j"$(nproc)" --timeout 1200
# The installed SDK: examples/ built against `cmake --install` output only (issue 11).
scripts/test-install.sh build
# The config parser and case loader under libFuzzer for a bounded time, the corpus seeded from
# configs/ (issue 14): a second build with clang (about 3.5 min on 2 cores), then 30 s of fuzzing;
# a crash, sanitizer report, non-flexloc exception, slow input or memory blow-up fails the suite.
scripts/fuzz.sh 30

#!/usr/bin/env bash
# Quick start 2: set up, build, and run the whole test suite.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/build.sh
ctest --test-dir build --output-on-failure -j"$(nproc)" --timeout 1200
# The installed SDK: examples/ built against `cmake --install` output only (issue 11).
scripts/test-install.sh build

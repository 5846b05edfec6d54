#!/usr/bin/env bash
# The SDK as a plugin author gets it (issue 11): install flexloc into a temporary prefix, then
# build the example plugins of examples/ against that prefix only (find_package(flexloc), no path
# into the source or build tree), run their tests (unit tests with the SDK's test helpers,
# check-gradient and a converging run with the installed flexloc), and list them with their
# parameters through FLEXLOC_PLUGIN_PATH. Called by scripts/test.sh after the main suite.
#   scripts/test-install.sh [BUILD_DIR]     (default build)
set -euo pipefail
cd "$(dirname "$0")/.."
build=$(realpath "${1:-build}")
source_dir=$(pwd)
work=$(mktemp -d "${TMPDIR:-/tmp}/flexloc-install-test.XXXXXX")
trap 'rm -rf "$work"' EXIT
prefix="$work/prefix"
fail() { echo "test-install: FAILED: $*" >&2; exit 1; }

echo "test-install: cmake --install $build --prefix $prefix"
cmake --install "$build" --prefix "$prefix" > "$work/install.log"

# The install is self-contained: nothing refers back to the source or build tree.
for f in "$prefix/bin/flexloc" "$prefix"/lib/*.so* "$prefix"/lib/flexloc/plugins/*.so; do
  if readelf -d "$f" | grep -E 'R(UN)?PATH' | grep -qE "$build|$source_dir"; then
    fail "$f has a run path into the build or source tree: $(readelf -d "$f" | grep -E 'R(UN)?PATH')"
  fi
done
if grep -rqE "$build|$source_dir" "$prefix/lib/cmake/flexloc"; then
  fail "the CMake package refers to the build or source tree"
fi
soname=$(readelf -d "$prefix/lib/libflexloc_core.so" | sed -n 's/.*Library soname: \[\(.*\)\]/\1/p')
[[ "$soname" =~ ^libflexloc_core\.so\.[0-9]+$ ]] || fail "libflexloc_core.so has SONAME '$soname', expected libflexloc_core.so.<SDK major>"
[ -f "$prefix/share/flexloc/plots/flexloc_plot.py" ] || fail "the plot script is not installed"
# The installed binary finds the installed plugins next to itself.
env -u FLEXLOC_PLUGIN_PATH "$prefix/bin/flexloc" plugins > "$work/plugins.txt"
grep -q "beam_modal" "$work/plugins.txt" || fail "the installed flexloc does not list its installed plugins"

# The examples, copied out of the source tree and configured from the prefix alone.
cp -r examples "$work/examples"
cmake -S "$work/examples" -B "$work/build" -DCMAKE_BUILD_TYPE=Release -DCMAKE_PREFIX_PATH="$prefix" \
      -DCMAKE_FIND_USE_PACKAGE_REGISTRY=OFF > "$work/configure.log" || { cat "$work/configure.log"; fail "configuring examples"; }
flexloc_dir=$(sed -n 's/^flexloc_DIR:PATH=//p' "$work/build/CMakeCache.txt")
[ "$flexloc_dir" = "$prefix/lib/cmake/flexloc" ] || fail "examples found flexloc at '$flexloc_dir', not in the prefix"
cmake --build "$work/build" -j"$(nproc)" > "$work/build.log" || { cat "$work/build.log"; fail "building examples"; }
ctest --test-dir "$work/build" --output-on-failure --timeout 300

# Listed with their parameters by the installed flexloc, found through FLEXLOC_PLUGIN_PATH.
FLEXLOC_PLUGIN_PATH="$work/build/plugins" "$prefix/bin/flexloc" plugins > "$work/plugins.txt"
for word in cantilever_beam basis rhoA rate_feedback time_constant gain; do
  grep -qw "$word" "$work/plugins.txt" || { cat "$work/plugins.txt"; fail "flexloc plugins does not list '$word'"; }
done
# The Python module (issue 12), whenever the build made one: importable from the prefix alone, it
# finds the installed plugins and gives the same J as the installed command line.
if compgen -G "$build/lib/python3/dist-packages/flexloc*.so" > /dev/null; then
  module_dir="$prefix/lib/python3/dist-packages"
  compgen -G "$module_dir/flexloc*.so" > /dev/null || fail "the Python module is not installed in $module_dir"
  cli_J=$(env -u FLEXLOC_PLUGIN_PATH "$prefix/bin/flexloc" eval configs/thesis/beam_6_1.toml --json |
          /usr/bin/python3 -c 'import json, sys; print(repr(json.load(sys.stdin)["J"]))')
  (cd "$work" && env -u FLEXLOC_PLUGIN_PATH PYTHONPATH="$module_dir" /usr/bin/python3 - "$source_dir/configs/thesis/beam_6_1.toml" "$cli_J" "$module_dir" <<'PY') || fail "the installed Python module"
import sys
import flexloc
assert flexloc.__file__.startswith(sys.argv[3]), flexloc.__file__
case = flexloc.load(sys.argv[1])
J = case.evaluate(case.x0, gradient=True).J
assert J == float(sys.argv[2]), (J, sys.argv[2])
print(f"test-install: the installed Python module gives J = {J!r}, as the installed flexloc eval")
PY
fi

echo "test-install: the example plugins are listed:"
grep -E "cantilever_beam|rate_feedback" "$work/plugins.txt"

# The package refuses another Eigen than the one flexloc was built with (a stand-in Eigen 3.3.9).
# System paths are off (after project(), which needs them to find make and the compiler) so that
# only the stand-in is considered.
fake_eigen="$work/other_eigen/share/eigen3/cmake"
mkdir -p "$fake_eigen" "$work/eigen_probe"
cat > "$fake_eigen/Eigen3Config.cmake" <<'CMAKE'
add_library(Eigen3::Eigen INTERFACE IMPORTED)
CMAKE
cat > "$fake_eigen/Eigen3ConfigVersion.cmake" <<'CMAKE'
set(PACKAGE_VERSION 3.3.9)
if(PACKAGE_FIND_VERSION VERSION_EQUAL PACKAGE_VERSION)
  set(PACKAGE_VERSION_EXACT TRUE)
endif()
set(PACKAGE_VERSION_COMPATIBLE TRUE)
CMAKE
cat > "$work/eigen_probe/CMakeLists.txt" <<'CMAKE'
cmake_minimum_required(VERSION 3.25)
project(eigen_probe LANGUAGES CXX)
set(CMAKE_FIND_USE_CMAKE_SYSTEM_PATH OFF)
set(CMAKE_FIND_USE_SYSTEM_ENVIRONMENT_PATH OFF)
find_package(flexloc REQUIRED)
CMAKE
if cmake -S "$work/eigen_probe" -B "$work/eigen_probe/build" -DCMAKE_PREFIX_PATH="$prefix;$work/other_eigen" \
         > "$work/probe.log" 2>&1; then
  fail "find_package(flexloc) accepted Eigen 3.3.9"
fi
# CMake wraps the message: compare with line breaks and indentation folded to single spaces.
probe_message=$(tr -s ' \n' '  ' < "$work/probe.log")
grep -q "needs exactly that version; found Eigen: 3.3.9" <<<"$probe_message" || { cat "$work/probe.log"; fail "no Eigen version message"; }
echo "test-install: find_package(flexloc) refuses Eigen 3.3.9 with: $(grep -o 'flexloc [0-9.]* was built with Eigen [0-9.]*' <<<"$probe_message")"
echo "test-install: passed"

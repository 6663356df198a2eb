#!/usr/bin/env bash
# Runs the CTest of one target sub-build (tests/targets/CMakeLists.txt). Every test there
# runs under the target's emulator through run_on_target.sh.
#
#   ctest_subbuild.sh EMULATOR BUILD_DIR CTEST [--native]
#
# Exit status: CTest's; 77 (skip) when the emulator is not installed.
#
# Every test of the sub-build runs, carm_query_* included: their driver starts carm-query
# through CMAKE_CROSSCOMPILING_EMULATOR with CARM_TARGET_PASS_STDIO=1. Set
# CARM_TARGET_EXCLUDE to a CTest regex to leave some out (e.g. while debugging).
set -uo pipefail
if [ $# -lt 3 ] || [ $# -gt 4 ] || { [ $# -eq 4 ] && [ "$4" != --native ]; }; then
  echo "usage: ctest_subbuild.sh EMULATOR BUILD_DIR CTEST [--native]" >&2
  exit 2
fi
emulator=$1 dir=$2 ctest=$3 native=${4:-}
if ! command -v "$emulator" >/dev/null 2>&1; then
  echo "SKIPPED: $emulator not found; run tools/setup" >&2
  exit 77
fi
if [ ! -f "$dir/CTestTestfile.cmake" ]; then
  echo "ctest_subbuild: $dir is not built; run cmake --build on the main build first" >&2
  exit 1
fi
exclude='^$'
if [ -n "${CARM_TARGET_EXCLUDE:-}" ]; then
  exclude="$exclude|$CARM_TARGET_EXCLUDE"
fi
args=(--test-dir "$dir" --output-on-failure --no-tests=error -j1 -E "$exclude")
exec "$ctest" "${args[@]}"

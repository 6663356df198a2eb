#!/usr/bin/env bash
# Instructions per evaluation, counted by callgrind inside the evaluation function only
# (--toggle-collect; sin/cos and every other callee included), for carm_eval and the lean
# Eigen version, each compiled at -O2 and at -O3 (bench/runtime/CMakeLists.txt), and for
# reference_eval. Not a CTest test: run it by hand (bench/RESULTS.md).
#
#   bench/runtime/count_instructions.sh [path/to/carm_bench_runtime] [extra bench args]
set -euo pipefail
bench=${1:-build/bin/carm_bench_runtime}
shift || true
extra=("$@")
if ! command -v valgrind >/dev/null 2>&1; then
  echo "count_instructions: valgrind not found (apt-get install valgrind)" >&2
  exit 1
fi
if [ ! -x "$bench" ]; then
  echo "count_instructions: $bench not found; build it: cmake --build build --target carm_bench_runtime" >&2
  exit 1
fi
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

sweeps=2          # passes over the benchmark's sweep
per_sweep=4096    # queries per sweep (bench_runtime.cpp)
evals=$((sweeps * per_sweep))

count() { # name function-pattern
  local out="$tmp/cg.$1"
  valgrind --tool=callgrind --callgrind-out-file="$out" --toggle-collect="$2" \
    "$bench" ${extra[@]+"${extra[@]}"} --only "$1" "$sweeps" >/dev/null 2>"$tmp/log.$1" || {
    cat "$tmp/log.$1" >&2
    exit 1
  }
  local total
  total=$(awk '/^totals:/ {print $2}' "$out")
  if [ -z "$total" ]; then total=$(awk '/^summary:/ {print $2}' "$out"); fi
  awk -v t="$total" -v n="$evals" -v name="$1" \
    'BEGIN { printf "  %-10s %10.0f instructions per eval (%d evals)\n", name, t / n, n }'
  echo "$total" >"$tmp/total.$1"
}

echo "callgrind instruction counts, $bench:"
count runtime_o2 'carm_bench_eval_o2'
count runtime_o3 'carm_bench_eval_o3'
count lean_o2 '*carm_bench_lean_o2*lean_eigen_eval*'
count lean_o3 '*carm_bench_lean_o3*lean_eigen_eval*'
count reference '*reference_eval*'
ratio() { awk -v a="$(cat "$tmp/total.$1")" -v b="$(cat "$tmp/total.$2")" -v n="$1/$2" \
  'BEGIN { printf "  ratio %s = %.3f\n", n, a / b }'; }
ratio runtime_o2 lean_o2
ratio runtime_o3 lean_o3
ratio runtime_o3 reference

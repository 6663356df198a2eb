#!/usr/bin/env bash
# Instructions per evaluation, counted by callgrind inside the evaluation function only
# (--toggle-collect; sin/cos and every other callee included), for carm_eval and the lean
# Eigen version, each compiled at -O2 and at -O3 (bench/runtime/CMakeLists.txt), and for
# reference_eval. Not a CTest test: run it by hand (bench/RESULTS.md).
#
#   bench/runtime/count_instructions.sh [path/to/carm_bench_runtime] [extra bench args]
#
# With --flex: instructions per carm_eval (its own sines included) of the golden M3 and
# FLEX models instead, each run alone by carm_bench_flex --only:
#
#   bench/runtime/count_instructions.sh --flex [path/to/carm_bench_flex]
set -euo pipefail
flex=0
if [ "${1:-}" = "--flex" ]; then
  flex=1
  shift
fi
if [ "$flex" = 1 ]; then default=build/bin/carm_bench_flex; else default=build/bin/carm_bench_runtime; fi
bench=${1:-$default}
shift || true
extra=("$@")
if ! command -v valgrind >/dev/null 2>&1; then
  echo "count_instructions: valgrind not found (apt-get install valgrind)" >&2
  exit 1
fi
if [ ! -x "$bench" ]; then
  echo "count_instructions: $bench not found; build it: cmake --build build --target $(basename "$default")" >&2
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

if [ "$flex" = 1 ]; then
  reps=2                        # repetitions of carm_bench_flex's sweep of 4096 queries
  echo "callgrind instruction counts per carm_eval, $bench:"
  for name in m3_deg4 flex_poly flex_gravity; do
    valgrind --tool=callgrind --callgrind-out-file="$tmp/cg.$name" --toggle-collect=carm_eval \
      "$bench" --only "$name" --reps "$reps" >/dev/null 2>"$tmp/log.$name" || {
      cat "$tmp/log.$name" >&2
      exit 1
    }
    total=$(awk '/^totals:/ {print $2}' "$tmp/cg.$name")
    if [ -z "$total" ]; then total=$(awk '/^summary:/ {print $2}' "$tmp/cg.$name"); fi
    echo "$total" >"$tmp/total.$name"
    awk -v t="$total" -v n="$((reps * 4096))" -v name="$name" \
      'BEGIN { printf "  %-13s %6.0f instructions per eval (%d evals)\n", name, t / n, n }'
  done
  for name in flex_poly flex_gravity; do
    awk -v a="$(cat "$tmp/total.$name")" -v b="$(cat "$tmp/total.m3_deg4")" -v n="$name" \
      'BEGIN { printf "  ratio %s / m3_deg4 = %.3f\n", n, a / b }'
  done
  exit 0
fi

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

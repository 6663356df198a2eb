#!/usr/bin/env bash
# Stack frames of the runtime from gcc -fstack-usage, and the worst call chain below
# carm_eval and carm_load from -fcallgraph-info=su (frames summed along the deepest path;
# library calls such as sin/cos are not counted). Compiles the runtime sources into a temp
# dir with the flags of a release build; not a CTest test (bench/RESULTS.md).
#
#   bench/runtime/stack_usage.sh [host|m4f ...]      default: host m4f
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=(host m4f)
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

for t in "${targets[@]}"; do
  case "$t" in
    host) cc=${CC:-gcc}; flags=(-O2) ;;
    m4f)
      cc=arm-none-eabi-gcc
      flags=(-O2 -mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard --specs=picolibc.specs)
      ;;
    *) echo "stack_usage: unknown target $t (host, m4f)" >&2; exit 2 ;;
  esac
  if ! command -v "$cc" >/dev/null 2>&1; then
    echo "stack_usage: $t: $cc not found, skipped"
    continue
  fi
  for prec in double f32; do
    dir="$tmp/$t-$prec"
    mkdir -p "$dir"
    defs=()
    [ "$prec" = f32 ] && defs=(-DCARM_SINGLE_PRECISION)
    for src in "$root"/runtime/*.c; do
      "$cc" -std=c99 "${flags[@]}" "${defs[@]}" -I"$root/include" -fstack-usage \
        -fcallgraph-info=su -c "$src" -o "$dir/$(basename "$src" .c).o" \
        -dumpdir "$dir/" 2>&1
    done
    echo "== $t ($cc ${flags[*]}), $prec: frames of the public functions (bytes)"
    cat "$dir"/*.su | awk -F'\t' '{ n = $1; sub(/.*:/, "", n); printf "%s\t%s\t%s\n", n, $2, $3 }' |
      grep -E '^carm_' | sort -t$'\t' -k2,2nr | sed 's/^/   /'
    sfx=""
    [ "$prec" = f32 ] && sfx=_f32 # carm.h gives the float build its own names
    python3 - "$dir" "$sfx" <<'PY'
import glob, re, sys
nodes, edges = {}, {}
for path in glob.glob(sys.argv[1] + "/*.ci"):
    text = open(path).read()
    for m in re.finditer(r'node:\s*\{\s*title:\s*"([^"]+)"\s*label:\s*"([^"]*)"', text):
        # A function called from another file has a node there too, without a frame
        # size: keep the defining file's.
        su = re.search(r'(\d+) bytes', m.group(2))
        nodes[m.group(1)] = max(nodes.get(m.group(1), 0), int(su.group(1)) if su else 0)
    for m in re.finditer(r'edge:\s*\{\s*sourcename:\s*"([^"]+)"\s*targetname:\s*"([^"]+)"', text):
        edges.setdefault(m.group(1), set()).add(m.group(2))
def worst(f, seen=()):
    if f in seen:
        return 0, [f + " (recursion!)"]
    best, path = 0, []
    for g in edges.get(f, ()):
        s, p = worst(g, seen + (f,))
        if s > best:
            best, path = s, p
    return nodes.get(f, 0) + best, [f] + path
for f in ("carm_eval" + sys.argv[2], "carm_load" + sys.argv[2]):
    total, path = worst(f)
    print("   worst chain from %s: %d bytes: %s" % (f, total, " -> ".join(
        "%s(%d)" % (p.split("/")[-1], nodes.get(p, 0)) for p in path)))
PY
  done
done

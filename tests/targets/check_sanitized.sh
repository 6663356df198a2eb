#!/usr/bin/env bash
# Proves that the sanitizer build really instruments the runtime and its tests: each file
# must reference both the ASan and the UBSan runtime (a CMake change that dropped the flags
# would otherwise leave target_sanitize passing with plain binaries).
#
#   check_sanitized.sh NM FILE...
set -uo pipefail
if [ $# -lt 2 ]; then
  echo "usage: check_sanitized.sh NM FILE..." >&2
  exit 2
fi
nm=$1
shift
status=0
for f in "$@"; do
  if [ ! -f "$f" ]; then
    echo "check_sanitized: missing $f (is the sanitize sub-build built?)" >&2
    status=1
    continue
  fi
  syms=$("$nm" -A "$f" 2>/dev/null)
  for want in __asan_report __ubsan_handle_; do
    if ! grep -q "$want" <<<"$syms"; then
      echo "check_sanitized: $f has no $want* symbol: not built with -fsanitize=address,undefined" >&2
      status=1
    fi
  done
done
[ $status -eq 0 ] && echo "check_sanitized: $# files instrumented with ASan and UBSan"
exit $status

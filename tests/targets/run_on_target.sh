#!/usr/bin/env bash
# Runs one cross-compiled test program under its emulator and returns the program's exit
# status. Used as CMAKE_CROSSCOMPILING_EMULATOR by cmake/toolchains/*.cmake, so every
# add_test(COMMAND <target>) of a cross build runs through here.
#
#   run_on_target.sh KIND PROGRAM [ARGS...]     KIND: m4f | aarch64 | s390x
#
# Exit status: the program's own; 77 (CTest SKIP_RETURN_CODE) when the emulator is not
# installed; 124 when it ran longer than CARM_TARGET_TIMEOUT seconds (default 900).
set -uo pipefail

if [ $# -lt 2 ]; then
  echo "usage: run_on_target.sh m4f|aarch64|s390x PROGRAM [ARGS...]" >&2
  exit 2
fi
kind=$1
prog=$2
shift 2
timeout_s=${CARM_TARGET_TIMEOUT:-900}

if [ ! -f "$prog" ]; then
  echo "run_on_target: no such program: $prog (build it first)" >&2
  exit 2
fi

need() {
  if ! command -v "$1" >/dev/null 2>&1; then
    echo "run_on_target: SKIPPED: $1 not found (install it with tools/setup)" >&2
    exit 77
  fi
}

case "$kind" in
  m4f)
    need qemu-system-arm
    # Semihosting handled by qemu itself (target=native): the program's printf reaches this
    # stdout and its exit status (SYS_EXIT_EXTENDED) becomes qemu's.
    sh_args="enable=on,target=native,arg=$(basename "$prog")"
    for a in "$@"; do sh_args="$sh_args,arg=$a"; done
    cmd=(qemu-system-arm -M mps2-an386 -nographic -monitor none -serial null
         -semihosting-config "$sh_args" -kernel "$prog")
    ;;
  aarch64 | s390x)
    need "qemu-$kind"
    cmd=("qemu-$kind" -L "/usr/$kind-linux-gnu" "$prog" "$@")
    ;;
  *)
    echo "run_on_target: unknown target kind '$kind' (m4f, aarch64, s390x)" >&2
    exit 2
    ;;
esac

# qemu-system-arm writes the semihosting console to stderr: merge it so that the output
# keeps its order. A fault on the M4F ends the run through picolibc's fault handler
# ("ARM fault: hardfault", status 1) rather than by the timeout.
# stdin: /dev/null, so that no program (nor qemu-system-arm) waits on a terminal. With
# CARM_TARGET_PASS_STDIO=1 the qemu-user kinds get this script's stdin, stdout and stderr
# unchanged, as a native run would (tests/runtime/carm_query_test.cmake feeds query files
# to carm-query and tells its stdout from its stderr).
if [ "${CARM_TARGET_PASS_STDIO:-0}" = 1 ] && [ "$kind" != m4f ]; then
  timeout -k 5 "$timeout_s" "${cmd[@]}"
else
  timeout -k 5 "$timeout_s" "${cmd[@]}" </dev/null 2>&1
fi
rc=$?
if [ $rc -eq 124 ]; then
  echo "run_on_target: TIMEOUT: $prog did not finish within ${timeout_s} s under $kind" >&2
fi
exit $rc

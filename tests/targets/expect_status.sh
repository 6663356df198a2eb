#!/usr/bin/env bash
# Runs a program under its emulator and passes only when it exits with exactly the expected
# status and prints the expected text: the strict half of the must-fail test.
#
#   expect_status.sh KIND PROGRAM STATUS TEXT
set -uo pipefail
if [ $# -ne 4 ]; then
  echo "usage: expect_status.sh KIND PROGRAM STATUS TEXT" >&2
  exit 2
fi
kind=$1 prog=$2 want=$3 text=$4
out=$(bash "$(dirname "$0")/run_on_target.sh" "$kind" "$prog" 2>&1)
rc=$?
printf '%s\n' "$out"
if [ $rc -eq 77 ]; then
  exit 77
fi
if [ $rc -ne "$want" ]; then
  echo "expect_status: $prog under $kind exited with $rc, expected $want" >&2
  exit 1
fi
if ! printf '%s\n' "$out" | grep -qF -- "$text"; then
  echo "expect_status: the output of $prog under $kind lacks '$text'" >&2
  exit 1
fi
echo "expect_status: exit status $rc and output as expected"

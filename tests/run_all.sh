#!/usr/bin/env bash
# Run the default test suite one file per process. One long pytest process that compiles every
# solver variant once crashed inside XLA's compiler (abort while compiling the reverse-mode
# sensitivity function late in the run); each file in a fresh process does not. Exit code: non-zero
# if any file fails; pytest's 5 (no tests collected) counts as a failure.
set -u
cd "$(dirname "$0")/.."
status=0
total=0
for f in tests/test_*.py; do
  python -m pytest -q "$@" "$f"
  rc=$?
  if [ "$rc" -eq 5 ]; then echo "no tests collected in $f" >&2; rc=1; fi
  if [ "$rc" -ne 0 ]; then status=1; fi
  total=$((total + 1))
done
echo "ran $total test files; exit $status"
exit $status

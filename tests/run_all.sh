#!/usr/bin/env bash
# Run the default test suite one file per process, EGJAX_TEST_JOBS files at a time (default 2:
# most of the time is single-threaded XLA compilation, so two files share two cores well).
# One long pytest process that compiles every solver variant once crashed inside XLA's compiler
# (abort while compiling the reverse-mode sensitivity function late in the run); each file in a
# fresh process does not. Exit code: non-zero if any file fails; pytest's 5 (no tests collected)
# counts as a failure. Extra arguments go to pytest (e.g. -m slow). The files share one fresh
# program cache (EGJAX_CACHE) for the run.
set -u
cd "$(dirname "$0")/.."
jobs="${EGJAX_TEST_JOBS:-2}"
logs="$(mktemp -d)"
# One fresh program cache for the run: files share compiled programs, nothing from earlier runs.
export EGJAX_CACHE="${EGJAX_TEST_CACHE:-$logs/cache}"
run_one() {
  f="$1"; shift
  log="$logs/$(basename "$f").log"
  start=$(date +%s)
  python -m pytest -q "$@" "$f" > "$log" 2>&1
  rc=$?
  if [ "$rc" -eq 5 ]; then echo "no tests collected in $f" >> "$log"; rc=1; fi
  echo "== $f: exit $rc, $(( $(date +%s) - start )) s" >> "$log"
  echo "$rc" > "$log.rc"
}
export -f run_one
export logs
start=$(date +%s)
ls tests/test_*.py | xargs -P "$jobs" -I{} bash -c 'run_one "$@"' _ {} "$@"
status=0
total=0
for f in tests/test_*.py; do
  log="$logs/$(basename "$f").log"
  cat "$log"
  rc=$(cat "$log.rc" 2>/dev/null || echo 1)
  if [ "$rc" -ne 0 ]; then status=1; fi
  total=$((total + 1))
done
echo "ran $total test files in $(( $(date +%s) - start )) s with $jobs jobs; exit $status"
rm -rf "$logs"
exit $status

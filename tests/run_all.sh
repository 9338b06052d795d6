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
# JAX's tracing/compilation seconds per file (tests/conftest.py), summed at the end
export EGJAX_TEST_TIMES="$logs/times"
mkdir -p "$EGJAX_TEST_TIMES"
# Alphabetical order: files that build the same programs rarely run side by side, so the second
# loads what the first compiled (longest-first put test_docs next to test_cli_modes and
# test_notebooks next to test_sensitivity: both compiled the same programs at once, 4 min more).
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
python - "$EGJAX_TEST_TIMES" <<'PY' || true
import json, pathlib, sys
tot, progs = {}, {}
for f in pathlib.Path(sys.argv[1]).glob("*.json"):
    data = json.loads(f.read_text())
    for k, v in data["events"].items():
        tot[k] = tot.get(k, 0.0) + v
    for p in data.get("programs", []):
        q = progs.setdefault((p["name"], p["key"]), dict(files=0, traced=0, trace_s=0.0, compile_s=0.0, shapes=0))
        q["files"] += 1
        q["traced"] += p["source"] == "traced"
        q["trace_s"] += p["trace_s"]
        q["compile_s"] += p["compile_s"]
        q["shapes"] += p["shapes"]
keys = {"trace": "/jax/core/compile/jaxpr_trace_duration", "lower": "/jax/core/compile/jaxpr_to_mlir_module_duration",
        "compile": "/jax/core/compile/backend_compile_duration"}
print("JAX in all files (CPU seconds): " + ", ".join(f"{n} {tot.get(k, 0.0):.0f}" for n, k in keys.items()))
names = {}
for (name, _), q in progs.items():
    n = names.setdefault(name, dict(structures=0, traced=0, files=0, trace_s=0.0, compile_s=0.0, shapes=0))
    n["structures"] += 1
    for k in ("traced", "files", "trace_s", "compile_s", "shapes"):
        n[k] += q[k]
print(f"egjax programs: {len(progs)} distinct (name and structure), "
      f"{sum(q['traced'] for q in progs.values())} traces, {sum(q['shapes'] for q in progs.values())} executables "
      f"built or loaded; build seconds {sum(q['trace_s'] + q['compile_s'] for q in progs.values()):.0f}")
for name, n in sorted(names.items(), key=lambda x: -(x[1]["trace_s"] + x[1]["compile_s"])):
    print(f"  {name:22s} {n['structures']:3d} structures, traced {n['traced']:3d} times in {n['files']:3d} file "
          f"processes, {n['shapes']:3d} executables, trace {n['trace_s']:6.1f} s, compile/load {n['compile_s']:6.1f} s")
PY
rm -rf "$logs"
exit $status

#!/usr/bin/env bash
# Run the default test suite: the test files in EGJAX_TEST_JOBS groups (default 2, one per core),
# each group one pytest process, the groups side by side. A group is a set of files balanced by
# their measured seconds (tests/durations.txt; a file not listed there counts 30 s). Files of a
# process share what it built: the kernels loaded once per process instead of once per file
# (539 s against 714 s for one process per file, this 2-core machine; JAX's in-memory
# executables are kept across files, conftest.py). EGJAX_TEST_ISOLATE=1 runs
# every file in its own process instead (slower; for a failure that depends on what ran before).
# Exit code: non-zero if any test fails, or if a file contributes no test (pytest's 5, no tests
# collected, counts as a failure per file). Extra arguments go to pytest (e.g. -m slow). All
# processes share one fresh program cache (EGJAX_CACHE) for the run.
set -u
cd "$(dirname "$0")/.."
jobs="${EGJAX_TEST_JOBS:-2}"
logs="$(mktemp -d)"
# One fresh program cache for the run: processes share compiled programs, nothing from earlier runs.
export EGJAX_CACHE="${EGJAX_TEST_CACHE:-$logs/cache}"
# JAX's tracing/compilation seconds and each file's test seconds per process (tests/conftest.py)
export EGJAX_TEST_TIMES="$logs/times"
mkdir -p "$EGJAX_TEST_TIMES"
files=(tests/test_*.py)
if [ "${EGJAX_TEST_ISOLATE:-0}" = "1" ]; then
  printf '%s\n' "${files[@]}" > "$logs/groups"
else
  # longest first onto the lightest group (LPT), each group's files in alphabetical order
  python - "$jobs" "${files[@]}" > "$logs/groups" <<'PY'
import pathlib, sys
jobs, files = int(sys.argv[1]), sys.argv[2:]
known = {}
p = pathlib.Path("tests/durations.txt")
for line in p.read_text().splitlines() if p.exists() else []:
    if line.strip() and not line.startswith("#"):
        s, f = line.split()
        known[f] = float(s)
groups = [[0.0, []] for _ in range(max(1, jobs))]
for f in sorted(files, key=lambda f: -known.get(f, 30.0)):
    g = min(groups, key=lambda g: g[0])
    g[0] += known.get(f, 30.0)
    g[1].append(f)
for _, fs in groups:
    if fs:
        print(" ".join(sorted(fs)))
PY
fi
run_group() {
  i="$1"
  group="$2"
  log="$logs/group$i.log"
  start=$(date +%s)
  extra=()
  mapfile -d '' extra < "$logs/extra"  # the run's pytest arguments, as given
  # shellcheck disable=SC2086
  python -m pytest -q "${extra[@]}" $group > "$log" 2>&1
  rc=$?
  if [ "$rc" -ge 128 ]; then
    # a crash of the process (a signal: seen once inside XLA's compiler in a long process), not a
    # test's verdict: said, and the group's files rerun one per process
    echo "== group $i: the process died (exit $rc); its files again, one per process" >> "$log"
    rc=0
    for f in $group; do
      python -m pytest -q "${extra[@]}" "$f" >> "$log" 2>&1
      r=$?
      if [ "$r" -ne 0 ]; then rc=$r; fi
    done
  fi
  echo "== group $i ($(echo $group | wc -w) files): exit $rc, $(( $(date +%s) - start )) s" >> "$log"
  echo "$rc" > "$log.rc"
}
export -f run_group
export logs
if [ "$#" -gt 0 ]; then printf '%s\0' "$@" > "$logs/extra"; else : > "$logs/extra"; fi
start=$(date +%s)
n=$(wc -l < "$logs/groups")
i=0
while IFS= read -r group; do
  printf '%s\0%s\0' "$i" "$group"
  i=$((i + 1))
done < "$logs/groups" | xargs -0 -n 2 -P "$jobs" bash -c 'run_group "$0" "$1"' || true
status=0
for ((i = 0; i < n; i++)); do
  log="$logs/group$i.log"
  cat "$log"
  rc=$(cat "$log.rc" 2>/dev/null || echo 1)
  # 5 (nothing collected in a whole group) is a failure like any other non-zero code
  if [ "$rc" -ne 0 ]; then status=1; fi
done
python - "$EGJAX_TEST_TIMES" "${files[@]}" <<'PY' || status=1
import json, pathlib, sys
files = {}
for f in pathlib.Path(sys.argv[1]).glob("*.json"):
    for name, v in json.loads(f.read_text()).get("files", {}).items():
        q = files.setdefault(name, dict(selected=0, seconds=0.0, failed=0))
        for k in q:
            q[k] += v[k]
missing = [f for f in sys.argv[2:] if files.get(f, {}).get("selected", 0) == 0]
for f in sorted(files, key=lambda f: -files[f]["seconds"]):
    q = files[f]
    print(f"   {q['seconds']:6.1f} s  {q['selected']:3d} tests{'  FAILED ' + str(q['failed']) if q['failed'] else ''}  {f}")
for f in missing:
    print(f"no tests collected in {f}")
sys.exit(1 if missing else 0)
PY
echo "ran ${#files[@]} test files in $n processes in $(( $(date +%s) - start )) s with $jobs jobs; exit $status"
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
tests = {}
for f in pathlib.Path(sys.argv[1]).glob("*.json"):
    tests.update(json.loads(f.read_text()).get("tests", {}))
print("slowest tests (seconds, of which JAX tracing/lowering/compiling in this process):")
for name, (s, j) in sorted(tests.items(), key=lambda x: -x[1][0])[:15]:
    print(f"  {s:6.1f} s  jax {j:5.1f} s  {name}")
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
    print(f"  {name:22s} {n['structures']:3d} structures, traced {n['traced']:3d} times in {n['files']:3d} "
          f"processes, {n['shapes']:3d} executables, trace {n['trace_s']:6.1f} s, compile/load {n['compile_s']:6.1f} s")
PY
rm -rf "$logs"
exit $status

import os

os.environ.setdefault("XLA_FLAGS", "--xla_force_host_platform_device_count=2")
# Every compilation of the run (the tests' own jits and egjax's jitted functions too, not only the
# cached programs of `_programs.py`, which pass them as compiler options) with XLA's classic CPU
# emitter and LLVM optimisation level 1: about half the compile time, the same numbers
# (`_programs.CPU_COMPILER_OPTIONS`).
if "xla_cpu_use_fusion_emitters" not in os.environ["XLA_FLAGS"]:
    os.environ["XLA_FLAGS"] += " --xla_cpu_use_fusion_emitters=false"
if "xla_backend_optimization_level" not in os.environ["XLA_FLAGS"]:
    os.environ["XLA_FLAGS"] += " --xla_backend_optimization_level=1"
# The program cache: `tests/run_all.sh` points EGJAX_CACHE at one fresh directory for the whole run,
# so test files share compiled programs (as a user's commands do); run alone, pytest uses none.
os.environ.setdefault("EGJAX_CACHE", "")

import jax

jax.config.update("jax_enable_x64", True)

from egjax import _programs  # noqa: E402 - after XLA_FLAGS and x64 are set

# every jit of the run (egjax's and the tests' own) goes to the run's persistent XLA cache, so a
# function compiled by one test file is loaded by the next (nothing when EGJAX_CACHE is "")
_programs._configure()

import pytest  # noqa: E402 - (the same)


@pytest.fixture(autouse=True, scope="module")
def _fresh_compilation_caches():
    """With EGJAX_TEST_CLEAR_CACHES=1, drop JAX's in-memory executables after each test module (a
    bound on a long process's memory). Off by default: the files of a `run_all.sh` process then
    share the tests' own jitted functions as they share egjax's kernels."""
    yield
    if os.environ.get("EGJAX_TEST_CLEAR_CACHES") == "1":
        jax.clear_caches()


# `EGJAX_TEST_TIMES=<dir>`: each test file's process writes the seconds JAX spent tracing, lowering
# and compiling (its monitoring events, egjax's programs and the tests' own jits alike) to
# <dir>/<pid>.json, so `tests/run_all.sh` can say how much of the suite is compilation.
_TIMES: dict[str, float] = {}
if os.environ.get("EGJAX_TEST_TIMES"):
    import jax.monitoring

    def _listen(event: str, duration: float, **_) -> None:
        if event.startswith("/jax/core/compile/"):
            _TIMES[event] = _TIMES.get(event, 0.0) + duration

    jax.monitoring.register_event_duration_secs_listener(_listen)


# per test file: the tests selected to run and the seconds they took (setup, call and teardown), so
# that `tests/run_all.sh`, which runs several files per process, reports each file and refuses a
# file that contributes no test (what pytest's exit code 5 says of a whole process)
_FILES: dict[str, dict] = {}


def pytest_collection_finish(session):
    for item in session.items:  # after deselection (-m, -k)
        _FILES.setdefault(item.nodeid.split("::")[0], dict(selected=0, seconds=0.0, failed=0))["selected"] += 1


_TESTS: dict[str, list[float]] = {}  # per test: seconds, and JAX's compile-event seconds during it


def pytest_runtest_logreport(report):
    f = _FILES.setdefault(report.nodeid.split("::")[0], dict(selected=0, seconds=0.0, failed=0))
    f["seconds"] += report.duration
    f["failed"] += report.failed
    jax_s = sum(_TIMES.values())
    t = _TESTS.setdefault(report.nodeid, [0.0, 0.0, jax_s])
    t[0] += report.duration
    t[1] += jax_s - t[2]
    t[2] = jax_s


def pytest_sessionfinish(session):
    d = os.environ.get("EGJAX_TEST_TIMES")
    if d:
        import json
        import pathlib

        built = [dict(name=p["name"], key=p["key"], source=p.get("source", ""), trace_s=p.get("trace_s", 0.0),
                      compile_s=p.get("compile_s", 0.0), shapes=p.get("shapes", 0)) for p in _programs.programs()]
        tests = {k: v[:2] for k, v in _TESTS.items()}
        (pathlib.Path(d) / f"{os.getpid()}.json").write_text(json.dumps(dict(events=_TIMES, programs=built,
                                                                              files=_FILES, tests=tests)))

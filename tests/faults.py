"""A user's energy that fails while its program is traced, a set number of times (for sweeps that
must retry a task exactly `retries` times: `test_exit_codes.py`).

`[material] energy = "faults:flaky_once"` (or `flaky_twice`): W = (I1 - 3)/2 + k (I2 - 3), the
Mooney-Rivlin form, raising RuntimeError on the first `LEFT[name]` calls. The call comes when
the solver program is traced (the task's first attempt, and every attempt until one succeeds,
since a failed trace leaves no program behind); a program with user code is never loaded from
disk (`_programs`), so each process traces it. Each function has its own counter and its own
program structure (the function is part of it), so the two never share a compiled program.
"""

LEFT = {"flaky_once": 0, "flaky_twice": 0}
CALLS = {"flaky_once": 0, "flaky_twice": 0}


def _energy(name, I1, I2, k):
    CALLS[name] += 1
    if LEFT[name] > 0:
        LEFT[name] -= 1
        raise RuntimeError(f"planted failure while tracing ({name}, {LEFT[name]} left)")
    return 0.5 * (I1 - 3.0) + k * (I2 - 3.0)


def flaky_once(I1, I2, k):
    return _energy("flaky_once", I1, I2, k)


def flaky_twice(I1, I2, k):
    return _energy("flaky_twice", I1, I2, k)

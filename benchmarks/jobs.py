"""The benchmark jobs' scenes and grids, defined once for every side of the comparison.

`scipy_baseline.py`, `numba_baseline.py` and `bench_latency.py` (which builds the egjax commands
and the sweep configurations from these lists) import this module, so all sides solve exactly the
same points. Plain Python floats (no NumPy), written as decimals, so that a TOML file or a command
line carries the same float64 values as the scripts.

Scene of every job but `demo`: Ro = 1.1, P = -0.001, J_m = 20, alpha = 0, beta = 0.1.
"""

from __future__ import annotations

SCENE = {"Ro": 1.1, "P": -0.001, "Jm": 20.0, "alpha": 0.0, "beta": 0.1}

# the Section 5.2 table: (Gv, V) for `demo` (modes 2-12, both conventions)
PAPER = [(0.5, 0.8), (0.7, 0.9), (0.9, 0.9), (1.1, 0.1), (1.3, 0.2), (1.5, 0.3)]

# one `egjax cgr` point: paper convention, modes 2-12, rtol 1e-10
CGR = {"Gv": 0.5, "V": 0.8, "modes": list(range(2, 13)), "rtol": 1e-10, "convention": "paper"}

# Fig. Perturbation-1a: Gv = 0.5, 20 voltages 0.05..1.0, modes 2-20, rtol 1e-8, paper convention
MAP = {"Gv": 0.5, "V": [round(0.05 * (i + 1), 2) for i in range(20)], "modes": list(range(2, 21)),
       "rtol": 1e-8, "convention": "paper"}

# the 40-point sweep: Gv x V = 4 x 10, modes 3-8, rtol 1e-10, paper convention
SWEEP = {"Gv": [0.5, 0.6, 0.7, 0.8], "V": [round(0.55 + 0.05 * i, 2) for i in range(10)],
         "modes": list(range(3, 9)), "rtol": 1e-10, "convention": "paper"}

# the 1000-point sweep: Gv in 10 values 0.3..0.8 (4 decimals) x V in 100 values 0.01..1.0,
# modes 2-20, rtol 1e-8, paper convention
SWEEP1000 = {"Gv": [round(0.3 + 0.5 * i / 9, 4) for i in range(10)],
             "V": [round(0.01 * (i + 1), 2) for i in range(100)],
             "modes": list(range(2, 21)), "rtol": 1e-8, "convention": "paper"}

SWEEPS = {"sweep": SWEEP, "sweep1000": SWEEP1000}


def sweep_points(job: dict) -> list[tuple[float, float]]:
    """The (Gv, V) points of a sweep, Gv outer and V inner (the order of egjax's grid axes)."""
    return [(g, v) for g in job["Gv"] for v in job["V"]]


def sweep_toml(job: dict, path: str) -> str:
    """The `egjax sweep` configuration of a sweep job, writing its store to `path`."""
    fmt = lambda xs: "[" + ", ".join(repr(x) for x in xs) + "]"  # repr: the exact float64 value
    scene = "\n".join(f"{k} = {v!r}" for k, v in SCENE.items())
    return (f"[scene]\n{scene}\nconvention = \"{job['convention']}\"\n"
            f"[grid]\nGv = {fmt(job['Gv'])}\nV = {fmt(job['V'])}\nm = {fmt(job['modes'])}\n"
            f"[output]\npath = \"{path}\"\n[solver]\nrtol = {job['rtol']!r}\n")

"""The default scene's parameters, written once.

`make_scene`'s keyword defaults, `egjax.sensitivity`'s, the energy registry's defaults of J_m,
alpha and beta, and `egjax.DEFAULT_SCENE` (so every subcommand's flags and their `--help`, a
sweep's `[scene]` table, and the docs' tables generated from them) all read `SCENE`: change a value
here and each follows (`tests/test_registry.py`). Why this scene: `egjax.DEFAULT_SCENE`.

`RTOL` is the default Riccati (ODE) tolerance of every method (`Integrator.rtol`), of
`SolverSettings` (the command line's `--rtol`, a sweep's `[solver] rtol`) and of `mode_shape`;
the root is refined to `refine_rtol(RTOL)` (`_settings`).
"""

from __future__ import annotations

__all__ = ["RTOL", "SCENE"]

SCENE: dict = dict(Ro=2.0, P=0.0, V=0.1, Gv=0.2, Jm=20.0, alpha=0.0, beta=0.5, convention="consistent")
RTOL: float = 1e-10  # the default Riccati tolerance (errors of the default method <= ~3e-11 in the atlas)

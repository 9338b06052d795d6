"""The default scene's parameters, written once.

`make_scene`'s keyword defaults, `egjax.sensitivity`'s, the energy registry's defaults of J_m,
alpha and beta, and `egjax.DEFAULT_SCENE` (so every subcommand's flags and their `--help`, a
sweep's `[scene]` table, and the docs' tables generated from them) all read `SCENE`: change a value
here and each follows (`tests/test_registry.py`). Why this scene: `egjax.DEFAULT_SCENE`.
"""

from __future__ import annotations

__all__ = ["SCENE"]

SCENE: dict = dict(Ro=2.0, P=0.0, V=0.1, Gv=0.2, Jm=20.0, alpha=0.0, beta=0.5, convention="consistent")

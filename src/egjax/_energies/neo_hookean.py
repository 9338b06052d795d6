"""The neo-Hookean material, W = (I1 - 3)/2."""

from __future__ import annotations

from ._abstract import AbstractMaterial

__all__ = ["NeoHookean"]


class NeoHookean(AbstractMaterial):
    """W = (I1 - 3)/2, the J_m -> infinity limit of the Gent model."""

    def strain_energy(self, I1):
        return 0.5 * (I1 - 3.0)

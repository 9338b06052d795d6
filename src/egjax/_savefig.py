"""Writing a figure: the PNG and, beside it, the numbers it draws (`figure_data`), each written
whole (`_files.replacing`), so that a figure is checked against a recomputation by numbers rather
than pixels.

The numbers of `fig.png` go to `fig.png.json` (`data_path`): a name derived from the whole PNG
name, so that writing a figure never touches a file the user named differently (such as
`fig.json`). Used by `egjax.plot` and `egjax._figures`; imports only `egjax._files`.
"""

from __future__ import annotations

import json
import math
import os

import numpy as np

from ._files import replacing

__all__ = ["data_path", "figure_data", "pyplot", "save_figure", "set_dpi"]

_DPI = {"override": None}  # `egjax figures --dpi`: the resolution of every figure written


def pyplot():
    """matplotlib.pyplot on the Agg backend (no display needed)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def set_dpi(dpi: int | None) -> None:
    """Write every following figure at `dpi` (None: each figure's own resolution)."""
    _DPI["override"] = dpi


def data_path(png: str) -> str:
    """Where the numbers of the figure `png` are written: `png + ".json"`."""
    return png + ".json"


def _numbers(a) -> list:
    return [None if not math.isfinite(float(v)) else float(v) for v in np.ravel(np.asarray(a, dtype=float))]


def figure_data(fig, dpi: float | None = None) -> dict:
    """The numbers a figure draws, panel by panel: title, axis labels, every line (label, x, y)
    and every colour mesh (its values, row-major); NaN (a point left blank) as null. 3-D pictures
    (mode shapes, drawn from the profiles beside them) are not panels; `dpi` and `size_inches`
    say how the PNG was written."""
    from matplotlib.collections import QuadMesh

    panels = []
    for ax in fig.axes:
        if hasattr(ax, "_colorbar") or getattr(ax, "name", "") == "3d" or (
                not ax.get_title() and not ax.lines and not ax.collections):
            continue  # a colour bar, a 3-D picture, or an empty axes
        lines = [dict(label=str(ln.get_label()), x=_numbers(ln.get_xdata()), y=_numbers(ln.get_ydata()))
                 for ln in ax.lines]
        meshes = [dict(shape=list(np.shape(c.get_array())), values=_numbers(c.get_array()))
                  for c in ax.collections if isinstance(c, QuadMesh)]
        panels.append(dict(title=ax.get_title(), xlabel=ax.get_xlabel(), ylabel=ax.get_ylabel(), lines=lines,
                           meshes=meshes))
    title = fig._suptitle.get_text() if fig._suptitle is not None else ""
    return dict(title=title, dpi=dpi, size_inches=[float(v) for v in fig.get_size_inches()], panels=panels)


def save_figure(fig, path: str, dpi: int = 150) -> str:
    """Write the PNG and, beside it, `figure_data` as JSON (`data_path`); close the figure."""
    dpi = _DPI["override"] or dpi
    with replacing(path) as tmp:
        fig.savefig(tmp, dpi=dpi, format=os.path.splitext(path)[1][1:] or "png")
    with replacing(data_path(path)) as tmp, open(tmp, "w") as f:
        json.dump(figure_data(fig, dpi), f, indent=None, separators=(",", ":"))
    pyplot().close(fig)
    return path

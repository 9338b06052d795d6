"""The paper's perturbation figures (Fig. Perturbation-1..4, mode shapes) in either convention,
and a consistent-model set over ranges where that model bifurcates.

Every panel is computed through `solve_points` (the sweep engine): all points of one convention
go through one chunked, compiled pipeline, modes 2-20 (2-9 and a 32-point path scan with `quick`).
In the paper convention the parameters follow the captions and Section 5.2 (Ro = 1.1,
Pbar = -0.001, J_m = 20, beta = 0.1, alpha = 0 unless stated). The consistent model has no
bifurcation there (`no_equilibrium` past its pull-in voltage, `no_bifurcation` below it: the
reproduction report), so its figures keep the paper's layout at a thick shell under strong area
growth where it does wrinkle (`SPECS["consistent"]`: Ro = 2, beta = 0.5, Gv = 0.1-0.35, Vbar
below pull-in). Where the paper is silent the choice is ours and printed in the panel title.
Points whose status is not ok are left blank and counted, never drawn as numbers; colour meshes
end at the physical bounds of their axes (no cell in Ro < 1, beta < 0, Vbar < 0).

Fig. Perturbation-1..4 are data: `perturbation_table` lists each `Figure`'s `Panel`s (place,
title, axes) and their `Series` (what is drawn, from which tagged points); `_add_points` collects
the points the table names, and `draw_figure` draws each panel by its kind (`_map_panel`,
`_curve`, `_slice_panel`, steps of m_cr, a dashed neo-Hookean line).
"""

from __future__ import annotations

import dataclasses
import os
import textwrap
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from ._results import status_name
from ._savefig import pyplot, save_figure
from ._scenes import PAPER_TABLE, SECTION_52
from ._sweep import solve_points

# the Section 5.2 scene at its first row; each panel varies some of it
BASE = {k: v for k, v in SECTION_52.params.items() if k != "convention"}
GV6 = tuple(row[0] for row in PAPER_TABLE)
PAPER_V = {row[0]: row[1] for row in PAPER_TABLE}  # Section 5.2 (0.9 for Gv = 0.9: docs/conventions.md)
DPI = 150

_plt = pyplot

SYMBOL = {"V": r"$\bar V$", "Gv": r"$G_v$", "beta": r"$\beta$", "Jm": r"$J_m$", "Ro": r"$R_o$", "P": r"$\bar P$",
          "alpha": r"$\alpha$", "m": "mode $m$"}
CGR = r"extreme CGR $(\eta/\gamma)_{cr}$"
RATIO = r"critical $\eta/\gamma$"
LOWER = {"V": 0.0, "beta": 0.0, "Jm": 0.0, "Ro": 1.0, "Gv": 0.0, "alpha": 0.0, "m": 1.5}  # physical bounds


def _spec(conv: str, quick: bool) -> dict:
    """The parameters of each panel in one convention (`SPECS`): the paper's captions, or the
    thick shell where the consistent model wrinkles."""
    n = 4 if quick else 16
    k = 3 if quick else 7
    if conv == "paper":
        return dict(
            base=BASE, gv6=GV6, star=PAPER_V, Vs=np.linspace(0.05, 1.0, n), p1g_V=(0.2, 0.5, 0.8),
            p1g_Gv=np.array([g for g in np.linspace(0.1, 1.9, 7 if quick else 19) if abs(g - 1) > 1e-9]),
            pair=(0.9, 1.1), p2_V=0.1, betas=np.linspace(0.1, 1.0, n), Jms=np.geomspace(0.02, 50.0, n + 2),
            Ro_s=np.linspace(1.05, 1.5, k),
            Gv_s=np.array([0.7, 0.9, 1.3]) if quick else np.array([0.5, 0.7, 0.8, 0.9, 1.1, 1.2, 1.3, 1.5]),
            be_s=np.linspace(0.1, 0.9, k), V_s=np.linspace(0.1, 1.0, k), J_s=np.geomspace(0.02, 5.0, k),
            p3=dict(d=dict(V=0.6), e=dict(Gv=0.9), f=dict(Gv=1.1, beta=0.4), g=dict(Gv=1.3), h=dict(Ro=1.4),
                    i=dict(Gv=1.1, V=0.4)),
            p4=dict(beta=0.1, Jm=20.0, Ro=1.2, V=0.4, P=-0.001), p4_Gv=1.1, p4_V=(0.2, 0.4, 0.6),
            p4_Ro=(1.1, 1.2, 1.3), where="Ro=1.1, Pbar=-0.001, J_m=20, beta=0.1, alpha=0 (Section 5.2)",
            note="paper's Vbar (Eq. 29)", ours={"f", "i"})
    base = dict(BASE, Ro=2.0, beta=0.5, V=0.1, Gv=0.2)
    gv6 = (0.1, 0.15, 0.2, 0.25, 0.3, 0.35)
    return dict(
        base=base, gv6=gv6, star={g: 0.1 for g in gv6}, Vs=np.linspace(0.0, 0.3, n), p1g_V=(0.0, 0.1, 0.2),
        p1g_Gv=np.linspace(0.05, 0.45, 7 if quick else 17), pair=(0.2, 0.3), p2_V=0.1,
        betas=np.linspace(0.1, 1.0, n), Jms=np.geomspace(0.5, 50.0, n + 2),
        Ro_s=np.linspace(1.5, 3.0, k), Gv_s=np.linspace(0.1, 0.4, k), be_s=np.linspace(0.1, 0.9, k),
        V_s=np.linspace(0.0, 0.3, k), J_s=np.geomspace(0.5, 50.0, k),
        p3=dict(d=dict(V=0.1), e=dict(Gv=0.2), f=dict(Gv=0.2, beta=0.4), g=dict(Gv=0.3), h=dict(Ro=2.5),
                i=dict(Gv=0.2, V=0.1)),
        p4=dict(beta=0.5, Jm=20.0, Ro=2.0, V=0.1, P=-0.001), p4_Gv=0.2, p4_V=(0.05, 0.1, 0.2),
        p4_Ro=(1.8, 2.0, 2.5), where="Ro=2, Pbar=-0.001, J_m=20, beta=0.5, alpha=0: a thick shell under strong area "
        "growth, where the consistent model wrinkles (at the paper's Ro=1.1, beta=0.1 it has none)",
        note="Vbar = potential difference", ours=set("defghi"))


class _Batch:
    """Collects tagged points, solves them in one go, answers queries by tag."""

    def __init__(self, convention: str, base: dict | None = None):
        self.conv = convention
        self.base = BASE if base is None else base
        self.points: list[dict] = []
        self.tags: list[tuple] = []

    def add(self, tag: tuple, **kw):
        self.tags.append(tag)
        self.points.append(dict(self.base, convention=self.conv, **kw))

    def solve(self, modes, solver, progress):
        self.modes = np.asarray(sorted(modes))
        self.mode, self.ext = solve_points(self.points, self.modes, solver, progress=progress,
                                           desc=f"figures ({self.conv})")

    def sel(self, head: tuple):
        idx = [i for i, t in enumerate(self.tags) if t[: len(head)] == head]
        return idx, [self.tags[i][len(head):] for i in idx]


def _ok(x, status):
    return np.where(status == 0, x, np.nan)


def _edges(xs, name: str, log: bool = False):
    """Cell edges of a mesh over the grid `xs`: midway between points, the outer half cells kept
    inside the parameter's physical range (`LOWER`)."""
    x = np.asarray(xs, float)
    if x.size == 1:
        return np.array([max(x[0] - 0.5, LOWER.get(name, -np.inf)), x[0] + 0.5])
    if log:
        mid = np.sqrt(x[1:] * x[:-1])
        return np.concatenate([[x[0] ** 2 / mid[0]], mid, [x[-1] ** 2 / mid[-1]]])
    mid = 0.5 * (x[1:] + x[:-1])
    e = np.concatenate([[x[0] - (mid[0] - x[0])], mid, [x[-1] + (x[-1] - mid[-1])]])
    e[0] = max(e[0], LOWER.get(name, -np.inf))
    return e


def _centres(edges, log: bool):
    e = np.asarray(edges, float)
    return np.sqrt(e[1:] * e[:-1]) if log else 0.5 * (e[1:] + e[:-1])


def _label_cells(ax, xs, ys, Z, M, edge=None):
    """m_cr printed at the centre of each finite cell (`xs`, `ys`: the cell centres), black on a
    white outline (readable on any colour); `edge` (bool, like Z): a star where m_cr is an end of
    the modes searched (`at_edge`)."""
    from matplotlib import patheffects

    for i, x in enumerate(xs):
        for j, y in enumerate(ys):
            if np.isfinite(Z[i, j]):
                star = "*" if edge is not None and edge[i, j] else ""
                ax.text(x, y, f"{int(M[i, j])}{star}", ha="center", va="center", fontsize=8, color="k",
                        path_effects=[patheffects.withStroke(linewidth=2, foreground="w")])


def _grid_ticks(ax, xs, ys, logx: bool, logy: bool):
    """Ticks at the grid values only (no overprinted minor labels on short log axes)."""
    from matplotlib.ticker import NullFormatter, NullLocator

    for axis, vals, log in ((ax.xaxis, xs, logx), (ax.yaxis, ys, logy)):
        if log:
            axis.set_minor_locator(NullLocator())
            axis.set_minor_formatter(NullFormatter())
        axis.set_ticks(vals, [f"{v:.3g}" for v in vals])


def _map_panel(ax, b: _Batch, head, xs, xname, title, logx=False):
    """Critical ratio over (x, m) with the stepped extreme curve (m_cr against x)."""
    idx, _ = b.sel(head)
    R = _ok(b.mode["ratio"][idx], b.mode["status"][idx])
    if np.all(np.isnan(R)):
        ax.text(0.5, 0.5, "no bifurcation for any (x, m)\n" + _why(b, idx), ha="center", va="center",
                transform=ax.transAxes, fontsize=8)
    else:
        pc = ax.pcolormesh(_edges(xs, xname, logx), _edges(b.modes, "m"), R.T, shading="flat", cmap="viridis")
        ax.figure.colorbar(pc, ax=ax, label=RATIO)
        mcr = np.where(b.ext["extreme_status"][idx] == 0, b.ext["m_cr"][idx], np.nan)
        ax.step(xs, mcr, "r-", where="mid", lw=2, label=r"$m_{cr}$ (extreme CGR)")
        ax.legend(fontsize=7, loc="upper right")
    if logx:
        ax.set_xscale("log")
    ax.set_xlabel(SYMBOL[xname])
    ax.set_ylabel(SYMBOL["m"])
    ax.set_title(title, fontsize=8)


def _why(b: _Batch, idx) -> str:
    codes, counts = np.unique(b.ext["extreme_status"][idx].astype(int), return_counts=True)
    return ", ".join(f"{status_name(c)}: {n}" for c, n in zip(codes, counts, strict=True))


def _curve(ax, b: _Batch, head, xs, label, field="extreme_ratio", transform=None, marker="o-", split=None):
    """One line of an extreme quantity against x; `split`: an x where the series is discontinuous
    (Gv = 1, isotropic growth), drawn as a gap."""
    idx, _ = b.sel(head)
    y = _ok(b.ext[field][idx] if isinstance(field, str) else field(b, idx), b.ext["extreme_status"][idx])
    if transform is not None:
        y = transform(y)
    x = np.asarray(xs, float)
    if split is not None and np.any(x < split) and np.any(x > split):
        k = int(np.searchsorted(x, split))
        x, y = np.insert(x, k, np.nan), np.insert(y, k, np.nan)
    nbad = int(np.sum(b.ext["extreme_status"][idx] != 0))
    ax.plot(x, y, marker, ms=3, label=label + (f" ({nbad} not ok)" if nbad else ""))
    return y


def _critical_stretch_ratio(b: _Batch, idx):
    """lambda_o/lambda_i at m_cr."""
    out = np.full(len(idx), np.nan)
    for k, i in enumerate(idx):
        if b.ext["extreme_status"][i] == 0:
            j = int(np.argmax(b.modes == b.ext["m_cr"][i]))
            out[k] = b.mode["lambda_o"][i, j] / b.mode["lambda_i"][i, j]
    return out


def _figure(nrows, ncols, size):
    return _plt().subplots(nrows, ncols, figsize=size, layout="constrained")


def _finish(fig, path, title):
    fig.suptitle("\n".join(textwrap.wrap(title, 150)), fontsize=10)
    return save_figure(fig, path, dpi=DPI)


@dataclasses.dataclass(frozen=True)
class Series:
    """What one element of a panel draws and from which points: the points tagged `head`, the
    convention's base scene with `fixed` and the varied parameter `vary` at each value of `xs`
    (a slice: `vary` = (x, y) over the grid `xs` = (xs, ys); a line `hline`: one point).

    `draw`: "curve" (`field` of the extreme against x, `transform`ed, a gap at `split`), "map"
    (the critical ratio over (x, m) with the stepped m_cr), "mcr" (m_cr against x, stepped),
    "slice" (the extreme CGR over (x, y), m_cr printed), "hline" (one point's extreme CGR)."""

    head: tuple
    vary: str | tuple[str, str] | None
    xs: Any = ()
    fixed: Mapping = dataclasses.field(default_factory=dict)
    label: str = ""
    draw: str = "curve"
    field: str | Callable = "extreme_ratio"
    transform: Callable | None = None
    split: float | None = None
    color: str | None = None


@dataclasses.dataclass(frozen=True)
class Panel:
    """One panel: its place `at` (row, column), what it draws (`series`), its title (a string, or
    a function of the solved batch for a title that quotes a result), its axes (`x`: the varied
    parameter, a `SYMBOL` key; `ylabel`; `logx`; `int_y` integer ticks; `xticks` at most so many
    ticks), `vline` a thin vertical line at an x (isotropic growth)."""

    at: tuple[int, int]
    series: tuple[Series, ...]
    title: str | Callable[[_Batch], str]
    x: str = ""
    ylabel: str = CGR
    logx: bool = False
    int_y: bool = False
    xticks: int | None = None
    vline: float | None = None


@dataclasses.dataclass(frozen=True)
class Figure:
    """A figure of the gallery: its file stem, grid of panels, size (inches), panels and title."""

    stem: str
    shape: tuple[int, int]
    size: tuple[float, float]
    panels: tuple[Panel, ...]
    title: str


def _at_star(b: _Batch, Gv, Vs, star) -> str:
    """The extreme CGR of Fig. Perturbation-1's panel at its starred voltage (or its status)."""
    idx, _ = b.sel(("P1", Gv))
    i = idx[int(np.argmin(np.abs(Vs - star[Gv])))]
    return (f"{b.ext['extreme_ratio'][i]:.5f} (m={int(b.ext['m_cr'][i])})" if b.ext["extreme_status"][i] == 0
            else status_name(b.ext["extreme_status"][i]))


def perturbation_table(conv: str, quick: bool = False) -> tuple[Figure, ...]:
    """Fig. Perturbation-1..4 of one convention as data: every panel, what it plots and from which
    points (`_spec`: the paper's captions, or the thick shell where the consistent
    model wrinkles). `perturbation_figures` solves the points the table names and draws it."""
    s = _spec(conv, quick)
    gv6, star, base, pair = s["gv6"], s["star"], s["base"], s["pair"]
    Vs = np.unique(np.round(np.concatenate([s["Vs"], list(star.values())]), 12))
    tag, where, vnote = f"{conv} convention", s["where"], s["note"]
    paper = conv == "paper"

    def curves(head, vary, xs, items, key, fixed=None, **kw):
        return tuple(Series((head, v), vary, xs, dict(fixed or {}, **{key: v}), f"{lab}={v}", **kw) for v, lab in items)

    # ---- Fig. Perturbation-1: the maps over (Vbar, m) per Gv, and the extreme CGR against Gv and Vbar
    p1 = [Panel(divmod(j, 3), (Series(("P1", Gv), "V", Vs, dict(Gv=Gv), draw="map"),),
                lambda b, j=j, Gv=Gv: f"({'abcdef'[j]}) Gv={Gv}; at Vbar={star[Gv]}: {_at_star(b, Gv, Vs, star)}")
          for j, Gv in enumerate(gv6)]
    p1.append(Panel((2, 0), curves("P1g", "Gv", s["p1g_Gv"], [(V, "Vbar") for V in s["p1g_V"]], "V", split=1.0),
                    "(g) extreme CGR against Gv (split at isotropic growth Gv=1)" if paper else
                    "(g) extreme CGR against Gv", x="Gv", vline=1.0 if paper else None))
    lo, hi = ("area growth", "fibre growth") if paper else (f"Gv={gv6[0]}-{gv6[2]}", f"Gv={gv6[3]}-{gv6[5]}")
    for col, (gvs, what, letter) in enumerate(((gv6[:3], lo, "h"), (gv6[3:], hi, "i")), start=1):
        p1.append(Panel((2, col), tuple(Series(("P1", Gv), "V", Vs, dict(Gv=Gv), f"Gv={Gv}") for Gv in gvs),
                        f"({letter}) {what}: extreme CGR against Vbar", x="V"))

    # ---- Fig. Perturbation-2: beta and J_m at the pair of growth ratios
    g0, g1 = pair
    V2, betas, Jms = s["p2_V"], s["betas"], s["Jms"]
    by_beta = {Gv: Series(("P2b", Gv), "beta", betas, dict(Gv=Gv, V=V2), f"Gv={Gv}") for Gv in pair}
    by_Jm = {Gv: Series(("P2J", Gv), "Jm", Jms, dict(Gv=Gv, V=V2), f"Gv={Gv}") for Gv in pair}
    nh = {Gv: Series(("P2NH", Gv), None, fixed=dict(Gv=Gv, V=V2, Jm=float("inf")), label=f"neo-Hookean, Gv={Gv}",
                     draw="hline", color=c) for Gv, c in ((g0, "C0"), (g1, "C1"))}
    p2 = [Panel((0, 0), (dataclasses.replace(by_beta[g0], draw="map"),), f"(a) Gv={g0}, Vbar={V2}, J_m=20"),
          Panel((0, 1), (dataclasses.replace(by_beta[g1], draw="map"),), f"(b) Gv={g1}, Vbar={V2}, J_m=20"),
          Panel((0, 2), tuple(by_beta.values()), "(c) extreme CGR against beta", x="beta"),
          Panel((1, 0), (dataclasses.replace(by_Jm[g0], draw="map"),), f"(d) Gv={g0}, Vbar={V2}, beta={base['beta']}",
                logx=True),
          Panel((1, 1), (dataclasses.replace(by_Jm[g1], draw="map"),), f"(e) Gv={g1}, Vbar={V2}, beta={base['beta']}",
                logx=True),
          Panel((1, 2), (by_Jm[g0], nh[g0], by_Jm[g1], nh[g1]), "(f) extreme CGR against J_m (dashed: neo-Hookean)",
                x="Jm", logx=True),
          Panel((2, 0), tuple(dataclasses.replace(by_Jm[Gv], transform=lambda y: np.sqrt(1.0 / np.abs(y - 1.0)))
                              for Gv in pair), "(g) sqrt(1/|CGR - 1|) against J_m", x="Jm",
                ylabel=r"$\sqrt{1/|\mathrm{CGR} - 1|}$", logx=True),
          Panel((2, 1), tuple(dataclasses.replace(by_Jm[Gv], field=_critical_stretch_ratio) for Gv in pair),
                "(h) stretch ratio lambda_o/lambda_i at m_cr", x="Jm", ylabel=r"$\lambda_o/\lambda_i$ at $m_{cr}$",
                logx=True),
          Panel((2, 2), tuple(dataclasses.replace(by_Jm[Gv], draw="mcr") for Gv in pair),
                "(i) m_cr against J_m\n(the paper's (i), tau_rr(lambda_o)/tau_rr(lambda_i),\n"
                "is identically 0: traction-free outer face, Eq. 27)", x="Jm", ylabel=r"$m_{cr}$", logx=True,
                int_y=True)]

    # ---- Fig. Perturbation-3: slices of the extreme CGR over two parameters (the others fixed)
    def fixed(key):
        parts = [f"{'Vbar' if k == 'V' else k}={v}" for k, v in s["p3"][key].items()]
        return f"({key}) " + ", ".join(parts) + (" (our choice)" if key in s["ours"] else "")

    grids = dict(Ro=s["Ro_s"], Gv=s["Gv_s"], beta=s["be_s"], V=s["V_s"], Jm=s["J_s"])
    p3 = [Panel(divmod(k, 3), (Series((f"P3{key}",), (x, y), (grids[x], grids[y]), s["p3"][key], draw="slice"),),
                fixed(key), x=x)
          for k, (key, x, y) in enumerate((("d", "Ro", "Gv"), ("e", "Ro", "beta"), ("f", "V", "Jm"), ("g", "Ro", "V"),
                                           ("h", "Gv", "beta"), ("i", "Jm", "beta")))]

    # ---- Fig. Perturbation-4: alpha and Pbar at fixed Gv, Vbar and Ro
    n = 4 if quick else 16
    alphas, Ps = np.linspace(0.0, 0.8, n), np.linspace(-0.02, 0.02, n)
    p4, g4 = s["p4"], s["p4_Gv"]
    p4_panels = []
    for j, (key, items, t) in enumerate((("Gv", [(Gv, "Gv") for Gv in pair], "Gv"),
                                         ("V", [(V, "Vbar") for V in s["p4_V"]], f"Vbar (Gv={g4})"),
                                         ("Ro", [(Ro, "Ro") for Ro in s["p4_Ro"]], f"Ro (Gv={g4})"))):
        at = p4 if key == "Gv" else dict(p4, Gv=g4)
        p4_panels.append(Panel((0, j), curves(f"P4{'abc'[j]}", "alpha", alphas, items, key, at),
                               f"({'abc'[j]}) {t}: extreme CGR against alpha", x="alpha"))
        p4_panels.append(Panel((1, j), curves(f"P4{'def'[j]}", "P", Ps, items, key, at),
                               f"({'def'[j]}) {t}: extreme CGR against Pbar", x="P", xticks=5))
    p4s = ", ".join(f"{'Vbar' if k == 'V' else 'Pbar' if k == 'P' else k}={v}" for k, v in p4.items())

    return (Figure(f"fig_perturbation1_{conv}", (3, 3), (15, 12.5), tuple(p1),
                   f"Fig. Perturbation-1, {tag}: {where}; {vnote}"),
            Figure(f"fig_perturbation2_{conv}", (3, 3), (15, 12.5), tuple(p2),
                   f"Fig. Perturbation-2, {tag}: {where}; {vnote}"),
            Figure(f"fig_perturbation3_{conv}", (2, 3), (15, 8.5), tuple(p3),
                   f"Fig. Perturbation-3 slices, {tag}: others at {where}, Vbar={base['V']}; {vnote}"),
            Figure(f"fig_perturbation4_{conv}", (2, 3), (15, 8.5), tuple(p4_panels),
                   f"Fig. Perturbation-4, {tag}: {p4s} unless varied; {vnote}"))


def _add_points(b: _Batch, figures: Sequence[Figure]) -> None:
    """The points every series of `figures` needs, once per tag head, in table order."""
    seen = set()
    for fig in figures:
        for panel in fig.panels:
            for sr in panel.series:
                if sr.head in seen:
                    continue
                seen.add(sr.head)
                if sr.draw == "hline":
                    b.add(sr.head, **sr.fixed)
                elif sr.draw == "slice":
                    (xn, yn), (xs, ys) = sr.vary, sr.xs
                    for x in xs:
                        for y in ys:
                            b.add(sr.head + (x, y), **dict(sr.fixed, **{xn: x, yn: y}))
                else:
                    for x in sr.xs:
                        b.add(sr.head + (x,), **dict(sr.fixed, **{sr.vary: x}))


def _slice_panel(ax, b: _Batch, sr: Series, title: str) -> None:
    """The extreme CGR over a 2-D slice (blank where not ok, the reason counted), m_cr printed."""
    (xl, yl), (xs, ys) = sr.vary, sr.xs
    idx, _ = b.sel(sr.head)
    Z = _ok(b.ext["extreme_ratio"][idx], b.ext["extreme_status"][idx]).reshape(len(xs), len(ys))
    M = b.ext["m_cr"][idx].reshape(len(xs), len(ys))
    if np.all(np.isnan(Z)):
        ax.text(0.5, 0.5, "no extreme CGR anywhere\n" + _why(b, idx), ha="center", va="center",
                transform=ax.transAxes, fontsize=8)
    else:
        xe, ye = _edges(xs, xl, xl == "Jm"), _edges(ys, yl, yl == "Jm")
        pc = ax.pcolormesh(xe, ye, Z.T, shading="flat", cmap="viridis")
        ax.figure.colorbar(pc, ax=ax, label=CGR)
        _label_cells(ax, _centres(xe, xl == "Jm"), _centres(ye, yl == "Jm"), Z, M)
    if xl == "Jm":
        ax.set_xscale("log")
    if yl == "Jm":
        ax.set_yscale("log")
    _grid_ticks(ax, xs, ys, xl == "Jm", yl == "Jm")
    ax.set_xlabel(SYMBOL[xl])
    ax.set_ylabel(SYMBOL[yl])
    nbad = int(np.sum(~np.isfinite(Z)))
    ax.set_title(title + "; numbers: m_cr" + (f"; blank: {_why(b, idx)}" if nbad else ""), fontsize=8)


def _draw_panel(ax, b: _Batch, panel: Panel) -> None:
    """Draw one `Panel` from the solved batch."""
    from matplotlib.ticker import MaxNLocator

    title = panel.title(b) if callable(panel.title) else panel.title
    first = panel.series[0]
    if first.draw == "map":
        _map_panel(ax, b, first.head, first.xs, first.vary, title, logx=panel.logx)
        return
    if first.draw == "slice":
        _slice_panel(ax, b, first, title)
        return
    for sr in panel.series:
        idx, _ = b.sel(sr.head)
        if sr.draw == "curve":
            _curve(ax, b, sr.head, sr.xs, sr.label, field=sr.field, transform=sr.transform, split=sr.split)
        elif sr.draw == "mcr":
            ax.step(sr.xs, np.where(b.ext["extreme_status"][idx] == 0, b.ext["m_cr"][idx], np.nan), where="mid",
                    label=sr.label)
        elif sr.draw == "hline" and np.isfinite(b.ext["extreme_ratio"][idx[0]]):
            ax.axhline(b.ext["extreme_ratio"][idx[0]], color=sr.color, ls="--", lw=0.8, label=sr.label)
    if panel.vline is not None:
        ax.axvline(panel.vline, color="k", lw=0.5)
    ax.set_title(title, fontsize=8)
    if panel.logx:
        ax.set_xscale("log")
    ax.set_xlabel(SYMBOL[panel.x])
    ax.set_ylabel(panel.ylabel)
    ax.legend(fontsize=7)
    if panel.int_y:
        ax.yaxis.set_major_locator(MaxNLocator(integer=True))
    if panel.xticks:
        ax.xaxis.set_major_locator(MaxNLocator(panel.xticks))  # no overprinted tick labels


def draw_figure(spec: Figure, b: _Batch, out: str) -> str:
    """Draw a `Figure` of the table from its solved batch into `out`/`spec.stem`.png."""
    fig, ax = _figure(*spec.shape, spec.size)
    for panel in spec.panels:
        _draw_panel(ax[panel.at], b, panel)
    return _finish(fig, os.path.join(out, f"{spec.stem}.png"), spec.title)


def perturbation_figures(out: str, *, quick: bool = False, conventions: Sequence[str] = ("paper", "consistent"),
                         progress: bool = True, consistent_set: bool = True) -> list[str]:
    """Write Fig. Perturbation-1..4 (`perturbation_table`: what each panel plots, from which
    points) and the mode-shape pictures per convention (PNG files in `out`)."""
    os.makedirs(out, exist_ok=True)
    modes = range(2, 10) if quick else range(2, 21)
    solver = dict(rtol=1e-8, eta_max=20.0, n_scan=32 if quick else 48, chunk=8)
    files = []
    for conv in conventions:
        s = _spec(conv, quick)
        table = perturbation_table(conv, quick)
        b = _Batch(conv, s["base"])
        _add_points(b, table)
        b.solve(modes, solver, progress)
        files += [draw_figure(spec, b, out) for spec in table]
        files.append(mode_shape_figure(os.path.join(out, f"fig_modes_{conv}.png"), b, s["gv6"], s["star"],
                                       quick=quick))
    if consistent_set:
        files.append(consistent_figure(os.path.join(out, "fig_consistent_set.png"), quick=quick, progress=progress))
    return files


def _surface(ax, m: int, amp: float, title: str):
    """Sphere perturbed by the axisymmetric mode: r = 1 + amp P_m(cos theta), coloured by P_m."""
    from numpy.polynomial import legendre

    th, ph = np.meshgrid(np.linspace(0, np.pi, 120), np.linspace(0, 2 * np.pi, 120))
    Pm = legendre.legval(np.cos(th), [0] * m + [1])
    r = 1.0 + amp * Pm
    x, y, z = r * np.sin(th) * np.cos(ph), r * np.sin(th) * np.sin(ph), r * np.cos(th)
    ax.plot_surface(x, y, z, facecolors=_plt().cm.coolwarm(0.5 + 0.5 * Pm), rstride=2, cstride=2, linewidth=0)
    ax.set_box_aspect((1, 1, 1))
    ax.set_axis_off()
    ax.set_title(title, fontsize=8)


def mode_shape_figure(path: str, b: _Batch, gv6=GV6, star=None, *, quick: bool = False) -> str:
    """The wrinkled shell at the critical mode of six cases (the Section 5.2 rows in the paper
    convention; panels j-l of Fig. Perturbation-3): a 3-D picture coloured by the radial
    displacement P_m(cos theta), and the incremental displacements through the thickness."""
    import jax.numpy as jnp
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize

    from ._modes import mode_shape
    from ._sweep.points import point_scene

    star = PAPER_V if star is None else star
    plt = _plt()
    fig = plt.figure(figsize=(18, 7.5), layout="constrained")
    grid = fig.add_gridspec(2, len(gv6), height_ratios=(1.2, 1.0))
    surfaces = []
    for j, Gv in enumerate(gv6):
        idx, tags = b.sel(("P1", Gv))
        Vs = np.array([t[0] for t in tags])
        i = idx[int(np.argmin(np.abs(Vs - star[Gv])))]
        ax = fig.add_subplot(grid[0, j], projection="3d")
        prof = fig.add_subplot(grid[1, j])
        if b.ext["extreme_status"][i] != 0:
            ax.set_axis_off()
            prof.text(0.5, 0.5, f"Gv={Gv}: {status_name(b.ext['extreme_status'][i])}", ha="center",
                      transform=prof.transAxes)
            continue
        m = int(b.ext["m_cr"][i])
        k = int(np.argmax(b.modes == m))
        p = b.points[i]
        ms = mode_shape(point_scene(p), jnp.asarray(b.mode["eta"][i, k]), m, n=21)
        u_i, u_o = float(ms.U[0]), float(ms.U[-1])  # radial amplitudes at the faces (max |U| = 1)
        face, u = ("outer", u_o) if abs(u_o) >= abs(u_i) else ("inner", u_i)  # draw the face that wrinkles
        _surface(ax, m, 0.08 * np.sign(u or 1.0), f"Gv={Gv}, Vbar={p['V']:.2f}: {face} face")
        surfaces.append(ax)
        prof.plot(np.asarray(ms.R), np.asarray(ms.U), label="U (radial)")
        prof.plot(np.asarray(ms.R), np.asarray(ms.V), label="V (hoop)")
        prof.set_xlabel(r"$R$ ($R_i = 1$)")
        prof.set_ylabel(r"$U$, $V$ (max $|U|$ = 1)")
        prof.set_title(f"m_cr={m}, eta/gamma={b.mode['ratio'][i, k]:.4f}\nouter/inner radial amplitude "
                       f"{u_o / u_i:.3g}", fontsize=8)
        prof.legend(fontsize=7)
    if surfaces:
        fig.colorbar(ScalarMappable(Normalize(-1.0, 1.0), "coolwarm"), ax=surfaces, shrink=0.6,
                     label=r"radial displacement $P_m(\cos\theta)$ of the drawn face (max 1)")
    where = "Section 5.2 cases" if b.conv == "paper" else "cases of Fig. Perturbation-1 (a-f) at Vbar = 0.1"
    return _finish(fig, path, f"Critical mode shapes (Eq. 60-62), {b.conv} convention, {where}; "
                   "exaggerated amplitude")


def consistent_figure(path: str, *, quick: bool = False, progress: bool = True) -> str:
    """Consistent model where it bifurcates: thick, strongly area-growing shells (Gv 0.05-0.4,
    Ro 1.2-3), without and with voltage (below pull-in) and pressure."""
    b = _Batch("consistent")
    k = 4 if quick else 9
    Gvs, Ros = np.linspace(0.05, 0.4, k), np.linspace(1.2, 3.0, k)
    for Gv in Gvs:
        for Ro in Ros:
            b.add(("map", Gv, Ro), Gv=Gv, Ro=Ro, V=0.0, P=0.0, beta=0.1)
    Vs = np.linspace(0.0, 0.1, k)
    for Gv in (0.2, 0.3):
        for V in Vs:
            b.add(("V", Gv, V), Gv=Gv, Ro=2.0, V=V, P=0.0, beta=0.5)
    Ps = np.linspace(-0.05, 0.05, k)
    for Gv in (0.2, 0.3):
        for P in Ps:
            b.add(("P", Gv, P), Gv=Gv, Ro=2.0, V=0.0, P=P)
    modes = range(2, 10) if quick else range(2, 21)
    b.solve(modes, dict(rtol=1e-8, eta_max=20.0, n_scan=32 if quick else 48, chunk=8), progress)
    fig, ax = _figure(1, 3, (15, 5))
    idx, _ = b.sel(("map",))
    Z = _ok(b.ext["extreme_ratio"][idx], b.ext["extreme_status"][idx]).reshape(k, k)
    M = b.ext["m_cr"][idx].reshape(k, k)
    xe, ye = _edges(Gvs, "Gv"), _edges(Ros, "Ro")
    pc = ax[0].pcolormesh(xe, ye, Z.T, shading="flat", cmap="viridis")
    fig.colorbar(pc, ax=ax[0], label=CGR)
    _label_cells(ax[0], _centres(xe, False), _centres(ye, False), Z, M)
    _grid_ticks(ax[0], Gvs, Ros, False, False)
    ax[0].set_xlabel(SYMBOL["Gv"])
    ax[0].set_ylabel(SYMBOL["Ro"])
    ax[0].set_title("(a) no field, Pbar=0, J_m=20; numbers: m_cr\nthe CGR depends on Ro only (scale "
                    "invariance);\nblank: Gv >= CGR, never reached on the path", fontsize=8)
    for Gv in (0.2, 0.3):
        _curve(ax[1], b, ("V", Gv), Vs, f"Gv={Gv}")
        _curve(ax[2], b, ("P", Gv), Ps, f"Gv={Gv}")
    ax[1].set_xlabel(SYMBOL["V"] + " (potential difference)")
    ax[1].set_title("(b) Ro=2, beta=0.5, Pbar=0, J_m=20", fontsize=8)
    ax[2].set_xlabel(SYMBOL["P"])
    ax[2].set_title("(c) Ro=2, no field, J_m=20", fontsize=8)
    for a in ax[1:]:
        a.legend(fontsize=7)
        a.set_ylabel(CGR)
    return _finish(fig, path, "Consistent model where it bifurcates (thick shells, strong area growth)")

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
"""

from __future__ import annotations

import os
import textwrap
from collections.abc import Sequence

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


def perturbation_figures(out: str, *, quick: bool = False, conventions: Sequence[str] = ("paper", "consistent"),
                         progress: bool = True, consistent_set: bool = True) -> list[str]:
    """Write Fig. Perturbation-1..4 and mode-shape pictures per convention (PNG files in `out`)."""
    os.makedirs(out, exist_ok=True)
    modes = range(2, 10) if quick else range(2, 21)
    solver = dict(rtol=1e-8, eta_max=20.0, n_scan=32 if quick else 48, chunk=8)
    files = []
    for conv in conventions:
        s = _spec(conv, quick)
        gv6, star = s["gv6"], s["star"]
        Vs = np.unique(np.round(np.concatenate([s["Vs"], list(star.values())]), 12))
        b = _Batch(conv, s["base"])
        for Gv in gv6:
            for V in Vs:
                b.add(("P1", Gv, V), Gv=Gv, V=V)
        Gvs = s["p1g_Gv"]
        for V in s["p1g_V"]:
            for Gv in Gvs:
                b.add(("P1g", V, Gv), Gv=Gv, V=V)
        betas, Jms, pair = s["betas"], s["Jms"], s["pair"]
        for Gv in pair:
            for be in betas:
                b.add(("P2b", Gv, be), Gv=Gv, V=s["p2_V"], beta=be)
            for J in Jms:
                b.add(("P2J", Gv, J), Gv=Gv, V=s["p2_V"], Jm=J)
            b.add(("P2NH", Gv), Gv=Gv, V=s["p2_V"], Jm=float("inf"))
        Ro_s, Gv_s, be_s, V_s, J_s, p3 = s["Ro_s"], s["Gv_s"], s["be_s"], s["V_s"], s["J_s"], s["p3"]
        for Ro in Ro_s:
            for Gv in Gv_s:
                b.add(("P3d", Ro, Gv), **dict(p3["d"], Ro=Ro, Gv=Gv))
            for be in be_s:
                b.add(("P3e", Ro, be), **dict(p3["e"], Ro=Ro, beta=be))
            for V in V_s:
                b.add(("P3g", Ro, V), **dict(p3["g"], Ro=Ro, V=V))
        for V in V_s:
            for J in J_s:
                b.add(("P3f", V, J), **dict(p3["f"], V=V, Jm=J))
        for Gv in Gv_s:
            for be in be_s:
                b.add(("P3h", Gv, be), **dict(p3["h"], Gv=Gv, beta=be))
        for J in J_s:
            for be in be_s:
                b.add(("P3i", J, be), **dict(p3["i"], Jm=J, beta=be))
        n = 4 if quick else 16
        alphas = np.linspace(0.0, 0.8, n)
        Ps = np.linspace(-0.02, 0.02, n)
        p4, g4 = s["p4"], s["p4_Gv"]
        for a in alphas:
            for Gv in pair:
                b.add(("P4a", Gv, a), **dict(p4, Gv=Gv, alpha=a))
            for V in s["p4_V"]:
                b.add(("P4b", V, a), **dict(p4, Gv=g4, V=V, alpha=a))
            for Ro in s["p4_Ro"]:
                b.add(("P4c", Ro, a), **dict(p4, Gv=g4, Ro=Ro, alpha=a))
        for P in Ps:
            for Gv in pair:
                b.add(("P4d", Gv, P), **dict(p4, Gv=Gv, P=P))
            for V in s["p4_V"]:
                b.add(("P4e", V, P), **dict(p4, Gv=g4, V=V, P=P))
            for Ro in s["p4_Ro"]:
                b.add(("P4f", Ro, P), **dict(p4, Gv=g4, Ro=Ro, P=P))
        b.solve(modes, solver, progress)
        from matplotlib.ticker import MaxNLocator

        tag = f"{conv} convention"
        where, vnote = s["where"], s["note"]
        base = s["base"]

        # ---- Fig. Perturbation-1
        fig, ax = _figure(3, 3, (15, 12.5))
        for j, Gv in enumerate(gv6):
            idx, _ = b.sel(("P1", Gv))
            i_star = idx[int(np.argmin(np.abs(Vs - star[Gv])))]
            e = b.ext["extreme_ratio"][i_star]
            st = (f"{e:.5f} (m={int(b.ext['m_cr'][i_star])})" if b.ext["extreme_status"][i_star] == 0 else
                  status_name(b.ext["extreme_status"][i_star]))
            _map_panel(ax.flat[j], b, ("P1", Gv), Vs, "V", f"({'abcdef'[j]}) Gv={Gv}; at Vbar={star[Gv]}: {st}")
        for V in s["p1g_V"]:
            _curve(ax[2, 0], b, ("P1g", V), Gvs, f"Vbar={V}", split=1.0)
        if conv == "paper":
            ax[2, 0].axvline(1.0, color="k", lw=0.5)
            ax[2, 0].set_title("(g) extreme CGR against Gv (split at isotropic growth Gv=1)", fontsize=8)
        else:
            ax[2, 0].set_title("(g) extreme CGR against Gv", fontsize=8)
        ax[2, 0].set_xlabel(SYMBOL["Gv"])
        for Gv in gv6[:3]:
            _curve(ax[2, 1], b, ("P1", Gv), Vs, f"Gv={Gv}")
        for Gv in gv6[3:]:
            _curve(ax[2, 2], b, ("P1", Gv), Vs, f"Gv={Gv}")
        lo, hi = ("area growth", "fibre growth") if conv == "paper" else (f"Gv={gv6[0]}-{gv6[2]}",
                                                                          f"Gv={gv6[3]}-{gv6[5]}")
        ax[2, 1].set_title(f"(h) {lo}: extreme CGR against Vbar", fontsize=8)
        ax[2, 2].set_title(f"(i) {hi}: extreme CGR against Vbar", fontsize=8)
        for a in ax[2]:
            a.legend(fontsize=7)
            a.set_ylabel(CGR)
        ax[2, 1].set_xlabel(SYMBOL["V"])
        ax[2, 2].set_xlabel(SYMBOL["V"])
        files.append(_finish(fig, os.path.join(out, f"fig_perturbation1_{conv}.png"),
                             f"Fig. Perturbation-1, {tag}: {where}; {vnote}"))

        # ---- Fig. Perturbation-2
        fig, ax = _figure(3, 3, (15, 12.5))
        g0, g1 = pair
        V2 = s["p2_V"]
        _map_panel(ax[0, 0], b, ("P2b", g0), betas, "beta", f"(a) Gv={g0}, Vbar={V2}, J_m=20")
        _map_panel(ax[0, 1], b, ("P2b", g1), betas, "beta", f"(b) Gv={g1}, Vbar={V2}, J_m=20")
        for Gv in pair:
            _curve(ax[0, 2], b, ("P2b", Gv), betas, f"Gv={Gv}")
        ax[0, 2].set_xlabel(SYMBOL["beta"])
        ax[0, 2].set_ylabel(CGR)
        ax[0, 2].set_title("(c) extreme CGR against beta", fontsize=8)
        _map_panel(ax[1, 0], b, ("P2J", g0), Jms, "Jm", f"(d) Gv={g0}, Vbar={V2}, beta={base['beta']}", logx=True)
        _map_panel(ax[1, 1], b, ("P2J", g1), Jms, "Jm", f"(e) Gv={g1}, Vbar={V2}, beta={base['beta']}", logx=True)
        for Gv, c in ((g0, "C0"), (g1, "C1")):
            _curve(ax[1, 2], b, ("P2J", Gv), Jms, f"Gv={Gv}")
            i_nh, _ = b.sel(("P2NH", Gv))
            e_nh = b.ext["extreme_ratio"][i_nh[0]]
            if np.isfinite(e_nh):
                ax[1, 2].axhline(e_nh, color=c, ls="--", lw=0.8, label=f"neo-Hookean, Gv={Gv}")
            _curve(ax[2, 0], b, ("P2J", Gv), Jms, f"Gv={Gv}", transform=lambda y: np.sqrt(1.0 / np.abs(y - 1.0)))
            _curve(ax[2, 1], b, ("P2J", Gv), Jms, f"Gv={Gv}", field=_critical_stretch_ratio)
            idx, _ = b.sel(("P2J", Gv))
            mcr = np.where(b.ext["extreme_status"][idx] == 0, b.ext["m_cr"][idx], np.nan)
            ax[2, 2].step(Jms, mcr, where="mid", label=f"Gv={Gv}")
        ax[1, 2].set_title("(f) extreme CGR against J_m (dashed: neo-Hookean)", fontsize=8)
        ax[2, 0].set_title("(g) sqrt(1/|CGR - 1|) against J_m", fontsize=8)
        ax[2, 1].set_title("(h) stretch ratio lambda_o/lambda_i at m_cr", fontsize=8)
        ax[2, 2].set_title("(i) m_cr against J_m\n(the paper's (i), tau_rr(lambda_o)/tau_rr(lambda_i),\n"
                           "is identically 0: traction-free outer face, Eq. 27)", fontsize=8)
        for a, yl in ((ax[1, 2], CGR), (ax[2, 0], r"$\sqrt{1/|\mathrm{CGR} - 1|}$"),
                      (ax[2, 1], r"$\lambda_o/\lambda_i$ at $m_{cr}$"), (ax[2, 2], r"$m_{cr}$")):
            a.set_xscale("log")
            a.set_xlabel(SYMBOL["Jm"])
            a.set_ylabel(yl)
            a.legend(fontsize=7)
        ax[2, 2].yaxis.set_major_locator(MaxNLocator(integer=True))
        ax[0, 2].legend(fontsize=7)
        files.append(_finish(fig, os.path.join(out, f"fig_perturbation2_{conv}.png"),
                             f"Fig. Perturbation-2, {tag}: {where}; {vnote}"))

        # ---- Fig. Perturbation-3 (slices d-i; the modes of the red stars are in the mode-shape figure)
        fig, ax = _figure(2, 3, (15, 8.5))

        def fixed(key, s=s):
            parts = [f"{'Vbar' if k == 'V' else k}={v}" for k, v in s["p3"][key].items()]
            return f"({key}) " + ", ".join(parts) + (" (our choice)" if key in s["ours"] else "")

        slices = [("P3d", Ro_s, Gv_s, "Ro", "Gv", fixed("d")), ("P3e", Ro_s, be_s, "Ro", "beta", fixed("e")),
                  ("P3f", V_s, J_s, "V", "Jm", fixed("f")), ("P3g", Ro_s, V_s, "Ro", "V", fixed("g")),
                  ("P3h", Gv_s, be_s, "Gv", "beta", fixed("h")), ("P3i", J_s, be_s, "Jm", "beta", fixed("i"))]
        for a, (h, xs, ys, xl, yl, title) in zip(ax.flat, slices, strict=True):
            idx, _ = b.sel((h,))
            Z = _ok(b.ext["extreme_ratio"][idx], b.ext["extreme_status"][idx]).reshape(len(xs), len(ys))
            M = b.ext["m_cr"][idx].reshape(len(xs), len(ys))
            if np.all(np.isnan(Z)):
                a.text(0.5, 0.5, "no extreme CGR anywhere\n" + _why(b, idx), ha="center", va="center",
                       transform=a.transAxes, fontsize=8)
            else:
                xe, ye = _edges(xs, xl, xl == "Jm"), _edges(ys, yl, yl == "Jm")
                pc = a.pcolormesh(xe, ye, Z.T, shading="flat", cmap="viridis")
                fig.colorbar(pc, ax=a, label=CGR)
                _label_cells(a, _centres(xe, xl == "Jm"), _centres(ye, yl == "Jm"), Z, M)
            if xl == "Jm":
                a.set_xscale("log")
            if yl == "Jm":
                a.set_yscale("log")
            _grid_ticks(a, xs, ys, xl == "Jm", yl == "Jm")
            a.set_xlabel(SYMBOL[xl])
            a.set_ylabel(SYMBOL[yl])
            nbad = int(np.sum(~np.isfinite(Z)))
            a.set_title(title + "; numbers: m_cr" + (f"; blank: {_why(b, idx)}" if nbad else ""), fontsize=8)
        files.append(_finish(fig, os.path.join(out, f"fig_perturbation3_{conv}.png"),
                             f"Fig. Perturbation-3 slices, {tag}: others at {where}, Vbar={base['V']}; {vnote}"))

        # ---- Fig. Perturbation-4
        fig, ax = _figure(2, 3, (15, 8.5))
        for Gv in pair:
            _curve(ax[0, 0], b, ("P4a", Gv), alphas, f"Gv={Gv}")
            _curve(ax[1, 0], b, ("P4d", Gv), Ps, f"Gv={Gv}")
        for V in s["p4_V"]:
            _curve(ax[0, 1], b, ("P4b", V), alphas, f"Vbar={V}")
            _curve(ax[1, 1], b, ("P4e", V), Ps, f"Vbar={V}")
        for Ro in s["p4_Ro"]:
            _curve(ax[0, 2], b, ("P4c", Ro), alphas, f"Ro={Ro}")
            _curve(ax[1, 2], b, ("P4f", Ro), Ps, f"Ro={Ro}")
        for j, t in enumerate(("Gv", f"Vbar (Gv={g4})", f"Ro (Gv={g4})")):
            ax[0, j].set_title(f"({'abc'[j]}) {t}: extreme CGR against alpha", fontsize=8)
            ax[0, j].set_xlabel(SYMBOL["alpha"])
            ax[1, j].set_title(f"({'def'[j]}) {t}: extreme CGR against Pbar", fontsize=8)
            ax[1, j].set_xlabel(SYMBOL["P"])
            ax[1, j].xaxis.set_major_locator(MaxNLocator(5))  # no overprinted tick labels
        for a in ax.flat:
            a.legend(fontsize=7)
            a.set_ylabel(CGR)
        p4s = ", ".join(f"{'Vbar' if k == 'V' else 'Pbar' if k == 'P' else k}={v}" for k, v in p4.items())
        files.append(_finish(fig, os.path.join(out, f"fig_perturbation4_{conv}.png"),
                             f"Fig. Perturbation-4, {tag}: {p4s} unless varied; {vnote}"))
        files.append(mode_shape_figure(os.path.join(out, f"fig_modes_{conv}.png"), b, gv6, star, quick=quick))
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

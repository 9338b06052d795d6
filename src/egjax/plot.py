"""Figures (matplotlib, Agg). Thin shell over the API: each function writes PNG files, each with
the numbers it draws beside it (`figure_data`, in `FILE.png.json`), so that a figure can be
checked against a recomputation by numbers rather than pixels. The paper's perturbation figures
are drawn in `egjax._figures`."""

from __future__ import annotations

import json
import os

import jax
import jax.numpy as jnp
import numpy as np

from . import _figures
from ._base_state import pressure_voltage, profile, voltage_for_stretch
from ._continuation import base_state
from ._results import STATUS
from ._savefig import data_path, figure_data, pyplot, save_figure, set_dpi
from ._scene import make_scene

__all__ = ["base_state_figures", "cgr_figure", "consistent_figure", "critical_figure", "data_path", "events_figure",
           "limits_figure",
           "figure_data", "figure_files", "perturbation_figures", "save_figure", "sensitivity_map_figure", "set_dpi",
           "sweep_figure"]


_plt = pyplot


def base_state_figures(out: str, *, quick: bool = False) -> list[str]:
    """Fig. P&V (a-f) and Fig. Cauchy (a-f) of the paper.

    The captions fix gamma, eta, beta, J_m, Vbar ranges, Pbar = -0.02 for (d); they do not give Ro,
    the voltage of (a-c) or the pressure of the Cauchy panels: we use Ro = 1.2, Vbar = 0.1 (a-c),
    Pbar = 0.05 (Cauchy), J_m = 20, beta = 1 where unstated, the paper's voltage (Eq. 29), and say so
    in each title.
    """
    plt = _plt()
    n = 121 if quick else 400
    lam = jnp.linspace(1.0, 3.2, n)
    files = []
    fig, ax = plt.subplots(2, 3, figsize=(15, 8.5))
    conv = "paper"

    from ._limits import limit_points

    def branch_plot(a, y, sc, along, g, e, label):
        """The whole branch, parametrised by lambda_i (so through every fold): solid where the
        controlled load rises with lambda_i (stable under load control), dashed where it falls;
        the located folds (`limit_points`, extended system) marked."""
        rising = np.gradient(y, np.asarray(lam)) > 0
        line, = a.plot(np.where(rising, lam, np.nan), np.where(rising, y, np.nan), label=label)
        a.plot(np.where(~rising, lam, np.nan), np.where(~rising, y, np.nan), "--", color=line.get_color(), lw=1)
        for p in limit_points(sc, along, g, e):
            if p["status"] == STATUS.ok and p["lambda_i"] <= float(lam[-1]):
                a.plot(p["lambda_i"], p[along], "o", ms=4, color=line.get_color())

    def P_curve(a, g, e, label, **kw):
        sc = make_scene(convention=conv, **kw)
        branch_plot(a, np.asarray(jax.vmap(lambda l: pressure_voltage(sc, l, g, e))(lam)), sc, "P", g, e, label)

    def V_curve(a, g, e, label, **kw):
        sc = make_scene(convention=conv, **kw)
        branch_plot(a, np.asarray(jax.vmap(lambda l: voltage_for_stretch(sc, l, g, e))(lam)), sc, "V", g, e, label)

    for beta in (0.1, 1.1, 2.1, 3.1, 4.1, 5.1):
        P_curve(ax[0, 0], 1.1, 1.1, f"beta={beta}", Ro=1.2, Jm=20.0, V=0.1, beta=beta)
    ax[0, 0].set_title("(a) isotropic growth gamma=eta=1.1, J_m=20, Vbar=0.1, Ro=1.2")
    for e in (0.9, 1.0, 1.1):
        P_curve(ax[0, 1], 1.0, e, f"eta={e}", Ro=1.2, Jm=20.0, V=0.1, beta=1.0)
    ax[0, 1].set_title("(b) area growth gamma=1, J_m=20, beta=1, Vbar=0.1")
    for g in (0.9, 1.0, 1.1):
        P_curve(ax[0, 2], g, 1.0, f"gamma={g}", Ro=1.2, Jm=20.0, V=0.1, beta=1.0)
    ax[0, 2].set_title("(c) fibre growth eta=1, J_m=20, beta=1, Vbar=0.1")
    for Jm in (10.0, 20.0, 50.0, None):
        V_curve(ax[1, 0], 1.1, 1.1, "neo-Hookean" if Jm is None else f"J_m={Jm:g}", Ro=1.2, Jm=Jm, V=0.1, P=-0.02,
                beta=1.0)
    ax[1, 0].set_title("(d) Pbar=-0.02, gamma=eta=1.1, beta=1")
    for e in (0.9, 1.0, 1.1):
        V_curve(ax[1, 1], 1.0, e, f"eta={e}", Ro=1.2, Jm=20.0, V=0.1, P=-0.02, beta=1.0)
    ax[1, 1].set_title("(e) area growth, Pbar=-0.02, J_m=20, beta=1")
    for g in (0.9, 1.0, 1.1):
        V_curve(ax[1, 2], g, 1.0, f"gamma={g}", Ro=1.2, Jm=20.0, V=0.1, P=-0.02, beta=1.0)
    ax[1, 2].set_title("(f) fibre growth, Pbar=-0.02, J_m=20, beta=1")
    for a in ax.ravel():
        a.set_xlabel(r"inner stretch $\lambda_i$")
        a.legend(fontsize=7)
        a.title.set_fontsize(9)
    for a in ax[0]:
        a.set_ylabel(r"inner pressure $\bar P$")
    for a in ax[1]:
        a.set_ylabel(r"voltage $\bar V$")
    fig.suptitle("Fig. P&V (paper's voltage, Eq. 29); Ro, Vbar of a-c and beta of b-f are our choices; "
                 "dashed: load falls with lambda_i (unstable under load control), dots: located folds")
    fig.tight_layout()
    files.append(save_figure(fig, os.path.join(out, "fig_PV.png"), dpi=150))

    fig, ax = plt.subplots(2, 3, figsize=(15, 8.5))
    growths = [("isotropic", 1.1, 1.1), ("area", 1.0, 1.1), ("fibre", 1.2, 1.0)]
    for j, (name, g, e) in enumerate(growths):
        for V in (0.4, 0.5, 0.6):
            sc = make_scene(Ro=1.2, Jm=20.0, V=V, P=0.05, beta=1.0, convention=conv)
            st = base_state(sc, g, e)
            if int(st.result) != 0:
                continue
            pr = profile(sc, st, n=41)
            ax[0, j].plot(pr["lambda"], pr["tau_rr"], label=f"Vbar={V}")
            ax[1, j].plot(pr["lambda"], pr["tau_tt"], label=f"Vbar={V}")
        ax[0, j].set_title(f"({'abc'[j]}) tau_rr, {name} growth gamma={g}, eta={e}")
        ax[1, j].set_title(f"({'def'[j]}) tau_tt = tau_pp, {name} growth")
    for a in ax.ravel():
        a.set_xlabel(r"hoop stretch $\lambda = r/R$")
        a.legend(fontsize=7)
        a.title.set_fontsize(9)
    for a in ax[0]:
        a.set_ylabel(r"radial stress $\tau_{rr}/\mu$")
    for a in ax[1]:
        a.set_ylabel(r"hoop stress $\tau_{\theta\theta}/\mu$")
    fig.suptitle("Fig. Cauchy: Ro=1.2, Pbar=0.05, J_m=20, beta=1 (our choices), paper's voltage (Eq. 29); each curve "
                 "runs from the inner face (tau_rr = -Pbar) to the outer face (tau_rr = 0),\nalong which lambda "
                 "decreases, except for fibre growth at the lowest voltage (c, f), where it increases slightly")
    fig.tight_layout()
    files.append(save_figure(fig, os.path.join(out, "fig_cauchy.png"), dpi=150))
    return files


def _wrap(text: str, width_in: float, fontsize: float) -> str:
    """A title broken into lines that fit a figure `width_in` inches wide at `fontsize` points (a
    character is about 0.55 em wide): a long scene description is never cut at the edges."""
    import textwrap

    return textwrap.fill(text, width=max(30, int(width_in * 72 / (0.55 * fontsize))), break_on_hyphens=False)


def _save_titled(fig, path: str, title: str, fontsize: float = 8) -> str:
    """The figure's title wrapped to its width (`_wrap`), a tight layout, and the PNG with its
    numbers (`save_figure`, 150 dpi)."""
    fig.suptitle(_wrap(title, fig.get_figwidth(), fontsize), fontsize=fontsize)
    fig.tight_layout()
    return save_figure(fig, path, dpi=150)


def _integer_ticks(axis) -> None:
    """Ticks at integers only (a mode number axis)."""
    from matplotlib.ticker import MaxNLocator

    axis.set_major_locator(MaxNLocator(integer=True))


def sensitivity_map_figure(smap, path: str, title: str) -> str:
    """Extreme CGR and its derivatives d/d(beta), d/d(J_m) over a (beta, J_m) grid (one PNG).

    Points whose status is not ok are left blank; near-ties of m_cr (the derivative jumps there)
    are marked with crosses."""
    plt = _plt()
    b, J = np.asarray(smap.beta), np.asarray(smap.Jm)
    fields = [(np.asarray(smap.ratio), "extreme CGR (Eq. 63)"),
              (np.asarray(smap.dratio_dbeta), r"$\partial\,$CGR$/\partial\beta$"),
              (np.asarray(smap.dratio_dJm), r"$\partial\,$CGR$/\partial J_m$")]
    fig, ax = plt.subplots(1, 3, figsize=(16, 4.6))
    tie = np.asarray(smap.near_tie)
    for a, (z, name) in zip(ax, fields, strict=True):
        if len(b) > 1 and len(J) > 1:
            pc = a.pcolormesh(_figures._edges(J, "Jm"), _figures._edges(b, "beta"), np.ma.masked_invalid(z),
                              shading="flat", cmap="viridis")
            fig.colorbar(pc, ax=a, label=name)
            ms = np.asarray(smap.m)
            if name.startswith("extreme"):
                for i in range(len(b)):
                    for j in range(len(J)):
                        if ms[i, j] > 0:
                            a.text(J[j], b[i], str(ms[i, j]), ha="center", va="center", fontsize=7, color="w")
        else:
            x = J if len(b) == 1 else b
            a.plot(x, z.ravel(), "o-")
        if tie.any():
            ii, jj = np.nonzero(tie)
            a.plot(J[jj], b[ii], "rx", label="m_cr near-tie")
            a.legend(fontsize=7)
        a.set_xlabel(r"$J_m$")
        a.set_ylabel(r"$\beta$")
        a.set_title(name, fontsize=10)
    return _save_titled(fig, path, title, fontsize=10)


def _on_grid(xs, edges):
    """Where a cell's label goes: at its grid value, or at the cell's centre where the grid value is
    the cell's edge (a range's end kept inside the physical range, e.g. Vbar = 0)."""
    xs, e = np.asarray(xs, float), np.asarray(edges, float)
    on_edge = np.isclose(xs, e[:-1]) | np.isclose(xs, e[1:])
    return np.where(on_edge, 0.5 * (e[:-1] + e[1:]), xs)


def events_figure(ev: dict, path: str, title: str, modes=None) -> str:
    """The first event along the growth path over (Vbar, Ro or Gv) (`first_events`): colour per
    event, m_cr printed at the centre of each wrinkling cell, starred where it is an end of `modes`
    (the modes searched; `at_edge`). The legend stands beside the map, never over a cell."""
    from matplotlib.colors import ListedColormap

    from ._events import EVENTS
    from ._results import at_edge

    plt = _plt()
    fig, ax = plt.subplots(figsize=(9, 5))
    colors = ["tab:green", "tab:red", "tab:purple", "lightgrey", "black"]
    V, x = np.asarray(ev["V"]), np.asarray(ev["x"])
    xe, ye = _figures._edges(x, ev["x_name"]), _figures._edges(V, "V")
    ax.pcolormesh(xe, ye, ev["event"], cmap=ListedColormap(colors), vmin=-0.5, vmax=len(EVENTS) - 0.5, shading="flat")
    wrinkles = np.asarray(ev["event"]) == EVENTS.index("wrinkling")
    m = np.asarray(ev["m_cr"])
    edge = np.array([[bool(w) and modes is not None and at_edge(mm, modes) for w, mm in zip(wr, mr, strict=True)]
                     for wr, mr in zip(wrinkles, m, strict=True)])
    _figures._label_cells(ax, _on_grid(x, xe), _on_grid(V, ye), np.where(wrinkles, 1.0, np.nan).T, m.T, edge.T)
    names = ["wrinkling (m_cr printed)", "fold (pull-in / growth limit)", "Gent locking",
             "nothing up to the end of the path", "method failure"]
    for c, name in zip(colors, names, strict=True):
        ax.plot([], [], "s", color=c, label=name)
    if edge.any():
        ax.plot([], [], " ", label="*: m_cr is an end of the modes searched")
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0)
    ax.set_xlabel(_figures.SYMBOL.get(ev["x_name"], ev["x_name"]))
    ax.set_ylabel(_figures.SYMBOL["V"])
    ax.set_title(_wrap(title, 6.5, 8), fontsize=8)
    fig.tight_layout()
    return save_figure(fig, path, dpi=150)


def cgr_figure(results: list[dict], path: str, title: str) -> str:
    """`egjax cgr --plot`: the critical ratio per mode, one line per voltage, m_cr starred.
    `results` is the `results` list of `egjax cgr --json`; non-ok modes are left blank."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    for r in results:
        ms = [mm["m"] for mm in r["modes"]]
        ys = [np.nan if mm["ratio"] is None else mm["ratio"] for mm in r["modes"]]
        ex = r["extreme"]
        line, = ax.plot(ms, ys, "o-", ms=4, label=f"Vbar = {r['V']:g}: " + (
            f"m_cr = {ex['m']}, {ex['ratio']:.6f}" if ex["status"] == STATUS.ok else ex["status"]))
        if ex["status"] == STATUS.ok:
            ax.plot(ex["m"], ex["ratio"], "*", ms=14, color=line.get_color())
    ax.set_xlabel("mode m")
    _integer_ticks(ax.xaxis)
    ax.set_ylabel("critical eta/gamma")
    ax.set_title(_wrap(title, 6.4, 9), fontsize=9)
    ax.legend(fontsize=7)
    fig.tight_layout()
    return save_figure(fig, path, dpi=150)


def limits_figure(rec: dict, branch: dict, path: str, title: str) -> str:
    """`egjax limits --plot`: the traced branch from the unloaded shell (the traced parameter
    against lambda_i; `branch`: `Limits.branch`), stable parts solid and unstable ones dashed,
    its folds (`rec`: the record of `egjax limits --json`) and where the trace ended, and why."""
    plt = _plt()
    name = {"V": "Vbar", "P": "Pbar", "growth": "eta"}[rec["along"]]
    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    lam, mu, stable = (np.asarray(branch.get(k, []), float) for k in ("lam_i", "mu", "stable"))
    st = stable.astype(bool)
    un = ~st  # each unstable stretch drawn with its neighbours, so that the two line styles meet
    un_wide = un | np.r_[un[1:], False] | np.r_[False, un[:-1]]
    ax.plot(lam, np.where(st, mu, np.nan), "k-", lw=1.2, label="traced branch (stable)")
    if un.any():
        ax.plot(lam, np.where(un_wide, mu, np.nan), "k--", lw=1.0, label="traced branch (unstable)")
    folds = rec["points"]
    value = {"V": "V", "P": "P", "growth": "eta"}[rec["along"]]
    ax.plot([f["lambda_i"] for f in folds], [f[value] for f in folds], "rv", ms=8,
            label=f"folds ({len(folds)})" if folds else "no fold")
    end = rec["end"]
    if end["reason"] != "no_start":
        ax.plot([end["lambda_i"]], [end["mu"]], "kx", ms=8, label=f"end: {end['reason']}")
    ax.set_xlabel("lambda_i")
    ax.set_ylabel(name)
    ax.set_title(f"status {rec['status']}", fontsize=9)
    ax.legend(fontsize=7)
    return _save_titled(fig, path, title)


def critical_figure(rec: dict, branch: dict, path: str, title: str) -> str:
    """`egjax critical --plot`: (a) the first critical load per mode (`rec`: the record of `egjax
    critical --json`; modes without a root left blank), the first event starred; (b) the traced
    branch (lambda_i against the load, `branch`: `LoadPath.branch`) with its folds and each mode's
    root, in order along the path."""
    plt = _plt()
    name = rec["load"]
    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4.2))
    ms = [r["m"] for r in rec["modes"]]
    ys = [np.nan if r["load"] is None else r["load"] for r in rec["modes"]]
    a.plot(ms, ys, "o-", ms=4, label=f"first critical {name} per mode")
    first = rec["first"]
    if first.get("kind") == "wrinkling":
        a.plot([first["m"]], [first["load"]], "*", ms=14, label=f"first along the path: m = {first['m']}")
    a.set_xlabel("mode m")
    a.set_ylabel(f"critical {name}")
    _integer_ticks(a.xaxis)
    a.set_title("(a) first critical load per mode", fontsize=9)
    a.legend(fontsize=7)
    b.plot(branch.get("lam_i", []), branch.get("load", []), "k-", lw=1, label="traced branch")
    folds = rec["folds"]
    b.plot([f["lam_i"] for f in folds], [f["load"] for f in folds], "kv", ms=8, label="folds")
    ok = [r for r in rec["modes"] if r["load"] is not None]
    b.plot([r["lam_i"] for r in ok], [r["load"] for r in ok], "o", ms=5, label="wrinkling (one per mode)")
    b.set_xlabel("lambda_i")
    b.set_ylabel(name)
    b.set_title(f"(b) the path: ends at {rec['end']['reason']}", fontsize=9)
    b.legend(fontsize=7)
    return _save_titled(fig, path, title)


def sweep_figure(ds, path: str, *, x: str | None = None, max_lines: int = 8) -> str:
    """`egjax sweep --plot`: the stepped m_cr curve and the extreme CGR against one grid
    coordinate `x` (V when swept, else the first), one line per combination of the other swept
    coordinates (at most `max_lines`); with only (x, m) swept, also the ratio over (x, m)."""
    import itertools

    if "first_load" in ds:
        return _path_sweep_figure(ds, path, x=x, max_lines=max_lines)
    plt = _plt()
    dims = [d for d in ds["extreme_ratio"].dims]
    numeric = [d for d in dims if np.issubdtype(ds[d].dtype, np.number)]
    if not numeric:
        raise ValueError("the sweep has no numeric grid coordinate besides m to plot against")
    x = x or ("V" if "V" in numeric else numeric[0])
    others = [d for d in dims if d != x]
    combos = list(itertools.product(*[range(ds.sizes[d]) for d in others]))[:max_lines]
    single = not others
    fig, ax = plt.subplots(1, 3 if single else 2, figsize=(15 if single else 11, 4.2))
    xs = ds[x].values
    drew_edge = False
    for combo in combos:
        sel = ds.isel({d: i for d, i in zip(others, combo, strict=True)})
        ok = sel["extreme_status"].values == 0
        label = ", ".join(f"{d} = {ds[d].values[i]}" for d, i in zip(others, combo, strict=True)) or "extreme"
        ax[-2].plot(xs, np.where(ok, sel["extreme_ratio"].values, np.nan), "o-", ms=3, label=label)
        ax[-1].step(xs, np.where(ok, sel["m_cr"].values, np.nan), where="mid", label=label)
        if "m_cr_at_edge" in sel:  # an m_cr at an end of the modes searched: circled
            edge = ok & (sel["m_cr_at_edge"].values == 1)
            ax[-1].plot(xs[edge], sel["m_cr"].values[edge], "o", mfc="none", mec="k", ms=7,
                        label="m_cr at an end of the modes searched" if edge.any() and not drew_edge else None)
            drew_edge = drew_edge or bool(edge.any())
    if single:
        R = np.where(ds["status"].values == 0, ds["ratio"].values, np.nan)
        if ds["ratio"].dims[0] != x:
            R = R.T
        if np.isfinite(R).any():
            pc = ax[0].pcolormesh(xs, ds["m"].values, R.T, shading="nearest")
            fig.colorbar(pc, ax=ax[0], label="critical eta/gamma")
        ok = ds["extreme_status"].values == 0
        ax[0].step(xs, np.where(ok, ds["m_cr"].values, np.nan), "r-", where="mid", lw=2, label="m_cr")
        ax[0].set_xlabel(x)
        ax[0].set_ylabel("mode m")
        ax[0].set_title(f"critical ratio per ({x}, m), blank where not ok", fontsize=9)
        ax[0].legend(fontsize=7)
    ax[-2].set_ylabel("extreme CGR")
    ax[-1].set_ylabel("m_cr")
    _integer_ticks(ax[-1].yaxis)
    mcr = ds["m_cr"].values[ds["extreme_status"].values == 0]
    if mcr.size:  # whole modes, one above and below: a constant m_cr is a step at a mode, not 7.6-8.4
        ax[-1].set_ylim(int(mcr.min()) - 1, int(mcr.max()) + 1)
    if single:
        _integer_ticks(ax[0].yaxis)
    for a in ax[-2:]:
        a.set_xlabel(x)
        a.legend(fontsize=7)
    fixed = ds.attrs.get("fixed", "")
    title = (f"egjax {ds.attrs.get('egjax_version', '?')}: sweep over {', '.join(dims)} and m"
             + (f" (first {max_lines} combinations of {', '.join(others)})"
                if len(combos) < np.prod([ds.sizes[d] for d in others]) else "")
             + (f"; fixed: {fixed}" if fixed else ""))
    fig.suptitle(_wrap(title, fig.get_figwidth(), 9), fontsize=9)
    fig.tight_layout()
    return save_figure(fig, path, dpi=150)


def _path_sweep_figure(ds, path: str, *, x: str | None, max_lines: int) -> str:
    """A sweep along a load path: the first event's load and the mode of a first wrinkling
    against one grid dimension, one line per combination of the others (at most `max_lines`)."""
    import itertools

    plt = _plt()
    dims = list(ds["first_load"].dims)
    numeric = [d for d in dims if np.issubdtype(ds[d].dtype, np.number)]
    if not numeric:
        raise ValueError("the sweep has no numeric grid coordinate besides m to plot against")
    x = x or numeric[0]
    others = [d for d in dims if d != x]
    fig, ax = plt.subplots(1, 2, figsize=(11, 4.2))
    xs = ds[x].values
    along = json.loads(ds.attrs["config"]).get("path", {}).get("along", "?")
    for combo in list(itertools.product(*[range(ds.sizes[d]) for d in others]))[:max_lines]:
        sel = ds.isel({d: i for d, i in zip(others, combo, strict=True)})
        label = ", ".join(f"{d} = {ds[d].values[i]}" for d, i in zip(others, combo, strict=True)) or "first event"
        ax[0].plot(xs, sel["first_load"].values, "o-", ms=3, label=label)
        m = np.where(sel["first_m"].values >= 0, sel["first_m"].values, np.nan)
        ax[1].step(xs, m, where="mid", label=label)
    ax[0].set_ylabel(f"load of the first event along {along}")
    ax[1].set_ylabel("mode of a first wrinkling")
    _integer_ticks(ax[1].yaxis)
    for a in ax:
        a.set_xlabel(x)
        a.legend(fontsize=7)
    fig.suptitle(f"sweep along {along} over {', '.join(dims)}, modes {int(ds.m.values[0])}-{int(ds.m.values[-1])}",
                 fontsize=9)
    fig.tight_layout()
    return save_figure(fig, path, dpi=150)


perturbation_figures = _figures.perturbation_figures
consistent_figure = _figures.consistent_figure


def figure_files(only: str = "all", conventions=("paper", "consistent")) -> list[str]:
    """The PNG names `egjax figures --only ONLY --conventions ...` writes (each with its
    `.png.json`), so that the command can refuse to overwrite them before computing."""
    out = []
    if only in ("all", "base"):
        out += ["fig_PV.png", "fig_cauchy.png"]
    if only in ("all", "perturbation"):
        out += [f"fig_{k}_{c}.png" for c in conventions for k in
                ("perturbation1", "perturbation2", "perturbation3", "perturbation4", "modes")]
    if only in ("all", "consistent"):
        out.append("fig_consistent_set.png")
    return out

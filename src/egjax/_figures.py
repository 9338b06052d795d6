"""The paper's perturbation figures (Fig. Perturbation-1..4, mode shapes) in either convention,
and a consistent-model set over ranges where that model bifurcates.

Every panel is computed through `solve_points` (the sweep engine): all points of one convention
go through one chunked, compiled pipeline, modes 2-20 (2-9 and a 32-point path scan with `quick`). Parameters follow the
captions and Section 5.2 (Ro = 1.1, Pbar = -0.001, J_m = 20, beta = 0.1, alpha = 0 unless stated);
where the paper is silent the choice is ours and printed in the panel title. Points whose status
is not ok are left blank and counted in the title, never drawn as numbers.
"""

from __future__ import annotations

import os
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


_plt = pyplot


class _Batch:
    """Collects tagged points, solves them in one go, answers queries by tag."""

    def __init__(self, convention: str):
        self.conv = convention
        self.points: list[dict] = []
        self.tags: list[tuple] = []

    def add(self, tag: tuple, **kw):
        self.tags.append(tag)
        self.points.append(dict(BASE, convention=self.conv, **kw))

    def solve(self, modes, solver, progress):
        self.modes = np.asarray(sorted(modes))
        self.mode, self.ext = solve_points(self.points, self.modes, solver, progress=progress,
                                           desc=f"figures ({self.conv})")

    def sel(self, head: tuple):
        idx = [i for i, t in enumerate(self.tags) if t[: len(head)] == head]
        return idx, [self.tags[i][len(head):] for i in idx]


def _ok(x, status):
    return np.where(status == 0, x, np.nan)


def _map_panel(ax, b: _Batch, head, xs, xlabel, title, logx=False):
    """Critical ratio over (x, m) with the stepped extreme curve (m_cr against x)."""
    idx, _ = b.sel(head)
    R = _ok(b.mode["ratio"][idx], b.mode["status"][idx])
    if np.all(np.isnan(R)):
        ax.text(0.5, 0.5, "no bifurcation for any (x, m)\n" + _why(b, idx), ha="center", va="center",
                transform=ax.transAxes, fontsize=8)
    else:
        pc = ax.pcolormesh(xs, b.modes, R.T, shading="nearest", cmap="viridis")
        ax.figure.colorbar(pc, ax=ax, label="eta/gamma at criticality")
        mcr = np.where(b.ext["extreme_status"][idx] == 0, b.ext["m_cr"][idx], np.nan)
        ax.step(xs, mcr, "r-", where="mid", lw=2, label="m_cr (extreme CGR)")
        ax.legend(fontsize=7, loc="upper right")
    if logx:
        ax.set_xscale("log")
    ax.set_xlabel(xlabel)
    ax.set_ylabel("mode m")
    ax.set_title(title, fontsize=8)


def _why(b: _Batch, idx) -> str:
    codes, counts = np.unique(b.ext["extreme_status"][idx].astype(int), return_counts=True)
    return ", ".join(f"{status_name(c)}: {n}" for c, n in zip(codes, counts, strict=True))


def _curve(ax, b: _Batch, head, xs, label, field="extreme_ratio", transform=None, marker="o-"):
    idx, _ = b.sel(head)
    y = _ok(b.ext[field][idx] if field in b.ext else field(b, idx), b.ext["extreme_status"][idx])
    if transform is not None:
        y = transform(y)
    nbad = int(np.sum(b.ext["extreme_status"][idx] != 0))
    ax.plot(xs, y, marker, ms=3, label=label + (f" ({nbad} not ok)" if nbad else ""))
    if np.all(np.isnan(y)):
        n_empty = sum(1 for line in ax.get_lines() if np.all(np.isnan(line.get_ydata())))
        ax.text(0.02, 0.95 - 0.07 * (n_empty - 1), f"{label}: no extreme CGR ({_why(b, idx)})", fontsize=7,
                transform=ax.transAxes, va="top")
        ax.set_xlim(min(xs), max(xs))
    return y


def _critical_stretch_ratio(b: _Batch, idx):
    """lambda_o/lambda_i at m_cr."""
    out = np.full(len(idx), np.nan)
    for k, i in enumerate(idx):
        if b.ext["extreme_status"][i] == 0:
            j = int(np.argmax(b.modes == b.ext["m_cr"][i]))
            out[k] = b.mode["lambda_o"][i, j] / b.mode["lambda_i"][i, j]
    return out


def _finish(fig, path, title):
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return save_figure(fig, path, dpi=100)


def perturbation_figures(out: str, *, quick: bool = False, conventions: Sequence[str] = ("paper", "consistent"),
                         progress: bool = True, consistent_set: bool = True) -> list[str]:
    """Write Fig. Perturbation-1..4 and mode-shape pictures per convention (PNG files in `out`)."""
    os.makedirs(out, exist_ok=True)
    plt = _plt()
    modes = range(2, 10) if quick else range(2, 21)
    solver = dict(rtol=1e-8, eta_max=20.0, n_scan=32 if quick else 48, chunk=8)
    n = 4 if quick else 16
    Vs = np.unique(np.round(np.concatenate([np.linspace(0.05, 1.0, n), list(PAPER_V.values())]), 12))
    files = []
    for conv in conventions:
        b = _Batch(conv)
        for Gv in GV6:
            for V in Vs:
                b.add(("P1", Gv, V), Gv=Gv, V=V)
        Gvs = np.array([g for g in np.linspace(0.1, 1.9, 7 if quick else 19) if abs(g - 1) > 1e-9])
        for V in (0.2, 0.5, 0.8):
            for Gv in Gvs:
                b.add(("P1g", V, Gv), Gv=Gv, V=V)
        betas = np.linspace(0.1, 1.0, n)
        Jms = np.geomspace(0.02, 50.0, n + 2)
        for Gv in (0.9, 1.1):
            for be in betas:
                b.add(("P2b", Gv, be), Gv=Gv, V=0.1, beta=be)
            for J in Jms:
                b.add(("P2J", Gv, J), Gv=Gv, V=0.1, Jm=J)
            b.add(("P2NH", Gv), Gv=Gv, V=0.1, Jm=float("inf"))
        k = 3 if quick else 7
        Ro_s = np.linspace(1.05, 1.5, k)
        Gv_s = np.array([0.7, 0.9, 1.3]) if quick else np.array([0.5, 0.7, 0.8, 0.9, 1.1, 1.2, 1.3, 1.5])
        be_s, V_s, J_s = np.linspace(0.1, 0.9, k), np.linspace(0.1, 1.0, k), np.geomspace(0.02, 5.0, k)
        for Ro in Ro_s:
            for Gv in Gv_s:
                b.add(("P3d", Ro, Gv), Ro=Ro, Gv=Gv, V=0.6)
            for be in be_s:
                b.add(("P3e", Ro, be), Ro=Ro, Gv=0.9, beta=be)
            for V in V_s:
                b.add(("P3g", Ro, V), Ro=Ro, Gv=1.3, V=V)
        for V in V_s:
            for J in J_s:
                b.add(("P3f", V, J), Gv=1.1, V=V, Jm=J, beta=0.4)
        for Gv in Gv_s:
            for be in be_s:
                b.add(("P3h", Gv, be), Ro=1.4, Gv=Gv, beta=be)
        for J in J_s:
            for be in be_s:
                b.add(("P3i", J, be), Gv=1.1, V=0.4, Jm=J, beta=be)
        alphas = np.linspace(0.0, 0.8, n)
        Ps = np.linspace(-0.02, 0.02, n)
        p4 = dict(beta=0.1, Jm=20.0, Ro=1.2, V=0.4, P=-0.001)
        for a in alphas:
            for Gv in (0.9, 1.1):
                b.add(("P4a", Gv, a), **dict(p4, Gv=Gv, alpha=a))
            for V in (0.2, 0.4, 0.6):
                b.add(("P4b", V, a), **dict(p4, Gv=1.1, V=V, alpha=a))
            for Ro in (1.1, 1.2, 1.3):
                b.add(("P4c", Ro, a), **dict(p4, Gv=1.1, Ro=Ro, alpha=a))
        for P in Ps:
            for Gv in (0.9, 1.1):
                b.add(("P4d", Gv, P), **dict(p4, Gv=Gv, P=P))
            for V in (0.2, 0.4, 0.6):
                b.add(("P4e", V, P), **dict(p4, Gv=1.1, V=V, P=P))
            for Ro in (1.1, 1.2, 1.3):
                b.add(("P4f", Ro, P), **dict(p4, Gv=1.1, Ro=Ro, P=P))
        b.solve(modes, solver, progress)
        tag = f"{conv} convention"
        vnote = "Vbar = potential difference (consistent)" if conv == "consistent" else "paper's Vbar (Eq. 29)"

        # ---- Fig. Perturbation-1
        fig, ax = plt.subplots(3, 3, figsize=(16, 13))
        for j, Gv in enumerate(GV6):
            idx, _ = b.sel(("P1", Gv))
            i_star = idx[int(np.argmin(np.abs(Vs - PAPER_V[Gv])))]
            e = b.ext["extreme_ratio"][i_star]
            star = f"; at Vbar={PAPER_V[Gv]}: " + (f"{e:.5f} (m={int(b.ext['m_cr'][i_star])})" if np.isfinite(e) else
                                                    status_name(b.ext["extreme_status"][i_star]))
            _map_panel(ax.flat[j], b, ("P1", Gv), Vs, "Vbar", f"({'abcdef'[j]}) Gv={Gv}{star}")
        for V in (0.2, 0.5, 0.8):
            _curve(ax[2, 0], b, ("P1g", V), Gvs, f"Vbar={V}")
        ax[2, 0].axvline(1.0, color="k", lw=0.5)
        ax[2, 0].set_xlabel("Gv")
        ax[2, 0].set_title("(g) extreme CGR against Gv", fontsize=8)
        for Gv in GV6[:3]:
            _curve(ax[2, 1], b, ("P1", Gv), Vs, f"Gv={Gv}")
        for Gv in GV6[3:]:
            _curve(ax[2, 2], b, ("P1", Gv), Vs, f"Gv={Gv}")
        ax[2, 1].set_title("(h) area growth: extreme CGR against Vbar", fontsize=8)
        ax[2, 2].set_title("(i) fibre growth: extreme CGR against Vbar", fontsize=8)
        for a in ax[2]:
            a.legend(fontsize=7)
            a.set_ylabel("extreme CGR")
        ax[2, 1].set_xlabel("Vbar")
        ax[2, 2].set_xlabel("Vbar")
        files.append(_finish(fig, os.path.join(out, f"fig_perturbation1_{conv}.png"),
                             f"Fig. Perturbation-1, {tag}: Ro=1.1, Pbar=-0.001, J_m=20, beta=0.1, alpha=0; {vnote}"))

        # ---- Fig. Perturbation-2
        fig, ax = plt.subplots(3, 3, figsize=(16, 13))
        _map_panel(ax[0, 0], b, ("P2b", 0.9), betas, "beta", "(a) Gv=0.9, Vbar=0.1, J_m=20")
        _map_panel(ax[0, 1], b, ("P2b", 1.1), betas, "beta", "(b) Gv=1.1, Vbar=0.1, J_m=20")
        for Gv in (0.9, 1.1):
            _curve(ax[0, 2], b, ("P2b", Gv), betas, f"Gv={Gv}")
        ax[0, 2].set_xlabel("beta")
        ax[0, 2].set_title("(c) extreme CGR against beta", fontsize=8)
        _map_panel(ax[1, 0], b, ("P2J", 0.9), Jms, "J_m", "(d) Gv=0.9, Vbar=0.1, beta=0.1", logx=True)
        _map_panel(ax[1, 1], b, ("P2J", 1.1), Jms, "J_m", "(e) Gv=1.1, Vbar=0.1, beta=0.1", logx=True)
        for Gv, c in ((0.9, "C0"), (1.1, "C1")):
            _curve(ax[1, 2], b, ("P2J", Gv), Jms, f"Gv={Gv}")
            i_nh, _ = b.sel(("P2NH", Gv))
            e_nh = b.ext["extreme_ratio"][i_nh[0]]
            if np.isfinite(e_nh):
                ax[1, 2].axhline(e_nh, color=c, ls="--", lw=0.8, label=f"neo-Hookean, Gv={Gv}")
            _curve(ax[2, 0], b, ("P2J", Gv), Jms, f"Gv={Gv}", transform=lambda y: np.sqrt(1.0 / np.abs(y - 1.0)))
            _curve(ax[2, 1], b, ("P2J", Gv), Jms, f"Gv={Gv}", field=_critical_stretch_ratio)
            idx, _ = b.sel(("P2J", Gv))
            # tau_rr(lambda_o) = 0 on the traction-free outer face (Eq. 27): the ratio is identically 0.
            ax[2, 2].plot(Jms, _ok(np.zeros(len(idx)), b.ext["extreme_status"][idx]), "o-", ms=3, label=f"Gv={Gv}")
        ax[1, 2].set_title("(f) extreme CGR against J_m (dashed: neo-Hookean)", fontsize=8)
        ax[2, 0].set_title("(g) sqrt(1/|CGR - 1|)", fontsize=8)
        ax[2, 1].set_title("(h) [lambda_o/lambda_i] at m_cr", fontsize=8)
        ax[2, 2].set_title("(i) [tau_rr(lambda_o)/tau_rr(lambda_i)]: identically 0 (traction-free outer face, "
                           "Eq. 27)", fontsize=8)
        for a in (ax[1, 2], ax[2, 0], ax[2, 1], ax[2, 2]):
            a.set_xscale("log")
            a.set_xlabel("J_m")
            a.legend(fontsize=7)
        ax[0, 2].legend(fontsize=7)
        files.append(_finish(fig, os.path.join(out, f"fig_perturbation2_{conv}.png"),
                             f"Fig. Perturbation-2, {tag}: Ro=1.1, Pbar=-0.001, alpha=0; {vnote}"))

        # ---- Fig. Perturbation-3 (slices d-i; the modes of the red stars are in the mode-shape figure)
        fig, ax = plt.subplots(2, 3, figsize=(16, 9))
        slices = [("P3d", Ro_s, Gv_s, "Ro", "Gv", "(d) Vbar=0.6"), ("P3e", Ro_s, be_s, "Ro", "beta", "(e) Gv=0.9"),
                  ("P3f", V_s, J_s, "Vbar", "J_m", "(f) beta=0.4, Gv=1.1 (our Gv)"),
                  ("P3g", Ro_s, V_s, "Ro", "Vbar", "(g) Gv=1.3"), ("P3h", Gv_s, be_s, "Gv", "beta", "(h) Ro=1.4"),
                  ("P3i", J_s, be_s, "J_m", "beta", "(i) Vbar=0.4, Gv=1.1 (our Gv)")]
        for a, (h, xs, ys, xl, yl, title) in zip(ax.flat, slices, strict=True):
            idx, _ = b.sel((h,))
            Z = _ok(b.ext["extreme_ratio"][idx], b.ext["extreme_status"][idx]).reshape(len(xs), len(ys))
            M = b.ext["m_cr"][idx].reshape(len(xs), len(ys))
            if np.all(np.isnan(Z)):
                a.text(0.5, 0.5, "no extreme CGR anywhere\n" + _why(b, idx), ha="center", va="center",
                       transform=a.transAxes, fontsize=8)
            else:
                pc = a.pcolormesh(xs, ys, Z.T, shading="nearest", cmap="viridis")
                fig.colorbar(pc, ax=a, label="extreme CGR")
                for i, x in enumerate(xs):
                    for j, y in enumerate(ys):
                        if np.isfinite(Z[i, j]):
                            a.text(x, y, str(int(M[i, j])), ha="center", va="center", fontsize=6, color="w")
            if "J_m" in (xl, yl):
                (a.set_xscale if xl == "J_m" else a.set_yscale)("log")
            a.set_xlabel(xl)
            a.set_ylabel(yl)
            a.set_title(title + " (numbers: m_cr)", fontsize=8)
        files.append(_finish(fig, os.path.join(out, f"fig_perturbation3_{conv}.png"),
                             f"Fig. Perturbation-3 slices, {tag}: defaults Ro=1.1, Vbar=0.8, Pbar=-0.001, J_m=20, "
                             f"beta=0.1, alpha=0; {vnote}"))

        # ---- Fig. Perturbation-4
        fig, ax = plt.subplots(2, 3, figsize=(16, 9))
        for Gv in (0.9, 1.1):
            _curve(ax[0, 0], b, ("P4a", Gv), alphas, f"Gv={Gv}")
            _curve(ax[1, 0], b, ("P4d", Gv), Ps, f"Gv={Gv}")
        for V in (0.2, 0.4, 0.6):
            _curve(ax[0, 1], b, ("P4b", V), alphas, f"Vbar={V}")
            _curve(ax[1, 1], b, ("P4e", V), Ps, f"Vbar={V}")
        for Ro in (1.1, 1.2, 1.3):
            _curve(ax[0, 2], b, ("P4c", Ro), alphas, f"Ro={Ro}")
            _curve(ax[1, 2], b, ("P4f", Ro), Ps, f"Ro={Ro}")
        for j, t in enumerate(("(a) Gv", "(b) Vbar (Gv=1.1)", "(c) Ro (Gv=1.1)")):
            ax[0, j].set_title(t + ": extreme CGR against alpha", fontsize=8)
            ax[0, j].set_xlabel("alpha")
            ax[1, j].set_title("(" + "def"[j] + t[3:] + ": extreme CGR against Pbar", fontsize=8)
            ax[1, j].set_xlabel("Pbar")
        for a in ax.flat:
            a.legend(fontsize=7)
        files.append(_finish(fig, os.path.join(out, f"fig_perturbation4_{conv}.png"),
                             f"Fig. Perturbation-4, {tag}: beta=0.1, J_m=20, Ro=1.2, Vbar=0.4, Pbar=-0.001 unless "
                             f"varied; {vnote}"))
        files.append(mode_shape_figure(os.path.join(out, f"fig_modes_{conv}.png"), b, quick=quick))
    if consistent_set:
        files.append(consistent_figure(os.path.join(out, "fig_consistent_set.png"), quick=quick, progress=progress))
    return files


def _surface(ax, m: int, amp: float, title: str):
    """Sphere perturbed by the axisymmetric mode: r = 1 + amp P_m(cos theta)."""
    from numpy.polynomial import legendre

    th, ph = np.meshgrid(np.linspace(0, np.pi, 120), np.linspace(0, 2 * np.pi, 120))
    Pm = legendre.legval(np.cos(th), [0] * m + [1])
    r = 1.0 + amp * Pm
    x, y, z = r * np.sin(th) * np.cos(ph), r * np.sin(th) * np.sin(ph), r * np.cos(th)
    ax.plot_surface(x, y, z, facecolors=_plt().cm.coolwarm(0.5 + 0.5 * Pm), rstride=2, cstride=2, linewidth=0)
    ax.set_box_aspect((1, 1, 1))
    ax.set_axis_off()
    ax.set_title(title, fontsize=8)


def mode_shape_figure(path: str, b: _Batch, *, quick: bool = False) -> str:
    """3-D pictures of the wrinkled shell at the critical mode of the Section 5.2 cases (panels j-l)."""
    import jax.numpy as jnp

    from ._modes import mode_shape
    from ._scene import make_scene

    plt = _plt()
    fig = plt.figure(figsize=(15, 9))
    for j, Gv in enumerate(GV6):
        idx, tags = b.sel(("P1", Gv))
        Vs = np.array([t[0] for t in tags])
        i = idx[int(np.argmin(np.abs(Vs - PAPER_V[Gv])))]
        ax = fig.add_subplot(2, 3, j + 1, projection="3d")
        if b.ext["extreme_status"][i] != 0:
            ax.text2D(0.5, 0.5, f"Gv={Gv}: {status_name(b.ext['extreme_status'][i])}", ha="center",
                      transform=ax.transAxes)
            ax.set_axis_off()
            continue
        m = int(b.ext["m_cr"][i])
        k = int(np.argmax(b.modes == m))
        p = b.points[i]
        sc = make_scene(**{kk: p[kk] for kk in ("Ro", "P", "V", "Gv", "Jm", "alpha", "beta", "convention")})
        ms = mode_shape(sc, jnp.asarray(b.mode["eta"][i, k]), m, n=21)
        u_o = float(ms.U[-1])  # radial amplitude on the outer face (normalised max |U| = 1)
        _surface(ax, m, 0.08 * np.sign(u_o or 1.0), f"Gv={Gv}, Vbar={p['V']:.2f}: m_cr={m}, "
                 f"eta/gamma={b.mode['ratio'][i, k]:.4f}\nouter/inner radial amplitude {u_o / float(ms.U[0]):.3f}")
    return _finish(fig, path, f"Critical mode shapes (Eq. 60-62), {b.conv} convention, exaggerated amplitude")


def consistent_figure(path: str, *, quick: bool = False, progress: bool = True) -> str:
    """Consistent model where it bifurcates: thick, strongly area-growing shells (Gv 0.05-0.4,
    Ro 1.2-3), without and with voltage (below pull-in) and pressure."""
    plt = _plt()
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
    fig, ax = plt.subplots(1, 3, figsize=(16, 4.8))
    idx, _ = b.sel(("map",))
    Z = _ok(b.ext["extreme_ratio"][idx], b.ext["extreme_status"][idx]).reshape(k, k)
    M = b.ext["m_cr"][idx].reshape(k, k)
    pc = ax[0].pcolormesh(Gvs, Ros, Z.T, shading="nearest", cmap="viridis")
    fig.colorbar(pc, ax=ax[0], label="extreme CGR")
    for i, g in enumerate(Gvs):
        for j, r in enumerate(Ros):
            if np.isfinite(Z[i, j]):
                ax[0].text(g, r, str(int(M[i, j])), ha="center", va="center", fontsize=6, color="w")
    ax[0].set_xlabel("Gv")
    ax[0].set_ylabel("Ro")
    ax[0].set_title(f"(a) no field, Pbar=0, J_m=20 (numbers: m_cr); statuses: {_why(b, idx)}\n"
                    "unloaded: CGR depends on Ro only (scale invariance); blank where Gv >= CGR (never reached)",
                    fontsize=8)
    for Gv in (0.2, 0.3):
        _curve(ax[1], b, ("V", Gv), Vs, f"Gv={Gv}")
        _curve(ax[2], b, ("P", Gv), Ps, f"Gv={Gv}")
    ax[1].set_xlabel("Vbar (potential difference)")
    ax[1].set_title("(b) Ro=2, beta=0.5, Pbar=0, J_m=20", fontsize=8)
    ax[2].set_xlabel("Pbar")
    ax[2].set_title("(c) Ro=2, no field, J_m=20", fontsize=8)
    for a in ax[1:]:
        a.legend(fontsize=7)
        a.set_ylabel("extreme CGR")
    return _finish(fig, path, "Consistent model where it bifurcates (thick shells, strong area growth)")

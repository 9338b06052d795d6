"""The reproduction report (`egjax report`, `docs/reproduction.md`): every number computed here.

`compute()` evaluates what the report states (Section 5.2 in both conventions, the relation
between the two voltages, the misprints' numerical evidence, where the consistent model
bifurcates); `render(data)` writes it as Markdown. `tests/test_docs.py` recomputes it and compares
the numbers with the committed page, so the page cannot drift from the code.
"""

from __future__ import annotations

import math
from concurrent.futures import ThreadPoolExecutor

import jax.numpy as jnp
import numpy as np

from ._api import solve_points
from ._constitutive import elastic_moduli
from ._continuation import base_state
from ._limits import limit_points
from ._records import number
from ._results import STATUS, at_edge, status_name
from ._scene import make_scene
from ._scenes import PAPER_TABLE, SECTION_52 as _SECTION_52
from ._settings import SolverSettings

# the Section 5.2 scene without its convention (each row below names one)
SECTION_52 = {k: v for k, v in _SECTION_52.params.items() if k not in ("convention", "Gv", "V")}
MODES = np.arange(_SECTION_52.modes[0], _SECTION_52.modes[1] + 1)


def _solve(points: list[dict], progress=None) -> list[dict]:
    scenes = [make_scene(**p) for p in points]
    out = solve_points(scenes, MODES, **SolverSettings().solver(scenes), progress=progress)
    rows = []
    for i in range(len(points)):
        st = status_name(out["extreme_result"][i])
        rows.append(dict(ratio=float(out["extreme_ratio"][i]) if st == STATUS.ok else None,
                         m=int(out["extreme_m"][i]) if st == STATUS.ok else None, status=st))
    return rows


def section_52(modes=None, *, eta_max: float = math.inf, progress=None) -> dict:
    """The six rows of Section 5.2 in both conventions (`egjax demo`): `rows`, each with Gv, V, the
    printed ratio and m_cr, and the extreme CGR (ratio, m, status) of the paper convention and of
    the consistent model; `max_relative_deviation` of the paper convention from the printed values.

    One compiled program serves both conventions (`_api.canonical_scene`): the column that starts
    second waits for its build, then the rows of both columns run on the threads, one point per core."""
    modes = MODES if modes is None else modes
    settings = SolverSettings(eta_max=eta_max)

    def column(conv):  # the six rows of one convention: one program, rows on the thread pool
        scenes = [_SECTION_52.scene(Gv=Gv, V=V, convention=conv) for Gv, V, _, _ in PAPER_TABLE]
        return solve_points(scenes, modes, **settings.solver(scenes), progress=progress, share=True)

    with ThreadPoolExecutor(2) as pool:
        paper, consistent = pool.map(column, ("paper", "consistent"))
    rows, worst = [], 0.0
    for i, (Gv, V, cgr, mcr) in enumerate(PAPER_TABLE):
        (rp, mp, sp), (rc, mc, sc) = [(float(c["extreme_ratio"][i]), int(c["extreme_m"][i]),
                                       status_name(c["extreme_result"][i])) for c in (paper, consistent)]
        worst = max(worst, abs(rp - cgr) / cgr)
        rows.append({"Gv": Gv, "V": V, "printed": cgr, "printed_m": mcr,
                     "paper": {"ratio": number(rp), "m": mp, "status": sp,
                               "at_edge": sp == STATUS.ok and at_edge(mp, modes)},
                     "consistent": {"ratio": number(rc), "m": mc if sc == STATUS.ok else None, "status": sc,
                                    "at_edge": sc == STATUS.ok and at_edge(mc, modes)}})
    return dict(rows=rows, max_relative_deviation=worst)


def _pushforward_gap(gamma: float, eta: float, lam_i: float) -> float:
    """max |A0(F) - A0(A)| / max |A0(A)| at the inner face of a grown state: the text below Eq. 43
    pushes the Hessian of Omega forward with F = A G, Eq. 57 holds with the elastic A. (The elastic
    part of Omega suffices to show it; the electric terms are pushed forward the same way.)"""
    sc = make_scene(**SECTION_52, V=0.0, Gv=0.5)
    a = lam_i / eta
    A = jnp.diag(jnp.array([a**-2, a, a]))
    F = A @ jnp.diag(jnp.array([gamma, eta, eta]))
    with_A = elastic_moduli(sc.material, A)  # the elastic part of Omega
    with_F = elastic_moduli(sc.material, A, push=F)
    return float(jnp.max(jnp.abs(with_F - with_A)) / jnp.max(jnp.abs(with_A)))


def compute(progress=None) -> dict:
    """Every number of the report (about a minute on 2 cores from an empty program cache)."""
    paper_pts = [dict(SECTION_52, Gv=Gv, V=V, convention="paper") for Gv, V, _, _ in PAPER_TABLE]
    paper_pts += [dict(SECTION_52, Gv=0.9, V=1.0, convention="paper")]  # the printed Vbar of Gv = 0.9
    paper_pts += [dict(SECTION_52, Gv=0.5, V=0.8, convention="paper", Ro=Ro) for Ro in (1.05, 1.2)]
    cons_pts = [dict(SECTION_52, Gv=Gv, V=V, convention="consistent") for Gv, V, _, _ in PAPER_TABLE]
    cons_pts += [dict(SECTION_52, Gv=Gv, V=SECTION_52["beta"] * V, convention="consistent")
                 for Gv, V, _, _ in PAPER_TABLE]
    thick_V = [dict(Ro=2.0, P=0.0, Jm=20.0, beta=0.5, alpha=0.0, Gv=0.2, V=V, convention="consistent")
               for V in (0.05, 0.1)]
    cons_pts += thick_V
    ros = (1.2, 1.5, 2.0, 3.0)
    mech_pts = [dict(Ro=2.0, P=-0.001, V=0.0, Jm=20.0, beta=0.1, Gv=0.2, convention="consistent")]
    mech_pts += [dict(Ro=Ro, P=0.0, V=0.0, Jm=20.0, beta=0.1, Gv=Gv, convention="consistent")
                 for Ro in ros for Gv in (0.05, 0.1)]
    mech_pts += [dict(Ro=2.0, P=0.0, V=0.0, Jm=20.0, beta=0.5, Gv=0.2, convention="consistent")]
    paper, cons, mech = (_solve(p, progress) for p in (paper_pts, cons_pts, mech_pts))
    n = len(PAPER_TABLE)
    section = []
    for i, (Gv, V, printed, m) in enumerate(PAPER_TABLE):
        section.append(dict(Gv=Gv, V=V, printed=printed, printed_m=m, paper=paper[i], consistent=cons[i],
                            consistent_paper_field=cons[n + i]))

    # The two voltages: for alpha = 0 the consistent state at beta Vbar is the paper's state at Vbar.
    voltages = []
    for alpha, V in ((0.0, 0.5), (0.0, 0.8), (0.5, 0.8)):
        for gamma, eta in ((1.0, 1.0), (1.2, 1.1)):
            common = dict(SECTION_52, alpha=alpha, Gv=0.5)
            sp = base_state(make_scene(**common, V=V, convention="paper"), gamma, eta)
            sc = base_state(make_scene(**common, V=common["beta"] * V, convention="consistent"), gamma, eta)
            voltages.append(dict(alpha=alpha, V_paper=V, V_consistent=common["beta"] * V, gamma=gamma, eta=eta,
                                 lam_paper=float(sp.lam_i), lam_consistent=float(sc.lam_i)))

    # along V the trace sets the voltage itself; the scene's V only makes it electric
    pull_in = limit_points(make_scene(**SECTION_52, V=0.1, Gv=0.5, convention="consistent"), along="V")
    crit = paper[0]  # Gv = 0.5 at its critical state, for the push-forward comparison
    gv05 = [make_scene(**paper_pts[0])]
    out_gv05 = solve_points(gv05, [crit["m"]], **SolverSettings().solver(gv05))
    eta_c, gamma_c, lam_c = (float(out_gv05[k][0, 0]) for k in ("eta", "gamma", "lam_i"))
    misprints = dict(
        gv09_at_printed_V=paper[n], Ro_variants=[dict(Ro=Ro, **paper[n + 1 + k]) for k, Ro in enumerate((1.05, 1.2))],
        pushforward=dict(eta=eta_c, gamma=gamma_c, lam_i=lam_c, gap=_pushforward_gap(gamma_c, eta_c, lam_c)),
    )
    k = 2 * n
    consistent = dict(
        pull_in=[dict(V=p["V"], lambda_i=p["lambda_i"], status=p["status"]) for p in pull_in[:1]],
        thick=dict(no_field=mech[0],
                   with_field=[dict(V=p["V"], **r) for p, r in zip(thick_V, cons[k:k + 2], strict=True)],
                   unloaded_beta05=mech[-1]),
        unloaded=[dict(Ro=Ro, Gv=Gv, **mech[1 + 2 * i + j]) for i, Ro in enumerate(ros)
                  for j, Gv in enumerate((0.05, 0.1))],
    )
    return dict(section=section, voltages=voltages, misprints=misprints, consistent=consistent,
                modes=[int(MODES[0]), int(MODES[-1])])


def _r(row: dict, digits: int = 10) -> str:
    return f"{row['ratio']:.{digits}f} (m = {row['m']})" if row["status"] == STATUS.ok else f"`{row['status']}`"


def render(d: dict) -> str:
    """The report as Markdown (the page `docs/reproduction.md`)."""
    m0, m1 = d["modes"]
    L = ["# Reproduction report", "",
         "<!-- generated by `egjax report --out docs/reproduction.md --force`; do not edit by hand -->", "",
         "Every number on this page is computed by egjax (`egjax report`, module `egjax._report`); "
         "`tests/test_docs.py` recomputes them and compares them with this page. Settings: modes "
         f"{m0}-{m1}, `OuterRiccati(rtol=1e-10)`, roots refined to 1e-11, growth paths to within 1 % of "
         "the eta/gamma asymptote. Why there are two conventions is explained in [Conventions](conventions.md).", "",
         "## Section 5.2: the six extreme critical growth ratios", "",
         f"Ro = 1.1, Pbar = -0.001, J_m = 20, beta = 0.1, alpha = 0 (Gent), modes {m0}-{m1}.", "",
         "| Gv | Vbar | printed (m_cr) | paper convention | absolute deviation | consistent model at Vbar | "
         "consistent model at beta Vbar |", "|---|---|---|---|---|---|---|"]
    worst = worst_rel = 0.0
    for s in d["section"]:
        dev = abs(s["paper"]["ratio"] - s["printed"])
        worst, worst_rel = max(worst, dev), max(worst_rel, dev / s["printed"])
        L.append(f"| {s['Gv']} | {s['V']} | {s['printed']:.5f} ({s['printed_m']}) | {_r(s['paper'])} | "
                 f"{dev:.1e} | {_r(s['consistent'])} | {_r(s['consistent_paper_field'])} |")
    L += ["", f"The paper convention reproduces every printed value to {worst:.1e} absolute, {worst_rel:.1e} "
          "relative (`egjax demo` prints the relative deviation; the printed values have five digits) with the "
          "printed m_cr. The consistent model, which reads Vbar as the potential difference "
          "of the constitutive field, gives the statuses of the last two columns: at the printed Vbar the "
          "shell is beyond its electric pull-in in the rows marked `no_equilibrium`; at the paper's field "
          "(for alpha = 0 the consistent Vbar equal to beta times the paper's, see below) the base state is "
          "the paper's, but with the moduli evaluated at the Eulerian D none of the six settings bifurcates "
          "before the end of its growth path (`no_bifurcation`). So the printed values need both halves of "
          "the paper convention: the voltage of Eq. 29 and the moduli at the Lagrangian D_R.", ""]
    pi = d["consistent"]["pull_in"]
    if pi:
        L += [f"Electric pull-in of the ungrown Section 5.2 shell in the consistent model: Vbar = {pi[0]['V']:.6f} "
              f"at lambda_i = {pi[0]['lambda_i']:.6f} (`egjax limits --along V --Ro 1.1 --beta 0.1 --Jm 20 "
              "--P -0.001`), below the printed voltages 0.8, 0.9 and 0.3.", ""]
    L += ["## The two voltages", "",
          "Eq. 29 defines Vbar as the integral of D_r/epsilon through the thickness (the paper convention); the "
          "constitutive law gives the field E = (alpha b^-1 + beta) D/epsilon, whose integral is the potential "
          "difference (the consistent convention). For alpha = 0 the field is beta D/epsilon, so the consistent "
          "state at Vbar = beta V is the paper's state at V. Inner stretch lambda_i of the base state:", "",
          "| alpha | paper Vbar | consistent Vbar | gamma | eta | lambda_i (paper) | lambda_i (consistent) | "
          "difference |", "|---|---|---|---|---|---|---|---|"]
    for v in d["voltages"]:
        L.append(f"| {v['alpha']} | {v['V_paper']} | {v['V_consistent']:.3f} | {v['gamma']} | {v['eta']} | "
                 f"{v['lam_paper']:.12f} | {v['lam_consistent']:.12f} | "
                 f"{abs(v['lam_paper'] - v['lam_consistent']):.1e} |")
    L += ["", "For alpha = 0 the two agree to round-off; for alpha != 0 they do not (the field then depends on "
          "b, and there is no closed-form relation).", "",
          "## Misprints, and how each was decided", ""]
    mp = d["misprints"]
    g9 = mp["gv09_at_printed_V"]
    pf = mp["pushforward"]
    L += ["1. **Section 5.2, Gv = 0.9: Vbar = 1.0 as printed; 0.9 reproduces the table.** In the paper "
          f"convention Vbar = 1.0 gives {_r(g9)}, Vbar = 0.9 gives {_r(d['section'][2]['paper'])} against the "
          "printed 0.95574 (m = 5). egjax's demo and tests use 0.9.",
          "2. **Ro = 1.1 is not stated in Section 5.2**; of the values tried it is the one that reproduces the table. "
          "For Gv = 0.5, Vbar = 0.8 in the paper convention: "
          + ", ".join(f"Ro = {r['Ro']} gives {_r(r)}" for r in mp["Ro_variants"])
          + f", Ro = 1.1 gives {_r(d['section'][0]['paper'])} (printed 0.57396, m = 4).",
          "3. **Text below Eq. 43: the push-forward with F.** Eq. 57 holds when the Hessian of Omega is pushed "
          "forward with the elastic deformation A (A0_jilk = A_ja A_lb A*_aibk), not with F = A G. At the "
          f"critical state of the Gv = 0.5 row (eta = {pf['eta']:.6f}, gamma = {pf['gamma']:.6f}, lambda_i = "
          f"{pf['lam_i']:.6f}) the largest difference between the two push-forwards at the inner face is "
          f"{pf['gap']:.2f} times the largest modulus (with F the growth enters squared): an O(1) error. egjax uses A; "
          "`tests/test_moduli.py` checks the autodiff moduli against Eq. 57 "
          "in closed form to 1e-12.",
          "4. **Eq. 53, second line: dU/dr Z for Z dU/dr.** Differentiating S = Z U gives S' = Z' U + Z U'; "
          "the printed order does not type-check as a matrix product acting on U, and the Riccati equation "
          "Eq. 54 that follows is the one derived with the correct order. egjax integrates Eq. 54; "
          "`tests/test_reference.py` checks its impedance against an independent integration of the Stroh "
          "system.",
          "5. **Eq. 62, third component: the sign of the Z32 term.** At the traction-free outer face Z U = 0, "
          "and its third row gives r D_r = -(Z31/Z33 + Z32/(Z33 K_uv)) U with K_uv = U/V; the paper prints "
          "+Z32/(Z33 K_uv). egjax's mode shapes never use the formula (the null vector is computed directly); "
          "`tests/test_reference.py::test_mode_shape_by_independent_integration` integrates the Stroh system "
          "from egjax's mode and confirms the corrected sign (the printed one is off by more than 1 %).", "",
          "## Where the consistent model bifurcates", "",
          "Thin shells at the paper's parameters do not wrinkle in the consistent model; thick shells under "
          "strong area growth (small Gv) do. Unloaded (P = V = 0) the problem is scale invariant: the state "
          "depends on eta/gamma only, so the critical ratio is a property of Ro alone, reached by every "
          "growth path whose asymptote Gv lies below it (two values of Gv give the same ratio):", "",
          "| Ro | Gv | extreme CGR (m_cr) |", "|---|---|---|"]
    for u in d["consistent"]["unloaded"]:
        L.append(f"| {u['Ro']} | {u['Gv']} | {_r(u)} |")
    th = d["consistent"]["thick"]
    L += ["", f"Ro = 2, Gv = 0.2, J_m = 20: with Pbar = -0.001 and no field {_r(th['no_field'])} "
          "(`egjax cgr --Gv 0.2 --Ro 2 --V 0 --modes 2-12`); with beta = 0.5, Pbar = 0: unloaded "
          f"{_r(th['unloaded_beta05'])}, "
          + ", ".join(f"Vbar = {w['V']}: {_r(w)}" for w in th["with_field"])
          + ". The no-field case (m = 8) is one of the critical states that `tests/test_reference.py` checks "
          "against the independent NumPy/SciPy reference model.", ""]
    return "\n".join(L)


def main(argv=None) -> int:  # python -m egjax._report [OUT]
    import sys

    argv = sys.argv[1:] if argv is None else argv
    text = render(compute())
    if argv:
        with open(argv[0], "w") as f:
            f.write(text)
    else:
        print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

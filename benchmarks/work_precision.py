"""Work-precision chart: error of the critical ratio against wall time per critical solve.

    python benchmarks/work_precision.py [--quick | --replot]

For each method (the tabulated Riccati method at three table sizes; the outer Riccati with three
Diffrax solvers) and rtol from 1e-3
to 1e-12: the error |ratio - ref| / ref of one mode's critical ratio, and the best-of-3 wall time
of one critical solve (scan + refinement, `critical_modes` for one mode) after compilation.
Tolerances are JAX arrays, so each (method, solver, scene structure) compiles once.
Reference: the lambda-form Riccati (Eq. 54, a different coordinate from the default) with Dopri8
at rtol 1e-13; the orthonormal frame at 1e-13 is reported alongside as a check of the reference.
Writes benchmarks/results/work_precision.csv and .png.
"""

import csv
import functools
import os
import sys
import time

import diffrax
import jax
import jax.numpy as jnp

import egjax
from egjax._api import critical_modes

QUICK = "--quick" in sys.argv
HERE = os.path.dirname(os.path.abspath(__file__))
SCENES = {
    "easy: paper Sec. 5.2, Gv=0.5, Vbar=0.8, m=4": (
        egjax.make_scene(Ro=1.1, P=-0.001, V=0.8, Gv=0.5, Jm=20.0, beta=0.1, convention="paper"), 4),
    "high m: Ro=2, Gv=0.2, J_m=20, m=40": (egjax.make_scene(Ro=2.0, P=-0.001, V=0.0, Gv=0.2, Jm=20.0), 40),
    "thick: Ro=3, Gv=0.2, J_m=20, m=8 (inner-start pole)": (
        egjax.make_scene(Ro=3.0, P=-0.001, V=0.0, Gv=0.2, Jm=20.0), 8),
}
VARIANTS = {
    "TabulatedRiccati/Dopri8, 17 nodes (default, thin)": (functools.partial(egjax.TabulatedRiccati, nodes=17),
                                                         diffrax.Dopri8()),
    "TabulatedRiccati/Dopri8, 33 nodes (default, Ro > 1.3)": (functools.partial(egjax.TabulatedRiccati, nodes=33),
                                                             diffrax.Dopri8()),
    "TabulatedRiccati/Dopri8, 65 nodes": (functools.partial(egjax.TabulatedRiccati, nodes=65), diffrax.Dopri8()),
    "OuterRiccati/Tsit5": (egjax.OuterRiccati, diffrax.Tsit5()),
    "OuterRiccati/Dopri8 (reference method)": (egjax.OuterRiccati, diffrax.Dopri8()),
    "OuterRiccati/Kvaerno5": (egjax.OuterRiccati, diffrax.Kvaerno5()),
    "InnerRiccati/Tsit5": (egjax.InnerRiccati, diffrax.Tsit5()),
    "LambdaRiccati/Tsit5": (egjax.LambdaRiccati, diffrax.Tsit5()),
    "DeterminantShooting/Tsit5": (egjax.DeterminantShooting, diffrax.Tsit5()),
    "OuterOrthonormal/Tsit5": (egjax.OuterOrthonormal, diffrax.Tsit5()),
}
RTOLS = [1e-3, 1e-5, 1e-7, 1e-9, 1e-11] if QUICK else [10.0**-k for k in range(3, 13)]

_F = {}


def solver_fn(cls, solver):
    key = (cls, type(solver)) if isinstance(cls, type) else (cls.func, tuple(cls.keywords.items()), type(solver))
    if key not in _F:
        def f(scene, m, rtol):
            meth = cls(solver=solver, rtol=rtol, scan_rtol=jnp.maximum(rtol, 1e-6), max_steps=16384)
            c = critical_modes(scene, m, method=meth, eta_max=20.0, rtol=rtol / 10)
            return c.ratio[0], c.result[0]

        _F[key] = jax.jit(f)
    return _F[key]


def run(cls, solver, scene, m, rtol, repeat=3):
    f = solver_fn(cls, solver)
    args = (scene, jnp.asarray([m]), jnp.asarray(rtol))
    r, code = jax.block_until_ready(f(*args))
    ts = []
    for _ in range(repeat):
        t = time.perf_counter()
        jax.block_until_ready(f(*args))
        ts.append(time.perf_counter() - t)
    return float(r), int(code), min(ts)


def main():
    rows = []
    refs = {}
    for sname, (scene, m) in SCENES.items():
        ref, code, _ = run(egjax.LambdaRiccati, diffrax.Dopri8(), scene, m, 1e-13, repeat=1)
        check, ccode, _ = run(egjax.OuterOrthonormal, diffrax.Dopri8(), scene, m, 1e-13, repeat=1)
        assert code == 0, (sname, egjax.status_name(code))
        refs[sname] = ref
        agree = abs(check - ref) / ref if ccode == 0 else float("nan")
        print(f"{sname}: reference {ref:.14f}; orthonormal/Dopri8 1e-13 {egjax.status_name(ccode)}, "
              f"relative difference {agree:.1e}", flush=True)
        for vname, (cls, solver) in VARIANTS.items():
            t0 = time.perf_counter()
            for rtol in RTOLS:
                r, code, t = run(cls, solver, scene, m, rtol)
                err = abs(r - ref) / ref if code == 0 else float("nan")
                rows.append(dict(scene=sname, variant=vname, rtol=rtol, status=egjax.status_name(code), error=err,
                                 seconds=t, ratio=r, reference=ref))
            print(f"  {vname:<30} done in {time.perf_counter() - t0:.0f} s (incl. compile): "
                  + " ".join(f"{row['error']:.0e}" if row["status"] == "ok" else row["status"][:6]
                             for row in rows[-len(RTOLS):]), flush=True)
    os.makedirs(os.path.join(HERE, "results"), exist_ok=True)
    with open(os.path.join(HERE, "results", "work_precision.csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    plot(rows)


def plot(rows):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(18, 6))
    for ax, sname in zip(axes, SCENES, strict=True):
        for k, vname in enumerate(VARIANTS):
            rs = [r for r in rows if r["scene"] == sname and r["variant"] == vname]
            ok = [r for r in rs if r["status"] == "ok"]
            nbad = len(rs) - len(ok)
            bad = sorted({r["status"] for r in rs if r["status"] != "ok"})
            label = vname + (f" ({nbad}/{len(rs)} not ok: {', '.join(bad)})" if nbad else "")
            if ok:
                ax.loglog([r["seconds"] for r in ok], [max(r["error"], 1e-16) for r in ok], "o-", ms=4,
                          label=label, color=f"C{k}")
                for r in ok:
                    ax.annotate(f"{r['rtol']:.0e}", (r["seconds"], max(r["error"], 1e-16)), fontsize=5, color=f"C{k}")
            else:
                ax.plot([], [], "x", color=f"C{k}", label=label)
        ax.set_xlabel("wall time per critical solve [s] (after compilation)")
        ax.set_ylabel("relative error of eta/gamma")
        ax.set_title(sname, fontsize=9)
        ax.legend(fontsize=6)
        ax.grid(True, which="both", lw=0.3)
    fig.suptitle(f"Work-precision, {jax.devices()[0].platform.upper()} ({os.cpu_count()} cores), "
                 "labels: rtol; reference: LambdaRiccati/Dopri8 at 1e-13")
    fig.tight_layout()
    fig.savefig(os.path.join(HERE, "results", "work_precision.png"), dpi=150)


if __name__ == "__main__":
    if "--replot" in sys.argv:  # redraw the chart from the committed CSV
        with open(os.path.join(HERE, "results", "work_precision.csv")) as f:
            rows = [dict(r, rtol=float(r["rtol"]), error=float(r["error"]), seconds=float(r["seconds"]))
                    for r in csv.DictReader(f)]
        plot(rows)
    else:
        main()

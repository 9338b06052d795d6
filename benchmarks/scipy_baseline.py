"""A NumPy/SciPy implementation of egjax's method: the speed baseline of the benchmarks.

What a careful researcher would write by hand, with the same numerics as egjax:

- base state: brentq on the pressure integral of Eq. 27 (scipy.integrate.quad in ln R), field
  constant from Eq. 29 (paper) or from V = int E_r dr (consistent), closed-form Gent stresses;
- moduli: Eq. 57 in closed form; Stroh matrix Eq. A1-A2 written as C0 + kappa C1 + kappa^2 C2 and
  evaluated for all modes at once (NumPy broadcasting);
- impedance: the outer-start Riccati equation in ln R (Z(r_o) = 0, residual det(Z(r_i) - Z_i)),
  solve_ivp with DOP853 (the Dormand-Prince 8 family of egjax's default), **all modes in one ODE**
  in the strongest variant (`--mode-by-mode` integrates one mode at a time);
- search: the same grid (48 points to within 1 % of the eta/gamma asymptote, uniform in
  log(x + 0.1), x = (eta/gamma - Gv)/(1 - Gv)), the same scan tolerance
  (1e-6), the same validity rule (|Z| > 1e2 (1 + |P|)(1 + kappa^2) is a pole), the first sign
  change, then brentq at the Riccati tolerance with the root to rtol/10 (min 1e-10);
- sensitivity: central differences (h = 1e-4 |x|), each perturbed root by brentq in a bracket of
  +-1e-3 around the unperturbed one.

Jobs (the same as `bench_latency.py`'s egjax commands; scenes and grids from `jobs.py`):

    python benchmarks/scipy_baseline.py demo|cgr|map|sensitivity|sweep|sweep1000|base [--mode-by-mode]
        [--voltages K] [--points K]

prints one JSON line (results and seconds). `--voltages K` runs only K of the map's 20 voltages
(evenly spaced) and reports the time per voltage too, for the slow mode-by-mode variant; `--points
K` likewise runs K evenly spaced points of a sweep (the 1000-point sweep takes ~15 minutes whole).
"""

from __future__ import annotations

import argparse
import json
import math
import time

T_START = time.perf_counter()

import jobs  # noqa: E402 - after T_START: the import time is measured
import numpy as np  # noqa: E402 - (the same)
import scipy.integrate as si  # noqa: E402 - (the same)
import scipy.optimize as so  # noqa: E402 - (the same)

OK, NO_EQ, NO_BIF, BLOWUP, ROOT_FAILED = "ok", "no_equilibrium", "no_bifurcation", "riccati_blowup", "root_failed"


class Shell:
    def __init__(self, Ro=1.1, P=-0.001, V=0.8, Gv=0.5, Jm=20.0, alpha=0.0, beta=0.1, convention="paper"):
        self.Ro, self.P, self.V, self.Gv, self.Jm = Ro, P, V, Gv, Jm
        self.alpha, self.beta, self.conv = alpha, beta, convention

    def W(self, I1):
        x = 1.0 - (I1 - 3.0) / self.Jm
        return 0.5 / x, 0.5 / (self.Jm * x * x)

    def gamma(self, e):
        return (e - 1.0) / self.Gv + 1.0

    # ---------------------------------------------------------------- base state
    def kin(self, R, li, g, e):
        Jg = g * e * e
        r = np.cbrt(li**3 + Jg * (R**3 - 1.0))
        return r, r / R, Jg

    def c_of(self, li, g, e, V):
        Jg = g * e * e
        ro = np.cbrt(li**3 + Jg * (self.Ro**3 - 1.0))
        if self.conv == "paper":
            return V * (self.Ro - 1) / (1 / li - 1 / ro)

        def f(t):
            r, lam, _ = self.kin(np.exp(t), li, g, e)
            a = lam / e
            return (self.alpha * a**4 + self.beta) / r**2 * r * Jg / lam**3

        return V * (self.Ro - 1) / si.quad(f, 0.0, np.log(self.Ro), epsabs=0, epsrel=1e-13)[0]

    def hoop(self, R, li, g, e, c):
        r, lam, Jg = self.kin(R, li, g, e)
        a = lam / e
        W1, _ = self.W(a**-4 + 2 * a * a)
        return 2 * W1 * (a * a - a**-4) - self.beta * (c / r**2) ** 2, Jg / lam**3

    def pressure(self, li, g, e, V):
        ro = np.cbrt(li**3 + g * e * e * (self.Ro**3 - 1.0))
        for a in (li / e, ro / self.Ro / e):
            if a**-4 + 2 * a * a - 3 >= self.Jm:
                return np.nan
        c = self.c_of(li, g, e, V)

        def f(t):
            h, dl = self.hoop(np.exp(t), li, g, e, c)
            return 2 * h * dl

        return si.quad(f, 0, np.log(self.Ro), epsabs=1e-14, epsrel=1e-13)[0]

    def base(self, g, e, V, guess, P=None):
        """lambda_i near `guess`, or NaN (no equilibrium bracketed within 15 %)."""
        P = self.P if P is None else P
        f = lambda li: self.pressure(li, g, e, V) - P
        lo, hi = guess * 0.99, guess * 1.01
        for _ in range(14):
            flo, fhi = f(lo), f(hi)
            if np.isfinite(flo) and np.isfinite(fhi) and flo * fhi <= 0:
                return so.brentq(f, lo, hi, xtol=1e-14, rtol=1e-13)
            lo, hi = lo * 0.99, hi * 1.01
        return np.nan

    def follow(self, g, e, V, steps=8):
        """Load ramp at gamma = eta = 1, then growth, `steps` brentq solves each (like egjax)."""
        li = 1.0
        for s in np.linspace(0, 1, steps + 1)[1:]:
            li = self.base(1.0, 1.0, V * s, li, P=self.P * s)
            if not np.isfinite(li):
                return np.nan
        for s in np.linspace(0, 1, steps + 1)[1:]:
            gs, es = 1 + s * (g - 1), 1 + s * (e - 1)
            li = self.base(gs, es, V, li * es / (1 + (s - 1 / steps) * (e - 1)))
            if not np.isfinite(li):
                return np.nan
        return li

    def profile(self, li, g, e, V, n=11):
        c = self.c_of(li, g, e, V)
        R = np.linspace(1.0, self.Ro, n)
        tau = [-self.P + si.quad(lambda t: 2 * np.prod(self.hoop(np.exp(t), li, g, e, c)), 0, np.log(Rk),
                                 epsabs=1e-14, epsrel=1e-13)[0] for Rk in R]
        return R, np.array(tau)

    # ---------------------------------------------------------------- Stroh matrix, all modes
    def coefficients(self, R, li, g, e, c, tau):
        r, lam, Jg = self.kin(R, li, g, e)
        a = lam / e
        b = np.array([a**-4, a * a, a * a])
        W1, W11 = self.W(b.sum())
        D1 = c / r**2 * (lam * lam if self.conv == "paper" else 1.0)
        be = self.beta
        A1111 = 4 * W11 * b[0] ** 2 + 2 * W1 * b[0] + be * D1 * D1
        A1122 = 4 * W11 * b[0] * b[1]
        A2222 = 4 * W11 * b[1] ** 2 + 2 * W1 * b[1]
        A2233 = 4 * W11 * b[1] * b[2]
        A1212 = 2 * W1 * b[0] + be * D1 * D1
        A2121 = 2 * W1 * b[1]
        G122, G221, G111 = be * D1, 0.0, 2 * be * D1
        K11, K22 = self.alpha * a**4 + be, self.alpha * a**-2 + be
        rho = G122 / K22
        w = A1212 - G122**2 / K22
        s = A2121 - G122**2 / K22
        q = A1212 - tau
        Lam = 2 * A1111 - 4 * A1122 + A2222 + A2233 + 3 * q
        Dl = 2 * A1122 - A1111 - A2222 - 2 * q
        Up = A2222 - A2233 + q
        T = G221 - G111
        d = (w - tau) ** 2 / w
        C = np.zeros((3, 6, 6))
        C[0] = [[-2, 0, 0, 0, 0, 0], [0, (w - tau) / w, 0, 0, 1 / w, 0], [0, 0, -1, 0, 0, 0],
                [2 * Lam, 0, 2 * T, 1, 0, 0], [0, -(Up - s + d), 0, 0, (tau - 2 * w) / w, 0],
                [-2 * T, 0, -K11, 0, 0, 0]]
        C[1] = [[0, 1, 0, 0, 0, 0], [(tau - w) / w, 0, 0, 0, 0, rho / w], [0, tau * rho / w, 0, 0, -rho / w, 0],
                [0, d - s - Lam, 0, 0, (w - tau) / w, 0], [d - s - Lam, 0, -T, -1, 0, tau * rho / w],
                [0, T, 0, 0, 0, 0]]
        C[2] = [[0, 0, 0, 0, 0, 0], [0, 0, 0, 0, 0, 0], [-tau * rho / w, 0, 0, 0, 0, -rho * rho / w - 1 / K22],
                [s - d, 0, 0, 0, 0, -tau * rho / w], [0, -Dl, 0, 0, 0, 0], [0, 0, 0, 0, 0, 0]]
        return C, Jg / lam**3

    def residual(self, li, g, e, V, modes, rtol):
        """det(Z(r_i) - Z_i) per mode (NaN where Z blew up or the solve failed)."""
        modes = np.asarray(modes, float)
        k = np.sqrt(modes * (modes + 1))[:, None, None]
        M = modes.size
        c = self.c_of(li, g, e, V)
        bound = 1e2 * (1 + abs(self.P)) * (1 + k[:, 0, 0] ** 2)

        def f(t, y):
            Z = y[:-1].reshape(M, 3, 3)
            C, dl = self.coefficients(np.exp(t), li, g, e, c, y[-1])
            G = C[0] + k * (C[1] + k * C[2])
            G11, G12, G21, G22 = G[:, :3, :3], G[:, :3, 3:], G[:, 3:, :3], G[:, 3:, 3:]
            dZ = G21 + G22 @ Z - Z @ G11 - Z @ G12 @ Z
            frozen = np.abs(Z).max(axis=(1, 2)) > bound
            dZ[frozen] = 0.0
            h, _ = self.hoop(np.exp(t), li, g, e, c)
            return np.concatenate([(dl * dZ).ravel(), [dl * 2 * h]])

        sol = si.solve_ivp(f, (np.log(self.Ro), 0.0), np.zeros(9 * M + 1), method="DOP853", rtol=rtol,
                           atol=rtol * 1e-2)
        Z = sol.y[:-1, -1].reshape(M, 3, 3)
        P = self.P
        Zi = np.zeros((M, 3, 3))
        Zi[:, 0, 0], Zi[:, 0, 1], Zi[:, 1, 0], Zi[:, 1, 1] = -2 * P, P * k[:, 0, 0], P * k[:, 0, 0], -P
        det = np.linalg.det(Z - Zi)
        bad = (np.abs(Z).max(axis=(1, 2)) > bound) | (not sol.success) | ~np.isfinite(det)
        return np.where(bad, np.nan, det)

    # ---------------------------------------------------------------- the search
    def grid(self, n=48, eta_max=math.inf, c=0.1, margin=0.01):
        """egjax's grid (`GrowthSearch.grid`): x = (eta/gamma - Gv)/(1 - Gv) from 1 down to
        d = margin * s, s = min(Gv, |1 - Gv|)/|1 - Gv| (within margin * min(Gv, |1 - Gv|) of the
        asymptote Gv; or to eta_max), uniform in log(x + c s)."""
        s = min(self.Gv, abs(1 - self.Gv)) / abs(1 - self.Gv)
        d = margin * s
        eta_end = min(eta_max, (self.Gv + d * (1 - self.Gv)) / d)
        x_end = (eta_end / self.gamma(eta_end) - self.Gv) / (1 - self.Gv)
        c = c * s
        x = (1 + c) * ((x_end + c) / (1 + c)) ** np.linspace(0, 1, n) - c
        rho = self.Gv + x * (1 - self.Gv)
        etas = rho * (1 - self.Gv) / (rho - self.Gv)
        etas[0], etas[-1] = 1.0, eta_end
        return etas

    def critical(self, V, modes, rtol=1e-10, scan_rtol=1e-6, joint=True, eta_max=math.inf):
        """Per mode: (status, eta/gamma). All modes in one scan ODE when `joint`."""
        modes = list(modes)
        if not joint:
            return [self.critical(V, [m], rtol, scan_rtol, True, eta_max)[0] for m in modes]
        root_rtol = min(rtol, 1e-9) / 10
        out = {}
        li = self.follow(1.0, 1.0, V)
        if not np.isfinite(li):
            return [(NO_EQ, np.nan)] * len(modes)
        etas = self.grid(eta_max=eta_max)
        prev, e_prev = None, 1.0
        todo = list(modes)
        brackets = {}
        for e in etas:
            g = self.gamma(e)
            li_new = self.base(g, e, V, li * e / e_prev)
            if not np.isfinite(li_new):
                for m in todo:
                    out[m] = (NO_EQ, np.nan)
                todo = []
                break
            r = self.residual(li_new, g, e, V, todo, scan_rtol)
            keep = []
            for j, m in enumerate(todo):
                if not np.isfinite(r[j]):
                    out[m] = (BLOWUP, np.nan)
                elif prev is not None and prev[m] * r[j] <= 0:
                    brackets[m] = (e_prev, e, li, li_new)
                else:
                    keep.append(m)
            prev = {m: r[j] for j, m in enumerate(todo)}
            todo = keep
            li, e_prev = li_new, e
            if not todo:
                break
        for m in todo:
            out[m] = (NO_BIF, np.nan)
        for m, (e0, e1, l0, l1) in brackets.items():
            def f(x, m=m, e0=e0, e1=e1, l0=l0, l1=l1):
                lx = self.base(self.gamma(x), x, V, l0 + (l1 - l0) * (x - e0) / (e1 - e0))
                return self.residual(lx, self.gamma(x), x, V, [m], rtol)[0]

            try:
                eta = so.brentq(f, e0, e1, xtol=1e-14, rtol=max(root_rtol, 4e-16))
                out[m] = (OK, eta / self.gamma(eta))
            except ValueError:  # no sign change at the tight tolerance / NaN inside
                out[m] = (ROOT_FAILED, np.nan)
        return [out[m] for m in modes]

    def extreme(self, res, modes):
        ok = [(r, m) for (s, r), m in zip(res, modes, strict=True) if s == OK]
        if any(s in (BLOWUP, ROOT_FAILED) for s, _ in res):
            return None, None
        if not ok:
            return None, None
        r, m = (max if self.Gv < 1 else min)(ok)
        return r, m


PAPER = jobs.PAPER
MAP_V = jobs.MAP["V"]


def job(name, joint=True, voltages=None, points=None):
    res = {}
    if name == "demo":
        modes = range(2, 13)
        table = []
        for Gv, V in PAPER:
            row = {}
            for conv in ("paper", "consistent"):
                sh = Shell(Gv=Gv, V=V, convention=conv)
                c = sh.critical(V, modes, joint=joint)
                row[conv] = dict(ratio=sh.extreme(c, modes)[0], m=sh.extreme(c, modes)[1],
                                 statuses=sorted({s for s, _ in c}))
            table.append(row)
        res["table"] = table
    elif name == "cgr":
        j = jobs.CGR
        sh = Shell(Gv=j["Gv"], V=j["V"], convention=j["convention"])
        c = sh.critical(j["V"], j["modes"], rtol=j["rtol"], joint=joint)
        res.update(ratios=[r for _, r in c], statuses=[s for s, _ in c])
    elif name == "map":
        j = jobs.MAP
        idx = range(20) if voltages is None else np.unique(np.round(np.linspace(0, 19, voltages)).astype(int))
        rows = []
        for i in idx:
            sh = Shell(Gv=j["Gv"], V=MAP_V[i], convention=j["convention"])
            c = sh.critical(MAP_V[i], j["modes"], rtol=j["rtol"], joint=joint)
            rows.append(dict(i=int(i), ratios=[r for _, r in c], statuses=[s for s, _ in c]))
        res["rows"] = rows
    elif name == "sensitivity":
        base = dict(Gv=0.5, V=0.8, convention="paper", beta=0.1, Jm=20.0, alpha=0.0, P=-0.001, Ro=1.1)
        sh = Shell(**base)
        ((_, r0),) = sh.critical(0.8, [4])
        eta0 = r0 * (1 - sh.Gv) / (r0 - sh.Gv)
        grad = {}
        for k in ("beta", "Jm", "alpha", "V", "P", "Ro"):
            h = 1e-5 if k == "P" else 1e-4 * max(1.0, abs(base[k]))
            vals = []
            for sgn in (1, -1):
                p = dict(base, **{k: base[k] + sgn * h})
                s2 = Shell(**p)
                li0 = s2.follow(s2.gamma(eta0 * (1 - 1e-3)), eta0 * (1 - 1e-3), p["V"])

                def f(x, s2=s2, p=p, li0=li0):
                    lx = s2.base(s2.gamma(x), x, p["V"], li0 * x / (eta0 * (1 - 1e-3)))
                    return s2.residual(lx, s2.gamma(x), x, p["V"], [4], 1e-10)[0]

                eta = so.brentq(f, eta0 * (1 - 1e-3), eta0 * (1 + 1e-3), xtol=1e-14, rtol=1e-11)
                vals.append(eta / s2.gamma(eta))
            grad[k] = (vals[0] - vals[1]) / (2 * h)
        res.update(ratio=r0, grad=grad)
    elif name in jobs.SWEEPS:
        j = jobs.SWEEPS[name]
        grid = jobs.sweep_points(j)
        idx = range(len(grid)) if points is None else np.unique(np.round(np.linspace(0, len(grid) - 1, points)))
        pts = []
        for i in idx:
            Gv, V = grid[int(i)]
            sh = Shell(Gv=Gv, V=V, convention=j["convention"])
            c = sh.critical(V, j["modes"], rtol=j["rtol"], joint=joint)
            pts.append(dict(i=int(i), Gv=Gv, V=V, ratios=[r for _, r in c], statuses=[s for s, _ in c]))
        res["points"] = pts
        res["points_of"] = len(grid)
    elif name == "base":
        sh = Shell(Ro=1.5, P=0.05, V=0.05, Jm=20.0, beta=0.1, convention="consistent")
        li = sh.follow(1.2, 1.1, 0.05)
        R, tau = sh.profile(li, 1.2, 1.1, 0.05)
        res.update(lambda_i=li, tau_rr=tau.tolist())
    else:
        raise SystemExit(f"unknown job {name}")
    res["seconds_in_process"] = time.perf_counter() - T_START
    return res


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("job")
    ap.add_argument("--mode-by-mode", action="store_true")
    ap.add_argument("--voltages", type=int, default=None)
    ap.add_argument("--points", type=int, default=None)
    a = ap.parse_args()
    out = job(a.job, joint=not a.mode_by_mode, voltages=a.voltages, points=a.points)
    print(json.dumps(out, default=lambda x: None if (isinstance(x, float) and math.isnan(x)) else float(x)))

"""A straightforward NumPy/SciPy implementation of the same method, as the speed baseline.

Paper convention only (the benchmark scene): base state by brentq on the closed-form pressure
integral (scipy.integrate.quad in ln R), outer-face Riccati by solve_ivp (RK45) with closed-form
moduli (Eq. 57 at D_R), same eta grid as egjax, first sign change, brentq refinement. Mode by mode.
"""

from __future__ import annotations

import numpy as np
import scipy.integrate as si
import scipy.optimize as so


class Baseline:
    def __init__(self, Ro, P, Gv, Jm, beta, rtol=1e-8):
        self.Ro, self.P, self.Gv, self.Jm, self.beta, self.rtol = Ro, P, Gv, Jm, beta, rtol

    def W(self, I1):
        x = 1 - (I1 - 3) / self.Jm
        return 0.5 / x, 0.5 / (self.Jm * x**2)

    def kin(self, R, li, g, e):
        Jg = g * e * e
        r = np.cbrt(li**3 + Jg * (R**3 - 1))
        return r, r / R, Jg

    def c_of(self, li, g, e, V):
        _, _, Jg = self.kin(1.0, li, g, e)
        ro = np.cbrt(li**3 + Jg * (self.Ro**3 - 1))
        return V * (self.Ro - 1) / (1 / li - 1 / ro)

    def hoop(self, R, li, g, e, c):
        r, lam, Jg = self.kin(R, li, g, e)
        a = lam / e
        W1, _ = self.W(a**-4 + 2 * a * a)
        return 2 * W1 * (a * a - a**-4) - self.beta * (c / r**2) ** 2, Jg / lam**3

    def pressure(self, li, g, e, V):
        c = self.c_of(li, g, e, V)

        def f(t):
            h, dl = self.hoop(np.exp(t), li, g, e, c)
            return 2 * h * dl

        return si.quad(f, 0, np.log(self.Ro), epsabs=1e-13, epsrel=1e-12)[0]

    def base(self, g, e, V, guess):
        f = lambda li: self.pressure(li, g, e, V) - self.P  # noqa: E731
        lo, hi = guess * 0.97, guess * 1.03
        while f(lo) * f(hi) > 0:
            lo, hi = lo * 0.97, hi * 1.03
        return so.brentq(f, lo, hi, xtol=1e-14, rtol=1e-13)

    def stroh(self, R, li, g, e, c, tau, k):
        r, lam, Jg = self.kin(R, li, g, e)
        a = lam / e
        b = np.array([a**-4, a * a, a * a])
        W1, W11 = self.W(b.sum())
        D1 = c / r**2 * lam**2  # paper convention: D_R in place of D
        be = self.beta
        # Eq. 57 components needed by Eq. A2 (index 1 = r, 2 = theta, 3 = phi).
        A1111 = 4 * W11 * b[0] ** 2 + 2 * W1 * b[0] + be * D1 * D1
        A1122 = 4 * W11 * b[0] * b[1]
        A2222 = 4 * W11 * b[1] ** 2 + 2 * W1 * b[1]
        A2233 = 4 * W11 * b[1] * b[2]
        A1212 = 2 * W1 * b[0] + be * D1 * D1
        A2121 = 2 * W1 * b[1]
        A1221 = 0.0
        G122, G221, G111, K11, K22 = be * D1, 0.0, 2 * be * D1, be, be
        rho = G122 / K22
        w = A1212 - G122**2 / K22
        s = A2121 - G122**2 / K22
        q = A1212 - A1221 - tau
        Lam = 2 * A1111 - 4 * A1122 + A2222 + A2233 + 3 * q
        Dl = 2 * A1122 - A1111 - A2222 - 2 * q
        Up = A2222 - A2233 + q
        T = G221 - G111
        d = (w - tau) ** 2 / w
        G11 = np.array([[-2, k, 0], [(tau - w) * k / w, (w - tau) / w, 0], [-tau * rho * k * k / w, tau * rho * k / w, -1]])
        G12 = np.array([[0, 0, 0], [0, 1 / w, rho * k / w], [0, -rho * k / w, (-rho * rho / w - 1 / K22) * k * k]])
        G21 = np.array([[(s - d) * k * k + 2 * Lam, (d - s - Lam) * k, 2 * T], [(d - s - Lam) * k, -(k * k * Dl + Up - s + d), -k * T],
                        [-2 * T, k * T, -K11]])
        G22 = np.array([[1, (w - tau) * k / w, -tau * rho * k * k / w], [-k, (tau - 2 * w) / w, tau * k * rho / w], [0, 0, 0]])
        return G11, G12, G21, G22

    def residual(self, li, g, e, V, m):
        k = np.sqrt(m * (m + 1.0))
        c = self.c_of(li, g, e, V)

        def f(t, y):
            Z = y[:9].reshape(3, 3)
            G11, G12, G21, G22 = self.stroh(np.exp(t), li, g, e, c, y[9], k)
            h, dl = self.hoop(np.exp(t), li, g, e, c)
            dZ = G21 + G22 @ Z - Z @ G11 - Z @ G12 @ Z
            return np.concatenate([dl * dZ.ravel(), [dl * 2 * h]])

        sol = si.solve_ivp(f, (np.log(self.Ro), 0.0), np.zeros(10), method="RK45", rtol=self.rtol, atol=self.rtol * 1e-2)
        Z = sol.y[:9, -1].reshape(3, 3)
        P = self.P
        Zi = np.array([[-2 * P, P * k, 0], [P * k, -P, 0], [0, 0, 0]])
        return np.linalg.det(Z - Zi) if sol.success else np.nan

    def critical(self, V, m, etas):
        gam = lambda e: (e - 1) / self.Gv + 1  # noqa: E731
        li = self.base(1.0, 1.0, V, 1.0)
        prev = None
        for e in etas:
            li = self.base(gam(e), e, V, li * (e / (prev[0] if prev else 1.0)))
            r = self.residual(li, gam(e), e, V, m)
            if prev is not None and np.isfinite(r) and prev[2] * r <= 0:
                e0, li0, _ = prev

                def g(x):
                    return self.residual(self.base(gam(x), x, V, li0 * x / e0), gam(x), x, V, m)

                eta = so.brentq(g, e0, e, xtol=1e-12, rtol=1e-11)
                return eta / gam(eta)
            if not np.isfinite(r):
                return np.nan
            prev = (e, li, r)
        return np.nan

"""An independent reference implementation of the model, in NumPy/SciPy only.

It shares no function with `src/egjax` (`test_reference.py` checks that this module imports
nothing from egjax) and takes another route wherever one exists:

- **moduli**: the closed forms of Eq. 57 (Gent W' and W'' typed here), not autodiff; for a
  Mooney-Rivlin material (`c2 > 0`) the principal-axis closed forms derived in `moduli`;
- **base state**: the radial equilibrium d tau_rr/dr = 2 (tau_tt - tau_rr)/r integrated in r by
  `scipy.integrate.solve_ivp` from tau_rr(r_i) = -P, and lambda_i found by `scipy.optimize.brentq`
  on tau_rr(r_o) = 0 (egjax: a quadrature in ln R and Newton); the field constant c from Eq. 29
  (paper) or from V = int E_r dr by `scipy.integrate.quad` (consistent);
- **Stroh matrix**: typed from Eq. A1-A2 as printed, 6x6 (4x4 without field);
- **impedance**: the Riccati equation in the radius r itself (egjax: ln R), DOP853, from the
  traction-free outer face Z(r_o) = 0, with tau_rr(r) from the base-state integration's dense
  output; residual det(Z(r_i) - Z_i), Z_i from Eq. 58;
- **roots**: brentq;
- a second bifurcation condition, direct shooting of the Stroh system (`shooting_residual`, the
  determinant method) with the same closed-form moduli.

Units as in the paper (Eq. 31): lengths in R_i, stresses in mu, D in sqrt(eps mu), V = Vbar (Ro - 1).
Conventions: "consistent" (V is the potential difference of E = (alpha b^-1 + beta) D; moduli at
the Eulerian D) and "paper" (V from Eq. 29; Eq. 57 evaluated with D_R = lambda^2 D_r).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import scipy.integrate as si
import scipy.optimize as so


@dataclasses.dataclass(frozen=True)
class Model:
    Ro: float
    P: float = 0.0
    V: float = 0.0  # Vbar
    Gv: float = 0.5
    Jm: float | None = 20.0  # None: neo-Hookean (or Mooney-Rivlin with c2 > 0)
    c2: float = 0.0  # Mooney-Rivlin W = ((1 - c2)(I1 - 3) + c2 (I2 - 3))/2 (needs Jm = None)
    alpha: float = 0.0
    beta: float = 0.1
    convention: str = "consistent"
    electric: bool = True

    # ------------------------------------------------------------------ energy (Eq. 30)
    def W(self, I1):
        """W' and W'' of the elastic energy in I1."""
        if self.Jm is None:
            return 0.5, 0.0
        x = 1.0 - (I1 - 3.0) / self.Jm
        return 0.5 / x, 0.5 / (self.Jm * x * x)

    def __post_init__(self):
        if self.c2 and self.Jm is not None:
            raise ValueError("Mooney-Rivlin (c2 > 0) needs Jm = None")

    def gamma_of(self, eta):
        return (eta - 1.0) / self.Gv + 1.0

    # ------------------------------------------------------------------ base state
    def kin(self, r, li, g, e):
        """R(r), lambda(r), a(r) = lambda/eta for r^3 = li^3 + Jg (R^3 - 1) (Eq. 17)."""
        Jg = g * e * e
        R = np.cbrt((r**3 - li**3) / Jg + 1.0)
        lam = r / R
        return R, lam, lam / e

    def r_outer(self, li, g, e):
        return np.cbrt(li**3 + g * e * e * (self.Ro**3 - 1.0))

    def field_constant(self, li, g, e, V=None):
        """c in D_r = c / r^2."""
        if not self.electric:
            return 0.0
        V = (self.V if V is None else V) * (self.Ro - 1.0)
        ro = self.r_outer(li, g, e)
        if self.convention == "paper":  # Eq. 29: V = int D_r dr
            return V / (1.0 / li - 1.0 / ro)

        def e_r(r):  # E_r / c = (alpha a^4 + beta) / r^2
            a = self.kin(r, li, g, e)[2]
            return (self.alpha * a**4 + self.beta) / r**2

        return V / si.quad(e_r, li, ro, epsabs=0.0, epsrel=1e-13, limit=200)[0]

    def hoop(self, r, li, g, e, c):
        """tau_tt - tau_rr = 2 W1 (a^2 - a^-4) - beta D_r^2 (total Cauchy stress 2 W1 b + beta D D - q I);
        Mooney-Rivlin: l_2 W_2 - l_1 W_1 = ((1 - c2) + c2 a^2)(a^2 - a^-4) (see `moduli`)."""
        a = self.kin(r, li, g, e)[2]
        W1, _ = self.W(a**-4 + 2 * a * a)
        el = self.beta * (c / r**2) ** 2 if self.electric else 0.0
        if self.c2:
            return ((1 - self.c2) + self.c2 * a * a) * (a * a - a**-4) - el
        return 2 * W1 * (a * a - a**-4) - el

    def stress_ode(self, li, g, e, c, dense=False, P=None):
        ro = self.r_outer(li, g, e)
        P = self.P if P is None else P
        return si.solve_ivp(lambda r, y: [2.0 * self.hoop(r, li, g, e, c) / r], (li, ro), [-P],
                            method="DOP853", rtol=1e-13, atol=1e-15, dense_output=dense)

    def outer_traction(self, li, g, e, P=None, V=None):
        """tau_rr(r_o) for inner stretch li (zero at an equilibrium)."""
        if self.Jm is not None:  # past Gent locking at a face there is no state
            ro = self.r_outer(li, g, e)
            for a in (li / e, ro / self.Ro / e):
                if a**-4 + 2 * a * a - 3 >= self.Jm:
                    return np.nan
        c = self.field_constant(li, g, e, V)
        sol = self.stress_ode(li, g, e, c, P=P)
        return sol.y[0, -1] if sol.success else np.nan

    def base_state(self, g, e, guess, width=0.03, P=None, V=None):
        """lambda_i near `guess` (brentq in an expanding bracket)."""
        f = lambda li: self.outer_traction(li, g, e, P, V)

        def finite_towards(x, x0):  # past Gent locking f is NaN: back off to the locking stretch
            fx = f(x)
            for _ in range(60):
                if np.isfinite(fx) or not np.isfinite(f(x0)):
                    break
                x = 0.5 * (x + x0) if abs(x - x0) > 1e-15 * abs(x0) else x0
                fx = f(x)
            return x, fx

        lo, hi = guess * (1 - width), guess * (1 + width)
        for _ in range(40):
            (lo, flo), (hi, fhi) = finite_towards(lo, guess), finite_towards(hi, guess)
            if np.isfinite(flo) and np.isfinite(fhi) and flo * fhi <= 0:
                return so.brentq(f, lo, hi, xtol=1e-15, rtol=1e-15)
            lo, hi = lo * (1 - width), hi * (1 + width)
        raise RuntimeError("no equilibrium bracketed")

    def follow(self, g, e, steps=40):
        """lambda_i at (g, e) followed from the unloaded shell in small steps (loads, then growth)."""
        li = 1.0
        for s in np.linspace(0, 1, steps + 1)[1:]:  # load ramp at gamma = eta = 1
            li = self.base_state(1.0, 1.0, li, width=0.01, P=self.P * s, V=self.V * s)
        e_prev = 1.0
        for s in np.linspace(0, 1, steps + 1)[1:]:
            gs, es = 1 + s * (g - 1), 1 + s * (e - 1)
            li = self.base_state(gs, es, li * es / e_prev, width=0.01)
            e_prev = es
        return li

    # ------------------------------------------------------------------ moduli (Eq. 57) and Stroh (A1-A2)
    def moduli(self, r, li, g, e, c):
        """Radial/hoop components of Eq. 57 at radius r (indices 1 = r, 2 = theta, 3 = phi)."""
        a = self.kin(r, li, g, e)[2]
        lam = self.kin(r, li, g, e)[1]
        b = np.array([a**-4, a * a, a * a])
        W1, W11 = self.W(b.sum())
        D1 = c / r**2 if self.electric else 0.0
        if self.convention == "paper":
            D1 = D1 * lam * lam  # D_R of Eq. 34 in place of D
        be = self.beta if self.electric else 0.0
        A = dict(
            A1111=4 * W11 * b[0] ** 2 + 2 * W1 * b[0] + be * D1 * D1,
            A1122=4 * W11 * b[0] * b[1],
            A2222=4 * W11 * b[1] ** 2 + 2 * W1 * b[1],
            A2233=4 * W11 * b[1] * b[2],
            A1212=2 * W1 * b[0] + be * D1 * D1,  # A0_piqj with p = q = 1 (r), i = j = 2
            A2121=2 * W1 * b[1],
            A1221=0.0,
            G122=be * D1, G221=0.0, G111=2 * be * D1,
            K11=self.alpha * a**4 + be, K22=self.alpha * a**-2 + be,
        )
        if self.c2:
            # Mooney-Rivlin on principal axes, W(l) = ((1 - c2)(sum l^2 - 3) + c2 (sum_{i<j} l_i^2 l_j^2 - 3))/2,
            # b_i = l_i^2: l_i W_i = (1 - c2) b_i + c2 b_i (b_j + b_k), l_i l_j W_ij = 2 c2 b_i b_j
            # (i != j), l_i^2 W_ii = l_i W_i, and A0_ijij = (l_i W_i - l_j W_j) b_i / (b_i - b_j)
            # = ((1 - c2) + c2 b_k) b_i, A0_ijji = A0_ijij - l_i W_i = -c2 b_i b_j (no limit needed);
            # the electric terms of Eq. 57 (be D1^2 in A1111 and A1212) are added unchanged.
            c2, el = self.c2, be * D1 * D1
            A.update(
                A1111=(1 - c2) * b[0] + c2 * b[0] * (b[1] + b[2]) + el,
                A1122=2 * c2 * b[0] * b[1],
                A2222=(1 - c2) * b[1] + c2 * b[1] * (b[0] + b[2]),
                A2233=2 * c2 * b[1] * b[2],
                A1212=((1 - c2) + c2 * b[2]) * b[0] + el,
                A2121=((1 - c2) + c2 * b[2]) * b[1],
                A1221=-c2 * b[0] * b[1],
            )
        return A

    def stroh(self, r, li, g, e, c, tau, m):
        """The Stroh matrix of Eq. A1-A2 (6x6; 4x4 rows/columns U, V, rS_rr, rS_rt without field)."""
        M = self.moduli(r, li, g, e, c)
        k = np.sqrt(m * (m + 1.0))
        if self.electric:
            rho = M["G122"] / M["K22"]
            w = M["A1212"] - M["G122"] ** 2 / M["K22"]
            s = M["A2121"] - M["G122"] ** 2 / M["K22"]
        else:
            rho, w, s = 0.0, M["A1212"], M["A2121"]
        q = M["A1212"] - M["A1221"] - tau
        Lam = 2 * M["A1111"] - 4 * M["A1122"] + M["A2222"] + M["A2233"] + 3 * q
        Dl = 2 * M["A1122"] - M["A1111"] - M["A2222"] - 2 * q
        Up = M["A2222"] - M["A2233"] + q
        T = M["G221"] - M["G111"]
        K11, K22 = (M["K11"], M["K22"]) if self.electric else (0.0, 1.0)  # rows 3, 6 are dropped below
        d = (w - tau) ** 2 / w
        G11 = np.array([[-2, k, 0], [(tau - w) * k / w, (w - tau) / w, 0],
                        [-tau * rho * k * k / w, tau * rho * k / w, -1]])
        G12 = np.array([[0, 0, 0], [0, 1 / w, rho * k / w], [0, -rho * k / w, (-rho * rho / w - 1 / K22) * k * k]])
        G21 = np.array([[(s - d) * k * k + 2 * Lam, (d - s - Lam) * k, 2 * T],
                        [(d - s - Lam) * k, -(k * k * Dl + Up - s + d), -k * T],
                        [-2 * T, k * T, -K11]])
        G22 = np.array([[1, (w - tau) * k / w, -tau * rho * k * k / w], [-k, (tau - 2 * w) / w, tau * k * rho / w],
                        [0, 0, 0]])
        G = np.block([[G11, G12], [G21, G22]]).astype(float)
        if not self.electric:
            idx = [0, 1, 3, 4]
            G = G[np.ix_(idx, idx)]
        return G

    def inner_impedance(self, m):
        """Eq. 58."""
        k = np.sqrt(m * (m + 1.0))
        Z = np.array([[-2 * self.P, self.P * k, 0], [self.P * k, -self.P, 0], [0, 0, 0]])
        return Z if self.electric else Z[:2, :2]

    # ------------------------------------------------------------------ bifurcation
    def residual(self, li, g, e, m, rtol=1e-12):
        """det(Z(r_i) - Z_i) with Z from the traction-free outer face (Riccati in r)."""
        c = self.field_constant(li, g, e)
        tau_of = self.stress_ode(li, g, e, c, dense=True).sol
        n = 3 if self.electric else 2
        ro = self.r_outer(li, g, e)

        def f(r, y):
            Z = y.reshape(n, n)
            G = self.stroh(r, li, g, e, c, tau_of(r)[0], m)
            G11, G12, G21, G22 = G[:n, :n], G[:n, n:], G[n:, :n], G[n:, n:]
            return ((G21 + G22 @ Z - Z @ G11 - Z @ G12 @ Z) / r).ravel()

        sol = si.solve_ivp(f, (ro, li), np.zeros(n * n), method="DOP853", rtol=rtol, atol=1e-13 * rtol / 1e-12)
        Z = sol.y[:, -1].reshape(n, n)
        return np.linalg.det(Z - self.inner_impedance(m))

    def critical_eta(self, m, eta_lo, eta_hi, guess_lo, rtol=1e-12, residual=None):
        """The root of the residual (default `residual`, the Riccati one) along the growth path in
        [eta_lo, eta_hi] (brentq)."""
        residual = self.residual if residual is None else residual
        cache = {"li": guess_lo, "eta": eta_lo}

        def g(eta):
            li = self.base_state(self.gamma_of(eta), eta, cache["li"] * eta / cache["eta"], width=0.005)
            cache.update(li=li, eta=eta)
            return residual(li, self.gamma_of(eta), eta, m, rtol)

        return so.brentq(g, eta_lo, eta_hi, xtol=1e-14, rtol=1e-13)

    def critical_ratio(self, m, eta_lo, eta_hi, guess_lo, rtol=1e-12):
        eta = self.critical_eta(m, eta_lo, eta_hi, guess_lo, rtol)
        return eta / self.gamma_of(eta)

    def shooting_residual(self, li, g, e, m, rtol=1e-12):
        """The determinant method with the same closed-form Stroh matrix: the n solutions with
        U(r_o) = I, S(r_o) = 0 shot to r_i by DOP853 in r, residual det(S - Z_i U) with the columns
        normalised (precise where cond(Y(r_i)) * rtol is small: thin or moderately thick shells)."""
        c = self.field_constant(li, g, e)
        tau_of = self.stress_ode(li, g, e, c, dense=True).sol
        n = 3 if self.electric else 2
        ro = self.r_outer(li, g, e)
        Y0 = np.concatenate([np.eye(n), np.zeros((n, n))])

        def f(r, y):
            return (self.stroh(r, li, g, e, c, tau_of(r)[0], m) @ y.reshape(2 * n, n) / r).ravel()

        sol = si.solve_ivp(f, (ro, li), Y0.ravel(), method="DOP853", rtol=rtol, atol=1e-14)
        Y = sol.y[:, -1].reshape(2 * n, n)
        Y = Y / np.linalg.norm(Y, axis=0)
        return np.linalg.det(Y[n:] - self.inner_impedance(m) @ Y[:n])

    def critical_eta_shooting(self, m, eta_lo, eta_hi, guess_lo, rtol=1e-12):
        """The root of `shooting_residual` along the growth path in [eta_lo, eta_hi] (brentq)."""
        return self.critical_eta(m, eta_lo, eta_hi, guess_lo, rtol, residual=self.shooting_residual)

    # ------------------------------------------------------------------ Stroh system itself (mode shapes)
    def integrate_stroh(self, li, g, e, m, Y0, r_eval):
        """Y(r) at the radii `r_eval` for dY/dr = G Y / r from Y(r_eval[0]) = Y0 (either direction)."""
        c = self.field_constant(li, g, e)
        tau_of = self.stress_ode(li, g, e, c, dense=True).sol
        sol = si.solve_ivp(lambda r, y: self.stroh(r, li, g, e, c, tau_of(r)[0], m) @ y / r, (r_eval[0], r_eval[-1]),
                           Y0, method="DOP853", rtol=1e-12, atol=1e-14, t_eval=r_eval)
        return sol.y

    def inner_start_impedance(self, li, g, e, m):
        """Z(r_o) from the paper's inner start Z(r_i) = Z_i (Eq. 54, 58), in r."""
        c = self.field_constant(li, g, e)
        tau_of = self.stress_ode(li, g, e, c, dense=True).sol
        n = 3 if self.electric else 2
        ro = self.r_outer(li, g, e)

        def f(r, y):
            Z = y.reshape(n, n)
            G = self.stroh(r, li, g, e, c, tau_of(r)[0], m)
            G11, G12, G21, G22 = G[:n, :n], G[:n, n:], G[n:, :n], G[n:, n:]
            return ((G21 + G22 @ Z - Z @ G11 - Z @ G12 @ Z) / r).ravel()

        sol = si.solve_ivp(f, (li, ro), self.inner_impedance(m).ravel(), method="DOP853", rtol=1e-12, atol=1e-14)
        return sol.y[:, -1].reshape(n, n)

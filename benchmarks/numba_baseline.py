"""A Numba port of `scipy_baseline.py`'s method: the compiled-code peer of the benchmarks.

What a performance-minded user would write with Numba (`@njit(cache=True, error_model="numpy")`,
one thread; Python drives the jobs' loops over points), with the numerics of `scipy_baseline.py`
step for step:

- base state: the pressure integral of Eq. 27 in t = ln R by Gauss-Legendre quadrature
  (`N_GAUSS` nodes, see `quadrature_check`), Gent locking at a face (Eq. 57's I_1 - 3 >= J_m) is no
  state; the field constant from Eq. 29 (paper: moduli at D_R = lambda^2 D_r) or from the potential
  difference of E = (alpha b^-1 + beta) D / eps (consistent, Eulerian D); a hand-written brentq
  (SciPy's brentq.c, the same xtol/rtol; written in reverse communication, see `brent_start`) inside
  the same bracket expansion and the same continuation (`follow`: load ramp, then growth, 8 steps each);
- moduli: Eq. 57 for the Gent energy in closed form, the Stroh matrix Eq. A1-A2 as
  C0 + kappa C1 + kappa^2 C2 (its distinct entries once per right-hand side, shared by all modes;
  G written out entry by entry per mode, so that the products skip its zero blocks);
- impedance: the outer-start Riccati equation in ln R for ALL modes in one state vector (9 entries
  per mode) with tau_rr integrated alongside, Z(r_o) = 0, residual det(Z(r_i) - Z_i); a mode whose
  |Z| passed the pole bound 1e2 (1 + |P|)(1 + kappa^2) is frozen, then invalid;
- the integrator: DOP853 with SciPy's coefficients, error norm (the 5th/3rd-order blend), step-size
  control (safety 0.9, factors 0.2..10, no growth after a rejection, the minimum step) and initial
  step selection, i.e. `solve_ivp(method="DOP853", rtol=rtol, atol=rtol*1e-2)`;
- search: the same 48-point grid, scan tolerance 1e-6, validity rule, first sign change, then
  brentq at the Riccati tolerance, the root to rtol/10 (min 1e-10), xtol 1e-14.

Jobs (the scenes and grids of `jobs.py`, shared with `scipy_baseline.py` and `bench_latency.py`):

    python benchmarks/numba_baseline.py cgr|map|sweep|sweep1000|profile|quadrature [--repeat N] [--no-steady]
        [--convention paper|consistent] [--points K]

`profile` times one right-hand side (1 / 19 / 24 modes) and one Riccati solve; `quadrature` is the
convergence check of the Gauss-Legendre rule. The jobs print one JSON line: the results, `import_s`
(NumPy, Numba and this module), `first_call_s` (the job's first run: JIT compilation, or loading the
compiled functions from the cache, and the solve), `steady_s` (the best of `--repeat` further runs
of the same job in the same process), `after_first_s` (what ran after the first answer),
`seconds_in_process` and `stats` (Riccati solves, right-hand sides, DOP853 steps of one run).
`--points K` runs K evenly spaced points of a sweep (for estimates). Set `NUMBA_CACHE_DIR` to
choose where the compiled functions are cached (`cache=True`).
"""

from __future__ import annotations

import argparse
import json
import math
import time

T_START = time.perf_counter()

import jobs  # noqa: E402 - after T_START: the import time is measured
import numpy as np  # noqa: E402 - (the same)
from numba import njit  # noqa: E402 - (the same)

T_IMPORT = time.perf_counter() - T_START
# cached to disk; NumPy's error model: a division by zero gives inf/NaN (then an invalid residual, as in
# scipy_baseline) instead of raising, and costs no check per division
jit = njit(cache=True, error_model="numpy")

STATUS = ("ok", "no_equilibrium", "no_bifurcation", "riccati_blowup", "root_failed")
OK, NO_EQ, NO_BIF, BLOWUP, ROOT_FAILED = range(5)
# parameter vector `par`: indices
RO, P, GV, JM, ALPHA, BETA, PAPER = range(7)
# Gauss-Legendre nodes on [0, ln Ro]; `quadrature_check`: at the integrand's rounding floor from 10 nodes on
# the jobs' shell (Ro = 1.1), from 20 on Ro = 1.5
N_GAUSS = 20
GAUSS_X, GAUSS_W = np.polynomial.legendre.leggauss(N_GAUSS)

# ------------------------------------------------------------------ DOP853 (SciPy's coefficients)
N_STAGES = 12
DOP_C = np.array([0.0, 0.526001519587677318785587544488e-01, 0.789002279381515978178381316732e-01,
                  0.118350341907227396726757197510, 0.281649658092772603273242802490,
                  0.333333333333333333333333333333, 0.25, 0.307692307692307692307692307692,
                  0.651282051282051282051282051282, 0.6, 0.857142857142857142857142857142, 1.0])
DOP_A = np.zeros((N_STAGES + 1, N_STAGES))
for (_i, _j), _v in {
    (1, 0): 5.26001519587677318785587544488e-2,
    (2, 0): 1.97250569845378994544595329183e-2, (2, 1): 5.91751709536136983633785987549e-2,
    (3, 0): 2.95875854768068491816892993775e-2, (3, 2): 8.87627564304205475450678981324e-2,
    (4, 0): 2.41365134159266685502369798665e-1, (4, 2): -8.84549479328286085344864962717e-1,
    (4, 3): 9.24834003261792003115737966543e-1,
    (5, 0): 3.7037037037037037037037037037e-2, (5, 3): 1.70828608729473871279604482173e-1,
    (5, 4): 1.25467687566822425016691814123e-1,
    (6, 0): 3.7109375e-2, (6, 3): 1.70252211019544039314978060272e-1,
    (6, 4): 6.02165389804559606850219397283e-2, (6, 5): -1.7578125e-2,
    (7, 0): 3.70920001185047927108779319836e-2, (7, 3): 1.70383925712239993810214054705e-1,
    (7, 4): 1.07262030446373284651809199168e-1, (7, 5): -1.53194377486244017527936158236e-2,
    (7, 6): 8.27378916381402288758473766002e-3,
    (8, 0): 6.24110958716075717114429577812e-1, (8, 3): -3.36089262944694129406857109825,
    (8, 4): -8.68219346841726006818189891453e-1, (8, 5): 2.75920996994467083049415600797e1,
    (8, 6): 2.01540675504778934086186788979e1, (8, 7): -4.34898841810699588477366255144e1,
    (9, 0): 4.77662536438264365890433908527e-1, (9, 3): -2.48811461997166764192642586468,
    (9, 4): -5.90290826836842996371446475743e-1, (9, 5): 2.12300514481811942347288949897e1,
    (9, 6): 1.52792336328824235832596922938e1, (9, 7): -3.32882109689848629194453265587e1,
    (9, 8): -2.03312017085086261358222928593e-2,
    (10, 0): -9.3714243008598732571704021658e-1, (10, 3): 5.18637242884406370830023853209,
    (10, 4): 1.09143734899672957818500254654, (10, 5): -8.14978701074692612513997267357,
    (10, 6): -1.85200656599969598641566180701e1, (10, 7): 2.27394870993505042818970056734e1,
    (10, 8): 2.49360555267965238987089396762, (10, 9): -3.0467644718982195003823669022,
    (11, 0): 2.27331014751653820792359768449, (11, 3): -1.05344954667372501984066689879e1,
    (11, 4): -2.00087205822486249909675718444, (11, 5): -1.79589318631187989172765950534e1,
    (11, 6): 2.79488845294199600508499808837e1, (11, 7): -2.85899827713502369474065508674,
    (11, 8): -8.87285693353062954433549289258, (11, 9): 1.23605671757943030647266201528e1,
    (11, 10): 6.43392746015763530355970484046e-1,
    # row 12: the weights B of the 8th-order solution
    (12, 0): 5.42937341165687622380535766363e-2, (12, 5): 4.45031289275240888144113950566,
    (12, 6): 1.89151789931450038304281599044, (12, 7): -5.8012039600105847814672114227,
    (12, 8): 3.1116436695781989440891606237e-1, (12, 9): -1.52160949662516078556178806805e-1,
    (12, 10): 2.01365400804030348374776537501e-1, (12, 11): 4.47106157277725905176885569043e-2,
}.items():
    DOP_A[_i, _j] = _v
DOP_B = DOP_A[N_STAGES].copy()
DOP_E3 = np.zeros(N_STAGES + 1)  # 3rd-order error weights over the 12 stages and f(t + h, y_new)
DOP_E3[:-1] = DOP_B
DOP_E3[0] -= 0.244094488188976377952755905512
DOP_E3[8] -= 0.733846688281611857341361741547
DOP_E3[11] -= 0.220588235294117647058823529412e-1
DOP_E5 = np.zeros(N_STAGES + 1)  # 5th-order error weights
for _j, _v in {0: 0.1312004499419488073250102996e-1, 5: -0.1225156446376204440720569753e+1,
               6: -0.4957589496572501915214079952, 7: 0.1664377182454986536961530415e+1,
               8: -0.3503288487499736816886487290, 9: 0.3341791187130174790297318841,
               10: 0.8192320648511571246570742613e-1, 11: -0.2235530786388629525884427845e-1}.items():
    DOP_E5[_j] = _v
SAFETY, MIN_FACTOR, MAX_FACTOR = 0.9, 0.2, 10.0
ERROR_EXPONENT = -1.0 / 8.0  # -1 / (error estimator order 7 + 1)

# stats: counters of one job
N_SOLVES, N_RHS, N_STEPS, N_REJECTED = range(4)


# ------------------------------------------------------------------ the Gent shell (Eq. 27-29, 57)
@jit
def gent(I1, Jm):
    """W_1 and W_11 of the Gent energy W = -J_m/2 ln(1 - (I_1 - 3)/J_m) (mu = 1)."""
    x = 1.0 - (I1 - 3.0) / Jm
    return 0.5 / x, 0.5 / (Jm * x * x)


@jit
def kinematics(R, li, g, e):
    """r(R), lambda = r/R and J_g = gamma eta^2 of the grown, incompressible shell (Eq. 20)."""
    Jg = g * e * e
    r = np.cbrt(li**3 + Jg * (R**3 - 1.0))
    return r, r / R, Jg


@jit
def field_constant(li, g, e, V, par):
    """c in D_r = c / r^2: Eq. 29 (paper), or V = int E_r dr with E = (alpha b^-1 + beta) D (consistent)."""
    Ro = par[RO]
    Jg = g * e * e
    ro = np.cbrt(li**3 + Jg * (Ro**3 - 1.0))
    if par[PAPER] != 0.0:
        return V * (Ro - 1.0) / (1.0 / li - 1.0 / ro)
    L = math.log(Ro)
    s = 0.0
    for k in range(N_GAUSS):
        t = 0.5 * L * (1.0 + GAUSS_X[k])
        r, lam, _ = kinematics(math.exp(t), li, g, e)
        a = lam / e
        s += GAUSS_W[k] * (par[ALPHA] * a**4 + par[BETA]) / r * Jg / lam**3  # (.. / r^2) dr/dt
    return V * (Ro - 1.0) / (0.5 * L * s)


@jit
def hoop(R, li, g, e, c, par):
    """tau_thetatheta - tau_rr of the Gent shell and dr/dt / r = J_g / lambda^3 (t = ln R)."""
    r, lam, Jg = kinematics(R, li, g, e)
    a = lam / e
    W1, _ = gent(a**-4 + 2.0 * a * a, par[JM])
    D = c / (r * r)
    return 2.0 * W1 * (a * a - a**-4) - par[BETA] * D * D, Jg / lam**3


@jit
def pressure(li, g, e, V, par):
    """The inner pressure that holds the state (Eq. 27): int 2 (tau_tt - tau_rr) dr/r, NaN if locked."""
    Ro = par[RO]
    ro = np.cbrt(li**3 + g * e * e * (Ro**3 - 1.0))
    for a in (li / e, ro / Ro / e):
        if a**-4 + 2.0 * a * a - 3.0 >= par[JM]:
            return np.nan
    c = field_constant(li, g, e, V, par)
    L = math.log(Ro)
    s = 0.0
    for k in range(N_GAUSS):
        h, dl = hoop(math.exp(0.5 * L * (1.0 + GAUSS_X[k])), li, g, e, c, par)
        s += GAUSS_W[k] * 2.0 * h * dl
    return 0.5 * L * s


# ------------------------------------------------------------------ brentq (SciPy's algorithm)
# Written in reverse communication (the caller evaluates f): a function passed as an argument
# would make Numba's cache refuse every caller (a dispatcher object is a dynamic global).
BRENT_ROOT, BRENT_SIGN, BRENT_NAN, BRENT_MAXITER, BRENT_EVAL = 0, 1, 2, 3, -1
BRENT_MAXIT = 100  # SciPy's default maxiter


@jit
def brent_start(st, xa, xb, fa, fb, xtol, rtol):
    """Start Brent's method (SciPy's brentq.c) on [xa, xb] given f(xa), f(xb); `st` holds the state
    (10 floats). Returns (x, code): BRENT_EVAL asks for f(x) to be passed to `brent_next`;
    BRENT_ROOT: x is the root; BRENT_SIGN / BRENT_NAN: SciPy's ValueError (no sign change, NaN)."""
    if math.isnan(fa) or math.isnan(fb):
        return xa, BRENT_NAN
    if fa == 0.0:
        return xa, BRENT_ROOT
    if fb == 0.0:
        return xb, BRENT_ROOT
    if (fa < 0.0) == (fb < 0.0):
        return 0.0, BRENT_SIGN
    st[:] = 0.0
    st[0], st[1], st[3], st[4], st[8], st[9] = xa, xb, fa, fb, xtol, rtol  # xpre, xcur, fpre, fcur, tolerances
    return _brent_body(st)


@jit
def brent_next(st, fx):
    """Continue Brent's method with f at the point `brent_start`/`brent_next` asked for."""
    if math.isnan(fx):
        return st[1], BRENT_NAN
    st[4] = fx
    return _brent_body(st)


@jit
def _brent_body(st):
    """One pass of the loop of SciPy's brentq.c, f(xcur) known: converged, or the next point."""
    xpre, xcur, xblk, fpre, fcur, fblk, spre, scur, xtol, rtol = st[0], st[1], st[2], st[3], st[4], st[5], st[6], \
        st[7], st[8], st[9]
    if fpre != 0.0 and fcur != 0.0 and (fpre < 0.0) != (fcur < 0.0):
        xblk, fblk = xpre, fpre
        spre = scur = xcur - xpre
    if abs(fblk) < abs(fcur):
        xpre, xcur, xblk = xcur, xblk, xcur
        fpre, fcur, fblk = fcur, fblk, fcur
    delta = (xtol + rtol * abs(xcur)) / 2.0
    sbis = (xblk - xcur) / 2.0
    if fcur == 0.0 or abs(sbis) < delta:
        return xcur, BRENT_ROOT
    if abs(spre) > delta and abs(fcur) < abs(fpre):
        if xpre == xblk:  # interpolate
            stry = -fcur * (xcur - xpre) / (fcur - fpre)
        else:  # extrapolate (inverse quadratic)
            dpre = (fpre - fcur) / (xpre - xcur)
            dblk = (fblk - fcur) / (xblk - xcur)
            stry = -fcur * (fblk * dblk - fpre * dpre) / (dblk * dpre * (fblk - fpre))
        if 2.0 * abs(stry) < min(abs(spre), 3.0 * abs(sbis) - delta):  # good short step
            spre, scur = scur, stry
        else:  # bisect
            spre, scur = sbis, sbis
    else:
        spre, scur = sbis, sbis
    xpre, fpre = xcur, fcur
    xcur += scur if abs(scur) > delta else (delta if sbis > 0.0 else -delta)
    st[0], st[1], st[2], st[3], st[4], st[5], st[6], st[7] = xpre, xcur, xblk, fpre, fcur, fblk, spre, scur
    return xcur, BRENT_EVAL


# ------------------------------------------------------------------ base state and continuation
@jit
def gamma_of(e, Gv):
    """gamma on the growth path eta/gamma -> Gv (gamma - 1 = (eta - 1) / Gv)."""
    return (e - 1.0) / Gv + 1.0


@jit
def base(g, e, V, guess, P_, par):
    """lambda_i near `guess` holding the pressure P_, or NaN (no equilibrium bracketed within 15 %):
    brentq (xtol 1e-14, rtol 1e-13) on pressure(lambda_i) - P_."""
    lo, hi = guess * 0.99, guess * 1.01
    for _ in range(14):
        flo, fhi = pressure(lo, g, e, V, par) - P_, pressure(hi, g, e, V, par) - P_
        if np.isfinite(flo) and np.isfinite(fhi) and flo * fhi <= 0.0:
            st = np.empty(10)
            x, code = brent_start(st, lo, hi, flo, fhi, 1e-14, 1e-13)
            for _ in range(BRENT_MAXIT - 1):  # SciPy: at most maxiter passes of the loop
                if code != BRENT_EVAL:
                    break
                x, code = brent_next(st, pressure(x, g, e, V, par) - P_)
            return x if code == BRENT_ROOT else np.nan
        lo, hi = lo * 0.99, hi * 1.01
    return np.nan


@jit
def follow(g, e, V, par):
    """Load ramp at gamma = eta = 1, then growth to (g, e), 8 brentq solves each (scipy_baseline)."""
    steps = 8
    li = 1.0
    for k in range(1, steps + 1):
        s = k / steps
        li = base(1.0, 1.0, V * s, li, par[P] * s, par)
        if not np.isfinite(li):
            return np.nan
    for k in range(1, steps + 1):
        s = k / steps
        es = 1.0 + s * (e - 1.0)
        li = base(1.0 + s * (g - 1.0), es, V, li * es / (1.0 + (s - 1.0 / steps) * (e - 1.0)), par[P], par)
        if not np.isfinite(li):
            return np.nan
    return li


# ------------------------------------------------------------------ Stroh matrix and Riccati equation
@jit
def stroh_coefficients(R, li, g, e, c, tau, par):
    """The distinct entries of C0, C1, C2 in G = C0 + kappa C1 + kappa^2 C2 (Eq. A1-A2 with the Gent
    moduli of Eq. 57) at R, with dr/dt / r = J_g / lambda^3 and tau_tt - tau_rr (the `hoop`)."""
    r, lam, Jg = kinematics(R, li, g, e)
    a = lam / e
    b0, b1 = a**-4, a * a  # b = (a^-4, a^2, a^2): the principal stretches squared
    W1, W11 = gent(b0 + 2.0 * b1, par[JM])
    D = c / (r * r)
    D1 = D * lam * lam if par[PAPER] != 0.0 else D  # paper: moduli at D_R = lambda^2 D_r
    be = par[BETA]
    A1111 = 4.0 * W11 * b0 * b0 + 2.0 * W1 * b0 + be * D1 * D1
    A1122 = 4.0 * W11 * b0 * b1
    A2222 = 4.0 * W11 * b1 * b1 + 2.0 * W1 * b1
    A2233 = 4.0 * W11 * b1 * b1  # 4 W11 b1 b2 with b2 = b1
    A1212 = 2.0 * W1 * b0 + be * D1 * D1
    A2121 = 2.0 * W1 * b1
    G122, G111 = be * D1, 2.0 * be * D1  # G221 = 0
    K11, K22 = par[ALPHA] * a**4 + be, par[ALPHA] * a**-2 + be
    rho = G122 / K22
    w = A1212 - G122 * G122 / K22
    s = A2121 - G122 * G122 / K22
    q = A1212 - tau
    Lam = 2.0 * A1111 - 4.0 * A1122 + A2222 + A2233 + 3.0 * q
    Dl = 2.0 * A1122 - A1111 - A2222 - 2.0 * q
    Up = A2222 - A2233 + q
    T = -G111  # G221 - G111
    d = (w - tau) ** 2 / w
    hoop_diff = 2.0 * W1 * (b1 - b0) - be * D * D  # tau_tt - tau_rr, as `hoop`
    return Jg / lam**3, hoop_diff, w, tau, rho, K11, K22, Lam, Dl, Up, T, d, s


@jit
def stroh_matrices(R, li, g, e, c, tau, par):
    """C0, C1, C2 as 6x6 matrices (the layout of scipy_baseline's `coefficients`; for checks)."""
    _, _, w, tau, rho, K11, K22, Lam, Dl, Up, T, d, s = stroh_coefficients(R, li, g, e, c, tau, par)
    C = np.zeros((3, 6, 6))
    C[0, 0, 0], C[0, 1, 1], C[0, 1, 4], C[0, 2, 2] = -2.0, (w - tau) / w, 1.0 / w, -1.0
    C[0, 3, 0], C[0, 3, 2], C[0, 3, 3] = 2.0 * Lam, 2.0 * T, 1.0
    C[0, 4, 1], C[0, 4, 4], C[0, 5, 0], C[0, 5, 2] = -(Up - s + d), (tau - 2.0 * w) / w, -2.0 * T, -K11
    C[1, 0, 1], C[1, 1, 0], C[1, 1, 5], C[1, 2, 1], C[1, 2, 4] = 1.0, (tau - w) / w, rho / w, tau * rho / w, -rho / w
    C[1, 3, 1], C[1, 3, 4], C[1, 4, 0], C[1, 4, 2] = d - s - Lam, (w - tau) / w, d - s - Lam, -T
    C[1, 4, 3], C[1, 4, 5], C[1, 5, 1] = -1.0, tau * rho / w, T
    C[2, 2, 0], C[2, 2, 5], C[2, 3, 0] = -tau * rho / w, -rho * rho / w - 1.0 / K22, s - d
    C[2, 3, 5], C[2, 4, 1] = -tau * rho / w, -Dl
    return C


@jit
def riccati_rhs(t, y, dy, li, g, e, c, kap, bound, par):
    """dZ/dt = dl (G21 + G22 Z - Z G11 - Z G12 Z) for every mode (9 entries each, row-major), then
    dtau_rr/dt = dl 2 (tau_tt - tau_rr); a mode past its pole bound is frozen.

    G = C0 + kappa C1 + kappa^2 C2 written out (`stroh_matrices` holds the same entries), with
    u = (w - tau)/w, v = (tau - 2w)/w, iw = 1/w, rw = rho/w, trw = tau rho/w, q5 = rho^2/w + 1/K22:
    G11 = [[-2, k, 0], [-k u, u, 0], [-k^2 trw, k trw, -1]],  G12 = [[0, 0, 0], [0, iw, k rw], [0, -k rw, -k^2 q5]],
    G21 = [[2 Lam + k^2 (s - d), k (d - s - Lam), 2T], [k (d - s - Lam), -(Up - s + d) - k^2 Dl, -k T],
           [-2T, k T, -K11]],  G22 = [[1, k u, -k^2 trw], [-k, v, k trw], [0, 0, 0]].
    """
    M = kap.size
    dl, h, w, tau, rho, K11, K22, Lam, Dl, Up, T, d, s = stroh_coefficients(math.exp(t), li, g, e, c, y[9 * M], par)
    u, v, iw, rw = (w - tau) / w, (tau - 2.0 * w) / w, 1.0 / w, rho / w
    trw, q5, dsl, upsd = tau * rho / w, rho * rho / w + 1.0 / K22, d - s - Lam, Up - s + d
    for j in range(M):
        o = 9 * j
        zmax = 0.0
        for q in range(9):
            zmax = max(zmax, abs(y[o + q]))
        if zmax > bound[j]:
            for q in range(9):
                dy[o + q] = 0.0
            continue
        k = kap[j]
        k2 = k * k
        z00, z01, z02, z10, z11, z12, z20, z21, z22 = y[o], y[o + 1], y[o + 2], y[o + 3], y[o + 4], y[o + 5], \
            y[o + 6], y[o + 7], y[o + 8]
        # X = G11 + G12 Z (its first row is G11's: -2, k, 0)
        h12, h21, h22 = k * rw, -k * rw, -k2 * q5
        x10, x11, x12 = -k * u + iw * z10 + h12 * z20, u + iw * z11 + h12 * z21, iw * z12 + h12 * z22
        x20, x21, x22 = -k2 * trw + h21 * z10 + h22 * z20, k * trw + h21 * z11 + h22 * z21, -1.0 + h21 * z12 + h22 * z22
        # Y = G21 + G22 Z (its last row is G21's)
        p01, p02, p12 = k * u, -k2 * trw, k * trw
        y00 = 2.0 * Lam + k2 * (s - d) + z00 + p01 * z10 + p02 * z20
        y01 = k * dsl + z01 + p01 * z11 + p02 * z21
        y02 = 2.0 * T + z02 + p01 * z12 + p02 * z22
        y10 = k * dsl - k * z00 + v * z10 + p12 * z20
        y11 = -upsd - k2 * Dl - k * z01 + v * z11 + p12 * z21
        y12 = -k * T - k * z02 + v * z12 + p12 * z22
        # dZ = Y - Z X
        dy[o] = dl * (y00 - (-2.0 * z00 + z01 * x10 + z02 * x20))
        dy[o + 1] = dl * (y01 - (k * z00 + z01 * x11 + z02 * x21))
        dy[o + 2] = dl * (y02 - (z01 * x12 + z02 * x22))
        dy[o + 3] = dl * (y10 - (-2.0 * z10 + z11 * x10 + z12 * x20))
        dy[o + 4] = dl * (y11 - (k * z10 + z11 * x11 + z12 * x21))
        dy[o + 5] = dl * (y12 - (z11 * x12 + z12 * x22))
        dy[o + 6] = dl * (-2.0 * T - (-2.0 * z20 + z21 * x10 + z22 * x20))
        dy[o + 7] = dl * (k * T - (k * z20 + z21 * x11 + z22 * x21))
        dy[o + 8] = dl * (-K11 - (z21 * x12 + z22 * x22))
    dy[9 * M] = dl * 2.0 * h


@jit
def rms(x, scale):
    s = 0.0
    for i in range(x.size):
        s += (x[i] / scale[i]) ** 2
    return math.sqrt(s / x.size)


@jit
def dop853(t0, t1, y0, rtol, atol, li, g, e, c, kap, bound, par, stats):
    """solve_ivp(method="DOP853") from t0 to t1 on `riccati_rhs`: SciPy's tableau, error norm, step
    control and initial step. Returns (y(t1), success); failure = step below 10 ulp of t."""
    n = y0.size
    direction = 1.0 if t1 > t0 else -1.0
    K = np.empty((N_STAGES + 1, n))
    y, y_new, ys, sc = y0.copy(), np.empty(n), np.empty(n), np.empty(n)
    err5, err3 = np.empty(n), np.empty(n)
    t = t0
    riccati_rhs(t, y, K[0], li, g, e, c, kap, bound, par)
    stats[N_SOLVES] += 1
    stats[N_RHS] += 2
    # initial step (Hairer, Norsett & Wanner II.4, as scipy.integrate._ivp.common.select_initial_step)
    length = abs(t1 - t0)
    for i in range(n):
        sc[i] = atol + abs(y[i]) * rtol
    d0, d1 = rms(y, sc), rms(K[0], sc)
    h0 = 1e-6 if d0 < 1e-5 or d1 < 1e-5 else 0.01 * d0 / d1
    h0 = min(h0, length)
    for i in range(n):
        ys[i] = y[i] + h0 * direction * K[0, i]
    riccati_rhs(t + h0 * direction, ys, K[1], li, g, e, c, kap, bound, par)
    for i in range(n):
        ys[i] = K[1, i] - K[0, i]
    d2 = rms(ys, sc) / h0
    if d1 <= 1e-15 and d2 <= 1e-15:
        h1 = max(1e-6, h0 * 1e-3)
    else:
        h1 = (0.01 / max(d1, d2)) ** (1.0 / 8.0)
    h_abs = min(100.0 * h0, h1, length)
    while direction * (t - t1) < 0.0:
        min_step = 10.0 * abs(np.nextafter(t, direction * np.inf) - t)
        if h_abs < min_step:
            h_abs = min_step
        rejected = False
        while True:
            if h_abs < min_step:
                return y, False
            t_new = t + h_abs * direction
            if direction * (t_new - t1) > 0.0:
                t_new = t1
            h = t_new - t
            h_abs = abs(h)
            # stage sums with the state index innermost (contiguous, vectorised), zero weights skipped
            for s in range(1, N_STAGES + 1):
                out = ys if s < N_STAGES else y_new
                for i in range(n):
                    out[i] = 0.0
                for q in range(s):
                    a = DOP_A[s, q]  # row N_STAGES holds the weights B
                    if a != 0.0:
                        for i in range(n):
                            out[i] += a * K[q, i]
                for i in range(n):
                    out[i] = y[i] + h * out[i]
                riccati_rhs(t + (DOP_C[s] if s < N_STAGES else 1.0) * h, out, K[s], li, g, e, c, kap, bound, par)
            stats[N_RHS] += N_STAGES
            for i in range(n):
                err5[i], err3[i] = 0.0, 0.0
            for q in range(N_STAGES + 1):
                a5, a3 = DOP_E5[q], DOP_E3[q]
                for i in range(n):
                    err5[i] += a5 * K[q, i]
                    err3[i] += a3 * K[q, i]
            e5, e3 = 0.0, 0.0
            for i in range(n):
                scale = atol + max(abs(y[i]), abs(y_new[i])) * rtol
                e5 += (err5[i] / scale) ** 2
                e3 += (err3[i] / scale) ** 2
            if e5 == 0.0 and e3 == 0.0:
                err = 0.0
            else:
                err = h_abs * e5 / math.sqrt((e5 + 0.01 * e3) * n)
            if err < 1.0:
                factor = MAX_FACTOR if err == 0.0 else min(MAX_FACTOR, SAFETY * err**ERROR_EXPONENT)
                if rejected:
                    factor = min(1.0, factor)
                h_abs *= factor
                break
            fac = SAFETY * err**ERROR_EXPONENT
            h_abs *= fac if fac > MIN_FACTOR else MIN_FACTOR  # a NaN error shrinks by MIN_FACTOR (Python's max)
            rejected = True
            stats[N_REJECTED] += 1
        stats[N_STEPS] += 1
        t = t_new
        y, y_new = y_new, y
        K[0, :] = K[N_STAGES]
    return y, True


@jit
def riccati_residual(li, g, e, V, modes, rtol, par, stats):
    """det(Z(r_i) - Z_i) per mode (NaN where Z passed the pole bound or the solve failed)."""
    M = modes.size
    out = np.full(M, np.nan)
    if not np.isfinite(li):
        return out
    c = field_constant(li, g, e, V, par)
    kap = np.sqrt(modes * (modes + 1.0))
    bound = 1e2 * (1.0 + abs(par[P])) * (1.0 + kap * kap)
    y, ok = dop853(math.log(par[RO]), 0.0, np.zeros(9 * M + 1), rtol, rtol * 1e-2, li, g, e, c, kap, bound,
                   par, stats)
    if not ok:
        return out
    P_ = par[P]
    for j in range(M):
        o = 9 * j
        zmax = 0.0
        for q in range(9):
            zmax = max(zmax, abs(y[o + q]))
        if not zmax <= bound[j]:
            continue
        pk = P_ * kap[j]
        z00, z01, z02 = y[o] + 2.0 * P_, y[o + 1] - pk, y[o + 2]
        z10, z11, z12 = y[o + 3] - pk, y[o + 4] + P_, y[o + 5]
        z20, z21, z22 = y[o + 6], y[o + 7], y[o + 8]
        det = z00 * (z11 * z22 - z12 * z21) - z01 * (z10 * z22 - z12 * z20) + z02 * (z10 * z21 - z11 * z20)
        if np.isfinite(det):
            out[j] = det
    return out


# ------------------------------------------------------------------ the search
@jit
def grid(Gv, n=48, c=0.1, margin=0.01):
    """egjax's grid (`GrowthSearch.grid`): x = (eta/gamma - Gv)/(1 - Gv) from 1 down to
    d = margin * s, s = min(Gv, |1 - Gv|)/|1 - Gv| (within margin * min(Gv, |1 - Gv|) of the
    asymptote Gv), uniform in log(x + c s) (scipy_baseline's `grid` with eta_max = inf)."""
    s = min(Gv, abs(1.0 - Gv)) / abs(1.0 - Gv)
    d = margin * s
    eta_end = (Gv + d * (1.0 - Gv)) / d
    x_end = (eta_end / gamma_of(eta_end, Gv) - Gv) / (1.0 - Gv)
    c = c * s
    x = (1.0 + c) * ((x_end + c) / (1.0 + c)) ** np.linspace(0.0, 1.0, n) - c
    rho = Gv + x * (1.0 - Gv)
    etas = rho * (1.0 - Gv) / (rho - Gv)
    etas[0], etas[-1] = 1.0, eta_end
    return etas


@jit
def refine_gap(x, e0, e1, l0, l1, V, mode, rtol, par, stats):
    """The residual of one mode at eta = x, the base state from the bracket's secant guess."""
    g = gamma_of(x, par[GV])
    lx = base(g, x, V, l0 + (l1 - l0) * (x - e0) / (e1 - e0), par[P], par)
    return riccati_residual(lx, g, x, V, mode, rtol, par, stats)[0]


@jit
def critical(V, modes, rtol, scan_rtol, par, stats):
    """Per mode: status code (STATUS) and critical eta/gamma, all modes in one scan ODE."""
    M = modes.size
    status = np.full(M, -1, np.int64)
    ratio = np.full(M, np.nan)
    root_rtol = max(min(rtol, 1e-9) / 10.0, 4e-16)
    Gv = par[GV]
    li = follow(1.0, 1.0, V, par)
    if not np.isfinite(li):
        status[:] = NO_EQ
        return status, ratio
    todo = np.ones(M, np.bool_)
    prev = np.zeros(M)
    brackets = np.full((M, 4), np.nan)
    e_prev, first = 1.0, True
    for e in grid(Gv):
        g = gamma_of(e, Gv)
        li_new = base(g, e, V, li * e / e_prev, par[P], par)
        if not np.isfinite(li_new):
            for j in range(M):
                if todo[j]:
                    status[j], todo[j] = NO_EQ, False
            break
        idx = np.nonzero(todo)[0]
        r = riccati_residual(li_new, g, e, V, modes[idx], scan_rtol, par, stats)
        for jj in range(idx.size):
            j = idx[jj]
            if not np.isfinite(r[jj]):
                status[j], todo[j] = BLOWUP, False
            elif not first and prev[j] * r[jj] <= 0.0:
                brackets[j, 0], brackets[j, 1], brackets[j, 2], brackets[j, 3] = e_prev, e, li, li_new
                todo[j] = False
            prev[j] = r[jj]
        first = False
        li, e_prev = li_new, e
        if not todo.any():
            break
    for j in range(M):
        if todo[j]:
            status[j] = NO_BIF
        if np.isfinite(brackets[j, 0]):
            e0, e1, l0, l1 = brackets[j, 0], brackets[j, 1], brackets[j, 2], brackets[j, 3]
            mode = modes[j:j + 1]
            st = np.empty(10)
            f0 = refine_gap(e0, e0, e1, l0, l1, V, mode, rtol, par, stats)
            f1 = refine_gap(e1, e0, e1, l0, l1, V, mode, rtol, par, stats)
            eta, code = brent_start(st, e0, e1, f0, f1, 1e-14, root_rtol)
            for _ in range(BRENT_MAXIT - 1):  # SciPy: at most maxiter passes of the loop
                if code != BRENT_EVAL:
                    break
                eta, code = brent_next(st, refine_gap(eta, e0, e1, l0, l1, V, mode, rtol, par, stats))
            if code == BRENT_ROOT:
                status[j], ratio[j] = OK, eta / gamma_of(eta, Gv)
            else:  # scipy_baseline: ValueError (no sign change at the tight tolerance, NaN) -> root_failed;
                # also no convergence in 100 iterations (SciPy's RuntimeError)
                status[j] = ROOT_FAILED
    return status, ratio


# ------------------------------------------------------------------ jobs (Python drives the compiled search)
def make_par(Gv, convention="paper", **scene):
    sc = dict(jobs.SCENE, **scene)
    par = np.zeros(7)
    par[RO], par[P], par[GV], par[JM] = sc["Ro"], sc["P"], Gv, sc["Jm"]
    par[ALPHA], par[BETA], par[PAPER] = sc["alpha"], sc["beta"], 1.0 if convention == "paper" else 0.0
    return par


def solve_point(Gv, V, modes, rtol, convention, stats, scan_rtol=1e-6):
    st, ra = critical(float(V), np.asarray(modes, np.float64), rtol, scan_rtol, make_par(Gv, convention), stats)
    return [STATUS[s] for s in st], [float(r) for r in ra]


def run_job(name, convention=None, points=None):
    """(results, stats) of one job; `points` runs that many evenly spaced points of a sweep."""
    stats = np.zeros(4, np.int64)
    res = {}
    if name == "cgr":
        j = jobs.CGR
        s, r = solve_point(j["Gv"], j["V"], j["modes"], j["rtol"], convention or j["convention"], stats)
        res.update(ratios=r, statuses=s)
    elif name == "map":
        j = jobs.MAP
        rows = []
        for i, V in enumerate(j["V"]):
            s, r = solve_point(j["Gv"], V, j["modes"], j["rtol"], convention or j["convention"], stats)
            rows.append(dict(i=i, V=V, ratios=r, statuses=s))
        res["rows"] = rows
    elif name in jobs.SWEEPS:
        j = jobs.SWEEPS[name]
        pts = jobs.sweep_points(j)
        idx = range(len(pts)) if points is None else np.unique(np.round(np.linspace(0, len(pts) - 1, points)))
        out = []
        for i in idx:
            Gv, V = pts[int(i)]
            s, r = solve_point(Gv, V, j["modes"], j["rtol"], convention or j["convention"], stats)
            out.append(dict(i=int(i), Gv=Gv, V=V, ratios=r, statuses=s))
        res["points"] = out
        res["points_of"] = len(pts)
    else:
        raise SystemExit(f"unknown job {name}")
    return res, {"riccati_solves": int(stats[N_SOLVES]), "rhs_evaluations": int(stats[N_RHS]),
                 "dop853_steps": int(stats[N_STEPS]), "dop853_rejected": int(stats[N_REJECTED])}


# ------------------------------------------------------------------ micro-benchmarks and the quadrature check
@jit
def time_rhs(n, t, y, li, g, e, c, kap, bound, par):
    """n right-hand sides in a compiled loop (the sum keeps the work from being optimised away)."""
    dy = np.empty_like(y)
    acc = 0.0
    for _ in range(n):
        riccati_rhs(t, y, dy, li, g, e, c, kap, bound, par)
        acc += dy[0]
    return acc


@jit
def time_solves(n, li, g, e, V, modes, rtol, par, stats):
    """n Riccati solves (the residual of `modes`) in a compiled loop."""
    acc = 0.0
    for _ in range(n):
        acc += riccati_residual(li, g, e, V, modes, rtol, par, stats)[0]
    return acc


def _best_per_call(f, args, n, repeat=7):
    """Seconds per call of f(n, *args) / n (a compiled loop of n calls), best of `repeat`."""
    f(1, *args)
    best = math.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        f(n, *args)
        best = min(best, (time.perf_counter() - t0) / n)
    return best


def profile():
    """Cost of one right-hand side (1 / 19 / 24 modes) and of one Riccati solve at rtol 1e-8 (one mode
    and modes 2-20), on the Section 5.2 state (Gv = 0.5, V = 0.8, paper convention) at eta = 3; best
    of 7 compiled loops."""
    Gv, V, e = 0.5, 0.8, 3.0
    par = make_par(Gv, "paper")
    g = gamma_of(e, Gv)
    li = follow(g, e, V, par)
    c = field_constant(li, g, e, V, par)
    out = {"state": {"Gv": Gv, "V": V, "eta": e, "gamma": g, "lambda_i": li, "convention": "paper"},
           "rhs_us": {}, "solve_us": {}, "solve_steps": {}, "solve_rhs": {}}
    for label, modes in (("1 (m=4)", [4]), ("19 (m=2-20)", list(range(2, 21))), ("24 (m=2-25)", list(range(2, 26)))):
        mo = np.asarray(modes, np.float64)
        kap = np.sqrt(mo * (mo + 1.0))
        bound = 1e2 * (1.0 + abs(par[P])) * (1.0 + kap * kap)
        st = np.zeros(4, np.int64)
        # a state on the way in: Z halfway through the shell
        y, _ = dop853(math.log(par[RO]), 0.5 * math.log(par[RO]), np.zeros(9 * mo.size + 1), 1e-8, 1e-10, li, g, e,
                      c, kap, bound, par, st)
        out["rhs_us"][label] = 1e6 * _best_per_call(time_rhs, (0.05, y, li, g, e, c, kap, bound, par), 20000)
    for label, modes in (("1 (m=2)", [2]), ("1 (m=4)", [4]), ("1 (m=20)", [20]), ("19 (m=2-20)", list(range(2, 21)))):
        mo = np.asarray(modes, np.float64)
        st = np.zeros(4, np.int64)
        time_solves(1, li, g, e, V, mo, 1e-8, par, st)
        out["solve_steps"][label] = int(st[N_STEPS])
        out["solve_rhs"][label] = int(st[N_RHS])
        out["solve_us"][label] = 1e6 * _best_per_call(time_solves, (li, g, e, V, mo, 1e-8, par, st), 200)
    return out


def _gauss(f, L, n):
    """n-point Gauss-Legendre rule of f on [0, L]."""
    x, w = np.polynomial.legendre.leggauss(n)
    return 0.5 * L * sum(wk * f(0.5 * L * (1.0 + xk)) for xk, wk in zip(x, w, strict=True))


def quadrature_check():
    """The pressure integral (Eq. 27) and the consistent field integral by n-point Gauss-Legendre
    against a 64-point rule and SciPy's adaptive quad (epsrel 1e-13, as scipy_baseline), on states along the growth
    paths of the jobs' shell (Ro = 1.1, Gv = 0.5, V = 0.05 and 1.0, eta from 1 to the grid's end
    50.5) and of a thicker one (Ro = 1.5). Returns the worst relative error per n, and the worst
    error relative to int |f| (the pressure integral is a small difference of O(1) parts: its
    relative error has a rounding floor near 1e-13)."""
    import scipy.integrate as si

    ns = (4, 6, 8, 10, 12, 16, 20, 32)
    cases = []
    for Ro, V in ((1.1, 0.05), (1.1, 1.0), (1.5, 0.3)):
        L = math.log(Ro)
        for conv in ("paper", "consistent"):
            par = make_par(0.5, conv, Ro=Ro)
            for e in (1.0, 1.5, 3.0, 10.0, 50.5):
                g = gamma_of(e, 0.5)
                li = follow(g, e, V, par)
                if not np.isfinite(li):
                    continue
                c = field_constant(li, g, e, V, par)

                def f_p(t, li=li, g=g, e=e, c=c, par=par):
                    return 2.0 * np.prod(hoop(math.exp(t), li, g, e, c, par))

                def f_c(t, li=li, g=g, e=e, par=par):
                    r, lam, Jg = kinematics(math.exp(t), li, g, e)
                    return (par[ALPHA] * (lam / e) ** 4 + par[BETA]) / r * Jg / lam**3

                for what, f in (("pressure", f_p), ("field", f_c)):
                    ref = _gauss(f, L, 64)
                    quad = si.quad(f, 0.0, L, epsabs=0.0, epsrel=1e-13, limit=200)[0]
                    size = _gauss(lambda t, f=f: abs(f(t)), L, 64)  # the rounding scale: int |f|
                    cases.append({"Ro": Ro, "integral": what, "vs_quad_64": abs(ref - quad) / abs(quad),
                                  "rel_err": {n: abs(_gauss(f, L, n) - ref) / abs(ref) for n in ns},
                                  "err_over_int_abs": {n: abs(_gauss(f, L, n) - ref) / size for n in ns}})
    worst = lambda key, Ro: {n: max(c[key][n] for c in cases if c["Ro"] == Ro) for n in ns}
    return {"n_gauss": N_GAUSS, "cases": len(cases),
            "worst_rel_err": {f"Ro={Ro}": worst("rel_err", Ro) for Ro in (1.1, 1.5)},
            "worst_err_over_int_abs": {f"Ro={Ro}": worst("err_over_int_abs", Ro) for Ro in (1.1, 1.5)},
            "worst_64_vs_quad": max(c["vs_quad_64"] for c in cases)}


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("job")
    ap.add_argument("--repeat", type=int, default=2, help="steady runs after the first (best is reported)")
    ap.add_argument("--no-steady", action="store_true", help="run the job once (first call only)")
    ap.add_argument("--convention", choices=("paper", "consistent"), default=None)
    ap.add_argument("--points", type=int, default=None, help="run this many evenly spaced points of a sweep")
    a = ap.parse_args()
    out = {"import_s": T_IMPORT}
    if a.job == "profile":
        out.update(profile())
    elif a.job == "quadrature":
        out.update(quadrature_check())
    else:
        t0 = time.perf_counter()
        res, stats = run_job(a.job, a.convention, a.points)
        t_answer = time.perf_counter()
        out["first_call_s"] = t_answer - t0
        steady = []
        for _ in range(0 if a.no_steady else a.repeat):
            t0 = time.perf_counter()
            res2, _ = run_job(a.job, a.convention, a.points)
            steady.append(time.perf_counter() - t0)
            if json.dumps(res2) != json.dumps(res):
                raise SystemExit("steady run differs from the first run")
        out.update(res)
        out.update(steady_s=min(steady) if steady else None, steady_runs_s=steady, stats=stats)
        out["after_first_s"] = time.perf_counter() - t_answer  # what ran after the first answer (steady runs)
    out["seconds_in_process"] = time.perf_counter() - T_START
    print(json.dumps(out, default=lambda x: None if (isinstance(x, float) and math.isnan(x)) else float(x)))

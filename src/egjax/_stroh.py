"""Dimensionless Stroh matrix of axisymmetric perturbations (Eq. 52, Appendix B Eq. A1-A2).

The Stroh vector is Y = [U, V, r D_r; r S_rr, r S_rt, Xi] (Eq. 48, 52) and dY/dr = G Y / r. The
blocks are assembled from the moduli of `_constitutive` (never hand-typed), the base-state radial
stress tau_rr and kappa = sqrt(m (m + 1)). q-bar is taken from Eq. A2,
q = A0_1212 - A0_1221 - tau_rr; with moduli at the Eulerian D this is the Lagrange multiplier of
the base state. A mechanical scene uses the 4x4 system (U, V; r S_rr, r S_rt): the same
formulas with the electric rows and columns absent (and Gamma0 = 0, which makes rho = T = 0).

Every entry of Eq. A1 is a constant, a constant times kappa or a constant times kappa^2, so

    G(kappa) = C0 + kappa C1 + kappa^2 C2,

with C0, C1, C2 independent of the mode.

Eq. A1-A2 were printed for the paper's energy but hold for any objective isotropic energy at the
spherically symmetric state (objectivity gives q = A0_1212 - A0_1221 - tau_rr and
Gamma0_jik = Gamma0_ijk; rotational symmetry about e_r ties the theta-phi moduli to these twelve
components): `tests/test_stroh_general.py` checks G against the general incremental equations
(Eq. 42-51) with the full moduli tensors of Gent, Mooney-Rivlin, Gent-Gent and Ogden energies and
K4/K5, K6 and saturating dielectrics (docs/energies.md). `stroh_coefficients` assembles (C0, C1, C2) once per
radius (a few dozen scalar expressions placed into three small matrices),
and `stroh_at` evaluates G for any array of kappa (all modes share the moduli).
"""

from __future__ import annotations

import jax.numpy as jnp
from jaxtyping import Array, Float

__all__ = ["REDUCED", "reduced", "riccati_symmetric", "stroh_coefficients", "stroh_from_components", "stroh_at",
           "stroh_lists", "stroh_mechanical", "stroh_electroelastic", "stroh_blocks"]

# (row, column, power of kappa) of every non-zero entry of Eq. A1 (6x6), in the order of
# `_entries`' values. Indices: 0 U, 1 V, 2 r D_r | 3 r S_rr, 4 r S_rt, 5 Xi.
_SLOTS = (
    (0, 0, 0), (0, 1, 1),
    (1, 0, 1), (1, 1, 0), (1, 4, 0), (1, 5, 1),
    (2, 0, 2), (2, 1, 1), (2, 2, 0), (2, 4, 1), (2, 5, 2),
    (3, 0, 2), (3, 0, 0), (3, 1, 1), (3, 2, 0), (3, 3, 0), (3, 4, 1), (3, 5, 2),
    (4, 0, 1), (4, 1, 2), (4, 1, 0), (4, 2, 1), (4, 3, 1), (4, 4, 0), (4, 5, 1),
    (5, 0, 0), (5, 1, 1), (5, 2, 0),
)
_MECH = (0, 1, 3, 4)  # rows/columns of the 4x4 mechanical system


def _layout(index: tuple[int, ...]) -> list[list[list[int | None]]]:
    """For each power p and entry (i, j) of the n x n matrix, the position in `_SLOTS` or None."""
    where = {k: i for i, k in enumerate(index)}
    n = len(index)
    out = [[[None] * n for _ in range(n)] for _ in range(3)]
    for e, (i, j, p) in enumerate(_SLOTS):
        if i in where and j in where:
            out[p][where[i]][where[j]] = e
    return out


_L6 = _layout(tuple(range(6)))
_L4 = _layout(_MECH)


# The distinct non-constant expressions of Eq. A1-A2 (`reduced`): every entry of G is a constant or
# one of these, possibly negated, times kappa^0, kappa or kappa^2 (`_entries`). A mechanical scene
# uses the first seven only (rho = T = K11 = 0 there).
REDUCED = ("w_tau", "inv_w", "tau_2w", "s_d", "Lam", "Ups_s_d", "Delta",  # mechanical and electric
           "rho_w", "tau_rho_w", "rho2_w_K", "T", "K11")  # electric only
N_MECHANICAL = 7


def reduced(c: dict, tau) -> dict:
    """The quantities of `REDUCED` from the moduli components `c` (`_constitutive.COMPONENTS`;
    without the Gamma/K ones for a mechanical scene) and the radial stress tau_rr (Eq. A2):
    q = A1212 - A1221 - tau, and with w, s, rho, T of Eq. A2,
    w_tau = (w - tau)/w, inv_w = 1/w, tau_2w = (tau - 2w)/w, s_d = s - d with d = (w - tau)^2/w,
    Lam, Ups_s_d = Ups - s + d, Delta, rho_w = rho/w, tau_rho_w = tau rho/w,
    rho2_w_K = rho^2/w + 1/K22, T, K11."""
    tau = jnp.asarray(tau, jnp.float64)
    q = c["A1212"] - c["A1221"] - tau
    Lam = 2 * c["A1111"] - 4 * c["A1122"] + c["A2222"] + c["A2233"] + 3 * q
    Delta = 2 * c["A1122"] - c["A1111"] - c["A2222"] - 2 * q
    Ups = c["A2222"] - c["A2233"] + q
    electric = "G122" in c
    if not electric:  # mechanical scene: no electric unknowns, Gamma0 = 0
        w, s = c["A1212"], c["A2121"]
    else:
        K22 = c["K22"]
        rho = c["G122"] / K22
        w = c["A1212"] - c["G122"] ** 2 / K22
        s = c["A2121"] - c["G122"] ** 2 / K22
    d = (w - tau) ** 2 / w
    out = dict(w_tau=(w - tau) / w, inv_w=1.0 / w, tau_2w=(tau - 2 * w) / w, s_d=s - d, Lam=Lam, Ups_s_d=Ups - s + d,
               Delta=Delta)
    if electric:
        out.update(rho_w=rho / w, tau_rho_w=tau * rho / w, rho2_w_K=rho**2 / w + 1.0 / K22, T=c["G221"] - c["G111"],
                   K11=c["K11"])
    return out


def _entries(r: dict):
    """Values of the entries listed in `_SLOTS` (Eq. A1) from the `reduced` quantities `r`; the
    electric entries are None for a mechanical scene (they are not in its 4x4 layout)."""
    e = "rho_w" in r
    one = 1.0
    get = lambda k, f=lambda v: v: f(r[k]) if e else None  # electric-only entries
    return [
        -2.0 * one, one,
        -r["w_tau"], r["w_tau"], r["inv_w"], get("rho_w"),
        get("tau_rho_w", lambda v: -v), get("tau_rho_w"), -one if e else None, get("rho_w", lambda v: -v),
        get("rho2_w_K", lambda v: -v),
        r["s_d"], 2 * r["Lam"], -r["s_d"] - r["Lam"], get("T", lambda v: 2 * v), one, r["w_tau"],
        get("tau_rho_w", lambda v: -v),
        -r["s_d"] - r["Lam"], -r["Delta"], -r["Ups_s_d"], get("T", lambda v: -v), -one, r["tau_2w"],
        get("tau_rho_w"),
        get("T", lambda v: -2 * v), get("T"), get("K11", lambda v: -v),
    ]


def stroh_lists(r: dict, kappa, *, flip: bool = False) -> list[list]:
    """G(kappa) of Eq. A1 as nested lists (n x n) of arrays, None where the entry is structurally
    zero, from the `reduced` quantities `r` (each broadcasting with `kappa`).

    `flip=True` changes the sign of the third Stroh component r D_r (G_ij -> t_i t_j G_ij with
    t = (1, 1, -1, 1, 1, 1)): then G12 and G21 are symmetric and G22 = -G11^T - I, so the impedance
    Z of the Riccati equation stays symmetric (`riccati_symmetric`) and det Z changes sign only
    (Z -> Z diag(1, 1, -1)). The structural zeros let the Riccati right-hand side skip them."""
    electric = "rho_w" in r
    index = tuple(range(6)) if electric else _MECH
    where = {k: i for i, k in enumerate(index)}
    n = len(index)
    G: list[list] = [[None] * n for _ in range(n)]
    k = jnp.asarray(kappa)
    powers = (None, k, k * k)
    for (i, j, p), v in zip(_SLOTS, _entries(r), strict=True):
        if i not in where or j not in where:
            continue
        sign = -1.0 if flip and electric and ((i == 2) != (j == 2)) else 1.0
        val = sign * v if p == 0 else sign * v * powers[p]
        old = G[where[i]][where[j]]  # two slots share an entry where it has a kappa^0 and a kappa^2 part
        G[where[i]][where[j]] = val if old is None else old + val
    return G


def _mm(A, B):
    """Product of two nested-list matrices whose None entries are zero."""
    out = []
    for i in range(len(A)):
        row = []
        for j in range(len(B[0])):
            acc = None
            for k in range(len(B)):
                if A[i][k] is None or B[k][j] is None:
                    continue
                t = A[i][k] * B[k][j]
                acc = t if acc is None else acc + t
            row.append(acc)
        out.append(row)
    return out


def riccati_symmetric(G: list[list], Z: list[list]) -> list:
    """dZ/d ln r = G21 + G22 Z - Z G11 - Z G12 Z (Eq. 54 in ln r) for a symmetric Z given as a
    nested list (Z[i][j] is Z[j][i]), with G from `stroh_lists(..., flip=True)`: the upper
    triangle (i <= j, row by row) of dZ, which is symmetric again."""
    n = len(G) // 2
    G11 = [row[:n] for row in G[:n]]
    G12 = [row[n:] for row in G[:n]]
    G21 = [row[:n] for row in G[n:]]
    G22 = [row[n:] for row in G[n:]]
    A = _mm(G22, Z)
    B = _mm(Z, G11)
    C = _mm(Z, _mm(G12, Z))
    out = []
    for i in range(n):
        for j in range(i, n):
            acc = G21[i][j]
            for term, s in ((A[i][j], 1.0), (B[i][j], -1.0), (C[i][j], -1.0)):
                if term is not None:
                    acc = (s * term if s < 0 else term) if acc is None else (acc + term if s > 0 else acc - term)
            out.append(jnp.zeros(()) if acc is None else acc)
    return out


def stroh_from_components(c: dict, tau) -> Float[Array, "3 n n"]:
    """(C0, C1, C2) with G(kappa) = C0 + kappa C1 + kappa^2 C2 (Eq. A1-A2) from the moduli
    components (`_constitutive.principal_components`); 4x4 when `c` has no electric components."""
    L = _L4 if "G122" not in c else _L6
    r = reduced(c, tau)
    zero = jnp.zeros_like(r["Lam"])
    v = [zero if x is None else x + zero for x in _entries(r)]
    n = len(L[0])
    flat = [zero if e is None else v[e] for p in range(3) for row in L[p] for e in row]
    return jnp.stack(flat).reshape(3, n, n)


def stroh_coefficients(A0, G0, K0, tau) -> Float[Array, "3 n n"]:
    """(C0, C1, C2) from full moduli tensors; `G0 = K0 = None` for a mechanical scene (4x4)."""
    from ._constitutive import components_from_tensors

    return stroh_from_components(components_from_tensors(A0, G0, K0), tau)


def stroh_at(C: Float[Array, "3 n n"], kappa) -> Float[Array, "... n n"]:
    """G(kappa) = C0 + kappa C1 + kappa^2 C2, stacked over the shape of `kappa`."""
    k = jnp.asarray(kappa, jnp.float64)[..., None, None]
    return C[0] + k * (C[1] + k * C[2])


def stroh_mechanical(A0: Float[Array, "3 3 3 3"], tau, kappa) -> Float[Array, "... 4 4"]:
    """4x4 Stroh matrix of a scene without electric field (Eq. A1 without rows/columns 3, 6)."""
    return stroh_at(stroh_coefficients(A0, None, None, tau), kappa)


def stroh_electroelastic(A0, G0, K0, tau, kappa) -> Float[Array, "... 6 6"]:
    """6x6 Stroh matrix (Eq. A1, A2)."""
    return stroh_at(stroh_coefficients(A0, G0, K0, tau), kappa)


def stroh_blocks(G):
    n = G.shape[-1] // 2
    return G[..., :n, :n], G[..., :n, n:], G[..., n:, :n], G[..., n:, n:]

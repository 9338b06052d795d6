"""Shared test helpers: closed forms of the Gent energy and of Eq. 57 (the independent model is `reference.py`)."""

from __future__ import annotations

import jax.numpy as jnp


def gent_derivatives(I1, Jm):
    """W' and W'' of the Gent energy (Jm=None: neo-Hookean)."""
    if Jm is None:
        return 0.5, 0.0
    x = 1.0 - (I1 - 3.0) / Jm
    return 0.5 / x, 0.5 / (Jm * x**2)


def closed_form_moduli(A, D, Jm, alpha, beta):
    """Eq. 57 with A0_jilk = 4 W'' b_ij b_kl + 2 W' d_ik b_jl + beta d_ik D_j D_l (index map p=j,i=i,q=l,j=k),
    Gamma0_jik = beta (d_jk D_i + d_ik D_j), K0 = alpha b^-1 + beta I."""
    b = A @ A.T
    W1, W11 = gent_derivatives(jnp.trace(b), Jm)
    d = jnp.eye(3)
    A0 = (4 * W11 * jnp.einsum("ij,kl->jilk", b, b) + 2 * W1 * jnp.einsum("ik,jl->jilk", d, b)
          + beta * jnp.einsum("ik,j,l->jilk", d, D, D))
    G0 = beta * (jnp.einsum("jk,i->jik", d, D) + jnp.einsum("ik,j->jik", d, D))
    K0 = alpha * jnp.linalg.inv(b) + beta * d
    return A0, G0, K0


def mooney_rivlin(I1, I2, c2):
    """W = ((1 - c2)(I1 - 3) + c2 (I2 - 3))/2: a user's energy for `[material] energy = "helpers:mooney_rivlin"`."""
    return 0.5 * ((1.0 - c2) * (I1 - 3.0) + c2 * (I2 - 3.0))


def principal_closed_form(W1, W2, l):
    """The Stroh components A1111 ... A1221 of an energy given in principal stretches, from its
    W_i = dW/dl_i and W_ij at stretches l (the equal-stretch shear by its limit)."""
    lW = l * W1

    def shear(i, j):
        if abs(l[i] - l[j]) < 1e-12:
            return 0.5 * (l[i] ** 2 * W2[i, i] - l[i] * l[j] * W2[i, j] + lW[i])
        return (lW[i] - lW[j]) * l[i] ** 2 / (l[i] ** 2 - l[j] ** 2)

    return dict(A1111=l[0] ** 2 * W2[0, 0], A1122=l[0] * l[1] * W2[0, 1], A2222=l[1] ** 2 * W2[1, 1],
                A2233=l[1] * l[2] * W2[1, 2], A1212=shear(0, 1), A2121=shear(1, 0), A1221=shear(0, 1) - lW[0])


def run_cli(argv, env=None, *, process=False, close_stdout=False):
    """`egjax ARGV`: (exit code, stdout, stderr). In this process (`egjax.cli.main` with its
    output captured: the compiled kernels this process holds serve it) unless `process` or `env`
    (variables for the command: a fresh process, as a user's shell starts it)."""
    import contextlib
    import io
    import os
    import subprocess
    import sys

    if process or env or close_stdout:
        p = subprocess.Popen([sys.executable, "-m", "egjax.cli", *argv], stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, env=dict(os.environ, **(env or {})))
        if close_stdout:  # the reader goes away before anything is written (`egjax base | head -c 0`)
            p.stdout.close()
            err = p.stderr.read().decode()
            p.wait(timeout=900)
            return p.returncode, "", err
        out, err = p.communicate(timeout=900)
        return p.returncode, out.decode(), err.decode()
    from egjax import cli

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            rc = cli.main(list(argv))
        except SystemExit as e:  # argparse's own refusals
            rc = e.code
    return rc, out.getvalue(), err.getvalue()


def interruptible(argv):
    """The command line of `egjax ARGV` in a fresh process that takes Ctrl-C (SIGINT) even where this
    process was started ignoring it (a background job): the child restores SIGINT's default before
    egjax starts, in Python after exec (no `preexec_fn`, which runs Python between fork and exec of
    a multithreaded process)."""
    import sys

    code = ("import runpy, signal, sys; signal.signal(signal.SIGINT, signal.SIG_DFL); "
            "sys.argv = ['egjax', *sys.argv[1:]]; runpy.run_module('egjax.cli', run_name='__main__')")
    return [sys.executable, "-c", code, *argv]

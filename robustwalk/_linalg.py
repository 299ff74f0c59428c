"""Small dense linear algebra for the compiled dynamics.

For the 6-13 dimensional systems of the models, explicit loops beat BLAS/LAPACK calls, whose
per-call overhead (about 0.5 us) is larger than the arithmetic.
"""

from __future__ import annotations

import numba as nb
import numpy as np


@nb.njit(cache=True)
def matvec(A, x):
    """A x."""
    m, n = A.shape
    y = np.zeros(m)
    for i in range(m):
        s = 0.0
        for j in range(n):
            s += A[i, j] * x[j]
        y[i] = s
    return y


@nb.njit(cache=True)
def matTvec(A, x):
    """A' x."""
    m, n = A.shape
    y = np.zeros(n)
    for i in range(m):
        xi = x[i]
        if xi != 0.0:
            for j in range(n):
                y[j] += A[i, j] * xi
    return y


@nb.njit(cache=True)
def congruence(J, M):
    """J' M J."""
    m, n = J.shape
    MJ = np.zeros((m, n))
    for i in range(m):
        for k in range(m):
            mik = M[i, k]
            if mik != 0.0:
                for j in range(n):
                    MJ[i, j] += mik * J[k, j]
    out = np.zeros((n, n))
    for k in range(m):
        for i in range(n):
            jki = J[k, i]
            if jki != 0.0:
                for j in range(n):
                    out[i, j] += jki * MJ[k, j]
    return out


@nb.njit(cache=True)
def cholesky(M):
    """Lower Cholesky factor of a symmetric positive definite M (NaN if it is not)."""
    n = M.shape[0]
    Lf = np.zeros((n, n))
    for j in range(n):
        s = M[j, j]
        for k in range(j):
            s -= Lf[j, k] * Lf[j, k]
        if s <= 0.0:
            Lf[:, :] = np.nan
            return Lf
        d = np.sqrt(s)
        Lf[j, j] = d
        for i in range(j + 1, n):
            t = M[i, j]
            for k in range(j):
                t -= Lf[i, k] * Lf[j, k]
            Lf[i, j] = t / d
    return Lf


@nb.njit(cache=True)
def cholesky_solve(Lf, b):
    """Solve (L L') x = b with the factor from :func:`cholesky`."""
    n = b.shape[0]
    # forward, then back substitution in one array: the back pass reads y[i] before it
    # writes x[i] there, and only x[k > i] after
    x = np.empty(n)
    for i in range(n):
        t = b[i]
        for k in range(i):
            t -= Lf[i, k] * x[k]
        x[i] = t / Lf[i, i]
    for i in range(n - 1, -1, -1):
        t = x[i]
        for k in range(i + 1, n):
            t -= Lf[k, i] * x[k]
        x[i] = t / Lf[i, i]
    return x


@nb.njit(cache=True)
def spd_solve(M, b):
    """Solve M x = b for symmetric positive definite M."""
    return cholesky_solve(cholesky(M), b)


@nb.njit(cache=True)
def gauss_solve(M, b):
    """Solve M x = b for a small general M by Gaussian elimination with partial pivoting
    (no LAPACK call: its overhead exceeds the arithmetic at these sizes). NaN if singular."""
    n = b.shape[0]
    a = M.copy()
    x = b.copy()
    for col in range(n):
        piv = col
        best = abs(a[col, col])
        for r in range(col + 1, n):
            if abs(a[r, col]) > best:
                best = abs(a[r, col])
                piv = r
        if best == 0.0:
            x[:] = np.nan
            return x
        if piv != col:
            for j in range(n):
                a[col, j], a[piv, j] = a[piv, j], a[col, j]
            x[col], x[piv] = x[piv], x[col]
        for r in range(col + 1, n):
            f = a[r, col] / a[col, col]
            if f != 0.0:
                for j in range(col, n):
                    a[r, j] -= f * a[col, j]
                x[r] -= f * x[col]
    for i in range(n - 1, -1, -1):
        t = x[i]
        for j in range(i + 1, n):
            t -= a[i, j] * x[j]
        x[i] = t / a[i, i]
    return x

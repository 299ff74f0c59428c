"""Quasilinear control (QLC) of the saturated loop: stochastic linearisation (H.19)-(H.22).

The saturated feedback u = sat_nu(K xi) is replaced by u = N K xi with
    N = diag(erf(nu / (sqrt(2) sigma_i)))                                  (H.20)
where sigma_i^2 = sigma_w^2 (K P K^T)_ii is the variance of the i-th saturation
input (H.21) and P solves the Lyapunov equation of the quasilinear loop
    (A + B N K) P (A + B N K)^T - P + Bw Bw^T = 0.                         (H.22)
Note on (H.21): the thesis writes sigma_u^2 = ||T_wu||^2 sigma_w^2 = K P K^T sigma_w^2;
what enters (H.20) is the diagonal of K P K^T (per-channel variances of K xi, the
signal *before* the saturation). With several disturbances w, P uses Bw Bw^T, i.e.
independent components of equal variance sigma_w^2.

Two ways to meet (H.20)-(H.22):

* loop-first (used by Theorem H.1): the quasilinear loop gain Kt = N K is known
  (Kt = L Pbar^-1). P then depends on Kt only, s_i^2 = (Kt P Kt^T)_ii is fixed and
  (H.20) reads, per channel, N_i = erf(a_i N_i) with a_i = nu / (sqrt(2) sigma_w s_i).
  x -> erf(a x) is concave on x > 0 with slope 2a/sqrt(pi) at 0, so a root
  N_i in (0, 1) exists, and is unique, iff a_i > sqrt(pi)/2, i.e.
      s_i^2 < 2 nu^2 / (pi sigma_w^2)                                       (*)
  (the loop must keep the channel's standard deviation small enough; N = 0, the
  'always saturated' answer, is always a root). Then K = N^-1 Kt.
* gain-first: K is given and N solves N = F(N) with F from (H.20)-(H.22); this is a
  coupled fixed point (P depends on N), solved by iteration and Newton polishing.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
import scipy.optimize as sopt
from scipy.special import erf

SQRT_PI_2 = math.sqrt(math.pi) / 2.0


@dataclass
class QLCSolution:
    N: np.ndarray            # diagonal of N, shape (m,)
    K: np.ndarray            # gain of u = sat(K xi), shape (m, n)
    P: np.ndarray            # (H.22) solution, shape (n, n)
    sigma: np.ndarray        # std of the saturation inputs (H.21), shape (m,)
    residual: float          # max |N_i - erf(nu / (sqrt2 sigma_i))|
    exists: bool             # nonzero solution found (and checked)
    message: str = ""


def lyapunov(Acl: np.ndarray, Bw: np.ndarray) -> np.ndarray:
    """P of (H.22) for a Schur-stable Acl."""
    P = sla.solve_discrete_lyapunov(Acl, Bw @ Bw.T)
    return 0.5 * (P + P.T)


def _erf_root(a: float) -> float:
    """The positive root of x = erf(a x), 0 when a <= sqrt(pi)/2 (no nonzero root)."""
    if a <= SQRT_PI_2:
        return 0.0
    if a > 40.0:                 # erf(a x) = 1 to double precision near x = 1
        return 1.0
    f = lambda x: erf(a * x) - x
    # f > 0 just above 0 (slope 2a/sqrt(pi) > 1) and f(1) = erf(a) - 1 < 0.
    lo = min(1e-3, 0.5 / a)
    while f(lo) <= 0.0 and lo > 1e-300:
        lo *= 0.5
    return sopt.brentq(f, lo, 1.0, xtol=1e-16, rtol=4 * np.finfo(float).eps, maxiter=200)


def quasilinear_gains_for_loop(A, B, Bw, Kt, nu: float, sigma_w: float) -> QLCSolution:
    """Loop-first QLC: from the quasilinear loop gain Kt = N K, find N and K.

    Raises ValueError when A + B Kt is not Schur stable; ``exists`` is False when a
    channel violates (*) (then only N_i = 0 meets (H.20) and no finite K exists).
    """
    A, B, Bw, Kt = (np.asarray(x, float) for x in (A, B, Bw, Kt))
    Acl = A + B @ Kt
    rho = max(abs(np.linalg.eigvals(Acl)))
    if rho >= 1.0:
        raise ValueError(f"quasilinear loop A + B N K is not Schur stable (spectral radius "
                         f"{rho:.6g})")
    P = lyapunov(Acl, Bw)
    s = np.sqrt(np.maximum(np.einsum("ij,jk,ik->i", Kt, P, Kt), 0.0))
    N = np.ones(len(s))
    exists = True
    for i, si in enumerate(s):
        if si == 0.0:
            continue                 # zero row: no signal, no saturation, N_i = 1 by (H.20)
        N[i] = _erf_root(nu / (math.sqrt(2.0) * sigma_w * si))
        exists &= N[i] > 0.0
    if not exists:
        return QLCSolution(N, np.full_like(Kt, np.nan), P, np.full(len(s), np.inf), np.inf, False,
                           "condition s_i^2 < 2 nu^2/(pi sigma_w^2) fails: "
                           "only N = 0 solves (H.20)")
    K = Kt / N[:, None]
    sol = QLCSolution(N, K, P, sigma_w * s / N, 0.0, True)
    sol.residual = fixed_point_residual(A, B, Bw, K, N, nu, sigma_w)
    return sol


def _F(A, B, Bw, K, N, nu, sigma_w) -> tuple[np.ndarray, np.ndarray | None]:
    """The right-hand side of (H.20) for a given N, with P from (H.22)."""
    Acl = A + B @ (N[:, None] * K)
    if max(abs(np.linalg.eigvals(Acl))) >= 1.0:
        return np.zeros_like(N), None        # unbounded variance: erf(0) = 0
    P = lyapunov(Acl, Bw)
    sig = sigma_w * np.sqrt(np.maximum(np.einsum("ij,jk,ik->i", K, P, K), 0.0))
    with np.errstate(divide="ignore"):
        out = np.where(sig > 0, erf(nu / (math.sqrt(2.0) * np.where(sig > 0, sig, 1.0))), 1.0)
    return out, P


def fixed_point_residual(A, B, Bw, K, N, nu, sigma_w) -> float:
    """max_i |N_i - erf(nu / (sqrt2 sigma_i))| with sigma from (H.21)-(H.22)."""
    N = np.asarray(N, float).reshape(-1)
    F, P = _F(np.asarray(A, float), np.asarray(B, float), np.asarray(Bw, float),
              np.asarray(K, float), N, nu, sigma_w)
    return float(np.max(np.abs(N - F))) if P is not None else math.inf


def solve_fixed_point(A, B, Bw, K, nu: float, sigma_w: float, N0=None,
                      tol: float = 1e-12, max_iter: int = 500) -> QLCSolution:
    """Gain-first QLC: N = F(N) for a given K, from N0 (default I).

    Damped fixed-point iteration, then Newton (scipy ``hybr``) polishing. A nonzero
    solution is accepted only if A + B N K is Schur and the residual is <= 1e-10.
    """
    A, B, Bw, K = (np.asarray(x, float) for x in (A, B, Bw, K))
    m = K.shape[0]
    N = np.ones(m) if N0 is None else np.asarray(N0, float).reshape(-1).copy()
    for _ in range(max_iter):
        F, _P = _F(A, B, Bw, K, N, nu, sigma_w)
        step = F - N
        if np.max(np.abs(step)) < tol:
            break
        N = N + 0.5 * step               # damping: the undamped map can oscillate
    if np.all(N > 1e-6):
        root = sopt.root(lambda x: x - _F(A, B, Bw, K, x, nu, sigma_w)[0], N, method="hybr",
                         options={"xtol": 1e-14})
        if root.success and np.all(root.x > 0):
            N = root.x
    F, P = _F(A, B, Bw, K, N, nu, sigma_w)
    residual = float(np.max(np.abs(N - F))) if P is not None else math.inf
    exists = P is not None and bool(np.all(N > 1e-8)) and residual <= 1e-10
    if not exists:
        return QLCSolution(N, K, P if P is not None else np.full((A.shape[0],) * 2, np.nan),
                           np.full(m, np.inf), residual, False,
                           "no nonzero fixed point of (H.20)-(H.22) reached from N0")
    sig = sigma_w * np.sqrt(np.einsum("ij,jk,ik->i", K, P, K))
    return QLCSolution(N, K, P, sig, residual, True)

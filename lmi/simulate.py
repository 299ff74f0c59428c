"""The saturated linear loop (H.18) under bounded random disturbances (Figs. H.6-H.7).

    xi(k+1) = A xi(k) + B sat_nu(K xi(k)) + Bw w(k),   y(k) = C xi(k) + D u(k) + E w(k)

sat_nu clips each component of u to [-nu, nu] (nu in the units of u, rad). The open
loop is u = 0. All runs advance together (vectorised over the first axis).
"""
from __future__ import annotations

import numpy as np


def uniform_disturbances(rng: np.random.Generator, runs: int, steps: int, lam: float,
                         q: int = 1) -> np.ndarray:
    """w(k) uniform in W = [-lambda, lambda]^q, shape (runs, steps, q)."""
    return rng.uniform(-lam, lam, size=(runs, steps, q))


def simulate_saturated(A, B, Bw, C, K, nu: float, w: np.ndarray, xi0=None, D=None, E=None,
                       closed_loop: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """(y, u) of (H.18) for disturbances w of shape (runs, steps, q); xi(0) = xi0 or 0."""
    A, B, Bw, C = (np.asarray(x, float) for x in (A, B, Bw, C))
    K = np.asarray(K, float)
    w = np.asarray(w, float)
    runs, steps, _q = w.shape
    n, m, p = A.shape[0], B.shape[1], C.shape[0]
    D = np.zeros((p, m)) if D is None else np.asarray(D, float)
    E = np.zeros((p, Bw.shape[1])) if E is None else np.asarray(E, float)
    xi = np.zeros((runs, n)) if xi0 is None else np.broadcast_to(np.asarray(xi0, float), (runs,
                                                                                          n)).copy()
    y = np.empty((runs, steps, p))
    u = np.zeros((runs, steps, m))
    for k in range(steps):
        if closed_loop:
            u[:, k] = np.clip(xi @ K.T, -nu, nu)
        y[:, k] = xi @ C.T + u[:, k] @ D.T + w[:, k] @ E.T
        xi = xi @ A.T + u[:, k] @ B.T + w[:, k] @ Bw.T
    return y, u


def l2_ratios(y: np.ndarray, w: np.ndarray) -> np.ndarray:
    """||y||_2 / ||w||_2 per run (H.16) over the simulated horizon."""
    return np.sqrt(np.sum(y ** 2, axis=(1, 2)) / np.sum(w ** 2, axis=(1, 2)))


def running_l2_ratio(y: np.ndarray, w: np.ndarray) -> np.ndarray:
    """||y||_{0..k} / ||w||_{0..k} for every k, shape (runs, steps)."""
    return np.sqrt(np.cumsum(np.sum(y ** 2, axis=2), axis=1)
                   / np.cumsum(np.sum(w ** 2, axis=2), axis=1))

"""Timing of one Theorem H.1 solve, for ``robustwalk.bench`` (field ``lmi_solve_ms``)."""
from __future__ import annotations

import math
import statistics
import time

import numpy as np

from .status import Solver, SolverStatus
from .synthesis import compiled_problem, design, solve_h1
from .system import LinearMap


def random_stable_map(n: int, m: int = 2, seed: int = 0, radius: float = 0.9) -> LinearMap:
    """A random stable n-state map with m inputs, one w and one y (fixed seed)."""
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(n, n))
    A *= radius / max(abs(np.linalg.eigvals(A)))
    return LinearMap(A, rng.normal(size=(n, m)), rng.normal(size=(n, 1)),
                     rng.normal(size=(1, n)), np.zeros((1, m)), np.zeros((1, 1)), 0.05, None)


def bench_solve(n_states: int = 24, seed: int = 0, nu_deg: float = 5.14, repeats: int = 3,
                system: LinearMap | None = None, solver: str = Solver.IPM) -> dict:
    """Cold design (two passes) then warm solves (one pass in the basis of the cold
    solution) with ``solver``: "ipm" (what :func:`lmi.synthesis.solve_h1` does: the
    structured interior-point method, falling back to Clarabel when it cannot certify
    the optimum) or "clarabel" (the cvxpy reference, alone). ``ms`` is the
    median warm wall time in milliseconds, ``ms_min`` the fastest."""
    sys_ = system if system is not None else random_stable_map(n_states, seed=seed)
    _lam, sigma_w = sys_.disturbance_level()
    nu = math.radians(nu_deg)
    t0 = time.perf_counter()
    cold = design(sys_, nu, sigma_w)
    cold_ms = 1e3 * (time.perf_counter() - t0)
    prob = compiled_problem(sys_.n, sys_.m, sys_.q, sys_.p)
    warm, iters = [], []
    for _ in range(repeats):
        t0 = time.perf_counter()
        if solver == Solver.IPM:     # what a sweep point does: IPM, Clarabel if it fails
            raw, _passes = solve_h1(sys_, nu, sigma_w, basis=cold.basis)
        else:
            raw = prob.solve(sys_, nu / sigma_w, cold.basis, solver=solver)
        warm.append(1e3 * (time.perf_counter() - t0))
        iters.append(raw.iterations)
        if raw.status != SolverStatus.OPTIMAL:
            raise RuntimeError(f"warm bench solve returned {raw.status}")
    return {"ms": statistics.median(warm), "ms_min": min(warm), "cold_ms": cold_ms,
            "warm_ms_all": warm, "iterations": iters, "n_states": sys_.n,
            "gamma_min": cold.gamma_min, "gamma_min_warm": math.sqrt(raw.g),
            "nu_deg": nu_deg, "solver": raw.solver, "cold_solver": cold.solver}

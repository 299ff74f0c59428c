"""The design JSON (SPEC's `design` fields) built from a Theorem H.1 result."""
from __future__ import annotations

import math

import numpy as np

from .system import LinearMap


def _clean(x):
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, (np.floating, np.integer)):
        return x.item()
    return x


def design_record(sys: LinearMap, result: dict, lam: float, system_file: str | None = None) -> dict:
    """Fields: nu_deg, gamma_min, K, A, B, Bw, C, sigma_w, lambda, fit.r2_holdout (null
    here, robot only), qlc.N (diagonal of N), plus D, E, the certificate (Pbar, L),
    solver status and time. Units: nu in deg (nu_rad in rad, the units of u)."""
    return {
        "nu_deg": math.degrees(result["nu"]),
        "nu_rad": result["nu"],
        "gamma_min": result["gamma_min"],
        "K": _clean(result["K"]),
        "A": _clean(sys.A), "B": _clean(sys.B), "Bw": _clean(sys.Bw), "C": _clean(sys.C),
        "D": _clean(sys.D), "E": _clean(sys.E),
        "sigma_w": result["sigma_w"],
        "lambda": lam,
        "fit": {"r2_holdout": None},
        "qlc": {
            "N": _clean(result["N"]),
            "sigma_u": _clean(result["sigma_u"]),
            "fixed_point_residual": result["qlc_residual"],
            "loop_gain_NK": _clean(result["Kt"]),
        },
        "certificate": {"P_bar": _clean(result["Pbar"]), "L": _clean(result["L"])},
        "solver": {
            "name": result["solver"],
            "status": result["status"],
            "time_s": result["solve_time_s"],
            "final_solve_time_s": result["final_solve_time_s"],
            "iterations": result["iterations"],
        },
        "state_labels": sys.state_labels,
        "system_file": system_file,
        "units": {"nu": "deg (nu_rad: rad, units of u)", "K": "u units per state unit",
                  "lambda": "units of w", "gamma_min": "units of y per unit of w"},
    }

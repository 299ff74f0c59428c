"""The design JSON (SPEC's `design` fields) built from a Theorem H.1 result."""
from __future__ import annotations

import math

from .jsonable import to_jsonable
from .synthesis import H1Design
from .system import LinearMap


class VerificationFailed(ValueError):
    """A design failed its independent verification (:func:`lmi.verify.verify_design`);
    ``failed`` names the checks."""

    def __init__(self, nu_deg: float, failed: list[str]):
        self.failed = failed
        super().__init__(f"design at nu = {nu_deg:g} deg failed verification: "
                         f"{', '.join(failed)}")


def design_record(sys: LinearMap, result: H1Design, lam: float,
                  system_file: str | None = None) -> dict:
    """Fields: nu_deg, gamma_min, K, A, B, Bw, C, sigma_w, lambda, fit.r2_holdout (null
    here, robot only), qlc.N (diagonal of N), plus D, E, the certificate (Pbar, L),
    solver status and time. Units: nu in deg (nu_rad in rad, the units of u)."""
    return {
        "nu_deg": math.degrees(result.nu),
        "nu_rad": result.nu,
        "gamma_min": result.gamma_min,
        # the bound the certificate guarantees: gamma_min, or above it for a least-effort gain
        "gamma": result.gamma,
        "gamma_factor": result.gamma_factor,
        "K": to_jsonable(result.K),
        "A": to_jsonable(sys.A), "B": to_jsonable(sys.B), "Bw": to_jsonable(sys.Bw),
        "C": to_jsonable(sys.C),
        "D": to_jsonable(sys.D), "E": to_jsonable(sys.E),
        "sigma_w": result.sigma_w,
        "lambda": lam,
        "fit": {"r2_holdout": None},
        "qlc": {
            "N": to_jsonable(result.N),
            "sigma_u": to_jsonable(result.sigma_u),
            "fixed_point_residual": result.qlc_residual,
            "loop_gain_NK": to_jsonable(result.Kt),
        },
        "certificate": {"P_bar": to_jsonable(result.Pbar), "L": to_jsonable(result.L)},
        "solver": {
            "name": result.solver,
            "status": result.status.value,
            "time_s": result.solve_time_s,
            "final_solve_time_s": result.final_solve_time_s,
            "iterations": result.iterations,
        },
        "state_labels": sys.state_labels,
        "system_file": system_file,
        "units": {"nu": "deg (nu_rad: rad, units of u)", "K": "u units per state unit",
                  "lambda": "units of w", "gamma_min": "units of y per unit of w"},
    }


def require_verified(rec: dict, nu_deg: float) -> None:
    """Raise :class:`VerificationFailed` naming the failed checks unless
    ``rec["verification"]`` passed."""
    v = rec["verification"]
    if not v["passed"]:
        raise VerificationFailed(nu_deg, [c for c in v["checks"] if not v[c]])

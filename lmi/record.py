"""The design JSON (SPEC's `design` fields) built from a Theorem H.1 result."""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from .jsonable import to_jsonable
from .synthesis import H1Design
from .system import LinearMap, MapFileError, from_dict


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


def load_linear_design(path: str) -> dict:
    """Theorem H.1's view of a design JSON (``python -m lmi``'s or ``robustwalk.design``'s):
    the linear map, K, nu and gamma_min, validated; MapFileError with one line. (The robot's
    controller reads the same file as ``robustwalk.controllers.outer_design.OuterDesign``.)
    Returns {"sys" (LinearMap), "K", "nu" (rad), "nu_deg", "gamma" (gamma_min), "lambda"}."""
    try:
        obj = json.loads(Path(path).read_text())
    except FileNotFoundError:
        raise MapFileError(f"gain file not found: {path}") from None
    except json.JSONDecodeError as exc:
        raise MapFileError(f"malformed JSON in {path}: {exc.msg} at line {exc.lineno}") from None
    except OSError as exc:
        raise MapFileError(f"cannot read {path}: {exc.strerror}") from None
    sys_ = from_dict(obj if isinstance(obj, dict) else None)
    for key in ("K", "nu_deg", "gamma_min"):
        if key not in obj:
            raise MapFileError(f"the gain file lacks '{key}'")
    try:
        K = np.asarray(obj["K"], float).reshape(sys_.m, sys_.n)
    except (TypeError, ValueError):
        raise MapFileError(f"'K' must be {sys_.m}x{sys_.n}") from None
    if not np.all(np.isfinite(K)):
        raise MapFileError("'K' has non-finite entries")
    nu_deg, gamma = obj["nu_deg"], obj["gamma_min"]
    for name, val in (("nu_deg", nu_deg), ("gamma_min", gamma)):
        if not (isinstance(val, (int, float)) and math.isfinite(val) and val > 0):
            raise MapFileError(f"'{name}' must be a positive number, got {val!r}")
    lam, _sw = sys_.disturbance_level()
    return {"sys": sys_, "K": K, "nu": math.radians(nu_deg), "nu_deg": float(nu_deg),
            "gamma": float(gamma), "lambda": lam}

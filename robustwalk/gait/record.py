"""The gait record and its JSON file.

A gait is what the ``rw`` and ``baseline`` controllers need to walk it (the virtual
constraints (5.3)-(5.4), the virtual compliance (5.7), the feedback law and the feedforward
table of (5.6)) and the post-impact state of its periodic orbit (the design model's, (3.1)),
with the figures that were computed when it was made. The stored gait is package data,
``robustwalk/data/gait.json``.

A gait file is a JSON object with ``theta_plus`` < ``theta_minus`` (rad, (5.4)), ``alpha``
(4 x 6 Bezier coefficients, rows q_mLS_st, q_LA_sw, q_mLS_sw, q_T, (5.3)), ``fixed_point``
(12 numbers, the design state (3.1) and its rates), and optionally ``vc`` (k_vc, k_vd,
q_mLS_vr of (5.7); default (7.1)'s), ``law`` ("ct" or "pd") and ``feedforward`` (4 x n
torques, 2 <= n <= 101, or empty); every number finite. Any other key is kept as a figure.
:func:`load_gait` checks all of it and raises :class:`GaitFileError` with a one-line message.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from robustwalk import layout as L
from robustwalk.bezier import N_COEFF
from robustwalk.controllers.outputs import FF_MAX
from robustwalk.controllers.regular import ALPHA_VC_RW
from robustwalk.terrain import read_json_file

GAIT_PATH = Path(__file__).resolve().parent.parent / "data" / "gait.json"
LAWS = ("ct", "pd")
#: keys of the file that are not figures
_RECORD_KEYS = {"theta_plus", "theta_minus", "alpha", "vc", "law", "feedforward", "fixed_point",
                "description", "alpha_rows", "fixed_point_names"}


class GaitFileError(ValueError):
    """A gait file that cannot be read or does not describe a gait (one-line message)."""


def _finite_array(d: dict, key: str, shape: tuple) -> np.ndarray:
    """d[key] as a float array of ``shape`` (-1: any length), every entry finite."""
    try:
        arr = np.asarray(d[key], dtype=float)
    except (TypeError, ValueError):
        raise GaitFileError(f"'{key}' must be numbers") from None
    if arr.ndim != len(shape) or any(n not in (-1, m) for n, m in zip(shape, arr.shape)):
        want = " x ".join("n" if n == -1 else str(n) for n in shape) or "a number"
        got = " x ".join(str(m) for m in arr.shape) or "a single number"
        raise GaitFileError(f"'{key}' must be {want}, got {got}")
    if not np.all(np.isfinite(arr)):
        raise GaitFileError(f"'{key}' has non-finite entries")
    return arr


@dataclass
class Gait:
    """A gait: the rw controller's virtual constraints and the fixed point they walk."""

    theta_plus: float
    theta_minus: float
    alpha: np.ndarray  # (4, 6) rows (mLS_st, LA_sw, mLS_sw, T); row 0 is used by baseline only
    vc: tuple = ALPHA_VC_RW
    law: str = "ct"
    feedforward: np.ndarray = field(default_factory=lambda: np.zeros((4, 0)))
    fixed_point: np.ndarray = field(default_factory=lambda: np.zeros(12))
    figures: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        """The JSON object of the gait file (numpy values are left for the writer to convert)."""
        d = {"description": "regular-walking gait of the design model under the rw controller "
                            "(Sec. 7.1), impact-compatible Bezier virtual constraints, computed "
                            "torque; see robustwalk.gait",
             "theta_plus": float(self.theta_plus), "theta_minus": float(self.theta_minus),
             "alpha_rows": ["q_mLS_st (baseline only)", "q_LA_sw", "q_mLS_sw", "q_T"],
             "alpha": np.asarray(self.alpha).tolist(), "vc": list(self.vc), "law": self.law,
             "feedforward": np.asarray(self.feedforward).tolist(),
             "fixed_point": np.asarray(self.fixed_point).tolist(),
             "fixed_point_names": list(L.DESIGN_NAMES) + ["d" + n for n in L.DESIGN_NAMES]}
        d.update(self.figures)
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "Gait":
        """The gait of a gait file's object, checked (see the module docstring)."""
        if not isinstance(d, dict):
            raise GaitFileError(f"a gait file holds a JSON object, not a {type(d).__name__}")
        missing = [k for k in ("theta_plus", "theta_minus", "alpha", "fixed_point") if k not in d]
        if missing:
            raise GaitFileError(f"no {', '.join(repr(k) for k in missing)}")
        th_p, th_m = (float(_finite_array(d, k, ())) for k in ("theta_plus", "theta_minus"))
        if not th_p < th_m:
            raise GaitFileError(f"theta_plus ({th_p:g}) must be below theta_minus ({th_m:g}): "
                                "theta grows over a step (5.4)")
        law = d.get("law", "ct")
        if law not in LAWS:
            raise GaitFileError(f"'law' must be one of {', '.join(LAWS)}, got {law!r}")
        vc = tuple(_finite_array(d, "vc", (3,)).tolist()) if "vc" in d else ALPHA_VC_RW
        ff = np.zeros((4, 0))
        if d.get("feedforward") not in (None, []):
            ff = _finite_array(d, "feedforward", (4, -1))
            if not 2 <= ff.shape[1] <= FF_MAX:
                raise GaitFileError(f"'feedforward' needs 2 to {FF_MAX} values of s, "
                                    f"got {ff.shape[1]}")
        return cls(theta_plus=th_p, theta_minus=th_m,
                   alpha=_finite_array(d, "alpha", (4, N_COEFF)), vc=vc, law=law,
                   feedforward=ff, fixed_point=_finite_array(d, "fixed_point", (12,)),
                   figures={k: v for k, v in d.items() if k not in _RECORD_KEYS})

    def copy(self) -> "Gait":
        return Gait(self.theta_plus, self.theta_minus, np.array(self.alpha, float), self.vc,
                    self.law, np.array(self.feedforward, float),
                    np.array(self.fixed_point, float), dict(self.figures))

def load_gait(path: str | Path | None = None) -> Gait:
    """The stored gait (package data) or the one in ``path``; a file that cannot be read or
    is not a gait raises :class:`GaitFileError` naming the file."""
    p = Path(path) if path is not None else GAIT_PATH
    try:
        obj = read_json_file(p, "gait file")
    except ValueError as exc:
        raise GaitFileError(str(exc)) from None
    try:
        return Gait.from_dict(obj)
    except GaitFileError as exc:
        raise GaitFileError(f"bad gait file {p}: {exc}") from None

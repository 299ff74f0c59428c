"""The gait record and its JSON file.

A gait is what the ``rw`` and ``baseline`` controllers need to walk it (the virtual
constraints (5.3)-(5.4), the virtual compliance (5.7), the feedback law and the feedforward
table of (5.6)) and the post-impact state of its periodic orbit (the design model's, (3.1)),
with the figures that were computed when it was made. The stored gait is package data,
``robustwalk/data/gait.json``.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from robustwalk import layout as L
from robustwalk.bezier import N_COEFF
from robustwalk.controllers.regular import ALPHA_VC_RW

GAIT_PATH = Path(__file__).resolve().parent.parent / "data" / "gait.json"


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
        known = {"theta_plus", "theta_minus", "alpha", "vc", "law", "feedforward", "fixed_point",
                 "description", "alpha_rows", "fixed_point_names"}
        ff = np.asarray(d.get("feedforward", []), float)
        return cls(theta_plus=float(d["theta_plus"]), theta_minus=float(d["theta_minus"]),
                   alpha=np.asarray(d["alpha"], float).reshape(4, N_COEFF),
                   vc=tuple(d.get("vc", ALPHA_VC_RW)), law=d.get("law", "ct"),
                   feedforward=ff.reshape(4, -1) if ff.size else np.zeros((4, 0)),
                   fixed_point=np.asarray(d.get("fixed_point", np.zeros(12)), float),
                   figures={k: v for k, v in d.items() if k not in known})

    def copy(self) -> "Gait":
        return Gait(self.theta_plus, self.theta_minus, np.array(self.alpha, float), self.vc,
                    self.law, np.array(self.feedforward, float),
                    np.array(self.fixed_point, float), dict(self.figures))

def load_gait(path: str | Path | None = None) -> Gait:
    """The stored gait (package data) or one from ``path``."""
    p = Path(path) if path is not None else GAIT_PATH
    with open(p) as fh:
        return Gait.from_dict(json.load(fh))

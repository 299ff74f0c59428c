"""The parameter vector the step-down (5.8) and recovery (6.6) controllers share,

    Theta = [alpha_T, k_vc, k_vd, q_mLS_vr],

some of the torso row's Bezier coefficients (5.3) and the stance leg-shape motor's virtual
compliance (5.7). The two differ only in which torso coefficients are free: Theta^SD all but the
first and last (Sec. 5.2.2), Theta^RC all but the last (Sec. 6.2.1). :class:`TorsoTheta` is the
vector; ``controllers.step_down.ThetaSD`` and ``controllers.recovery.ThetaRC`` name their
coefficients (``index``) and symbol (``symbol``) as class keywords.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from robustwalk.controllers import outputs as O

#: the torso row of alpha (``outputs.ROW_T``)
TORSO_ROW = O.ROW_T
#: the virtual compliance (5.7), in Theta's order after alpha_T: names and units (at the motor)
COMPLIANCE_NAMES = ("k_vc", "k_vd", "q_mLS_vr")
COMPLIANCE_UNITS = ("N m/rad", "N m s/rad", "rad")


@dataclass(frozen=True)
class TorsoTheta:
    """Theta: the torso coefficients alpha_T,k for k in ``ALPHA_T_INDEX`` (rad) and the
    virtual compliance (5.7). A subclass is declared ``class ThetaX(TorsoTheta,
    index=(...), symbol="Theta^X")``, which sets ``ALPHA_T_INDEX``, ``SYMBOL`` and the
    vector's ``NAMES`` ("alpha_T<k>", then the compliance's) and ``UNITS``."""

    alpha_T: tuple  # rad: torso Bezier coefficients alpha_T,k, k in ALPHA_T_INDEX (5.3)
    k_vc: float  # N m/rad at the stance leg-shape motor (5.7)
    k_vd: float  # N m s/rad at the motor (5.7)
    q_mLS_vr: float  # rad at the motor, rest position (5.7)

    ALPHA_T_INDEX = ()
    SYMBOL = "Theta"
    NAMES = COMPLIANCE_NAMES
    UNITS = COMPLIANCE_UNITS

    def __init_subclass__(cls, *, index: tuple, symbol: str, **kw):
        super().__init_subclass__(**kw)
        cls.ALPHA_T_INDEX = tuple(index)
        cls.SYMBOL = symbol
        cls.NAMES = tuple(f"alpha_T{k}" for k in index) + COMPLIANCE_NAMES
        cls.UNITS = ("rad",) * len(index) + COMPLIANCE_UNITS

    def __post_init__(self):
        object.__setattr__(self, "alpha_T", tuple(float(a) for a in self.alpha_T))
        if len(self.alpha_T) != len(self.ALPHA_T_INDEX):
            raise ValueError(f"alpha_T has {len(self.ALPHA_T_INDEX)} coefficients, not "
                             f"{len(self.alpha_T)}")
        for name in COMPLIANCE_NAMES:
            object.__setattr__(self, name, float(getattr(self, name)))

    def vector(self) -> np.ndarray:
        """The numbers in the order of :attr:`NAMES` ((5.8)/(5.15) for Theta^SD, (6.6)/(6.10)
        for Theta^RC)."""
        return np.array([*self.alpha_T, self.k_vc, self.k_vd, self.q_mLS_vr])

    @classmethod
    def from_vector(cls, v):
        v = [float(a) for a in v]
        n = len(cls.ALPHA_T_INDEX)
        if len(v) != len(cls.NAMES):
            raise ValueError(f"{cls.SYMBOL} has {len(cls.NAMES)} numbers, not {len(v)}")
        return cls(tuple(v[:n]), v[n], v[n + 1], v[n + 2])

    @classmethod
    def of_gait(cls, gait):
        """rw's values: the gait's torso coefficients and alpha_vc^RW (7.1)."""
        a = np.asarray(gait.alpha, float).reshape(O.N_OUT, -1)
        k_vc, k_vd, q_vr = gait.vc
        return cls(tuple(a[TORSO_ROW, list(cls.ALPHA_T_INDEX)]), k_vc, k_vd, q_vr)

    def to_dict(self) -> dict:
        return {"alpha_T": list(self.alpha_T), "k_vc": self.k_vc, "k_vd": self.k_vd,
                "q_mLS_vr": self.q_mLS_vr,
                "units": dict(zip(("alpha_T", "k_vc", "k_vd", "q_mLS_vr"),
                                  ("rad", "N m/rad (motor)", "N m s/rad (motor)",
                                   "rad (motor)")))}

    @classmethod
    def from_dict(cls, d: dict):
        return cls(tuple(d["alpha_T"]), d["k_vc"], d["k_vd"], d["q_mLS_vr"])

    @classmethod
    def load(cls, path: Path, what: str, make: str):
        """The optimised Theta stored as ``"theta"`` in the design file ``path``; a missing
        file names the command that makes it (``what``: the controller, for the message)."""
        if not path.is_file():
            raise FileNotFoundError(f"no {what} design at {path}: make it with `{make}`")
        with open(path) as fh:
            return cls.from_dict(json.load(fh)["theta"])

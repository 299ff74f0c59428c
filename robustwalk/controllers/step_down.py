"""The step-down controller of Sec. 5.2 ("active force control"), mode "SD".

It is the regular-walking controller (7.1) with a redesigned torso virtual constraint and its
own virtual compliance (5.7). Its parameters are (5.8),

    Theta^SD = [alpha_T, k_vc, k_vd, q_mLS_vr],

* ``alpha_T``: the torso Bezier coefficients between the first and the last (Sec. 5.2.2: "the
  first and last coefficients of the Bezier polynomials from the baseline controller are
  retained"). The torso row has M + 1 = 6 coefficients (degree 5), so alpha_T has 4:
  alpha_T,1..alpha_T,4 (rad). (5.15) has 7 numbers, 4 + 3: consistent.
* ``k_vc`` (N m/rad at the motor), ``k_vd`` (N m s/rad at the motor), ``q_mLS_vr`` (rad at the
  motor): the stance leg-shape motor as a shock absorber (5.7).

The swing-leg rows (q_LA_sw, q_mLS_sw) are rw's (Sec. 5.2.2: "the baseline virtual constraints
could be retained for the swing leg angle and shape"), and so are the torso row's first and
last coefficients, the phase variable's theta+/-, the feedback law and the continuation past
s = 1 (``S_EXTEND_RW``). With Theta^SD equal to rw's values (:meth:`ThetaSD.of_gait`) the
controller is rw (a test holds this). SD lasts one step (Sec. 5.2.1; t1 to t2 of Fig. 5.5);
which step is the business of whoever switches it in (the FSM, or a test harness).

The optimised Theta^SD lives in package data ``robustwalk/data/step_down.json``, made by
``python -m robustwalk.gait.step_down_design --write`` (the optimisation (5.9)-(5.14) on the design
model, ``robustwalk.gait.step_down``); :func:`load_theta` reads it.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from robustwalk.controller import Sensors
from robustwalk.controllers import outputs as O
from robustwalk.controllers.fsm_logic import DELTA_H
from robustwalk.controllers.regular import RegularWalking
from robustwalk.controllers.section import height_change_estimate

#: the torso row of alpha (rows mLS_st, LA_sw, mLS_sw, T)
TORSO_ROW = 3
#: the coefficients of the torso row that Theta^SD redesigns (5.8): all but the first and last
ALPHA_T_INDEX = (1, 2, 3, 4)
#: package data: the optimised Theta^SD and its figures (``robustwalk.gait.step_down``)
STEP_DOWN_PATH = Path(__file__).resolve().parents[1] / "data" / "step_down.json"
MAKE_STEP_DOWN = "python -m robustwalk.gait.step_down_design --write"


@dataclass(frozen=True)
class ThetaSD:
    """Theta^SD of (5.8)."""

    alpha_T: tuple  # rad: torso Bezier coefficients alpha_T,1..alpha_T,4 (5.3), (5.8)
    k_vc: float  # N m/rad at the stance leg-shape motor (5.7)
    k_vd: float  # N m s/rad at the motor (5.7)
    q_mLS_vr: float  # rad at the motor, rest position (5.7)

    NAMES = ("alpha_T1", "alpha_T2", "alpha_T3", "alpha_T4", "k_vc", "k_vd", "q_mLS_vr")
    UNITS = ("rad", "rad", "rad", "rad", "N m/rad", "N m s/rad", "rad")

    def __post_init__(self):
        object.__setattr__(self, "alpha_T", tuple(float(a) for a in self.alpha_T))
        if len(self.alpha_T) != len(ALPHA_T_INDEX):
            raise ValueError(f"alpha_T has {len(ALPHA_T_INDEX)} coefficients, not "
                             f"{len(self.alpha_T)}")
        for name in ("k_vc", "k_vd", "q_mLS_vr"):
            object.__setattr__(self, name, float(getattr(self, name)))

    def vector(self) -> np.ndarray:
        """The 7 numbers in the order of (5.8)/(5.15)."""
        return np.array([*self.alpha_T, self.k_vc, self.k_vd, self.q_mLS_vr])

    @classmethod
    def from_vector(cls, v) -> "ThetaSD":
        v = [float(a) for a in v]
        if len(v) != 7:
            raise ValueError(f"Theta^SD has 7 numbers, not {len(v)}")
        return cls(tuple(v[:4]), v[4], v[5], v[6])

    @classmethod
    def of_gait(cls, gait) -> "ThetaSD":
        """rw's values: the gait's torso coefficients and alpha_vc^RW (7.1)."""
        a = np.asarray(gait.alpha, float).reshape(4, -1)
        k_vc, k_vd, q_vr = gait.vc
        return cls(tuple(a[TORSO_ROW, list(ALPHA_T_INDEX)]), k_vc, k_vd, q_vr)

    def to_dict(self) -> dict:
        return {"alpha_T": list(self.alpha_T), "k_vc": self.k_vc, "k_vd": self.k_vd,
                "q_mLS_vr": self.q_mLS_vr,
                "units": dict(zip(("alpha_T", "k_vc", "k_vd", "q_mLS_vr"),
                                  ("rad", "N m/rad (motor)", "N m s/rad (motor)",
                                   "rad (motor)")))}

    @classmethod
    def from_dict(cls, d: dict) -> "ThetaSD":
        return cls(tuple(d["alpha_T"]), d["k_vc"], d["k_vd"], d["q_mLS_vr"])


#: (5.15): the thesis's optimum on its own gait (another gait than ours: a starting point)
THETA_THESIS = ThetaSD((0.1417, -0.2338, -0.7765, -0.0529), 2.1088, 0.1297, 2.7028)


class StepDown(RegularWalking):
    """rw with Theta^SD (5.8): the torso's middle coefficients and the virtual compliance.
    ``theta`` defaults to the stored optimum (:func:`load_theta`). On the detailed model pass
    ``gamma_vc`` (App. E (E.1), modification (A) of Sec. 5.3) as for rw."""

    mode = "SD"

    def __init__(self, gait, theta: ThetaSD | None = None, **kw):
        super().__init__(gait, **kw)
        self.theta = theta if theta is not None else load_theta()
        self.alpha_nominal[TORSO_ROW, list(ALPHA_T_INDEX)] = self.theta.alpha_T
        self.params[O.K_ALPHA:O.K_ALPHA + self.alpha_nominal.size] = self.alpha_nominal.ravel()
        self.params[O.K_KVC] = self.theta.k_vc
        self.params[O.K_KVD] = self.theta.k_vd
        self.params[O.K_QVR] = self.theta.q_mLS_vr
        self.k_vc_nominal = self.theta.k_vc


class BlindStepDown(RegularWalking):
    """rw with SD switched in for one step, blind (Sec. 5.2.1's switching policy, not the FSM):
    at the start of each step the height change of the landing that began it is estimated
    from the encoders (``controllers.section.height_change_estimate``); below ``-delta_h``
    (default the FSM's Delta H = 5 cm; the thesis's Ch. V uses 3 cm) the step is walked with
    Theta^SD, any other with rw's values. ``mode`` is "SD" or "RW" accordingly;
    ``estimates`` logs (step, estimate, mode)."""

    def __init__(self, gait, theta: ThetaSD | None = None, *, delta_h: float = DELTA_H,
                 robot_params=None, **kw):
        self.mode = "RW"
        self.estimates = []
        self.delta_h = delta_h
        self.robot_params = robot_params
        super().__init__(gait, **kw)
        self.theta_sd = theta if theta is not None else load_theta()
        self.theta_rw = ThetaSD.of_gait(gait)

    def start_of_step(self, sensors: Sensors) -> None:
        h = height_change_estimate(sensors.q, self.robot_params, sensors.stance)
        sd = sensors.step > 0 and h < -self.delta_h
        self.mode = "SD" if sd else "RW"
        self.estimates.append((int(sensors.step), float(h), self.mode))
        th = self.theta_sd if sd else self.theta_rw
        self.alpha[TORSO_ROW, list(ALPHA_T_INDEX)] = th.alpha_T
        self.params[O.K_KVD] = th.k_vd
        self.params[O.K_QVR] = th.q_mLS_vr
        self.k_vc_nominal = th.k_vc
        super().start_of_step(sensors)


def load_theta(path: str | Path | None = None) -> ThetaSD:
    """The optimised Theta^SD (package data, or ``path``)."""
    p = Path(path) if path is not None else STEP_DOWN_PATH
    if not p.is_file():
        raise FileNotFoundError(f"no step-down design at {p}: make it with `{MAKE_STEP_DOWN}`")
    with open(p) as fh:
        return ThetaSD.from_dict(json.load(fh)["theta"])

"""The step-up controller SU of Sec. 6.1: regular walking (7.1) with a re-designed virtual
compliance Theta^SU (6.1) and hand-designed swing-leg virtual constraints (6.4) for the step
after the swing toe landed on a higher tread.

What the thesis gives (Sec. 6.1):

* (6.1) ``Theta^SU := [k_vc, k_vd, q_mLS_vr]``, the stance leg's virtual compliance (5.7):
  stiffness (N m/rad at the motor), damping (N m s/rad at the motor), rest position (motor
  rad). The torso's virtual constraint is rw's, unchanged ("the baseline virtual constraints
  for the torso could be retained").
* (6.3) the thesis's optimum for H = 0.10 m: ``[1.2198, 0.1417, 2.7027]`` (its own model and
  gait; :data:`THETA_SU_THESIS`). Our optimum on our design model is
  ``robustwalk/data/step_up.json`` (``robustwalk.reflexes.theta_su``), loaded by :func:`load_theta`.
* (6.4) hand-tuned swing-leg coefficients for the thesis's gait (:data:`ALPHA_LA_SW_THESIS`
  in rad, :data:`ALPHA_MLS_SW_THESIS` in motor rad: the same units as our coefficients, whose
  rw rows are 3.08..3.47 rad and 4.2..18 motor rad), designed by the rule "the knee is bent
  rapidly by repositioning the swing motor leg shape, and the swing leg is also moved
  backward at the beginning of the gait ... to avoid re-striking the obstacle".

The thesis's (6.4) belongs to its own gait (its first coefficients are its orbit's
post-impact posture, not ours), so ours is derived by the same rule, :func:`su_swing_rows`:

* swing leg angle: ``a1`` ours (the post-impact posture: the output starts at zero error);
  ``a2 = a1 + LA_BACK_FRACTION (2.4625 - 2.9894)``, the leg moved backward at the start by
  half the thesis's amount (-0.263 rad); ``a3..a6`` ours (the thesis's ``a3..a6`` are within
  0.03 rad of ours but for ``a4``; ours keep the landing of our orbit). The fraction is our
  hand tuning, as the thesis's was, measured on the design model (H = 0.10 m, rw's and the
  thesis's Theta^SU alike): 0 and 0.25 let the swing toe strike the riser or exceed the
  friction limit at t1+, 1 (the thesis's full amount) asks so fast a backward swing that the
  stance toe slips at the first sample after t1 (|F_t/F_n| 1.9), 0.5 walks the step;
* swing leg shape (motor): ``a1`` ours; ``a2 = a1 + (6.3703 - 2.3232)`` (the knee starts to
  bend at the thesis's rate); ``a3, a4, a5 = 30, 30, 15`` motor rad, the thesis's absolute
  mid-swing knee bend (the same motor and transmission (2.4)); ``a6`` ours (the landing).

The step before, [t0, t1] of Fig. 6.1, is walked by rw "with the modification on the virtual
constraints for the swing leg ... so that robot can clear a 10 cm obstacle"; the thesis does
not print that modification. Ours (:func:`approach_swing_row`) is the thesis's own rule for
clearing a 10 cm obstacle, App. F's rapid elevation (``controllers.elevation``) applied from
the start of the step (s0 = 0: c = 30 motor rad, the s0 <= 0.5 pattern
``[a1, 30, 30, 18, a5, a6]``). :class:`StepUpApproach` is rw with it.

Everything else is rw's (law, sensing, torso, the 7.3 detailed-model modifications,
App. E's gamma_vc on k_vc).
"""

from __future__ import annotations

import json
from dataclasses import astuple, dataclass
from pathlib import Path

import numpy as np

from robustwalk.controllers.interface import Sensors
from robustwalk.controllers import outputs as O
from robustwalk.controllers.elevation import elevation
from robustwalk.controllers.outputs import ROW_LA_SW, ROW_MLS_SW
from robustwalk.controllers.regular import ALPHA_VC_RW, RegularWalking
from robustwalk.controllers.step_numbers import StepNumbers, load_step_numbers
from robustwalk.controllers.torso_theta import COMPLIANCE_NAMES, COMPLIANCE_UNITS
from robustwalk.controllers.fsm_logic import Mode

#: Sec. 6.1: the step-up controller is switched in at an impact higher than Delta H (m)
DELTA_H = 0.05
#: the stored optimum on our design model (``python -m robustwalk.reflexes.optimise_step_up
#: --write``)
STEP_UP_PATH = Path(__file__).resolve().parents[1] / "data" / "step_up.json"
#: package data: Theta^SU optimised on the detailed model over a scenario set
#: (``robustwalk.reflexes.detailed_protocol``)
STEP_UP_DETAILED_PATH = STEP_UP_PATH.with_name("step_up.detailed.json")

#: (6.4), thesis's gait: swing leg angle (rad) and swing leg-shape motor (motor rad)
ALPHA_LA_SW_THESIS = (2.9894, 2.4625, 3.2327, 3.2277, 3.5248, 3.4748)
ALPHA_MLS_SW_THESIS = (2.3232, 6.3703, 30.0000, 30.0000, 15.0000, 3.8979)
#: our hand tuning of (6.4)'s backward swing at the start (module docstring)
LA_BACK_FRACTION = 0.5


@dataclass(frozen=True)
class ThetaSU:
    """(6.1): the stance leg's virtual compliance (5.7) of the step-up controller."""

    k_vc: float  # N m/rad at the stance leg-shape motor
    k_vd: float  # N m s/rad at the motor
    q_mls_vr: float  # rad at the motor, the rest position

    #: the interface the reflex designs search over (``controllers.torso_theta.TorsoTheta``'s):
    #: no torso coefficients, (6.1) keeps rw's torso row
    SYMBOL = "Theta^SU"
    NAMES = COMPLIANCE_NAMES
    UNITS = COMPLIANCE_UNITS

    def as_tuple(self) -> tuple[float, float, float]:
        return tuple(float(v) for v in astuple(self))

    def vector(self) -> np.ndarray:
        return np.array(self.as_tuple())

    @classmethod
    def from_vector(cls, v) -> "ThetaSU":
        if len(v) != 3:
            raise ValueError(f"Theta^SU has 3 numbers, not {len(v)}")
        return cls(*(float(a) for a in v))

    @classmethod
    def of_gait(cls, gait) -> "ThetaSU":
        """rw's values, alpha_vc^RW (7.1)."""
        return cls(*gait.vc)

    def to_dict(self) -> dict:
        return {"k_vc": self.k_vc, "k_vd": self.k_vd, "q_mLS_vr": self.q_mls_vr,
                "units": {"k_vc": "N m/rad (motor)", "k_vd": "N m s/rad (motor)",
                          "q_mLS_vr": "rad (motor)"}}

    @classmethod
    def from_dict(cls, d: dict) -> "ThetaSU":
        return cls(d["k_vc"], d["k_vd"], d["q_mLS_vr"])


#: (6.3): the thesis's optimum (its model and gait), H = 0.10 m
THETA_SU_THESIS = ThetaSU(1.2198, 0.1417, 2.7027)
#: (7.1): rw's virtual compliance, alpha_vc^RW = [1.8, 0.1297, 2.7]
THETA_RW = ThetaSU(*ALPHA_VC_RW)


def load_theta(path: Path | str | None = None) -> ThetaSU:
    """Theta^SU from the stored optimum (``robustwalk/data/step_up.json``)."""
    data = json.loads(Path(path or STEP_UP_PATH).read_text())
    return ThetaSU.from_dict(data["theta"])


def su_swing_rows(alpha) -> tuple[np.ndarray, np.ndarray]:
    """Our (6.4): the swing leg-angle and leg-shape rows of the SU step, derived from the 4 x 6
    rw coefficients ``alpha`` by the thesis's rule (module docstring)."""
    a = np.asarray(alpha, float).reshape(O.N_OUT, 6)
    la = a[ROW_LA_SW].copy()
    la[1] = la[0] + LA_BACK_FRACTION * (ALPHA_LA_SW_THESIS[1] - ALPHA_LA_SW_THESIS[0])
    mls = a[ROW_MLS_SW].copy()
    mls[1] = mls[0] + (ALPHA_MLS_SW_THESIS[1] - ALPHA_MLS_SW_THESIS[0])
    mls[2:5] = ALPHA_MLS_SW_THESIS[2:5]
    return la, mls


def approach_swing_row(alpha) -> np.ndarray:
    """The swing leg-shape row of the step onto the riser, [t0, t1]: App. F's elevation
    (F.3)-(F.4) from s0 = 0 (c = 30 motor rad), ``[a1, 30, 30, 18, a5, a6]``."""
    a = np.asarray(alpha, float).reshape(O.N_OUT, 6)
    return elevation(a[ROW_MLS_SW], 0.0).alpha_tilde


class StepUp(RegularWalking):
    """SU (Sec. 6.1): rw with the virtual compliance ``theta`` (6.1) and, with
    ``swing_modification``, our (6.4) swing-leg rows, at every step it walks."""

    mode = Mode.SU

    def __init__(self, gait, theta: ThetaSU | None = None, *, swing_modification: bool = True,
                 **kw):
        super().__init__(gait, **kw)
        self.theta = theta if theta is not None else load_theta()
        self.swing_modification = swing_modification
        k_vc, k_vd, q_vr = self.theta.as_tuple()
        self.params[O.K_KVC], self.params[O.K_KVD], self.params[O.K_QVR] = k_vc, k_vd, q_vr
        self.k_vc_nominal = k_vc
        if swing_modification:
            la, mls = su_swing_rows(self.alpha_nominal)
            self.alpha_nominal[ROW_LA_SW] = la
            self.alpha_nominal[ROW_MLS_SW] = mls
            self.alpha[:] = self.alpha_nominal


class StepUpApproach(RegularWalking):
    """rw with the swing leg-shape row of :func:`approach_swing_row` at every step: the step
    [t0, t1] of Fig. 6.1 onto a tread up to 10 cm higher."""

    mode = Mode.RW

    def __init__(self, gait, **kw):
        super().__init__(gait, **kw)
        self.alpha_nominal[ROW_MLS_SW] = approach_swing_row(self.alpha_nominal)
        self.alpha[:] = self.alpha_nominal


class SwitchAtStep(RegularWalking):
    """Test harness (not an FSM): ``first`` walks the steps before ``at`` (steps completed),
    then ``then`` from the start of step ``at`` on, its params and law state copied in at that
    step's start. Both are built on the same gait and options; ``mode`` follows."""

    def __init__(self, first: RegularWalking, then: RegularWalking, at: int = 1):
        # rw with ``first``'s options; each step's numbers and law parameters are adopted
        # from the controller that walks it (``_adopt``)
        super().__init__(first.gait, **first.options)
        self._first, self._then, self._at = first, then, at
        self._adopt(first)

    def _pick(self, sensors: Sensors) -> RegularWalking:
        return self._then if sensors.step >= self._at else self._first

    def _adopt(self, c: RegularWalking) -> None:
        # the law's other parameters too: the two may differ in more than their numbers
        self.params[:] = c.params  # in place: the simulator holds this array
        load_step_numbers(self, StepNumbers.of(c), c.mode)

    def reset(self, sensors: Sensors) -> None:
        self._adopt(self._pick(sensors))
        super().reset(sensors)

    def on_step(self, sensors: Sensors) -> None:
        self._adopt(self._pick(sensors))
        super().on_step(sensors)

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

On the detailed model Sec. 5.3 adds (A) gamma_vc on k_vc (rw's, App. E), (B) "the swing leg
height is increased according to the platform height calculated at impact" (here
:func:`raised_swing_row`) and (C) "a one-step transition phase ... between the step-down and
baseline controller" (here :func:`transition_theta`, :class:`StepDownTransition`, mode
"SD->RW"). :func:`step_down_params` and :func:`transition_params` give what a switch loads
for each step (:func:`sd_numbers`, loaded by ``step_numbers.load_step_numbers``);
:class:`BlindStepDown` is the blind harness that uses them.

The optimised Theta^SD lives in package data ``robustwalk/data/step_down.json``, made by
``python -m robustwalk.reflexes.optimise_step_down --write`` (the optimisation (5.9)-(5.14) on the
design
model, ``robustwalk.reflexes.theta_sd``); :func:`load_theta` reads it.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from robustwalk.bezier import N_COEFF
from robustwalk.controllers.interface import Sensors
from robustwalk.controllers.elevation import GAMMA_LS_MLS, shortened_leg_shape
from robustwalk.controllers.outputs import ROW_MLS_SW
from robustwalk.controllers.fsm_logic import DELTA_H, Mode
from robustwalk.controllers.regular import RegularWalking
from robustwalk.kinematics import height_change_estimate
from robustwalk.controllers.step_numbers import StepNumbers, load_step_numbers
from robustwalk.controllers.torso_theta import TORSO_ROW, TorsoTheta

#: the coefficients of the torso row that Theta^SD redesigns (5.8): all but the first and last
ALPHA_T_INDEX = (1, 2, 3, 4)
#: package data: the optimised Theta^SD and its figures (``robustwalk.reflexes.theta_sd``)
STEP_DOWN_PATH = Path(__file__).resolve().parents[1] / "data" / "step_down.json"
MAKE_STEP_DOWN = "python -m robustwalk.reflexes.optimise_step_down --write"
#: package data: Theta^SD optimised on the detailed model over a scenario set
#: (``robustwalk.reflexes.detailed_protocol``)
STEP_DOWN_DETAILED_PATH = STEP_DOWN_PATH.with_name("step_down.detailed.json")


@dataclass(frozen=True)
class ThetaSD(TorsoTheta, index=ALPHA_T_INDEX, symbol="Theta^SD"):
    """Theta^SD of (5.8): alpha_T,1..alpha_T,4 (rad), k_vc, k_vd, q_mLS_vr (5.7); the 7 numbers
    of (5.15) (:class:`~robustwalk.controllers.torso_theta.TorsoTheta`)."""


#: (5.15): the thesis's optimum on its own gait (another gait than ours: a starting point)
THETA_THESIS = ThetaSD((0.1417, -0.2338, -0.7765, -0.0529), 2.1088, 0.1297, 2.7028)


#: (B) of Sec. 5.3: the swing leg-shape coefficients shortened after a drop. Not the first
#: (the leg shape the impact left, where the row starts) and not the last two (they shape the
#: landing on the lower tread, where the nominal leg length is right).
RAISE_INDEX = (1, 2, 3)


def raised_swing_row(row, drop: float, gamma: float = GAMMA_LS_MLS) -> np.ndarray:
    """(B) of Sec. 5.3, "the swing leg height is increased according to the platform height
    calculated at impact": the swing leg-shape row ``row`` (6, motor rad) with coefficients
    :data:`RAISE_INDEX` moved to the leg shape of a leg ``drop`` metres shorter, by (F.1)-(F.2)
    (``elevation.shortened_leg_shape``: leg length 2 l cos q_LS, 2 l = 1 m), coefficient by
    coefficient. Why: the swing toe starts on the platform, ``drop`` above the stance toe, so
    relative to the hip the nominal swing path runs ``drop`` below the platform until the toe
    passes its edge (measured: the toe drags 0.22 m along it, docs/controllers.md). ``drop``
    <= 0 returns the row unchanged."""
    out = np.array(row, float)
    if drop <= 0.0:
        return out
    for k in RAISE_INDEX:
        out[k] = gamma * shortened_leg_shape(out[k] / gamma, drop)
    return out


def transition_theta(gait, theta_sd: ThetaSD) -> ThetaSD:
    """(C) of Sec. 5.3, the one-step transition "to connect the two phases smoothly": the torso
    coefficient alpha_T,k (k = 1..4) weighs rw's value by k/5 and Theta^SD's by 1 - k/5, so the
    row leaves along SD's (alpha_T,0 and alpha_T,1 set b(0), b'(0)) and arrives along rw's
    (alpha_T,4, alpha_T,5 set b(1), b'(1)); the first and last are rw's in both. The virtual
    compliance (5.7) is constant within a step in the law, so it is halfway between the two:
    the mean of Theta^SD's and rw's k_vc, k_vd, q_mLS_vr. Our reading; the thesis gives no
    formula."""
    rw = ThetaSD.of_gait(gait)
    w = np.array(ALPHA_T_INDEX, float) / (N_COEFF - 1)
    sd_v, rw_v = theta_sd.vector(), rw.vector()
    # written as SD's value plus a share of the difference, so rw's values give rw's exactly
    alpha_t = sd_v[:4] + w * (rw_v[:4] - sd_v[:4])
    return ThetaSD.from_vector(np.r_[alpha_t, sd_v[4:] + 0.5 * (rw_v[4:] - sd_v[4:])])


@dataclass(frozen=True)
class StepParams:
    """What one step of the step-down sequence loads into rw's params: its mode, the torso
    coefficients and virtual compliance (a Theta^SD, rw's values in RW) and the drop (m, >= 0)
    the swing leg-shape row is raised for ((B), :func:`raised_swing_row`; 0: rw's row)."""

    mode: str  # "RW", "SD" or "SD->RW"
    theta: ThetaSD
    drop: float  # m, >= 0


def drop_of(height: float, delta_h: float = DELTA_H) -> float:
    """The drop (m, >= 0) the swing row is raised for after a landing of estimated height
    change ``height`` (m, ``kinematics.height_change_estimate``): -height below -``delta_h``
    (the drop that switches SD in), else 0."""
    return -float(height) if height < -delta_h else 0.0


def step_down_params(theta_sd: ThetaSD, height: float, delta_h: float = DELTA_H) -> StepParams:
    """The SD step (t1 to t2) after a landing estimated ``height`` (m) below: Theta^SD (5.8) and
    (B)'s raise for that drop."""
    return StepParams(Mode.SD, theta_sd, drop_of(height, delta_h))


def transition_params(gait, theta_sd: ThetaSD, height: float,
                      delta_h: float = DELTA_H) -> StepParams:
    """The transition step after SD ((C)): :func:`transition_theta`; ``height`` is the estimate
    at the impact that ended the SD step, so (B) raises the swing row only if that landing
    dropped again (on a flat lower tread it is rw's row)."""
    return StepParams(Mode.SD_TO_RW, transition_theta(gait, theta_sd), drop_of(height, delta_h))


def sd_numbers(base: StepNumbers, p: StepParams) -> StepNumbers:
    """The numbers of a step of the step-down sequence: ``base`` (rw's) with the torso's
    middle coefficients and the virtual compliance of ``p.theta`` (5.8), and the swing
    leg-shape row raised for ``p.drop`` by (B) when it is positive."""
    a = np.array(base.alpha, float)
    a[TORSO_ROW, list(ALPHA_T_INDEX)] = p.theta.alpha_T
    if p.drop > 0.0:
        a[ROW_MLS_SW] = raised_swing_row(a[ROW_MLS_SW], p.drop)
    a.setflags(write=False)
    return StepNumbers(a, p.theta.k_vc, p.theta.k_vd, p.theta.q_mLS_vr)


class StepDown(RegularWalking):
    """rw with Theta^SD (5.8): the torso's middle coefficients and the virtual compliance.
    ``theta`` defaults to the stored optimum (:func:`load_theta`). On the detailed model pass
    ``gamma_vc`` (App. E (E.1), modification (A) of Sec. 5.3) as for rw; ``drop`` (m, >= 0)
    raises the swing leg-shape row by (B) (:func:`raised_swing_row`; default 0, Sec. 5.2.2's
    rw row)."""

    mode = Mode.SD

    def __init__(self, gait, theta: ThetaSD | None = None, *, drop: float = 0.0, **kw):
        super().__init__(gait, **kw)
        self.theta = theta if theta is not None else load_theta()
        p = StepParams(Mode.SD, self.theta, float(drop))
        load_step_numbers(self, sd_numbers(StepNumbers.of(self), p), p.mode)


class StepDownTransition(RegularWalking):
    """The transition step SD -> RW ((C) of Sec. 5.3, :func:`transition_params`), mode
    "SD->RW"; ``height`` (m) is the estimate at the impact that began it."""

    mode = Mode.SD_TO_RW

    def __init__(self, gait, theta_sd: ThetaSD | None = None, *, height: float = 0.0,
                 delta_h: float = DELTA_H, **kw):
        super().__init__(gait, **kw)
        self.theta_sd = theta_sd if theta_sd is not None else load_theta()
        p = transition_params(gait, self.theta_sd, height, delta_h)
        load_step_numbers(self, sd_numbers(StepNumbers.of(self), p), p.mode)


class BlindStepDown(RegularWalking):
    """rw with SD switched in blind (Sec. 5.2.1's switching policy, not the FSM): at the start
    of each step the height change of the landing that began it is estimated from the encoders
    (``kinematics.height_change_estimate``). Below ``-delta_h`` (default the FSM's
    Delta H = 5 cm; the thesis's Ch. V uses 3 cm) the step is walked with Theta^SD
    (:func:`step_down_params`), the step after an SD step with the transition
    (:func:`transition_params`, when ``transition``), any other with rw's values, untouched.
    ``raise_swing`` applies (B) to the SD (and transition) steps. ``mode`` is "SD", "SD->RW"
    or "RW"; ``estimates`` logs (step, estimate, mode)."""

    def __init__(self, gait, theta: ThetaSD | None = None, *, delta_h: float = DELTA_H,
                 raise_swing: bool = True, transition: bool = True, robot_params=None, **kw):
        self.mode = Mode.RW
        self.estimates = []
        self.delta_h = delta_h
        self.raise_swing = raise_swing
        self.transition = transition
        self.robot_params = robot_params
        super().__init__(gait, **kw)
        self.theta_sd = theta if theta is not None else load_theta()
        self.theta_rw = ThetaSD.of_gait(gait)
        #: rw's numbers, which every step's are made from
        self.rw_numbers = StepNumbers.of(self)

    def plan(self, step: int, h: float) -> StepParams:
        """The params of step ``step``, whose landing was estimated ``h`` (m); in RW, rw's own
        values (written as they are, so the walk is rw's bit for bit)."""
        if step > 0 and h < -self.delta_h:
            p = step_down_params(self.theta_sd, h, self.delta_h)
        elif self.transition and self.mode == Mode.SD:
            p = transition_params(self.gait, self.theta_sd, h, self.delta_h)
        else:
            return StepParams(Mode.RW, self.theta_rw, 0.0)
        return p if self.raise_swing else StepParams(p.mode, p.theta, 0.0)

    def start_of_step(self, sensors: Sensors) -> None:
        h = height_change_estimate(sensors.q, self.robot_params, sensors.stance)
        p = self.plan(int(sensors.step), h)
        load_step_numbers(self, sd_numbers(self.rw_numbers, p), p.mode)
        self.estimates.append((int(sensors.step), float(h), self.mode))
        super().start_of_step(sensors)


def load_theta(path: str | Path | None = None) -> ThetaSD:
    """The optimised Theta^SD (package data, or ``path``)."""
    return ThetaSD.load(Path(path) if path is not None else STEP_DOWN_PATH, "step-down",
                        MAKE_STEP_DOWN)

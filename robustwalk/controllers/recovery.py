"""The recovery controller RC of Sec. 6.2.1, mode "RC": the step after a late trip.

After a late trip (6.5) the rapid-lowering reflex (RL) lowers the swing foot to the ground
(t1 of Fig. 6.5); RC walks the ensuing step, [t1, t2]. It is the regular-walking controller
(7.1) with a redesigned torso virtual constraint, its own virtual compliance (5.7) and swing-leg
rows of its own. Its optimised parameters are (6.6),

    Theta^RC = [alpha~_T, k_vc, k_vd, q_mLS_vr],

* ``alpha_T``: the torso Bezier coefficients but the last (Sec. 6.2.1: "the last coefficient of
  the torso virtual constraint for the baseline controller is retained in order to provide a
  smooth transition to the baseline phase"). The torso row has 6 (degree 5), so 5 are free,
  alpha_T,0..alpha_T,4 (rad); with the 3 numbers of the compliance that makes 8, the count of
  (6.10): consistent.
* ``k_vc`` (N m/rad at the motor), ``k_vd`` (N m s/rad at the motor), ``q_mLS_vr`` (rad at the
  motor), as in :class:`~robustwalk.controllers.step_down.ThetaSD`.

The swing-leg rows are "tuned by hand" in the thesis against (6.11)-(6.14) and not printed. Ours
are a rule, :func:`rc_swing_rows`, checked against (6.11)-(6.14) on the design model by the
optimisation (``robustwalk.reflexes.theta_rc``):

* swing leg angle: rw's row (the thesis names no change to it; (6.11)-(6.12) only bound it);
* swing leg-shape motor: App. F's rapid elevation from s0 = 0 (``controllers.elevation``:
  ``[a1, 30, 30, 18, a5, a6]`` motor rad), the thesis's own rule for a foot that clears a 10 cm
  obstacle ((6.13) asks the toe above 10 cm in mid-step), with the landing coefficients
  ``a5 = a6`` set to the leg shape :data:`Q_LS_LANDING` = 23 deg, the middle of (6.14)'s
  20-26 deg, times gamma_LS->mLS = 31.42 ((2.4)): the knee bent for a landing on a 10 cm
  obstacle, held at zero rate at the end of the step.

Everything else is rw's (theta+/-, the law, ``S_EXTEND_RW``, gamma_vc and the 7.3 modifications
on the detailed model). With Theta^RC equal to rw's values (:meth:`ThetaRC.of_gait`) and
``swing_rows=False`` the controller is rw, param for param (a test). RC lasts one step; which
step is the business of whoever switches it in (the FSM, or a test harness).

The optimised Theta^RC lives in package data ``robustwalk/data/recovery.json``, made by
``python -m robustwalk.reflexes.optimise_recovery --write``; :func:`load_theta` reads it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from robustwalk.controllers import outputs as O
from robustwalk.controllers.elevation import GAMMA_LS_MLS, elevation
from robustwalk.controllers.outputs import ROW_MLS_SW
from robustwalk.controllers.regular import RegularWalking
from robustwalk.controllers.step_up import ROW_LA_SW
from robustwalk.controllers.torso_theta import TORSO_ROW, TorsoTheta
from robustwalk.controllers.fsm_logic import Mode

#: the coefficients of the torso row that Theta^RC redesigns (6.6): all but the last
ALPHA_T_INDEX = (0, 1, 2, 3, 4)
#: (6.14)'s band for the swing leg shape at t2b, rad, and the landing leg shape of our swing
#: rows, its middle (23 deg)
Q_LS_SW_T2B_BAND = (math.radians(20.0), math.radians(26.0))
Q_LS_LANDING = 0.5 * (Q_LS_SW_T2B_BAND[0] + Q_LS_SW_T2B_BAND[1])
#: package data: the optimised Theta^RC and its figures (``robustwalk.reflexes.theta_rc``)
RECOVERY_PATH = Path(__file__).resolve().parents[1] / "data" / "recovery.json"
MAKE_RECOVERY = "python -m robustwalk.reflexes.optimise_recovery --write"
#: package data: Theta^RC optimised on the detailed model over a scenario set
#: (``robustwalk.reflexes.detailed_protocol``)
RECOVERY_DETAILED_PATH = RECOVERY_PATH.with_name("recovery.detailed.json")


@dataclass(frozen=True)
class ThetaRC(TorsoTheta, index=ALPHA_T_INDEX, symbol="Theta^RC"):
    """Theta^RC of (6.6): alpha_T,0..alpha_T,4 (rad), k_vc, k_vd, q_mLS_vr (5.7); the 8 numbers
    of (6.10) (:class:`~robustwalk.controllers.torso_theta.TorsoTheta`)."""


#: (6.10): the thesis's optimum on its own gait (another gait than ours: a starting point)
THETA_RC_THESIS = ThetaRC((-0.0910, -0.1702, 0.0655, -0.2912, -0.1901), 1.2421, 0.3, 2.7)


def rc_swing_rows(alpha) -> tuple[np.ndarray, np.ndarray]:
    """Our swing rows of the RC step (module docstring) from the 4 x 6 rw coefficients
    ``alpha``: (swing leg angle row, rad; swing leg-shape motor row, motor rad)."""
    a = np.asarray(alpha, float).reshape(O.N_OUT, 6)
    mls = elevation(a[ROW_MLS_SW], 0.0).alpha_tilde.copy()  # App. F from s0 = 0
    mls[4] = mls[5] = GAMMA_LS_MLS * Q_LS_LANDING
    return a[ROW_LA_SW].copy(), mls


class Recovery(RegularWalking):
    """rw with Theta^RC (6.6) and, with ``swing_rows``, our swing rows (:func:`rc_swing_rows`).
    ``theta`` defaults to the stored optimum (:func:`load_theta`). On the detailed model pass
    ``gamma_vc`` (App. E (E.1)) and ``detailed_mods`` as for rw."""

    mode = Mode.RC

    def __init__(self, gait, theta: ThetaRC | None = None, *, swing_rows: bool = True, **kw):
        super().__init__(gait, **kw)
        self.theta = theta if theta is not None else load_theta()
        self.swing_rows = swing_rows
        self.alpha_nominal[TORSO_ROW, list(ALPHA_T_INDEX)] = self.theta.alpha_T
        if swing_rows:
            la, mls = rc_swing_rows(self.alpha_nominal)
            self.alpha_nominal[ROW_LA_SW] = la
            self.alpha_nominal[ROW_MLS_SW] = mls
        self.params[O.K_ALPHA:O.K_ALPHA + self.alpha_nominal.size] = self.alpha_nominal.ravel()
        self.params[O.K_KVC] = self.theta.k_vc
        self.params[O.K_KVD] = self.theta.k_vd
        self.params[O.K_QVR] = self.theta.q_mLS_vr
        self.k_vc_nominal = self.theta.k_vc


def load_theta(path: str | Path | None = None) -> ThetaRC:
    """The optimised Theta^RC (package data, or ``path``)."""
    return ThetaRC.load(Path(path) if path is not None else RECOVERY_PATH, "recovery",
                        MAKE_RECOVERY)

"""The regular-walking controller of Sec. 7.1: three virtual constraints (q_LA_sw, q_mLS_sw,
q_T) and the stance leg-shape motor as the virtual compliance (5.7) with
alpha_vc^RW = [k_vc, k_vd, q_mLS_vr] = [1.8, 0.1297, 2.7] (7.1).

On the detailed model (Sec. 7.3):
* 7.3.1.1 / App. E: k_vc is multiplied by gamma_vc = 2.5 (E.1) so that in series with the
  cable stretch it realises the designed stiffness;
* 7.3.1.3 (b): if the stance leg shape q_LS_st exceeds 10 deg at the start of a step, the two
  middle Bezier coefficients of the swing leg-shape motor are raised by ``scuff_gain`` times
  the excess (motor rad per rad of leg shape), so the swing toe does not scuff;
* 7.3.2: if the stance knee (2 q_LS_st) is bent beyond ``knee_nominal`` at the start of a step,
  the virtual compliance is softened: k_vc is divided by ``1 + soften_gain * excess``.
* 7.3.1.2 (10 % stiffer inner leg) compensates the boom's spherical geometry, which a planar
  model does not have: not applied.
"""

from __future__ import annotations

import math

import numpy as np

from robustwalk import layout as L
from robustwalk.controllers.interface import Capability, Sensors
from robustwalk.controllers import outputs as O
from robustwalk.controllers.base import VirtualConstraintController
from robustwalk.controllers.update_law import ROWS, control_coefficients
from robustwalk.params import Transmission
from robustwalk.controllers.fsm_logic import Mode

#: alpha_vc^RW of (7.1): N m/rad, N m s/rad at the motor, rad at the motor
ALPHA_VC_RW = (1.8, 0.1297, 2.7)
#: App. E (E.1)
GAMMA_VC_DETAILED = 2.5
#: how far past s = 1 the outputs continue along their tangent (``outputs.outputs``); on the
#: detailed model the toe meets a 3 cm lower tread at s = 1.19, a 5 cm one (H.4's deepest) at
#: 1.34 with the outputs held; the value was chosen on training terrains, docs/controllers.md
S_EXTEND_RW = 1.2
#: 7.3.1.3 (b): the swing leg-shape motor's rise per rad of excess stance leg shape: the
#: motor-to-leg-shape ratio gamma_LS->mLS of (2.4), so the swing leg shortens by the excess
SCUFF_GAIN = Transmission().ls_to_mls


class RegularWalking(VirtualConstraintController):
    """Three outputs and the virtual compliance (5.7), (7.1)."""

    kind = 1
    mode = Mode.RW
    capabilities = frozenset({Capability.STEP_UPDATE})

    def __init__(self, gait, *, detailed_mods: bool = False,
                 scuff_threshold: float = math.radians(10.0),
                 scuff_gain: float = SCUFF_GAIN, knee_nominal: float = math.radians(60.0),
                 soften_gain: float = 2.0, **kw):
        kw.setdefault("s_extend", S_EXTEND_RW)
        super().__init__(gait, **kw)
        self.detailed_mods = detailed_mods
        self.scuff_threshold = scuff_threshold
        self.scuff_gain = scuff_gain
        self.knee_nominal = knee_nominal
        self.soften_gain = soften_gain
        self.k_vc_nominal = float(self.params[O.K_KVC])
        self.options.update(detailed_mods=detailed_mods, scuff_threshold=scuff_threshold,
                            scuff_gain=scuff_gain, knee_nominal=knee_nominal,
                            soften_gain=soften_gain)

    # -- the step-to-step update (App. H.2.2) --------------------------------------------------
    update = None  # u(k) for the current step (rad, (H.7)), None: none
    #: callable(sensors) -> u(k) at each step's start (the outer loop), or None for a step it
    #: does not act in
    update_policy = None

    def set_update(self, u) -> None:
        """Add the control polynomials (H.4)-(H.6) of u = [alpha^1, alpha^2] (rad) to the
        outputs of the current step (``update_law``); held until the next step's start."""
        self.alpha[list(ROWS)] = self.alpha_nominal[list(ROWS)] + control_coefficients(u)
        self.update = np.array(u, float)

    def start_of_step(self, sensors: Sensors) -> None:
        self.update = None
        if self.update_policy is not None:
            u = self.update_policy(sensors)
            if u is not None:
                self.set_update(u)
        self.params[O.K_KVC] = self.k_vc_nominal
        if not self.detailed_mods:
            return
        q_ls = float(sensors.q[L.LS])
        excess = q_ls - self.scuff_threshold
        if excess > 0.0:
            a = self.alpha  # view into params
            a[2, 2] += self.scuff_gain * excess
            a[2, 3] += self.scuff_gain * excess
        knee_excess = 2.0 * q_ls - self.knee_nominal
        if knee_excess > 0.0:
            self.params[O.K_KVC] = self.k_vc_nominal / (1.0 + self.soften_gain * knee_excess)

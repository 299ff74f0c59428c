"""The common Python side of the virtual-constraint controllers: packing a gait into the
compiled law's params vector and the event hooks (step start, relabelling test (3.18))."""

from __future__ import annotations

import numpy as np

from robustwalk import layout as L
from robustwalk.bezier import N_COEFF, phase, theta_of
from robustwalk.controllers.interface import SENSING, CompiledController, Sensing, Sensors
from robustwalk.controllers import outputs as O
from robustwalk.controllers.fsm_logic import S_EARLY, Mode  # (3.18)'s s_early: its one home
from robustwalk.controllers.model import model_block
from robustwalk.params import MabelParams

#: Default torque limit (N m at each motor): the thesis reports commanded torques up to about
#: +/- 10 N m; the gait is designed to stay inside this, the law clips at it.
U_MAX = 10.0
#: Default computed-torque output dynamics: ddy + 2 zeta w dy + w^2 y = 0, w = 40 rad/s,
#: zeta = 1 (settles in about 0.15 s, a third of a step).
CT_OMEGA = 40.0
#: Default PD gains of (5.6) per output row (mLS_st, LA_sw, mLS_sw, T): leg-shape rows in
#: N m/rad and N m s/rad at the motor, leg-angle and torso rows at the joint. (5.6) names the law,
#: the thesis gives no gains: these are this package's choice (docs/controllers.md,
#: "Feedforward + PD(+I)"), and every walk, course and study of the package is walked with
#: them.
PD_KP = (3.0, 900.0, 3.0, 1500.0)
PD_KD = (0.06, 25.0, 0.06, 70.0)
#: Realistic sensing: low-pass time constant of the numerical derivative (s).
DQ_TAU = 3.0e-3


def encoder_resolutions(params: MabelParams | None = None, boom_radius: float | None = None):
    """Resolution of each relabelled coordinate (3.27) from the encoders of Sec. 2.3: the motor,
    pulley and spring encoders at 2048 counts/rev; q_LA through the thigh encoder (19.8:1);
    q_LS is half the knee angle (knee encoder, 2048 counts/rev); the torso encoder (3:1); the
    hip from the boom pitch (17.6:1) and tower (7.3987:1) encoders at the boom radius."""
    params = params if params is not None else MabelParams()
    e = params.encoders
    R = boom_radius if boom_radius is not None else params.boom.length
    res = np.zeros(L.N_DETAILED)
    for k in range(2):
        b = L.LEG_BLOCK * k
        res[b + L.LA] = e.thigh
        res[b + L.MLA] = e.joint
        res[b + L.LS] = 0.5 * e.joint
        res[b + L.MLS] = e.joint
        res[b + L.BSP] = e.joint
    res[L.TORSO] = e.torso
    res[L.HIP_X] = e.tower * R
    res[L.HIP_Y] = e.boom_pitch * R
    return res


class VirtualConstraintController(CompiledController):
    """Bezier virtual constraints (5.1)-(5.5) imposed by computed torque or by (5.6).

    ``gait`` is a :class:`robustwalk.gait.Gait` (or anything with ``theta_plus``,
    ``theta_minus``, ``alpha`` (4 x 6), ``vc`` = (k_vc, k_vd, q_mLS_vr), ``feedforward``
    (4 x n) and ``law``). ``law``: "ct" (computed torque) or "pd" ((5.6)); default the gait's.
    ``sensing``: "exact" or "realistic". ``gamma_vc``: App. E's correction of k_vc (1 on the
    design model, 2.5 on the detailed model).
    """

    kernel = O.vc_kernel
    kind = 0
    mode = Mode.RW

    def __init__(self, gait, *, law: str | None = None, sensing: str = "exact",
                 gamma_vc: float = 1.0, u_max: float = U_MAX, ct_omega: float = CT_OMEGA,
                 pd_gains=None, s_early: float = S_EARLY, s_extend: float = 1.0,
                 params: MabelParams | None = None):
        law = law if law is not None else getattr(gait, "law", "ct")
        if law not in ("ct", "pd"):
            raise ValueError(f"law must be 'ct' or 'pd', not {law!r}")
        if sensing not in SENSING:
            raise ValueError(f"sensing must be one of {', '.join(SENSING)}, not {sensing!r}")
        sensing = Sensing(sensing)
        self.gait = gait
        self.law = law
        self.sensing = sensing
        self.s_early = s_early
        p = np.zeros(O.PARAMS_SIZE)
        p[O.K_KIND] = self.kind
        p[O.K_LAW] = 0.0 if law == "ct" else 1.0
        p[O.K_SENSING] = 0.0 if sensing == Sensing.EXACT else 1.0
        p[O.K_THP] = gait.theta_plus
        p[O.K_THM] = gait.theta_minus
        p[O.K_S_EXTEND] = s_extend
        p[O.K_SNAP_DELAY] = O.SNAP_OFF  # the outer loop's section snapshot: off
        self.alpha_nominal = np.array(gait.alpha, float).reshape(O.N_OUT, N_COEFF)
        p[O.K_ALPHA:O.K_ALPHA + O.N_OUT * N_COEFF] = self.alpha_nominal.ravel()
        if law == "ct":
            p[O.K_KP:O.K_KP + O.N_OUT] = ct_omega ** 2
            p[O.K_KD:O.K_KD + O.N_OUT] = 2.0 * ct_omega
        else:
            kp, kd, ki = pd_gains if pd_gains is not None else (PD_KP, PD_KD, (0.0,) * 4)
            p[O.K_KP:O.K_KP + O.N_OUT] = kp
            p[O.K_KD:O.K_KD + O.N_OUT] = kd
            p[O.K_KI:O.K_KI + O.N_OUT] = ki
        k_vc, k_vd, q_vr = gait.vc
        p[O.K_KVC], p[O.K_KVD], p[O.K_QVR], p[O.K_GVC] = k_vc, k_vd, q_vr, gamma_vc
        p[O.K_UMAX] = u_max
        p[O.K_DQ_TAU] = DQ_TAU
        mp = params if params is not None else MabelParams()
        p[O.K_GLA] = mp.transmission.la_to_mla
        p[O.K_DT] = mp.sample_period
        p[O.K_RES:O.K_RES + L.N_DETAILED] = encoder_resolutions(mp)
        ff = np.asarray(getattr(gait, "feedforward", np.zeros((4, 0))), float)
        if ff.size:
            n = ff.shape[1]
            if n > O.FF_MAX or ff.shape[0] != 4:
                raise ValueError("feedforward table must be 4 x n with n <= 101")
            p[O.K_FF_N] = n
            for j in range(4):
                p[O.K_FF + O.FF_MAX * j:O.K_FF + O.FF_MAX * j + n] = ff[j]
        p[O.K_MODEL:O.K_MODEL + len(model_block())] = model_block()
        self.params = p
        self.state = np.zeros(O.STATE_SIZE)
        #: the options it was built with (a controller of the same kind is built from them)
        self.options = {"law": law, "sensing": sensing, "gamma_vc": gamma_vc, "u_max": u_max,
                        "ct_omega": ct_omega, "pd_gains": pd_gains, "s_early": s_early,
                        "s_extend": s_extend, "params": params}

    # -- views -------------------------------------------------------------------------------
    @property
    def alpha(self) -> np.ndarray:
        """The Bezier coefficients in use this step (4 x 6)."""
        return self.params[O.K_ALPHA:O.K_ALPHA + O.N_OUT * N_COEFF].reshape(O.N_OUT, N_COEFF)

    def phase_of(self, q: np.ndarray) -> float:
        return phase(theta_of(q[L.LA], q[L.TORSO]), self.params[O.K_THP], self.params[O.K_THM])[0]

    def output_values(self, q: np.ndarray, dq: np.ndarray):
        """(y, dy, s) of a relabelled reading, exact (no sensing model)."""
        y, dy, s, *_ = O.outputs(O.design_state(np.asarray(q, float), np.asarray(dq, float)),
                                 self.params)
        return y, dy, s

    @property
    def controlled_rows(self) -> list[int]:
        return [1, 2, 3] if self.kind == 1 else [0, 1, 2, 3]

    # -- hooks ---------------------------------------------------------------------------------
    def reset(self, sensors: Sensors) -> None:
        self.state[:] = 0.0
        self.params[O.K_ALPHA:O.K_ALPHA + O.N_OUT * N_COEFF] = self.alpha_nominal.ravel()
        self.start_of_step(sensors)

    def allow_relabel(self, sensors: Sensors) -> bool:
        """(3.18): a touchdown ends the step only late in it, s >= s_early."""
        return self.phase_of(sensors.q) >= self.s_early

    def on_step(self, sensors: Sensors) -> None:
        # the legs swapped names: so do the sensing filter's memories
        for base in (O.S_QPREV, O.S_DQF):
            blk = self.state[base:base + L.N_DETAILED]
            blk[:] = L.swap_leg_coordinates(blk)
        self.state[O.S_IY:O.S_IY + O.N_OUT] = 0.0
        self.params[O.K_ALPHA:O.K_ALPHA + O.N_OUT * N_COEFF] = self.alpha_nominal.ravel()
        self.start_of_step(sensors)

    def start_of_step(self, sensors: Sensors) -> None:
        """Event-based modifications at the start of a step (subclasses)."""

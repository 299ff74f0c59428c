"""The finite-state machine of Figs. 6.7 and 7.2 as a controller: ``fsm`` in ``walk``.

It is regular walking (7.1) whose parameters are replaced at each impact by those of the step
mode the machine enters, and changed inside a step when the swing leg trips. The decisions are
``controllers.fsm_logic`` (pure; its module docstring gives the surfaces (6.5), (6.15), (6.16),
(7.3)-(7.5) and the thresholds' choices); this module maps the simulator's hooks onto its events
and each mode onto the numbers the compiled law reads:

* ``RW`` (7.1): rw's gait coefficients and alpha_vc^RW.
* ``SD`` (Sec. 5.2): :class:`~robustwalk.controllers.step_down.StepDown`'s (Theta^SD (5.8))
  with Sec. 5.3 (B), the swing leg-shape row raised for the estimated drop
  (``step_down.raised_swing_row``); the step after it, when the machine goes back to RW, is
  Sec. 5.3 (C)'s transition (``step_down.transition_theta``, recorded as mode "SD->RW"; the
  machine's state is RW).
* ``SU`` (Sec. 6.1): :class:`~robustwalk.controllers.step_up.StepUp`'s (Theta^SU (6.1) and our
  (6.4) swing rows).
* ``RC`` (Sec. 6.2.1): :class:`~robustwalk.controllers.recovery.Recovery`'s (Theta^RC (6.6)).

Theta^SD, Theta^SU and Theta^RC are by default the detailed protocol's optima (chosen on the
detailed model over scenario sets), the design protocol's with ``thetas="design"``, the
thesis's printed ones with ``thetas="thesis"`` (:data:`THETA_SETS`, :func:`reflex_thetas`).
* ``RE`` (Sec. 6.2.2, App. F): from the trip on, the swing leg-shape row is App. F's
  (``controllers.elevation.elevation``: (F.1)-(F.4) at the trip's phase s0 and the measured
  swing leg shape chi), the rest of the step mode's numbers kept.
* ``RL`` (Sec. 6.2.1): "the controller is not changed until the swing foot touches the ground";
  only the mode (and so the next impact's arc, -> RC) changes.

Every step mode's numbers come from building that controller with the same options (law,
sensing, gamma_vc, the 7.3 modifications), so a mode here is exactly the controller the tests of
its own module hold; the 7.3 modifications (``RegularWalking.start_of_step``: the scuff raise and
the softened k_vc) apply at the start of every step, whatever its mode.

Hooks (``robustwalk.controllers.interface.Controller``):

* ``on_event(sensors, "touchdown")`` -> ``fsm_logic.Contact("toe", ...)``;
  ``on_event(sensors, "shin_contact")`` with the swing shin's switch closed -> ``Contact("shin")``
  (a stance-shin closure is not a trip of the swing leg);
* ``allow_relabel`` -> ``fsm_logic.accepts_touchdown``: the legs swap only at a landing;
* ``on_step`` (first reading of the new step) -> ``fsm_logic.Impact`` with the encoders'
  height-change estimate of that reading (``kinematics.height_change_estimate``) and s, q_abs and
  the swing toe's advance of the last touchdown reading of the step that ended.

What the machine reads is what the robot reads: the phase s (5.4), q_abs = q_LA_sw + q_T, the
swing toe's position relative to the stance toe and the height change are computed from the
encoder angles (quantised to their resolutions with ``sensing="realistic"``, as the compiled law
does) and the two swing-leg switches. It is told nothing about the terrain.

``transitions`` logs every event that the machine saw (time, step, event, arc, the numbers the
guard read); ``walk --json`` prints it as ``fsm_transitions``.
"""

from __future__ import annotations


import numpy as np

from robustwalk import layout as L
from robustwalk.bezier import phase, theta_of
from robustwalk.controllers.interface import Capability, Sensing, Sensors
from robustwalk.controllers import fsm_logic as FL
from robustwalk.controllers.fsm_logic import Mode
from robustwalk.controllers import outputs as O
from robustwalk.controllers.elevation import elevation
from robustwalk.controllers.outputs import ROW_MLS_SW
from robustwalk.controllers.regular import RegularWalking
from robustwalk.kinematics import height_change_estimate, swing_shin_front, toe_offsets
from robustwalk.controllers.step_up import THETA_SU_THESIS, StepUp
from robustwalk.controllers.step_down import (THETA_THESIS, StepDown, StepParams, ThetaSD,
                                              drop_of, sd_numbers, transition_theta)
from robustwalk.controllers.step_numbers import StepNumbers, load_step_numbers

#: the modes whose numbers are loaded at an impact (``fsm_logic.STEP_MODES``)
STEP_MODES = FL.STEP_MODES
#: the recorded mode of Sec. 5.3 (C)'s transition step (the machine's state is RW)
TRANSITION_MODE = Mode.SD_TO_RW
#: the drop (m) the design protocol's Theta^SD was designed for (Sec. 5.2.3)
SD_DESIGN_DROP = 0.20
#: the rise (m) the design protocol's Theta^SU and the (6.4) swing rows were designed for
SU_DESIGN_RISE = 0.10
#: the reflexes' parameters the machine walks (``walk --thetas``):
#:
#: * "detailed" (the default): the optima of the detailed protocol, each Theta chosen on the
#:   detailed model over a scenario set (``robustwalk/data/*.detailed.json``, made by
#:   ``reflexes.detailed_protocol``);
#: * "design": the design protocol's optima, one scenario each on the design model
#:   (``robustwalk/data/step_down.json``, ``step_up.json``, ``recovery.json``, made by
#:   ``reflexes.theta_sd``, ``theta_su``, ``theta_rc`` on S^H alone, ``reflexes.surface``);
#: * "thesis": the printed (5.15), (6.3), (6.10) (the thesis's own model and gait).
THETA_SETS = ("detailed", "design", "thesis")
DEFAULT_THETAS = "detailed"
#: per set, the height change (m) from which the schedules walk the whole Theta^SD and SU's
#: numbers (:meth:`FsmWalking.scheduled_theta_sd`): the design protocol's one scenario, or
#: the smallest height of the detailed protocol's set (``reflexes.detailed_protocol``:
#: drops of 10-25 cm, rises of 8-12.5 cm), below which it was not designed
SCHEDULE_FULL = {"detailed": {Mode.SD: 0.10, Mode.SU: 0.08},
                 "design": {Mode.SD: SD_DESIGN_DROP, Mode.SU: SU_DESIGN_RISE},
                 "thesis": {Mode.SD: SD_DESIGN_DROP, Mode.SU: SU_DESIGN_RISE}}
#: per set, the smallest estimated drop (m) whose SD step walks (a share of) Theta^SD; below
#: it the SD step walks rw's values (raised by (B), the transition (C) after it). Delta H for
#: the design and thesis sets; 8 cm for the detailed set, 2 cm below its smallest scenario:
#: its Theta^SD, designed for 10-25 cm drops, walked at a 20-30 % share on the 5-6.5 cm drops
#: of rough ground made the machine fall on 44 of the 100 training terrains at 2-6.5 cm
#: (``random:100``-``199``), 37 from 6.5 cm or 8 cm on (rw 29)
SCHEDULE_FROM = {"detailed": 0.08, "design": FL.DELTA_H, "thesis": FL.DELTA_H}


def reflex_thetas(thetas: str = DEFAULT_THETAS) -> dict:
    """Theta^SD, Theta^SU and Theta^RC of the set ``thetas`` (:data:`THETA_SETS`), by mode."""
    from robustwalk.controllers import recovery, step_down, step_up

    if thetas == "detailed":
        return {Mode.SD: step_down.load_theta(step_down.STEP_DOWN_DETAILED_PATH),
                Mode.SU: step_up.load_theta(step_up.STEP_UP_DETAILED_PATH),
                Mode.RC: recovery.load_theta(recovery.RECOVERY_DETAILED_PATH)}
    if thetas == "design":
        return {Mode.SD: step_down.load_theta(), Mode.SU: step_up.load_theta(),
                Mode.RC: recovery.load_theta()}
    if thetas == "thesis":
        return {Mode.SD: THETA_THESIS, Mode.SU: THETA_SU_THESIS, Mode.RC: recovery.THETA_RC_THESIS}
    raise ValueError(f"unknown thetas {thetas!r}: expected one of {', '.join(THETA_SETS)}")


#: the guard logged for a decision of the machine that a restricted machine does not walk
NOT_WALKED = "not walked"


def restricted(state: FL.FsmState, arc: FL.Arc, current: FL.FsmState, modes,
               why: str | None = None) -> tuple[FL.FsmState, FL.Arc]:
    """The machine's decision (``state``, ``arc``) taken from ``current`` as a machine that
    walks only ``modes`` takes it: a target outside them is RW after an impact and the current
    mode after a contact, the arc's guard saying so, with ``why`` (default: the modes walked)
    (pure)."""
    if state.mode in modes:
        return state, arc
    note = f"{arc.guard}; {NOT_WALKED} ({why or 'walked: ' + ', '.join(modes)})"
    if arc.kind == "impact":
        return FL.FsmState(Mode.RW), FL.Arc(arc.source, arc.kind, note, Mode.RW)
    return current, FL.Arc(arc.source, arc.kind, note, current.mode)


def gated(state: FL.FsmState, arc: FL.Arc, height_change: float,
          reflex_from: dict) -> tuple[FL.FsmState, FL.Arc]:
    """An impact's decision (``state``, ``arc``) with SD and SU entered only past the heights
    ``reflex_from`` (mode -> m, e.g. {"SD": 0.08}): a smaller change begins an RW step, the
    guard saying so (pure)."""
    floor = reflex_from.get(state.mode)
    if arc.kind != "impact" or floor is None or abs(height_change) >= floor:
        return state, arc
    note = f"{arc.guard}; |h| < {floor:g} m: {NOT_WALKED} (reflex_from)"
    return FL.FsmState(Mode.RW), FL.Arc(arc.source, arc.kind, note, Mode.RW)


def default_step_controllers(gait, thetas: str = DEFAULT_THETAS, **kw) -> dict[str, RegularWalking]:
    """The four step modes' controllers on ``gait`` with the options ``kw`` (law, sensing,
    gamma_vc, detailed_mods, ...): rw; SD, SU and RC with the Thetas of the set ``thetas``
    (:func:`reflex_thetas`)."""
    from robustwalk.controllers.recovery import Recovery

    th = reflex_thetas(thetas)
    return {Mode.RW: RegularWalking(gait, **kw), Mode.SD: StepDown(gait, th[Mode.SD], **kw),
            Mode.SU: StepUp(gait, th[Mode.SU], **kw), Mode.RC: Recovery(gait, th[Mode.RC], **kw)}


class FsmWalking(RegularWalking):
    """The controller of Ch. VII: RW, SD, SU and the trip reflexes RE, RL, RC of Fig. 6.7,
    switched by the surfaces of Fig. 7.2 (``controllers.fsm_logic``). ``walked_modes``: the
    modes walked (default every one; e.g. ("RW", "RE") for App. H.5's rapid elevation alone),
    ``walked_why`` what the log says of a decision not walked.

    ``thresholds``: a ``fsm_logic.Thresholds`` (default ``Thresholds.for_gait``: the module's
    constants, with q_early computed for this gait's theta+/-). ``step_controllers``: a dict mode ->
    controller for "RW", "SD", "SU", "RC" (default :func:`default_step_controllers` with this
    controller's options); only their numbers (:class:`StepNumbers`) are used. With a
    ``StepDown`` as "SD" the SD step is raised for its drop ((B)) and, with ``transition``,
    followed by the transition step ((C)) built on the Theta^SD walked. With ``sd_schedule``
    that Theta^SD is scheduled on the estimated drop (:meth:`scheduled_theta_sd`), in full from
    ``sd_design_drop`` (SU's from ``su_design_rise``; default: the heights of the set
    ``thetas``, :data:`SCHEDULE_FULL`).
    ``robot_params``: the ``MabelParams`` of the thigh and shin lengths the kinematic
    estimates use (default the measured robot's). ``thetas``: the reflexes' parameter set of
    the default step controllers (:data:`THETA_SETS`). ``reflex_from``: mode -> height (m),
    SD and SU entered only on a change at least that large (:func:`gated`; default: from
    Delta H, as Fig. 7.2). Other options are rw's."""

    capabilities = frozenset({Capability.STEP_UPDATE, Capability.FSM})

    def __init__(self, gait, *, thresholds: FL.Thresholds | None = None,
                 step_controllers: dict | None = None, robot_params=None,
                 transition: bool = True, sd_schedule: bool = True,
                 sd_design_drop: float | None = None, thetas: str = DEFAULT_THETAS,
                 sd_schedule_from: float | None = None,
                 su_schedule: bool = True, su_design_rise: float | None = None,
                 walked_modes=None, walked_why: str | None = None,
                 reflex_from: dict | None = None, **kw):
        super().__init__(gait, **kw)
        self.reflex_from = {} if reflex_from is None else dict(reflex_from)
        if not set(self.reflex_from) <= {Mode.SD, Mode.SU}:
            raise ValueError(f"reflex_from takes SD and SU, not {sorted(self.reflex_from)}")
        if walked_modes is not None and not {Mode.RW} <= set(walked_modes) <= set(FL.MODES):
            raise ValueError(f"walked_modes must include RW and be of {', '.join(FL.MODES)}, "
                             f"not {walked_modes!r}")
        self.walked_modes = None if walked_modes is None else tuple(walked_modes)
        self.walked_why = walked_why
        if thresholds is None:
            thresholds = FL.Thresholds.for_gait(gait.theta_plus, gait.theta_minus)
        self.thresholds = thresholds
        self.robot_params = robot_params
        if step_controllers is not None and thetas != DEFAULT_THETAS:
            raise ValueError("thetas chooses the default step controllers: not with "
                             "step_controllers")
        self.thetas = thetas
        ctrls = step_controllers if step_controllers is not None else \
            default_step_controllers(gait, thetas, **kw)
        missing = set(STEP_MODES) - set(ctrls)
        if missing:
            raise ValueError(f"step_controllers lacks {', '.join(sorted(missing))}")
        self.numbers = {m: StepNumbers.of(ctrls[m]) for m in STEP_MODES}
        sd = ctrls[Mode.SD]
        # with a StepDown as SD the machine knows its Theta^SD: (B), (C) and the schedule
        self.theta_sd = sd.theta if isinstance(sd, StepDown) else None
        self.theta_rw = ThetaSD.of_gait(gait)
        self.transition = bool(transition) and self.theta_sd is not None
        self.sd_schedule = bool(sd_schedule)
        self.su_schedule = bool(su_schedule)
        full = SCHEDULE_FULL[thetas] if thetas in SCHEDULE_FULL else SCHEDULE_FULL["design"]
        self.su_design_rise = float(full[Mode.SU] if su_design_rise is None else su_design_rise)
        if self.su_design_rise <= self.thresholds.delta_h:
            raise ValueError("su_design_rise must exceed Delta H")
        self.sd_design_drop = float(full[Mode.SD] if sd_design_drop is None else sd_design_drop)
        if self.sd_design_drop <= self.thresholds.delta_h:
            raise ValueError("sd_design_drop must exceed Delta H")
        self.sd_schedule_from = float(SCHEDULE_FROM[thetas] if sd_schedule_from is None
                                      else sd_schedule_from)
        if not self.thresholds.delta_h <= self.sd_schedule_from < self.sd_design_drop:
            raise ValueError("sd_schedule_from must be in [Delta H, sd_design_drop)")
        self._theta_walked = self.theta_sd  # the Theta^SD of the last SD step
        self.fsm = FL.FsmState()
        self.mode = self.fsm.mode
        self.transitions: list[dict] = []
        self.elevations: list = []  # the App. F row of each RE (controllers.elevation.Elevation)
        self._landing = None  # (s, q_abs, toe_x) of the last touchdown reading
        self._pending = None  # an early contact being confirmed (fsm_logic choice (i))
        self._toe_x0 = 0.0  # toe_x at the step's first reading (fsm_logic, choice (g))
        self._step_mode = Mode.RW  # the mode the current step began in

    # -- what the encoders say ---------------------------------------------------------------
    def measured_dq(self, sensors: Sensors) -> np.ndarray:
        """The rates the machine reads: exact, or the law's numerical rates of the encoders
        (``outputs.sense``'s filter, as of the last sample)."""
        if self.sensing == Sensing.EXACT:
            return np.asarray(sensors.dq, float)
        return np.array(self.state[O.S_DQF:O.S_DQF + L.N_DETAILED], float)

    def measured_q(self, sensors: Sensors) -> np.ndarray:
        """The angles the machine reads: exact, or quantised to the encoders' resolutions
        (``sensing="realistic"``, the same rounding as ``outputs.sense``)."""
        q = np.asarray(sensors.q, float)
        if self.sensing == Sensing.EXACT:
            return q
        res = self.params[O.K_RES:O.K_RES + L.N_DETAILED]
        out = q.copy()
        pos = res > 0.0
        out[pos] = res[pos] * np.floor(q[pos] / res[pos] + 0.5)
        return out

    def guard_values(self, sensors: Sensors) -> tuple[float, float, float]:
        """(s, q_abs, toe_x) of a reading: the phase (5.4) unclipped, q_LA_sw + q_T (6.5)
        and the swing toe's horizontal position relative to the stance toe (m)."""
        q = self.measured_q(sensors)
        s = float(phase(theta_of(q[L.LA], q[L.TORSO]), self.params[O.K_THP],
                        self.params[O.K_THM])[0])
        q_abs = float(q[L.LEG_BLOCK + L.LA] + q[L.TORSO])
        toe_x = toe_offsets(q, self.robot_params, sensors.stance)[0]
        return s, q_abs, toe_x

    # -- applying a mode ---------------------------------------------------------------------
    def scheduled_theta_sd(self, drop: float) -> ThetaSD:
        """Theta^SD for an estimated drop (m, > Delta H): rw's values plus the share
        w = (drop - Delta H) / (sd_design_drop - Delta H), clipped to [0, 1], of the way to
        the stored Theta^SD. Ours, not the thesis's: (5.15) is the optimum for one drop, 20 cm;
        measured on the detailed model it loses 6-7 cm drops that rw's values walk (its
        landings come short, q_abs below q_early), and rw's values lose 18-22 cm drops that it
        walks (docs/controllers.md, "The fsm controller")."""
        if not self.sd_schedule:
            return self.theta_sd
        if drop < self.sd_schedule_from:
            return self.theta_rw
        w = self._schedule_share(drop, self.sd_design_drop)
        if w >= 1.0:
            return self.theta_sd
        if w <= 0.0:
            return self.theta_rw
        rw, sd = self.theta_rw.vector(), self.theta_sd.vector()
        return ThetaSD.from_vector(rw + w * (sd - rw))

    def _schedule_share(self, change: float, design_change: float) -> float:
        """w of the schedules: (change - Delta H) / (design_change - Delta H) clipped to
        [0, 1] (0: rw's numbers, 1: the design's)."""
        dh = self.thresholds.delta_h
        return min(1.0, max(0.0, (change - dh) / (design_change - dh)))

    def scheduled_su_numbers(self, rise: float) -> StepNumbers:
        """SU's numbers for an estimated rise (m, > Delta H): rw's plus the share
        w = (rise - Delta H) / (su_design_rise - Delta H), clipped to [0, 1], of the way to
        SU's (its Theta^SU and its (6.4) swing rows alike). Ours, as the step-down schedule:
        Theta^SU and (6.4) are designed for one rise, 10 cm (Sec. 6.1)."""
        w = self._schedule_share(rise, self.su_design_rise)
        rw, su = self.numbers[Mode.RW], self.numbers[Mode.SU]
        if w >= 1.0:
            return su

        def mix(a, b):
            return a + w * (b - a)

        alpha = mix(np.asarray(rw.alpha, float), np.asarray(su.alpha, float))
        alpha.setflags(write=False)
        return StepNumbers(alpha, mix(rw.k_vc, su.k_vc), mix(rw.k_vd, su.k_vd),
                           mix(rw.q_mls_vr, su.q_mls_vr))

    def step_numbers(self, mode: str, height_change: float = 0.0) -> StepNumbers:
        """The numbers of a step that begins in ``mode``: the step mode's, or for SD and the
        transition those of their Theta^SD (``step_down.sd_numbers``: rw's with the Theta);
        after a landing more than Delta H below the tread left, an SD or transition step's
        swing row is raised for that drop (Sec. 5.3 (B)). The SD step walks the Theta^SD of
        :meth:`_load` (``_theta_walked``), and the transition is built on it."""
        if mode == Mode.SU and self.su_schedule:
            return self.scheduled_su_numbers(height_change)
        if self.theta_sd is None or mode not in (Mode.SD, TRANSITION_MODE):
            return self.numbers[mode]
        drop = drop_of(height_change, self.thresholds.delta_h)
        theta = (self._theta_walked if mode == Mode.SD
                 else transition_theta(self.gait, self._theta_walked))
        return sd_numbers(self.numbers[Mode.RW], StepParams(mode, theta, drop))

    def _load(self, mode: str, height_change: float = 0.0) -> None:
        """Load the numbers of the step that begins (before ``start_of_step``); an SD step
        first schedules its Theta^SD on the drop."""
        if mode == Mode.SD and self.theta_sd is not None:
            self._theta_walked = self.scheduled_theta_sd(
                drop_of(height_change, self.thresholds.delta_h))
        load_step_numbers(self, self.step_numbers(mode, height_change))

    def _log(self, sensors: Sensors, event: str, arc: FL.Arc, **values) -> None:
        self.transitions.append({"t": float(sensors.t), "step": int(sensors.step),
                                 "event": event, "source": arc.source, "target": arc.target,
                                 "guard": arc.guard,
                                 **{k: float(v) for k, v in values.items()}})

    # -- the machine -------------------------------------------------------------------------
    def machine_step(self, state: FL.FsmState, event) -> tuple[FL.FsmState, FL.Arc]:
        """``fsm_logic.step`` on ``event``, through :meth:`walked`."""
        return self.walked(*FL.step(state, event, self.thresholds))

    def walked(self, state: FL.FsmState, arc: FL.Arc) -> tuple[FL.FsmState, FL.Arc]:
        """The state the controller walks for the machine's decision (``state``, ``arc``):
        the whole machine of Fig. 7.2 walks every mode; with ``walked_modes`` the others are
        mapped away (:func:`restricted`)."""
        if self.walked_modes is None:
            return state, arc
        return restricted(state, arc, self.fsm, self.walked_modes, self.walked_why)

    def _enter(self, state: FL.FsmState) -> None:
        self.fsm = state
        self.mode = state.mode

    def _rapid_elevation(self, sensors: Sensors, s0: float) -> None:
        """RE (App. F): the swing leg-shape row from s0 on. A trip at s0 >= 1 (past the
        nominal end, while the outputs continue along their tangent) leaves no step to
        modify: (F.4) is undefined there (``elevation``), and the row is kept."""
        s0 = max(s0, 0.0)  # a contact at theta < theta+ (s < 0) is at the step's start
        if s0 >= 1.0:
            self.elevations.append(None)
            return
        chi = float(self.measured_q(sensors)[L.LEG_BLOCK + L.LS])
        e = elevation(self.alpha[ROW_MLS_SW], s0, chi)
        self.alpha[ROW_MLS_SW] = e.alpha_tilde
        self.elevations.append(e)

    # -- hooks -------------------------------------------------------------------------------
    def reset(self, sensors: Sensors) -> None:
        self._enter(FL.FsmState())
        self.transitions = []
        self.elevations = []
        self._landing = None
        self._pending = None
        self.wake_time = None
        self._toe_x0 = self.guard_values(sensors)[2]
        self._step_mode = Mode.RW
        self._load(Mode.RW)
        super().reset(sensors)

    def on_event(self, sensors: Sensors, kind: str) -> None:
        if kind == "wake":
            if self._pending is not None:
                self._confirm(sensors)
            return
        if kind == "touchdown":
            switch = "toe"
        elif kind == "shin_contact" and sensors.shin_switch[1]:
            switch = "shin"
        else:
            return
        s, q_abs, toe_x = self.guard_values(sensors)
        if switch == "toe":
            if not FL.toe_contact_counts(toe_x - self._toe_x0, sensors.step_time,
                                         self.thresholds):
                return  # the end of the double support (fsm_logic, choice (g))
            self._landing = (s, q_abs, toe_x)
        if self._pending is not None:
            return  # an early contact is being confirmed: this one is part of it
        contact = FL.Contact(switch, s, q_abs, toe_x, swing_shin_front(
            self.measured_q(sensors), self.robot_params, sensors.stance))
        state, arc = self.machine_step(self.fsm, contact)
        if FL.needs_confirmation(arc, self.thresholds):
            # choice (i): a block or a graze? look again confirm_time later
            j = L.LEG_BLOCK + L.LA
            self._pending = (contact, float(sensors.t), float(self.measured_q(sensors)[j]),
                             float(self.measured_dq(sensors)[j]))
            self.wake_time = float(sensors.t) + self.thresholds.confirm_time
            return
        self._log(sensors, switch, arc, s=s, q_abs=q_abs, toe_x=toe_x)
        self._apply(sensors, state, s)

    def _apply(self, sensors: Sensors, state: FL.FsmState, s: float) -> None:
        entering = state.mode != self.fsm.mode
        self._enter(state)
        if entering and state.mode == Mode.RE:
            self._rapid_elevation(sensors, s)

    def _confirm(self, sensors: Sensors) -> None:
        """Choice (i) of ``fsm_logic``: the early contact of ``_pending`` was a block (RE from
        now, App. F from the phase reached) or a graze (the mode kept)."""
        contact, t0, q0, v0 = self._pending
        self._pending = None
        j = L.LEG_BLOCK + L.LA
        lag = q0 + (float(sensors.t) - t0) * v0 - float(self.measured_q(sensors)[j])
        state, arc = self.walked(*FL.confirm_trip(self.fsm, contact, lag, self.thresholds))
        s = self.guard_values(sensors)[0]
        self._log(sensors, contact.switch, arc, s=contact.s, q_abs=contact.q_abs,
                  toe_x=contact.toe_x, lag=lag, s_confirmed=s)
        self._apply(sensors, state, s)

    def allow_relabel(self, sensors: Sensors) -> bool:
        s, q_abs, toe_x = self.guard_values(sensors)
        ok = FL.accepts_touchdown(self.fsm, s, q_abs, self.thresholds)
        if ok:
            self._landing = (s, q_abs, toe_x)
        return ok

    def on_step(self, sensors: Sensors) -> None:
        q = self.measured_q(sensors)
        h = height_change_estimate(q, self.robot_params, sensors.stance)
        if self._landing is None:
            # every step ends at a touchdown the hooks saw; a missing one would be a
            # simulator that changed its contract
            raise RuntimeError("a step ended without a touchdown reading")
        s, q_abs, toe_x = self._landing
        self._landing = None
        self._pending = None  # an early contact not yet confirmed when the step ended
        self.wake_time = None
        state, arc = self.machine_step(self.fsm, FL.Impact(h, s, q_abs, toe_x))
        if self.reflex_from:
            state, arc = gated(state, arc, h, self.reflex_from)
        self._log(sensors, "impact", arc, height_change=h, s=s, q_abs=q_abs, toe_x=toe_x)
        self._enter(state)
        began_in_sd = self._step_mode == Mode.SD  # an SD step, a trip in it or not
        if began_in_sd and state.mode == Mode.RW and self.transition:
            self.mode = TRANSITION_MODE  # Sec. 5.3 (C): the machine is in RW
            self._load(TRANSITION_MODE, h)
        else:
            self._load(state.mode, h)
        self._toe_x0 = self.guard_values(sensors)[2]
        self._step_mode = self.mode
        super().on_step(sensors)

"""The finite-state machine of Figs. 6.7 and 7.2 as pure transition logic (no controllers).

What it decides, and when
-------------------------
The machine picks the controller of each step and switches inside a step when the swing leg
trips. Its modes are the six controllers the simulator records:

* ``RW``, ``SD``, ``SU``: the phases of (7.2) (regular walking, step-down, step-up);
* ``RE``, ``RL``, ``RC``: the tripping phase ``TR`` of (7.2), refined by Fig. 6.7 into rapid
  elevation, rapid lowering and the recovery step (:data:`PHASE_OF_MODE` maps them back).

``RW``, ``SD``, ``SU`` and ``RC`` (:data:`STEP_MODES`) begin at an impact and last one step;
``RE`` and ``RL`` (:data:`REFLEX_MODES`) begin inside a step, at a trip, and end at its impact.
Two kinds of event drive it:

* :class:`Contact`: a swing-leg switch closed inside a step (the simulator's ``"touchdown"``
  (toe switch, Fig. 2.8b) and ``"shin_contact"`` (shin switch, Fig. 2.8a) events), with the
  phase ``s`` (5.4), the absolute swing-leg angle ``q_abs = q_LA_sw + q_T`` (6.5) and the swing
  toe's horizontal position relative to the stance toe, ``toe_x``, all from the encoders;
* :class:`Impact`: a step ended (the first reading of the new step, ``on_step``), with the
  estimated height change ``h`` (``kinematics.height_change_estimate``: the tread landed on minus
  the tread left, > 0 a step up; it is the thesis's "height of the swing toe at the moment of
  the impact", p^v_toesw, measured from the tread left), and ``s``, ``q_abs``, ``toe_x`` of the
  step that ended (its last reading, before the legs were relabelled).

The switching surfaces, transcribed
-----------------------------------
With ``G := s >= s_early and q_abs >= q_early`` (the landing gate, :func:`landing_gate`; see
"Choices" (a) and, for RE, (h)):

* (7.3) ``S_RW := {x in S^H | |p^v_toesw| <= Delta H, s >= s_early}``: impact with |h| <= dH -> RW;
* (7.4) ``S_SD := {x in S^H | p^v_toesw < -Delta H, s >= s_early}``: impact with h < -dH -> SD;
* (7.5) ``S_SU := {x in S^H | p^v_toesw > Delta H, s >= s_early}``: impact with h > dH -> SU;
  Delta H = 5 cm (Sec. 7.2). The boundaries are the thesis's: |h| = dH exactly is RW.
* (6.5) ``S_RL := {x | s >= s_early, q_abs >= q_early, sw_sh = 1}``: a shin contact with G
  -> RL (late trip: the gait is already lowering the foot; "the controller is not changed
  until the swing foot touches the ground", then "at the ensuing step, a recovery controller"
  -> RC at the impact, whatever the height);
* (6.15) ``S_RE := {x | s < s_early or q_abs < q_early} n {sw_sh = 1 or sw_toe = 1}``: a shin
  or toe contact without G -> RE (early trip, or premature contact with the ground, Fig. 6.4b);
* (7.2) text: ``S_TR := S_RL u S_RE``, reachable from every step mode (Sec. 7.4.3 walks an RE
  inside a step-down phase; Sec. 7.4.4 one at the end of a step-down step, which failed and
  was followed by RC);
* (6.16) ``S_(RE,RC) := {x in S^H | s >= s_early, q_abs >= q_early, |p^v_toesw| <= Delta H,
  |delta p^h_toesw| < c_fail}``: the impact that ends an RE step on the tread it left, the
  swing toe having advanced less than c_fail since the trip (it was stuck at the riser) -> RC.
  Otherwise RE's impact goes by (7.3)-(7.5): onto the obstacle's top (h > dH) -> SU (Fig. 7.5,
  "RE -> SU"), over a thin obstacle (|h| <= dH, advanced) -> RW (the 7 cm bump of Sec. 7.4.1),
  down (h < -dH) -> SD (Sec. 7.4.3, an RE in the step-down of the 18.5 cm platform). RE's
  landing test and its q_abs reading are choice (h) below.
* RC lasts one step (Fig. 6.5); its impact goes by (7.3)-(7.5) like any step mode's
  (Fig. 7.5's "RE -> RC -> SU").

The whole arc set is :data:`ARCS` (52 arcs; docs/controllers.md tabulates them): for each of
the four step modes (36), the four impact arcs (7.3), (7.4), (7.5) and early impact, the shin
trips (6.5) and (6.15), the toe's early trip (6.15) and its landing (3.18), which keeps the
mode, and a trailing shin's closure (choice (j)), which keeps it too; a shin's and a toe's graze
from RW, SU and RC (6; choice (i), :func:`confirm_trip`),
which keep it too; RE's five impact arcs and RL's one; the two contact arcs of each reflex mode,
which keep
it.

Choices where the thesis is silent or ambiguous (Ch. VIII (b): hand-tuned thresholds)
-------------------------------------------------------------------------------------
The rules, each tested in ``tests/test_fsm_logic.py``; what each was measured on, and what was
tried first, is docs/controllers.md ("The finite-state machine", "The fsm controller"):

(a) The landing gate. (6.15) is taken at its word: in a step mode a touchdown is a landing
    (the legs may swap, :func:`accepts_touchdown`, the (3.18) test of
    ``Controller.allow_relabel``) only with G, so the step modes' impact surfaces read G; a
    late touchdown with the leg held back is an early trip (Sec. 7.4.4: RE, then RC). In RE a
    touchdown lands on s >= s_early alone ((h)); in RL every touchdown is the landing.
(b) An impact without G ("early impact", ours; in RE: s < s_early), which only the design
    model's rigid impact can produce: the new step is RC.
(c) Contacts while RE or RL runs are absorbed (Fig. 6.7 has no arc between them); the trip's
    toe position (t_0 of (6.16)) is the first trip's.
(d) ``s_early`` (:data:`S_EARLY`, also the controllers' (3.18) gate: one value for the one
    symbol) lies between the swing toe's apex on the stored gait and the phase at which the
    descending toe is Delta H up, so every contact with s >= s_early is on the descending
    branch and a plain landing on a rise just above Delta H reaches SU by (7.5).
(e) ``q_early`` (:func:`q_early_for` the gait): (6.5)'s "advanced sufficiently to yield the
    next step starting with a value of s close to 0" with the next step's first s at most
    :data:`S_NEXT_MAX`: ``q_early = pi - theta+ - S_NEXT_MAX (theta- - theta+)``, read off
    rw's own landings on H.4 training ground (``python -m studies.landings``).
(f) ``c_fail`` (:data:`C_FAIL`, "c_fail ~ 0"): more than a toe pressed against a riser moves,
    less than the swing toe's travel over the last tenth of a step.
(g) A swing-toe closure is an event only off its footprint: the step older than
    :data:`DOUBLE_SUPPORT_TIME` and the toe more than :data:`LIFT_TRAVEL` forward of where it
    began (:func:`toe_contact_counts`); the re-touch at the end of the double support on the
    compliant ground is no trip. Shin closures are not filtered.
(h) RE's landing is on s >= s_early alone ((3.18) as printed), and its impact reads (6.16)
    without its q_abs term: on the tread it left a stuck toe (|advance| < c_fail) -> RC, a toe
    that moved on -> RW; onto a higher or lower tread (7.5)/(7.4).
(i) A graze from a block: an early contact in RW, SU or RC (:data:`CONFIRMED_MODES`) is
    confirmed :data:`CONFIRM_TIME` later from the encoders; a lag of the swing leg angle behind
    its extrapolation at the contact's rate of :data:`BLOCK_LAG` or more is a block (RE from
    the phase reached), less a graze (the mode kept, :func:`confirm_trip`). In SD the contacts
    act at once (the toe dragging on the platform it leaves).
(j) A trailing shin (``Thresholds.trailing_shin``; off by default, on in ``rw+outer+re``): a
    shin closure without G whose whole swing shin is behind the stance toe
    (``kinematics.swing_shin_front`` < 0) is the shin on the riser just climbed and keeps the
    mode (arc :data:`TRAILING_SHIN`); a toe behind the stance toe is still a trip.

Why a frozen state and a pure function: the controller keeps one :class:`FsmState` and
replaces it at each event; the logic has no hidden memory, so a walk's event log replays to
the same modes (:func:`replay`), the state pickles to joblib workers, and the tests drive it
with synthetic events alone. The controller's hooks map onto it: ``on_event(sensors,
"touchdown" | "shin_contact")`` -> :class:`Contact`; ``allow_relabel`` ->
:func:`accepts_touchdown`; ``on_step`` -> :class:`Impact` with
``kinematics.height_change_estimate`` of the new step's first reading.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass
from typing import Iterable, NamedTuple


class Mode(enum.StrEnum):
    """The modes of the machine (Figs. 6.7, 7.2), as the simulator records them per step."""

    RW = "RW"  # regular walking (7.1)
    SD = "SD"  # step-down (Sec. 5.2)
    SU = "SU"  # step-up (Sec. 6.1)
    RE = "RE"  # rapid elevation (Sec. 6.2.2, App. F)
    RL = "RL"  # rapid lowering (Sec. 6.2.1)
    RC = "RC"  # the recovery step (Sec. 6.2.1)
    SD_TO_RW = "SD->RW"  # recorded only: Sec. 5.3 (C)'s transition step; the machine is in RW


#: every mode the machine can be in (what the simulator records per step)
MODES = (Mode.RW, Mode.SD, Mode.SU, Mode.RE, Mode.RL, Mode.RC)
#: modes that begin at an impact and last the step
STEP_MODES = (Mode.RW, Mode.SD, Mode.SU, Mode.RC)
#: modes that begin at a trip inside a step and end at its impact (Fig. 6.7)
REFLEX_MODES = (Mode.RE, Mode.RL)
#: the phase of (7.2), W = {RW, SD, SU, TR}, of each mode (TR is refined by Fig. 6.7)
PHASE_OF_MODE = {Mode.RW: "RW", Mode.SD: "SD", Mode.SU: "SU", Mode.RE: "TR", Mode.RL: "TR",
                 Mode.RC: "TR"}
#: the event kinds
EVENTS = ("impact", "toe", "shin")

#: Delta H of (6.16), (7.3)-(7.5): 0.05 m (Sec. 7.2)
DELTA_H = 0.05
#: s_early of (3.18), (6.5), (6.15), (6.16), (7.3)-(7.5); choice (d) of the module docstring
S_EARLY = 0.66
#: the largest first phase of the next step that (6.5)'s "close to 0" admits; choice (e)
S_NEXT_MAX = 0.31
#: c_fail of (6.16) (m); choice (f)
C_FAIL = 0.02
#: how far the swing toe must have moved forward in a step before its closure is an event (m);
#: choice (g)
LIFT_TRAVEL = 0.05
#: how old a step must be before a swing-toe closure is an event (s); choice (g)
DOUBLE_SUPPORT_TIME = 0.05
#: how long after an early contact the machine looks whether the swing leg was held back (s),
#: and the lag (rad) of the swing leg angle behind its extrapolation from the contact that
#: makes the contact a block; choice (i)
CONFIRM_TIME = 0.003
BLOCK_LAG = 0.002
#: the step modes whose early contacts are confirmed; choice (i)
CONFIRMED_MODES = (Mode.RW, Mode.SU, Mode.RC)


def q_early_for(theta_plus: float, theta_minus: float, s_next_max: float = S_NEXT_MAX) -> float:
    """q_early (rad) of a gait: the absolute swing-leg angle q_LA_sw + q_T from which the next
    step starts at s <= ``s_next_max`` (its theta is pi - q_abs, (5.5)); choice (e)."""
    return math.pi - theta_plus - s_next_max * (theta_minus - theta_plus)




def _finite(name: str, value) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, not {value!r}") from None
    if not math.isfinite(v):
        raise ValueError(f"{name} must be finite, not {v}")
    return v


@dataclass(frozen=True, kw_only=True)
class Thresholds:
    """The thresholds of the switching surfaces (defaults: the module's constants). q_early
    belongs to a gait (:func:`q_early_for`, :meth:`for_gait`), so it has no default."""

    delta_h: float = DELTA_H
    s_early: float = S_EARLY
    q_early: float
    c_fail: float = C_FAIL
    lift_travel: float = LIFT_TRAVEL
    double_support_time: float = DOUBLE_SUPPORT_TIME
    confirm_time: float = CONFIRM_TIME
    block_lag: float = BLOCK_LAG
    #: choice (j): a shin closure with the whole swing shin behind the stance toe is no trip
    #: (False, the default: the thesis's (6.15), which reads it as one)
    trailing_shin: bool = False

    def __post_init__(self):
        if not isinstance(self.trailing_shin, bool):
            raise ValueError(f"trailing_shin must be True or False, not {self.trailing_shin!r}")
        for name in ("delta_h", "s_early", "q_early", "c_fail", "lift_travel",
                     "double_support_time", "confirm_time", "block_lag"):
            object.__setattr__(self, name, _finite(name, getattr(self, name)))
        if (self.delta_h <= 0.0 or self.c_fail < 0.0 or self.lift_travel < 0.0
                or self.double_support_time < 0.0 or self.confirm_time < 0.0):
            raise ValueError("delta_h must be positive; c_fail, lift_travel, "
                             "double_support_time and confirm_time non-negative")

    @classmethod
    def for_gait(cls, theta_plus: float, theta_minus: float, **kw) -> "Thresholds":
        """The thresholds of a gait with these theta+ and theta- (rad, (5.4)): its q_early
        (:func:`q_early_for`), the module's constants for the rest unless ``kw`` sets them."""
        return cls(q_early=q_early_for(theta_plus, theta_minus), **kw)




@dataclass(frozen=True)
class Contact:
    """A swing-leg switch closed inside a step: ``switch`` "toe" (Fig. 2.8b) or "shin"
    (Fig. 2.8a); ``s`` the phase (5.4); ``q_abs`` = q_LA_sw + q_T (rad, (6.5)); ``toe_x`` the
    swing toe's horizontal position relative to the stance toe (m, forward kinematics of the
    encoders; kept as t_0's position for (6.16)); ``shin_front`` how far ahead of the stance
    toe the swing shin reaches (m, ``kinematics.swing_shin_front``; choice (j))."""

    switch: str
    s: float
    q_abs: float
    toe_x: float
    shin_front: float = math.inf  # m; choice (j); inf: not read (ahead)

    def __post_init__(self):
        if self.switch not in ("toe", "shin"):
            raise ValueError(f"switch must be 'toe' or 'shin', not {self.switch!r}")
        for name in ("s", "q_abs", "toe_x"):
            object.__setattr__(self, name, _finite(name, getattr(self, name)))
        if self.shin_front != math.inf:
            object.__setattr__(self, "shin_front", _finite("shin_front", self.shin_front))

    @property
    def kind(self) -> str:
        return self.switch


@dataclass(frozen=True)
class Impact:
    """A step ended: ``height_change`` (m, > 0 up; ``kinematics.height_change_estimate`` of the
    new step's first reading); ``s``, ``q_abs`` and ``toe_x`` of the step that ended, read
    just before the legs were relabelled (``toe_x`` as in :class:`Contact`: for (6.16)'s
    advance since the trip)."""

    height_change: float
    s: float
    q_abs: float
    toe_x: float

    def __post_init__(self):
        for name in ("height_change", "s", "q_abs", "toe_x"):
            object.__setattr__(self, name, _finite(name, getattr(self, name)))

    kind = "impact"


@dataclass(frozen=True)
class FsmState:
    """The machine's state: the ``mode`` and, in a reflex mode, the swing toe's horizontal
    position at the trip, ``trip_toe_x`` (t_0 of (6.16)); None otherwise."""

    mode: str = Mode.RW
    trip_toe_x: float | None = None

    def __post_init__(self):
        if self.mode not in MODES:
            raise ValueError(f"unknown mode {self.mode!r}: expected one of {', '.join(MODES)}")
        if self.mode in REFLEX_MODES:
            object.__setattr__(self, "trip_toe_x", _finite("trip_toe_x", self.trip_toe_x))
        elif self.trip_toe_x is not None:
            raise ValueError(f"mode {self.mode} keeps no trip position")

    @property
    def phase(self) -> str:
        """The phase of (7.2): RW, SD, SU or TR."""
        return PHASE_OF_MODE[self.mode]


class Arc(NamedTuple):
    """One arc of the machine: from ``source`` on an event of ``kind`` ("impact", "toe",
    "shin") whose ``guard`` holds, to ``target``."""

    source: str
    kind: str
    guard: str
    target: str


# the guards, each with its equation
RW_73 = "(7.3) |h| <= dH"
SD_74 = "(7.4) h < -dH"
SU_75 = "(7.5) h > dH"
EARLY_IMPACT = "early impact (ours): not (s >= s_early and q_abs >= q_early)"
RE_EARLY_IMPACT = "early impact (ours): s < s_early"
RE_RC_616 = "(6.16) |h| <= dH and |advance| < c_fail"
RW_73_NOT_616 = "(7.3) and not (6.16): |h| <= dH and |advance| >= c_fail"
RL_IMPACT = "Fig. 6.7: RL ends at the touchdown, RC follows"
LATE_TRIP_65 = "(6.5) s >= s_early and q_abs >= q_early"
EARLY_TRIP_615 = "(6.15) s < s_early or q_abs < q_early"
LANDING_318 = "(3.18) s >= s_early and q_abs >= q_early: the impact follows"
ABSORBED = "reflex running: contact absorbed"
GRAZE = "graze (ours, (i)): the swing leg not held back after the early contact"
TRAILING_SHIN = "trailing shin (ours, (j)): the whole swing shin behind the stance toe"


def _arcs() -> frozenset[Arc]:
    arcs = set()
    for m in STEP_MODES:
        arcs |= {Arc(m, "impact", RW_73, Mode.RW), Arc(m, "impact", SD_74, Mode.SD),
                 Arc(m, "impact", SU_75, Mode.SU), Arc(m, "impact", EARLY_IMPACT, Mode.RC),
                 Arc(m, "shin", LATE_TRIP_65, Mode.RL), Arc(m, "shin", EARLY_TRIP_615, Mode.RE),
                 Arc(m, "toe", EARLY_TRIP_615, Mode.RE), Arc(m, "toe", LANDING_318, m),
                 Arc(m, "shin", TRAILING_SHIN, m)}
    arcs |= {Arc(m, sw, GRAZE, m) for m in CONFIRMED_MODES for sw in ("shin", "toe")}
    arcs |= {Arc(Mode.RE, "impact", RE_RC_616, Mode.RC), Arc(Mode.RE, "impact", RW_73_NOT_616,
                                                             Mode.RW),
             Arc(Mode.RE, "impact", SD_74, Mode.SD), Arc(Mode.RE, "impact", SU_75, Mode.SU),
             Arc(Mode.RE, "impact", RE_EARLY_IMPACT, Mode.RC), Arc(Mode.RL, "impact", RL_IMPACT,
                                                                   Mode.RC)}
    for m in REFLEX_MODES:
        arcs |= {Arc(m, "toe", ABSORBED, m), Arc(m, "shin", ABSORBED, m)}
    return frozenset(arcs)


#: every arc of Figs. 6.7 and 7.2 as this machine has them (docs/controllers.md tabulates them)
ARCS = _arcs()


def landing_gate(s: float, q_abs: float, th: Thresholds) -> bool:
    """G = s >= s_early and q_abs >= q_early: the conjunct that (6.5), (6.16) and (7.3)-(7.5)
    share (choice (a)); its negation is (6.15)'s state condition."""
    return s >= th.s_early and q_abs >= th.q_early


def toe_contact_counts(travel: float, step_time: float,
                       th: Thresholds) -> bool:
    """Is a swing-toe closure an event of the machine? Only ``step_time`` >
    ``double_support_time`` s into the step with the swing toe ``travel`` > ``lift_travel`` m
    forward of where it began (choice (g)); otherwise it is the end of the double support."""
    return (_finite("step_time", step_time) > th.double_support_time
            and _finite("travel", travel) > th.lift_travel)


def accepts_touchdown(state: FsmState, s: float, q_abs: float,
                      th: Thresholds) -> bool:
    """(3.18), for ``Controller.allow_relabel``: does a swing-toe touchdown at (s, q_abs) end
    the step? In RL always (the lowered foot's touchdown is the landing); in RE with
    s >= s_early, (3.18) as printed (choice (h)); otherwise only with the landing gate G (a
    touchdown without it is an early trip, (6.15))."""
    if state.mode == Mode.RL:
        return True
    if state.mode == Mode.RE:
        return s >= th.s_early
    return landing_gate(s, q_abs, th)


def _impact_arc(mode: str, ev: Impact, trip_toe_x, th: Thresholds) -> Arc:
    if mode == Mode.RL:
        return Arc(Mode.RL, "impact", RL_IMPACT, Mode.RC)
    if mode == Mode.RE:
        if ev.s < th.s_early:
            return Arc(Mode.RE, "impact", RE_EARLY_IMPACT, Mode.RC)
    elif not landing_gate(ev.s, ev.q_abs, th):
        return Arc(mode, "impact", EARLY_IMPACT, Mode.RC)
    h = ev.height_change
    if h > th.delta_h:
        return Arc(mode, "impact", SU_75, Mode.SU)
    if h < -th.delta_h:
        return Arc(mode, "impact", SD_74, Mode.SD)
    if mode == Mode.RE:  # |h| <= dH: stuck at the riser, or over a thin obstacle?
        if abs(ev.toe_x - trip_toe_x) < th.c_fail:
            return Arc(Mode.RE, "impact", RE_RC_616, Mode.RC)
        return Arc(Mode.RE, "impact", RW_73_NOT_616, Mode.RW)
    return Arc(mode, "impact", RW_73, Mode.RW)


def _contact_arc(mode: str, ev: Contact, th: Thresholds) -> Arc:
    if mode in REFLEX_MODES:
        return Arc(mode, ev.switch, ABSORBED, mode)
    if landing_gate(ev.s, ev.q_abs, th):
        if ev.switch == "shin":
            return Arc(mode, "shin", LATE_TRIP_65, Mode.RL)
        return Arc(mode, "toe", LANDING_318, mode)
    if ev.switch == "shin" and th.trailing_shin and ev.shin_front < 0.0:
        return Arc(mode, "shin", TRAILING_SHIN, mode)
    return Arc(mode, ev.switch, EARLY_TRIP_615, Mode.RE)


def step(state: FsmState, event: Contact | Impact,
         th: Thresholds) -> tuple[FsmState, Arc]:
    """The new state after ``event``, and the arc taken (a member of :data:`ARCS`)."""
    if isinstance(event, Impact):
        arc = _impact_arc(state.mode, event, state.trip_toe_x, th)
        return FsmState(arc.target), arc
    if isinstance(event, Contact):
        arc = _contact_arc(state.mode, event, th)
        if arc.target == state.mode:
            return state, arc
        return FsmState(arc.target, trip_toe_x=event.toe_x), arc  # a trip: t_0 of (6.16)
    raise TypeError(f"event must be a Contact or an Impact, not {type(event).__name__}")


def is_early_trip(arc: Arc) -> bool:
    """The arc is (6.15)'s early trip."""
    return arc.guard == EARLY_TRIP_615


def needs_confirmation(arc: Arc, th: Thresholds) -> bool:
    """Is the machine to confirm this arc before it acts on it (choice (i),
    :func:`confirm_trip`)? An early trip in a mode of :data:`CONFIRMED_MODES`, unless
    ``confirm_time`` is 0 (the thesis's (6.15): at once)."""
    return is_early_trip(arc) and arc.source in CONFIRMED_MODES and th.confirm_time > 0.0


def held_back(lag: float, th: Thresholds) -> bool:
    """Choice (i): a swing leg whose angle lags its extrapolation from the contact by at least
    ``block_lag`` rad ``confirm_time`` s later was blocked."""
    return _finite("lag", lag) >= th.block_lag


def confirm_trip(state: FsmState, contact: Contact, lag: float,
                 th: Thresholds) -> tuple[FsmState, Arc]:
    """The decision on an early contact (one :func:`step` called an early trip) once
    ``confirm_time`` has passed: a block (:func:`held_back`) is the trip, RE from the
    contact's t_0; a graze keeps the mode."""
    arc = _contact_arc(state.mode, contact, th)
    if not is_early_trip(arc) or state.mode not in CONFIRMED_MODES:
        raise ValueError(f"not an early trip to confirm in {state.mode}: {arc.guard}")
    if held_back(lag, th):
        return FsmState(arc.target, trip_toe_x=contact.toe_x), arc
    return state, Arc(state.mode, contact.switch, GRAZE, state.mode)


def transition(state: FsmState, event: Contact | Impact,
               th: Thresholds) -> FsmState:
    """The new state after ``event`` (pure: ``state`` is not changed)."""
    return step(state, event, th)[0]


def replay(events: Iterable[Contact | Impact], state: FsmState | None = None, *,
           th: Thresholds) -> list[tuple[FsmState, Arc]]:
    """Run ``events`` from ``state`` (default RW): the state and arc after each."""
    state = state if state is not None else FsmState()
    out = []
    for ev in events:
        state, arc = step(state, ev, th)
        out.append((state, arc))
    return out

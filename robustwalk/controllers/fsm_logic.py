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
mode, and a trailing shin's closure (choice (j)), which keeps it too; a shin's and a toe's graze from RW, SU and RC (6; choice (i), :func:`confirm_trip`),
which keep it too; RE's five impact arcs and RL's one; the two contact arcs of each reflex mode, which keep
it.

Choices where the thesis is silent or ambiguous (Ch. VIII (b): hand-tuned thresholds)
-------------------------------------------------------------------------------------
(a) The landing gate. (7.3)-(7.5) test ``s >= s_early`` alone, (6.15) calls a toe contact with
    ``q_abs < q_early`` an early trip even when ``s >= s_early``, and (6.16) tests both: the
    sets overlap. We take (6.15) at its word: in a step mode a touchdown is a landing (the legs
    may swap, :func:`accepts_touchdown`, the (3.18) test of ``Controller.allow_relabel``) only
    with G, so the step modes' impact surfaces read G; a late touchdown with the leg held back
    is an early trip (as in Sec. 7.4.4's experiment: a trip at the end of a step, RE, then RC).
    In RE a touchdown lands on s >= s_early alone (choice (h)); in RL every touchdown is the
    landing (the thesis lowers the foot until it touches down). Reading the toe by s alone in
    every mode was tried: it makes H.4's slightly short touchdowns landings, but it leaves
    Sec. 7.4.4's sequence (RE at the end of a step, then RC) unreachable, which a test
    replays; those touchdowns are kept out of RE by the choice of q_early instead ((e)).
(b) An impact without G ("early impact", ours; in RE: s < s_early). The detailed model and
    the robot refuse such a touchdown (a) and never report it; the design model's rigid impact
    cannot be refused. The legs have swapped, so RE is moot; the new step is RC, the controller
    "rejecting the tripping disturbance of the previous step" -- an early contact is a trip by
    (6.15).
(c) Contacts while RE or RL runs are absorbed: Fig. 6.7 has no arc between RE and RL, and the
    reflex already running ends at the impact. The trip's toe position (t_0 of (6.16)) is the
    first trip's.
(d) ``s_early = 0.66`` (:data:`S_EARLY`, also the controllers' (3.18) gate, one value for the
    one symbol). On the stored gait the swing toe peaks at s = 0.556 (7.4 cm) and is 6.6 cm up
    and descending at s = 0.66; it is 5 cm (Delta H) up at s = 0.75. So every contact with
    s >= s_early happens on the descending branch, where lowering (RL) continues what the gait
    does anyway; and a plain landing on a rise between Delta H and 6.6 cm passes the gate and
    reaches SU by (7.5) (with s_early past 0.75 no landing above Delta H would, and (7.5)
    would be reachable only through RE). 0.66 lies between the two bounds; it also closes the
    gait's clearance window s in [0.35, 0.65] (``gait.constraints``).
(e) ``q_early`` (:func:`q_early_for` the gait; 3.2231 rad = 184.7 deg for the stored one):
    (6.5) asks the swing leg to be "advanced sufficiently to yield the next step starting
    with a value of s close to 0". The
    next step's theta is pi - q_abs (the swing leg becomes the stance leg, (5.5)), so its first
    s is ``(pi - q_abs - theta+) / (theta- - theta+)``; we ask it to be at most
    :data:`S_NEXT_MAX` = 0.31: ``q_early = pi - theta+ - 0.31 (theta- - theta+)``
    (:func:`q_early_for`). The value is read off rw's own landings on rough ground, the
    "iterative simulation study" Ch. VIII (b) proposes for the thresholds: on the H.4
    training terrains ``random:100``-``199`` (detailed model, 25 steps each, 2487 landings,
    ``python -m studies.landings``) rw's landings have q_abs >= 3.2409 rad; 0.31 puts q_early
    1.0 deg below the lowest, so no landing rw makes there is an early trip. The first
    choice, 0.25 (q_early = 3.2468, from the gait's own retraction to 3.2847 rad past s = 1
    with a 2.2 deg margin), called 4 of those landings early trips, and on ``random:9120``
    such a landing (0.002 rad short, after a 4.9 cm drop) led to RE, RC and a fall where rw
    walks. Along the stored orbit q_abs passes q_early before s = 0.56 (the toe's apex), so on
    the undisturbed gait s >= s_early is the binding test and q_early bites when the swing leg
    lags its schedule at s_early -- a leg held back by an obstacle.
(g) A swing-toe closure is an event only once the swing toe has left its footprint: the step
    must be older than :data:`DOUBLE_SUPPORT_TIME` = 50 ms and the toe must have moved forward
    more than :data:`LIFT_TRAVEL` = 5 cm since the step began (:func:`toe_contact_counts`).
    At the start of every step the swing toe stands where the double support left it (about
    20 ms on the robot, Sec. 5.3), and on the detailed model's compliant ground it lifts and
    touches down again there: on flat ground 25-35 ms into the step and 1.2-2.2 cm forward
    (every other step); after the longer steps that follow a drop 32-38 ms in and 7-15 cm
    forward (the toe drags as it lifts). Read by (6.15) such a closure is an "early trip" at
    s < 0.1; it is the end of the double support, not a contact with anything new. Each bound
    alone lets one kind of re-touch through. The real toe contacts measured early in a step
    are a trailing toe scuffing a platform's top after a 20-25 cm drop, 50-72 ms in and
    12-36 cm forward: they count (RE). Shin closures are
    not filtered: the shin switch faces forward and is open in double support.
(h) RE's landing. An RE step lands on s >= s_early alone ((3.18) as printed), and its impact
    reads (6.16) without its q_abs term: on the tread it left, a stuck toe (|advance| <
    c_fail) -> RC, a toe that moved on -> RW, whatever q_abs; onto a higher or lower tread
    (7.5)/(7.4). Why not G: measured on the detailed model (12.5 cm riser at x = 0.98 m), a
    failed elevation leaves the toe at the riser's foot with the leg held back, q_abs = 3.14
    rad at s = 0.97, below q_early; with G the machine refuses that landing, and the robot
    stands on the foot it calls the swing foot while the unloaded stance leg swings back: it
    fell. Sending held-back landings that moved on to RC as well was measured worse on H.4
    terrain (random:9048, 9120): RC's swing leg is lifted for a 10 cm obstacle and its knee
    lands bent ((6.14)), and it fell where RW walks.
(i) A graze from a block. (6.15) acts on the switch alone; a switch also closes when the
    swing shin brushes a riser's corner or the toe scuffs a tread and the leg goes on, and on
    H.4 ground most early closures are of that kind (the trailing leg leaving the tread
    behind a riser, a toe scuffing a top), where RE's elevation, built for a foot blocked by
    an obstacle ahead, changes the rest of the step for nothing and the landing that follows
    slips. So an early contact is confirmed before RE: :data:`CONFIRM_TIME` = 3 ms after it,
    from the encoders alone, the swing leg angle is compared with its extrapolation at the
    contact's rate (``q_LA_sw(t0) + (t - t0) dq_LA_sw(t0)``); a lag of :data:`BLOCK_LAG` =
    2 mrad or more (the leg held back) is a block and RE starts then, with App. F's elevation
    from the phase reached; less is a graze and the mode is kept (:func:`confirm_trip`). Not in
    SD (:data:`CONFIRMED_MODES`): there the swing foot leaves a platform above the stance foot
    and a closure is the toe dragging on the top it must clear, which holds the leg angle back
    no more than a graze does; left alone it lost the blind 15 and 18 cm drops (measured), and
    the thesis's own run has an RE inside a step-down (Sec. 7.4.3). The values are read off rw walking H.4 training ground (``random:100``-``199``, 2-6.5 cm, the
    detailed model): 3 ms after an early shin closure the lag is a median 5.2 mrad (10 % below
    2.0) where the shin takes a blocking impulse (1 N s, ``SimOptions.trip_impulse``) within
    30 ms and 0.9 mrad (90 % below 2.8) where it does not; after a toe closure it is a median
    1.0 mrad.
(j) A trailing shin (``Thresholds.trailing_shin``; off by default, on in ``rw+outer+re``).
    On rough ground most early shin closures happen at the very start of a step (s = 0-0.1)
    with the swing toe 0.2-0.5 m behind the stance toe: the trailing shin meeting the top edge
    of the riser the robot has just stepped up. App. F's elevation is made to "place the swing
    foot on top of the obstacle"; that obstacle's top is the tread the stance foot already
    stands on, and the foot lands beyond it anyway. With ``trailing_shin`` a shin closure
    without G whose whole swing shin is behind the stance toe (both its ends,
    ``kinematics.swing_shin_front`` < 0, from the encoders) keeps the mode (arc
    :data:`TRAILING_SHIN`), as rw does, which pushes through such a block. A toe behind the
    stance toe is still a trip (SD's trailing toe on the platform it leaves needs RE,
    choice (i)). Measured on training ground (``random:1000``-``1199`` at 2-6.5 cm, the
    detailed model): rw+outer+re falls on 42 of 200 terrains with the thesis's reading and 37
    with (j); the fsm on 52 and 54. So it is on for rw+outer+re and off for the fsm, whose
    verification (the courses, the blind steps, H.4) is of the thesis's reading.
(f) ``c_fail = 2 cm`` (:data:`C_FAIL`, "c_fail ~ 0"): more than the few millimetres a toe
    pressed against a riser moves (toe compliance, the ground's 0.6 mm penetration, the
    estimate's error), less than the swing toe's travel over the last 10 % of a step on the
    stored gait (1.7 cm from s = 0.915, 18 cm from s_early). A successful elevation onto the
    obstacle lands with h > Delta H and never reaches this test.

Why a frozen state and a pure function: the controller keeps one :class:`FsmState` and
replaces it at each event; the logic has no hidden memory, so a walk's event log replays to
the same modes (:func:`replay`), the state pickles to joblib workers, and the tests drive it
with synthetic events alone. The controller's hooks map onto it: ``on_event(sensors,
"touchdown" | "shin_contact")`` -> :class:`Contact`; ``allow_relabel`` ->
:func:`accepts_touchdown`; ``on_step`` -> :class:`Impact` with
``kinematics.height_change_estimate`` of the new step's first reading.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterable, NamedTuple

#: every mode the machine can be in (what the simulator records per step)
MODES = ("RW", "SD", "SU", "RE", "RL", "RC")
#: modes that begin at an impact and last the step
STEP_MODES = ("RW", "SD", "SU", "RC")
#: modes that begin at a trip inside a step and end at its impact (Fig. 6.7)
REFLEX_MODES = ("RE", "RL")
#: the phase of (7.2), W = {RW, SD, SU, TR}, of each mode (TR is refined by Fig. 6.7)
PHASE_OF_MODE = {"RW": "RW", "SD": "SD", "SU": "SU", "RE": "TR", "RL": "TR", "RC": "TR"}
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
CONFIRMED_MODES = ("RW", "SU", "RC")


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

    mode: str = "RW"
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
        arcs |= {Arc(m, "impact", RW_73, "RW"), Arc(m, "impact", SD_74, "SD"),
                 Arc(m, "impact", SU_75, "SU"), Arc(m, "impact", EARLY_IMPACT, "RC"),
                 Arc(m, "shin", LATE_TRIP_65, "RL"), Arc(m, "shin", EARLY_TRIP_615, "RE"),
                 Arc(m, "toe", EARLY_TRIP_615, "RE"), Arc(m, "toe", LANDING_318, m),
                 Arc(m, "shin", TRAILING_SHIN, m)}
    arcs |= {Arc(m, sw, GRAZE, m) for m in CONFIRMED_MODES for sw in ("shin", "toe")}
    arcs |= {Arc("RE", "impact", RE_RC_616, "RC"), Arc("RE", "impact", RW_73_NOT_616, "RW"),
             Arc("RE", "impact", SD_74, "SD"), Arc("RE", "impact", SU_75, "SU"),
             Arc("RE", "impact", RE_EARLY_IMPACT, "RC"), Arc("RL", "impact", RL_IMPACT, "RC")}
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
    if state.mode == "RL":
        return True
    if state.mode == "RE":
        return s >= th.s_early
    return landing_gate(s, q_abs, th)


def _impact_arc(mode: str, ev: Impact, trip_toe_x, th: Thresholds) -> Arc:
    if mode == "RL":
        return Arc("RL", "impact", RL_IMPACT, "RC")
    if mode == "RE":
        if ev.s < th.s_early:
            return Arc("RE", "impact", RE_EARLY_IMPACT, "RC")
    elif not landing_gate(ev.s, ev.q_abs, th):
        return Arc(mode, "impact", EARLY_IMPACT, "RC")
    h = ev.height_change
    if h > th.delta_h:
        return Arc(mode, "impact", SU_75, "SU")
    if h < -th.delta_h:
        return Arc(mode, "impact", SD_74, "SD")
    if mode == "RE":  # |h| <= dH: stuck at the riser, or over a thin obstacle?
        if abs(ev.toe_x - trip_toe_x) < th.c_fail:
            return Arc("RE", "impact", RE_RC_616, "RC")
        return Arc("RE", "impact", RW_73_NOT_616, "RW")
    return Arc(mode, "impact", RW_73, "RW")


def _contact_arc(mode: str, ev: Contact, th: Thresholds) -> Arc:
    if mode in REFLEX_MODES:
        return Arc(mode, ev.switch, ABSORBED, mode)
    if landing_gate(ev.s, ev.q_abs, th):
        if ev.switch == "shin":
            return Arc(mode, "shin", LATE_TRIP_65, "RL")
        return Arc(mode, "toe", LANDING_318, mode)
    if ev.switch == "shin" and th.trailing_shin and ev.shin_front < 0.0:
        return Arc(mode, "shin", TRAILING_SHIN, mode)
    return Arc(mode, ev.switch, EARLY_TRIP_615, "RE")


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

"""The hybrid simulator: a controller sampled every 1 ms (Sec. 2.4) with zero-order hold,
the continuous dynamics integrated between samples, events located precisely, and a
trajectory record.

Integration (measured, see ``robustwalk.bench``): fixed-step RK4 for everything but the hard
stop's dampers, which are applied in closed form in a Strang splitting (``models.forces``).
The design model takes one 1 ms step per sample (its stiffest remaining mode, the stance
spring on the leg's reflected inertia, is about 55 rad/s); the detailed model takes eight
0.125 ms steps. Touchdown sets that: at 4-5 kN the friction damping (sigma_h1 + alpha_h2) F_n
on the landing toe's few kilograms is a rate of several thousand 1/s, and with 0.25 ms steps
the new stance toe bounces off and slips; 0.125 ms and 0.0625 ms agree.

**One driver.** :func:`simulate` runs one loop for both models; a small adapter per model
(:class:`_DesignAdapter`, :class:`_DetailedAdapter`) reads the sensors, integrates and records.
Every sample is: read the sensors, ask the controller, record, integrate one period with the
torques held, detect (``robustwalk._fastloop``: the same compiled period-and-detect functions
serve the compiled stretches of a :class:`~robustwalk.controller.CompiledController` and the
Python path, so both give the same run); what was detected is decided in Python, in this
order: numerical state; (design model) stance-toe force at the period's start; swing-toe
touchdown; shin contact; the end of the step; slip; fall.

Events (``Trajectory.events``, each with its time ``t``): ``touchdown`` (detailed model: the
swing toe reaches the ground, located to 1e-10 s), ``impact`` (design model: the swing toe's
rigid impact (3.11), located to 1e-12 s by bisection; the torques stay held through it),
``shin_contact`` (a shin switch closes, Fig. 2.8a), ``relabel`` (a new step begins, (3.17)),
``mode`` (the controller's ``mode`` changed; checked after every controller hook, so a
finite-state machine may switch in the middle of a step), and the terminal events below. The
controller's ``on_event(sensors, kind)`` is called at ``touchdown`` (both models; on the
design model with the reading just before the impact), ``shin_contact`` and ``relabel``.

**Step counting** (3.17)-(3.18). (3.18)'s switching surface is the swing toe reaching the
ground (any height H) with s >= s_early, the controller's ``allow_relabel``. A new step
begins only when, in addition, the swing toe lands ahead of the stance toe, at least
``SimOptions.min_step_time`` after the step began, at least ``min_swing_travel`` forward of
where it was when the step began, and while the stance toe is on the ground or has been off it
for at most ``max_stance_flight`` (``_fastloop.is_step``). The rule is judged at the landing
and holds while that contact lasts. On the detailed model a touchdown that fails it is just a
swing toe on the ground (the robot may lift it again, stall, or fall); so legs relabelled back
and forth while both toes are down (a "relabel storm") can never count as steps. The rigid
design model cannot go on with a toe on the ground: a touchdown behind the stance toe ends the
run as a ``scuff``, one that fails the rule as a ``premature_touchdown`` (Fig. 6.4b), both
trips. After an impact onto a higher or lower tread the new swing toe still stands on the
other level; the design model assumes it left the ground at the impact (3.11), so that tread
is not its switching surface until the toe has cleared it (``models.design.advance_from``).
``docs/model.md`` gives the measurements behind the limits.

**Every run ends.** With ``steps`` requested a run ends ``stalled`` when one step lasts longer
than ``stall_periods`` gait periods (``SimOptions.step_period``), so a run of N steps lasts at
most N ``stall_periods`` gait periods. A ``duration`` ends a run too, as "completed" if nothing
failed before it.

**Failure causes** are decided in one place, :func:`failure_cause`, from the events alone,
first match wins:

1. ``tripping``: a physical end (fall, slip, stall, or the design model's riser contact, scuff
   or premature touchdown) in a step in which the swing leg was blocked -- riser corners
   pressing on the shins with an impulse of at least ``trip_impulse`` (event ``shin_blocked``;
   a shin switch that closes for a graze is a ``shin_contact`` but blocks nothing), a riser
   contact, scuff or premature touchdown since the last relabelling. It takes precedence
   over the slip or fall that follows the trip.
2. ``falling_back``: a fall while the hip moves backwards.
3. ``slipping``: detailed model, the stance toe slid more than ``slip_distance`` on the ground
   (since the step began, or since it last landed) with its LuGre bristles saturated,
   |d| >= ``slip_saturation`` alpha_h0/sigma_h0 (3.25); design model, the stance-toe force
   outside the friction limit.
4. ``numerical``: NaN, blow-up, torques that are not finite, a singular impact: a defect of
   the simulation, never blamed on the robot, so a trip before it does not make it a trip.
5. ``stalled``.
6. ``other``: a forward fall, the design model's stance toe unloading or an invalid impact.

Nothing raises out of :func:`simulate` for a physical or numerical failure, so batches run
unattended.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from robustwalk import layout as L
from robustwalk import _fastloop as F
from robustwalk.controller import CompiledController, Controller, Sensors
from robustwalk.models import design as D
from robustwalk.models import detailed as Dm
from robustwalk.params import SAMPLE_PERIOD, MabelParams
from robustwalk.terrain import Terrain, flat

FAILURES = ("falling_back", "tripping", "slipping", "stalled", "numerical", "other")


@dataclass(frozen=True)
class SimOptions:
    """Integration, step-counting and failure-detection settings."""

    sample_period: float = SAMPLE_PERIOD  # s, Sec. 2.4
    design_substeps: int = 1  # RK4 steps per sample, design model
    detailed_substeps: int = 8  # RK4 steps per sample, detailed model (0.125 ms, see above)
    friction_limit: float = 1.0  # design model: |F_t / F_n| beyond this is a slip
    slip_distance: float = 0.02  # m, detailed model: stance-toe slide that counts as a slip...
    slip_saturation: float = 0.9  # ...with |d| at least this fraction of alpha_h0/sigma_h0 (3.25)
    min_hip_height: float = 0.5  # m above the ground under the hip: below it the robot fell
    max_torso_angle: float = 1.2  # rad, |q_T| beyond it the robot fell
    min_step_time: float = 0.1  # s: a touchdown earlier in the step does not end it (a quarter
    #                             of the gait period)
    min_swing_travel: float = 0.1  # m the swing toe must have moved forward in the step (a
    #                                quarter of the gait's 0.39 m step length)
    max_stance_flight: float = 0.04  # s the stance toe may have been off the ground at the
    #                                   touchdown that ends its step (see the module docstring)
    step_period: float = 0.41  # s, the stored gait's period (0.409 s): the time limits' unit
    stall_periods: float = 4.0  # a step longer than this many gait periods ends the run stalled
    trip_impulse: float = 1.0  # N s of riser corners on the shins in a step that block a leg
    #                            (a fifth of a swinging leg's ~5 kg m/s; trips measured 76-80 N s,
    #                            a graze that closes the switch for 1 ms 0.0015 N s)
    record: bool = True
    compiled: bool = True  # run CompiledController kernels in the compiled sample loop

    @property
    def stall_time(self) -> float:
        """Longest step (s) before a run that asked for steps ends ``stalled``."""
        return self.stall_periods * self.step_period


# --------------------------------------------------------------------------------------------
# Models and their states
# --------------------------------------------------------------------------------------------

class DesignModel:
    """The simplified design model (3.1)-(3.13); symmetric nominal parameters by default."""

    name = "design"

    def __init__(self, params: MabelParams | None = None):
        self.params = params if params is not None else MabelParams().symmetric()

    def chart(self, stance: str) -> D.DesignChart:
        return D.DesignChart(L.pack(self.params, first=stance))


class DetailedModel:
    """The detailed model (3.14)-(3.26); the measured, asymmetric robot by default."""

    name = "detailed"

    def __init__(self, params: MabelParams | None = None):
        self.params = params if params is not None else MabelParams()
        self.P = L.pack(self.params, first="left")


@dataclass
class DesignState:
    """A design-model state (3.1) with its stance-toe anchor and which leg is in stance."""

    x: np.ndarray  # (12,) q_s, dq_s
    anchor: np.ndarray = field(default_factory=lambda: np.zeros(2))
    stance: str = "left"


@dataclass
class DetailedState:
    """A detailed-model state (3.14) in left/right order, bristles included (28,)."""

    x: np.ndarray
    stance: str = "left"


def design_to_detailed_state(state: DesignState, model: DesignModel) -> DetailedState:
    """(3.28): start the detailed model where the design model is."""
    chart = model.chart(state.stance)
    q_hat, dq_hat = D.to_detailed(state.x, chart, state.anchor)
    return DetailedState(Dm.from_design(q_hat, dq_hat, state.stance), state.stance)


# --------------------------------------------------------------------------------------------
# The record
# --------------------------------------------------------------------------------------------

@dataclass
class Trajectory:
    """What a run returns. Per-sample arrays are at the 1 ms controller samples."""

    model: str
    t: np.ndarray
    q: np.ndarray  # (N, 13) relabelled detailed coordinates (3.27): stance leg first
    dq: np.ndarray  # (N, 13)
    u: np.ndarray  # (N, 4) [tau_mLS_st, tau_mLA_st, tau_mLS_sw, tau_mLA_sw]
    stance: np.ndarray  # (N,) 0 = left, 1 = right in stance
    grf: np.ndarray  # (N, 4) stance toe (F_x, F_y), swing toe (F_x, F_y), world frame
    switches: np.ndarray  # (N, 4) toe_st, toe_sw, shin_st, shin_sw
    step: np.ndarray  # (N,) index of the step each sample belongs to
    events: list[dict]  # every event with its time "t" and "kind" (see the module docstring)
    step_modes: list[str]  # the controller's mode at the start of each step
    step_start_times: list[float]
    outcome: str = "completed"
    failure: str | None = None
    final_state: object = None
    #: the model state at the start of each step (index 0: the initial state): the design
    #: model's post-impact state (3.11), the detailed model's state at relabelling (3.17)
    step_start_states: list = field(default_factory=list)
    #: the controller's reading at the start of each step (what ``on_step`` received; index 0:
    #: what ``reset`` received)
    step_start_readings: list = field(default_factory=list)

    @property
    def steps(self) -> int:
        """Completed steps (impacts or relabellings)."""
        return len(self.step_start_times) - 1

    @property
    def duration(self) -> float:
        return float(self.t[-1]) if len(self.t) else 0.0

    @property
    def distance(self) -> float:
        """Horizontal hip travel (m)."""
        return float(self.q[-1, L.HIP_X] - self.q[0, L.HIP_X]) if len(self.t) else 0.0

    @property
    def mean_speed(self) -> float:
        return self.distance / self.duration if self.duration > 0 else 0.0

    @property
    def steps_walked(self) -> int:
        """Steps with samples: the completed ones and the one a fall ended."""
        return self.steps + (1 if self.outcome == "fell" else 0)

    @property
    def mode_changes(self) -> list[dict]:
        """The ``mode`` events: when the controller's mode changed, from what to what."""
        return [e for e in self.events if e["kind"] == "mode"]

    @property
    def mode_sequence(self) -> list[str]:
        """The controller's modes in the order they ran: the mode at the start, then every
        "mode" event's (noted after every controller hook, also inside a step), repeats
        dropped: e.g. RW RE SU RW."""
        return mode_sequence_of(self.step_modes, self.mode_changes)

    def events_of(self, kind: str) -> list[dict]:
        return [e for e in self.events if e["kind"] == kind]

    def torso_p2p_deg(self) -> list[float]:
        """Peak-to-peak torso angle within each step (deg)."""
        out = []
        for k in range(self.steps + 1):
            sel = self.step == k
            if sel.any():
                qt = self.q[sel, L.TORSO]
                out.append(float(np.degrees(qt.max() - qt.min())))
        return out


class _Recorder:
    """Preallocated per-sample arrays, grown by doubling."""

    def __init__(self, n0: int = 4096):
        self.n = 0
        self._alloc(n0)

    def _alloc(self, size):
        self.t = np.zeros(size)
        self.q = np.zeros((size, 13))
        self.dq = np.zeros((size, 13))
        self.u = np.zeros((size, 4))
        self.stance = np.zeros(size, np.int8)
        self.grf = np.zeros((size, 4))
        self.switches = np.zeros((size, 4), bool)
        self.step = np.zeros(size, np.int32)

    def _grow(self):
        old = {k: getattr(self, k) for k in ("t", "q", "dq", "u", "stance", "grf", "switches", "step")}
        self._alloc(2 * len(self.t))
        for k, v in old.items():
            getattr(self, k)[: len(v)] = v

    def reserve(self, extra: int) -> None:
        """Room for at least ``extra`` more samples."""
        while len(self.t) < self.n + extra:
            self._grow()

    def fill_design_range(self, n_new: int, stance: str, step: int) -> None:
        """Complete the samples the compiled design loop wrote (t, q, dq, u, grf[:2])."""
        self.grf[self.n:n_new, 2:] = 0.0
        self.switches[self.n:n_new] = (True, False, False, False)
        self.fill_range(n_new, 0 if stance == "left" else 1, step)

    def fill_range(self, n_new: int, stance_code: int, step: int) -> None:
        """Complete the samples a compiled loop wrote: their stance and step labels."""
        sl = slice(self.n, n_new)
        self.stance[sl] = stance_code
        self.step[sl] = step
        self.n = n_new

    def add(self, t, q, dq, u, stance, grf, switches, step):
        if self.n == len(self.t):
            self._grow()
        i = self.n
        self.t[i] = t
        self.q[i] = q
        self.dq[i] = dq
        self.u[i] = u
        self.stance[i] = stance
        self.grf[i] = grf
        self.switches[i] = switches
        self.step[i] = step
        self.n += 1

    def arrays(self):
        n = self.n
        return dict(t=self.t[:n].copy(), q=self.q[:n].copy(), dq=self.dq[:n].copy(),
                    u=self.u[:n].copy(), stance=self.stance[:n].copy(), grf=self.grf[:n].copy(),
                    switches=self.switches[:n].copy(), step=self.step[:n].copy())


def compress_modes(modes) -> list[str]:
    """``modes`` with consecutive repeats dropped: RW RW RE SU SU RW -> RW RE SU RW."""
    out: list[str] = []
    for m in modes:
        if not out or out[-1] != m:
            out.append(m)
    return out


def mode_sequence_of(step_modes, mode_changes) -> list[str]:
    """:attr:`Trajectory.mode_sequence` from its two records."""
    return compress_modes(list(step_modes[:1]) + [e["mode"] for e in mode_changes])


def _sample_count(max_t: float, T: float) -> int:
    """Number of whole sample periods in max_t (a float duration; unbounded if infinite)."""
    return int(math.floor(max_t / T + 1e-9)) if math.isfinite(max_t) else 2**62


def _first_sample_at_or_after(t: float, T: float) -> int:
    """Index of the first sample instant k T >= t (unbounded if t is infinite)."""
    return int(math.ceil(t / T - 1e-9)) if math.isfinite(t) else 2**62


# --------------------------------------------------------------------------------------------
# Failure causes: one decision, from the events
# --------------------------------------------------------------------------------------------

#: events that end a run (they carry ``"terminal": True``)
TERMINAL_EVENTS = ("fall", "slip", "friction_exceeded", "stance_toe_unloaded", "invalid_impact",
                   "riser_contact", "scuff", "premature_touchdown", "numerical", "bad_torque",
                   "stalled")
#: the swing leg blocked: a trip, if the run ends physically in the same step
TRIP_EVIDENCE = ("shin_blocked", "riser_contact", "scuff", "premature_touchdown")
#: physical ends (not defects of the simulation)
_PHYSICAL_ENDS = ("fall", "slip", "friction_exceeded", "stalled", "riser_contact", "scuff",
                  "premature_touchdown")


def failure_cause(events: list[dict]) -> str | None:
    """The failure cause of a run from its events, or None if no terminal event ended it.

    First match wins: tripping (a physical end in a step whose swing leg was blocked),
    falling_back (a fall with the hip moving backwards), slipping, numerical, stalled, other;
    see the module docstring."""
    terminal = [e for e in events if e.get("terminal")]
    if not terminal:
        return None
    kinds = {e["kind"] for e in terminal}
    last_relabel = max((i for i, e in enumerate(events) if e["kind"] == "relabel"), default=-1)
    final_step = events[last_relabel + 1:]
    if kinds & set(_PHYSICAL_ENDS) and any(e["kind"] in TRIP_EVIDENCE for e in final_step):
        return "tripping"
    falls = [e for e in terminal if e["kind"] == "fall"]
    if falls and falls[-1]["hip_velocity"] < 0.0:
        return "falling_back"
    if kinds & {"slip", "friction_exceeded"}:
        return "slipping"
    if kinds & {"numerical", "bad_torque"}:
        return "numerical"
    if "stalled" in kinds:
        return "stalled"
    return "other"


# --------------------------------------------------------------------------------------------
# Adapters: what differs between the models
# --------------------------------------------------------------------------------------------

class _Detection:
    """What one period (or the part of it after a design-model event) handed back: its
    detections and the data to decide on them."""

    __slots__ = ("flags", "period_start", "t_start", "t_end", "touchdown", "code", "F", "u",
                 "elapsed")

    def __init__(self, flags, period_start, t_start, t_end, touchdown=-1.0, code=0, F=None,
                 u=None, elapsed=0.0):
        self.flags = flags
        self.period_start = period_start  # the sample instant the period began at
        self.t_start = t_start  # where this part of it began
        self.t_end = t_end  # the time of the state it ended in: the next sample, or an event
        self.touchdown = touchdown  # detailed model: touchdown time within the period, or -1
        self.code = code  # design model: the event code of models.design.advance
        self.F = F  # design model: the stance-toe force at t_start
        self.u = u  # design model: the torques held (chart order: stance leg first)
        self.elapsed = elapsed  # design model: time from period_start to t_end


class _DesignAdapter:
    """The design model: state x, anchor and chart of the current stance leg."""

    def __init__(self, model: DesignModel, state: DesignState, terrain: Terrain,
                 opts: SimOptions, limits: np.ndarray):
        self.stance = state.stance
        self.chart = model.chart(self.stance)
        self.x = np.array(state.x, float)
        self.anchor = np.array(state.anchor, float)
        self.xs, self.hs = terrain.as_arrays()
        self.terrain = terrain
        self.T = opts.sample_period
        self.n_sub = opts.design_substeps
        self.limits = limits
        self.swing_x0 = 0.0
        #: the tread the swing toe took off from (``models.design.takeoff_tread``)
        self.takeoff = D.level_takeoff()

    def stance_code(self) -> int:
        return 0 if self.stance == "left" else 1

    def reading(self, t, step, step_time) -> Sensors:
        c = self.chart
        q_hat, dq_hat = D.relabelled_reading(self.x, c.P, c.T, c.A, c.c, self.anchor)
        return Sensors(t, q_hat, dq_hat, (True, False), (False, False), self.stance, step,
                       step_time)

    def state(self) -> DesignState:
        return DesignState(self.x.copy(), self.anchor.copy(), self.stance)

    def swing_toe_x(self) -> float:
        c = self.chart
        return float(D.swing_toe(self.x, c.P, c.A, c.c, self.anchor)[0][0])

    def begin_step(self, t) -> None:
        """A step begins: where its swing toe starts, and the tread it takes off from (set
        aside until the toe clears it if the step began at a height change)."""
        self.swing_x0 = self.swing_toe_x()
        self.takeoff = D.takeoff_tread(self.xs, self.hs, self.swing_x0, self.anchor[0])

    def _detection(self, flags, code, Fst, u, period_start, t_start, elapsed, k_next):
        whole = code == D.EVENT_NONE and not flags & F.HAND_NUMERICAL
        t_end = k_next * self.T if whole else period_start + elapsed
        return _Detection(flags, period_start, t_start, t_end, code=code, F=Fst, u=u,
                          elapsed=elapsed)

    def python_sample(self, sensors: Sensors, u, k, step_start, step, rec, record) -> _Detection:
        c = self.chart
        self.x, elapsed, code, Fst, flags, _, _ = F.design_period(
            self.x, u, c.P, c.T, c.A, c.c, c.R, self.anchor, self.T / self.n_sub, self.n_sub,
            self.xs, self.hs, self.takeoff, self.limits, True)
        if record:
            rec.add(sensors.t, sensors.q, sensors.dq, u, self.stance_code(),
                    (Fst[0], Fst[1], 0.0, 0.0), (True, False, False, False), step)
        t = k * self.T
        return self._detection(flags, code, Fst, u, t, t, elapsed, k + 1)

    def compiled_stretch(self, controller, k, k_stop, step, step_start, rec, record):
        c = self.chart
        if record:
            rec.reserve(min(k_stop - k, 200_000))
        design_samples, _ = F.stretches_for(type(controller).kernel)
        reason, self.x, k, n_rec, u, Fst, code, elapsed, flags = design_samples(
            controller.params, controller.state, self.x, self.anchor,
            c.P, c.T, c.A, c.c, c.R, self.xs, self.hs, self.takeoff, k, k_stop, step_start,
            self.T, self.n_sub, self.limits, rec.t, rec.q, rec.dq, rec.u, rec.grf, rec.n)
        if record:
            rec.fill_design_range(n_rec, self.stance, step)
        if reason != F.STOP_DETECT:
            return reason, k, None
        t = (k - 1) * self.T
        return reason, k, self._detection(flags, code, Fst, u, t, t, elapsed, k)

    def finish_period(self, det: _Detection) -> _Detection | None:
        """After an event at det.t_end, integrate the rest of its period with the torques held
        (swapped to the new labels) in as many equal steps as the period had left."""
        remaining = self.T - det.elapsed
        if remaining <= 1e-12:
            return None
        m = max(1, int(math.ceil(remaining / (self.T / self.n_sub) - 1e-9)))
        u = F.swap_torques(det.u, True)
        c = self.chart
        self.x, dt, code, Fst, flags, _, _ = F.design_period(
            self.x, u, c.P, c.T, c.A, c.c, c.R, self.anchor, remaining / m, m, self.xs,
            self.hs, self.takeoff, self.limits, False)
        k_next = int(round((det.period_start + self.T) / self.T))
        return self._detection(flags, code, Fst, u, det.period_start, det.t_end,
                               det.elapsed + dt, k_next)

    def impact(self, t_event) -> tuple[dict, bool]:
        """(3.11): the rigid impact and relabelling; the event record and whether it is valid
        (positive vertical impulse, the old stance toe lifting off)."""
        self.x, self.anchor, self.chart, info = D.impact_map(self.x, self.chart, self.anchor)
        self.anchor[1] = self.terrain.height(self.anchor[0])  # on the surface, not 1e-13 m off it
        self.stance = "right" if self.stance == "left" else "left"
        impulse = info["impulse"]
        ev = {"t": t_event, "kind": "impact", "impulse": impulse.tolist(),
              "anchor": self.anchor.tolist()}
        return ev, bool(impulse[1] > 0.0 and info["old_stance_toe_velocity"][1] >= 0.0)

    def final_record(self, rec, t, sensors, step):
        rec.add(t, sensors.q, sensors.dq, np.zeros(4), self.stance_code(), (0.0, 0.0, 0.0, 0.0),
                (True, False, False, False), step)


class _DetailedAdapter:
    """The detailed model: state x in left/right order, the contact outputs of the last
    period, and which physical leg is in stance (the robot never relabels itself)."""

    def __init__(self, model: DetailedModel, state: DetailedState, terrain: Terrain,
                 opts: SimOptions, limits: np.ndarray):
        self.P = model.P
        self.x = np.array(state.x, float)
        self.stance = state.stance
        self.xs, self.hs = terrain.as_arrays()
        edges = terrain.edge_points()
        self.ex = np.ascontiguousarray(edges[:, 0]) if len(edges) else np.zeros(0)
        self.ey = np.ascontiguousarray(edges[:, 1]) if len(edges) else np.zeros(0)
        self.T = opts.sample_period
        self.n_sub = opts.detailed_substeps
        self.limits = limits
        _, self.out = Dm.dynamics(self.x, np.zeros(4), self.P, self.xs, self.hs, self.ex,
                                  self.ey, True)
        g = model.params.ground
        #: |d| of a sliding toe's bristles, alpha_h0/sigma_h0: (3.25) with dd/dt = 0
        self.bristle_saturation = g.static_coefficient / g.bristle_stiffness
        #: what the step rule and the slip test follow through a step (``_fastloop.TRK_*``)
        self.track = np.zeros(F.N_TRACK)

    def stance_code(self) -> int:
        return 0 if self.stance == "left" else 1

    def reading(self, t, step, step_time) -> Sensors:
        right = self.stance == "right"
        q_hat, dq_hat = F.detailed_reading(self.x, right)
        s = F.detailed_switches(self.out, right)
        return Sensors(t, q_hat, dq_hat, (bool(s[0]), bool(s[1])), (bool(s[2]), bool(s[3])),
                       self.stance, step, step_time)

    def state(self) -> DetailedState:
        return DetailedState(self.x.copy(), self.stance)

    def toe_x(self, leg: int) -> float:
        return float(Dm.toe_position_of(self.x, self.P, leg)[0])

    @property
    def toe_x0(self) -> float:
        return float(self.track[F.TRK_TOE_X0])

    def begin_step(self, t) -> None:
        """A step begins: the new stance toe is on the ground; the new swing toe's present
        contact (if any) began in the last step, so it must lift and land again."""
        st = self.stance_code()
        self.track[F.TRK_TOE_X0] = self.toe_x(st)
        self.track[F.TRK_SWING_X0] = self.toe_x(1 - st)
        self.track[F.TRK_STANCE_CONTACT] = t
        self.track[F.TRK_LANDING] = 0.0
        self.track[F.TRK_SHIN_IMPULSE] = 0.0

    def relabel(self) -> None:
        self.stance = "right" if self.stance == "left" else "left"

    def grf(self):
        st = self.stance_code()
        o = self.out
        return (o[2 * st], o[2 * st + 1], o[2 * (1 - st)], o[2 * (1 - st) + 1])

    def python_sample(self, sensors: Sensors, u_rel, k, step_start, step, rec,
                      record) -> _Detection:
        if record:
            rec.add(sensors.t, sensors.q, sensors.dq, u_rel, self.stance_code(), self.grf(),
                    sensors.toe_switch + sensors.shin_switch, step)
        t = k * self.T
        self.x, self.out, touchdown, flags = F.detailed_period(
            self.x, self.out, u_rel, self.stance == "right", self.P, self.xs, self.hs, self.ex,
            self.ey, self.T / self.n_sub, self.n_sub, (k + 1) * self.T, step_start,
            self.track, self.limits)
        return _Detection(flags, t, t, (k + 1) * self.T, touchdown=touchdown)

    def compiled_stretch(self, controller, k, k_stop, step, step_start, rec, record):
        if record:
            rec.reserve(min(k_stop - k, 200_000))
        _, detailed_samples = F.stretches_for(type(controller).kernel)
        reason, self.x, self.out, k, n_rec, touchdown, flags = detailed_samples(
            controller.params, controller.state, self.x, self.out,
            self.stance == "right", self.P, self.xs, self.hs, self.ex, self.ey, k, k_stop,
            step_start, self.track, self.T, self.n_sub, self.limits, rec.t, rec.q, rec.dq,
            rec.u, rec.grf, rec.switches, rec.n)
        if record:
            rec.fill_range(n_rec, self.stance_code(), step)
        if reason != F.STOP_DETECT:
            return reason, k, None
        t = (k - 1) * self.T
        return reason, k, _Detection(flags, t, t, k * self.T, touchdown=touchdown)

    def final_record(self, rec, t, sensors, step):
        rec.add(t, sensors.q, sensors.dq, np.zeros(4), self.stance_code(), self.grf(),
                sensors.toe_switch + sensors.shin_switch, step)


def _limits(model, opts: SimOptions) -> np.ndarray:
    lim = np.zeros(F.N_LIMITS)
    lim[F.LIM_MIN_HIP] = opts.min_hip_height
    lim[F.LIM_MAX_TORSO] = opts.max_torso_angle
    lim[F.LIM_SLIP_DISTANCE] = opts.slip_distance
    g = model.params.ground
    lim[F.LIM_SLIP_BRISTLE] = opts.slip_saturation * g.static_coefficient / g.bristle_stiffness
    lim[F.LIM_MIN_STEP_TIME] = opts.min_step_time
    lim[F.LIM_MIN_SWING_TRAVEL] = opts.min_swing_travel
    lim[F.LIM_FRICTION] = opts.friction_limit
    lim[F.LIM_RECORD] = 1.0 if opts.record else 0.0
    lim[F.LIM_MAX_STANCE_FLIGHT] = opts.max_stance_flight
    lim[F.LIM_TRIP_IMPULSE] = opts.trip_impulse
    return lim


# --------------------------------------------------------------------------------------------
# The driver
# --------------------------------------------------------------------------------------------

def simulate(model, controller: Controller, state, *, terrain: Terrain | None = None,
             steps: int | None = None, duration: float | None = None,
             options: SimOptions = SimOptions(), progress=None,
             after_last_step: float = 0.0) -> Trajectory:
    """Run ``controller`` on ``model`` (a :class:`DesignModel` or :class:`DetailedModel`) from
    ``state`` until ``steps`` steps are completed, ``duration`` seconds have passed, or the
    robot fails (see the module docstring for steps, events and failure causes). At least one
    of ``steps`` and ``duration`` must be given; with ``steps``, a step longer than
    ``options.stall_time`` ends the run ``stalled``. ``after_last_step`` (s) walks on that long
    after the last requested step begins, so that a reading some time into it is recorded (the
    run's last record is the first sample at or after it). ``progress``, if given, is called
    with the number of completed steps each time a step begins (for progress bars)."""
    if steps is None and duration is None:
        raise ValueError("give steps, duration or both")
    if not (math.isfinite(after_last_step) and after_last_step >= 0.0):
        raise ValueError(f"after_last_step must be a finite number >= 0, not {after_last_step!r}")
    terrain = terrain if terrain is not None else flat()
    if isinstance(model, DesignModel):
        adapter_type = _DesignAdapter
    elif isinstance(model, DetailedModel):
        adapter_type = _DetailedAdapter
    else:
        raise TypeError(f"unknown model {model!r}")
    adapter = adapter_type(model, state, terrain, options, _limits(model, options))
    return _Run(model.name, adapter, controller, terrain, steps, duration, options,
                progress, after_last_step).run()


class _End(Exception):
    """The requested steps are done."""


class _Run:
    """One run of the driver loop; the decisions on what the adapters detect."""

    def __init__(self, name, adapter, controller, terrain, steps, duration, opts, progress,
                 after_last_step=0.0):
        self.name = name
        self.after_last_step = after_last_step
        self.ad = adapter
        self.ctrl = controller
        self.terrain = terrain
        self.opts = opts
        self.T = opts.sample_period
        self.max_steps = steps
        self.k_end = _sample_count(duration if duration is not None else math.inf, self.T)
        # with steps requested, a step may last at most stall_time: the run lasts at most
        # steps * stall_time
        self.stall_time = opts.stall_time if steps is not None else math.inf
        self.progress = progress
        self.compiled = isinstance(controller, CompiledController) and opts.compiled
        self.record = opts.record
        self.rec = _Recorder()
        self.events: list[dict] = []
        self.step = 0
        self.step_starts = [0.0]
        self.modes: list[str] = []
        self.states: list = []
        self.readings: list[Sensors] = []
        self.mode = None
        self.t_now = 0.0  # the time of the adapter's state
        self.blew_up = False  # the integration gave a state that is not finite

    # -- bookkeeping -----------------------------------------------------------------------
    def reading(self, t) -> Sensors:
        return self.ad.reading(t, self.step, t - self.step_starts[-1])

    def note_mode(self, t) -> None:
        """Record a change of the controller's mode (after any call into the controller)."""
        mode = self.ctrl.mode
        if mode != self.mode:
            self.events.append({"t": t, "kind": "mode", "mode": mode, "previous": self.mode})
            self.mode = mode

    def notify(self, sensors: Sensors, kind: str) -> None:
        self.ctrl.on_event(sensors, kind)
        self.note_mode(sensors.t)

    def terminal(self, t, kind, **info) -> None:
        self.events.append({"t": t, "kind": kind, "terminal": True, **info})

    def begin_step(self, t) -> None:
        """A new step begins at t (the legs have been relabelled): tell the controller and
        record the step's start."""
        self.step += 1
        self.step_starts.append(t)
        self.events.append({"t": t, "kind": "relabel"})
        self.ad.begin_step(t)
        sensors = self.reading(t)
        self.notify(sensors, "relabel")
        self.ctrl.on_step(sensors)
        self.note_mode(t)
        self.modes.append(self.ctrl.mode)
        self.states.append(self.ad.state())
        self.readings.append(sensors)
        if self.progress is not None:
            self.progress(self.step)
        if self.max_steps is not None and self.step >= self.max_steps:
            if self.after_last_step == 0.0 or self.step > self.max_steps:
                raise _End
            # walk on into the last step: the loop stops at this sample, recorded last
            self.k_end = min(self.k_end,
                             _first_sample_at_or_after(t + self.after_last_step, self.T))

    # -- the loop ----------------------------------------------------------------------------
    def run(self) -> Trajectory:
        ad, ctrl, T = self.ad, self.ctrl, self.T
        sensors = self.reading(0.0)
        ctrl.reset(sensors)
        self.mode = ctrl.mode
        self.modes.append(ctrl.mode)
        self.states.append(ad.state())
        self.readings.append(sensors)
        ad.begin_step(0.0)
        k = 0
        try:
            while True:
                k_stall = _first_sample_at_or_after(self.step_starts[-1] + self.stall_time, T)
                if k >= k_stall:
                    self.terminal(k * T, "stalled", step_time=k * T - self.step_starts[-1])
                    break
                if k >= self.k_end:
                    break
                if self.compiled:
                    reason, k, det = ad.compiled_stretch(ctrl, k, min(self.k_end, k_stall),
                                                         self.step, self.step_starts[-1],
                                                         self.rec, self.record)
                    self.t_now = k * T
                    if reason == F.STOP_BAD_TORQUE:
                        self.terminal(k * T, "bad_torque")
                        break
                    if reason != F.STOP_DETECT:
                        continue
                else:
                    t = k * T
                    sensors = self.reading(t)
                    u = np.asarray(ctrl.torques(sensors), float)
                    self.note_mode(t)
                    if u.shape != (4,) or not np.all(np.isfinite(u)):
                        self.terminal(t, "bad_torque")
                        break
                    det = ad.python_sample(sensors, u, k, self.step_starts[-1], self.step,
                                           self.rec, self.record)
                    k += 1
                if self.decide(det):
                    break
        except _End:
            pass
        except (ArithmeticError, np.linalg.LinAlgError) as exc:
            # a singular impact system or an overflow: a numerical failure of this run,
            # reported like any other so that batches carry on
            self.terminal(self.t_now, "numerical", error=f"{type(exc).__name__}: {exc}")
        if self.record and not self.blew_up:
            ad.final_record(self.rec, self.t_now, self.reading(self.t_now), self.step)
        failure = failure_cause(self.events)
        return Trajectory(self.name, **self.rec.arrays(), events=self.events,
                          step_modes=self.modes, step_start_times=self.step_starts,
                          outcome="completed" if failure is None else "fell", failure=failure,
                          final_state=ad.state(), step_start_states=self.states,
                          step_start_readings=self.readings)

    def decide(self, det: _Detection) -> bool:
        """Act on what a period handed back, in the documented order; True ends the run.
        Raises _End when the requested steps are done."""
        while det is not None:
            self.t_now = det.t_end
            f = det.flags
            if f & F.HAND_NUMERICAL:
                # the state is the last finite one, from inside the period: the sample that
                # began the period is the last one recorded
                self.terminal(det.t_start, "numerical")
                self.t_now = det.t_start
                self.blew_up = True
                return True
            if f & F.HAND_FORCE:
                # the force at the start of the period: before anything else in it
                Fst = det.F
                kind = "stance_toe_unloaded" if Fst[1] <= 0.0 else "friction_exceeded"
                self.terminal(det.t_start, kind, force=[float(Fst[0]), float(Fst[1])])
                if f & F.HAND_FALL:
                    self.fall(det.t_end)
                return True
            if f & F.HAND_TOUCHDOWN and isinstance(self.ad, _DesignAdapter):
                if self.design_touchdown(det):
                    return True
                det = self.ad.finish_period(det)
                continue
            if isinstance(self.ad, _DetailedAdapter) and self.detailed_events(det):
                return True
            if f & F.HAND_FALL:
                self.fall(det.t_end)
                return True
            return False
        return False

    def fall(self, t) -> None:
        s = self.reading(t)
        self.terminal(t, "fall", hip_velocity=float(s.dq[L.HIP_X]),
                      hip_clearance=float(s.q[L.HIP_Y] - self.terrain.height(s.q[L.HIP_X])),
                      torso=float(s.q[L.TORSO]))

    def design_touchdown(self, det: _Detection) -> bool:
        """The design model's swing toe crossed the switching surface (3.12) at det.t_end:
        a riser face or a scuff ends the run; an impact ahead of the stance toe begins a new
        step if the step rule holds, else it is a premature touchdown. True ends the run."""
        ad = self.ad
        t = det.t_end
        if det.code == D.EVENT_RISER:
            self.terminal(t, "riser_contact")
            return True
        if det.code == D.EVENT_SCUFF:
            self.terminal(t, "scuff")
            return True
        swing_x = ad.swing_toe_x()
        step_time = t - self.step_starts[-1]
        # (the design model's stance toe is pinned: it never leaves the ground)
        if not F.is_step(swing_x, ad.anchor[0], ad.swing_x0, step_time, 0.0, ad.limits):
            self.terminal(t, "premature_touchdown", step_time=step_time,
                          swing_travel=swing_x - ad.swing_x0)
            return True
        self.notify(self.reading(t), "touchdown")
        ev, valid = ad.impact(t)
        self.events.append(ev)
        if not valid:
            self.terminal(t, "invalid_impact")
            return True
        self.begin_step(t)
        return False

    def detailed_events(self, det: _Detection) -> bool:
        """Touchdown, shin contact, the end of the step and slip, in that order, of a
        detailed-model period that ended at det.t_end. True ends the run."""
        ad = self.ad
        f = det.flags
        t = det.t_end
        sensors = self.reading(t)
        st = ad.stance_code()
        if f & F.HAND_TOUCHDOWN:
            self.events.append({"t": det.t_start + det.touchdown, "kind": "touchdown",
                                "swing_toe_x": ad.toe_x(1 - st), "stance_toe_x": ad.toe_x(st)})
            self.notify(sensors, "touchdown")
        for leg, bit in ((0, F.HAND_SHIN_0), (1, F.HAND_SHIN_1)):
            if f & bit:
                self.events.append({"t": t, "kind": "shin_contact",
                                    "leg": "stance" if leg == st else "swing"})
                self.notify(sensors, "shin_contact")
        if f & F.HAND_SHIN_BLOCKED:
            self.events.append({"t": t, "kind": "shin_blocked",
                                "impulse": float(ad.track[F.TRK_SHIN_IMPULSE])})
        relabelled = False
        if f & F.HAND_STEP:
            allow = self.ctrl.allow_relabel(sensors)
            self.note_mode(t)
            if allow:
                ad.relabel()
                relabelled = True
                self.begin_step(t)
        if f & F.HAND_SLIP and not relabelled:
            # (after relabelling, the new stance toe is the slip test's reference: no slide yet)
            self.terminal(t, "slip", slide=ad.toe_x(st) - ad.toe_x0,
                          bristle_ratio=float(abs(ad.x[2 * L.N_DETAILED + st])
                                              / ad.bristle_saturation))
            if f & F.HAND_FALL:
                self.fall(t)
            return True
        return False

"""A height change walked on the design model, as the thesis's design-model optimisations
evaluate it (Secs. 5.2.3, 6.1; the step-to-step ground variation of App. H.2.1).

The protocol of Sec. 5.2.3 (Fig. 5.5) and Sec. 6.1 (Fig. 6.1): the robot starts a step on the
old level (the post-impact state x_plus, e.g. the gait's fixed point, at t0); the swing toe
lands on ground ``height`` higher or lower, the switching surface S^H of (3.12) (t1); the
steps after it are walked on the new level (t2 is the end of the first of them). Per step the
figures of the constraints (5.11)-(5.12) (the stance toe's |F_t/F_n| and F_n) and (5.9),
(5.14) (the torso's peak-to-peak angle and peak rate), and how far the post-impact section
point (``gait.section``) that ends the step is from the gait's fixed point: whether the walk
returns to the orbit. The design model sets aside the tread the new swing toe takes off from
at t1 until the toe has cleared it (``models.design.advance_from``); how deep the toe went
into that tread meanwhile is reported too, as what the model cannot represent.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from robustwalk import layout as L
from robustwalk.controllers.outputs import design_state
from robustwalk.controllers.regular import RegularWalking
from robustwalk.gait.record import Gait
from robustwalk.gait.section import design_model, section_of
from robustwalk.models import design as D
from robustwalk.simulator import DesignState, SimOptions, Trajectory, simulate
from robustwalk.terrain import Terrain, step
from robustwalk.simulator.outcomes import Outcome


@dataclass
class StepFigures:
    """One step of a height-change walk (step 0 ends on the new level)."""

    start_time: float  # s
    max_friction_ratio: float  # max |F_t/F_n| at the stance toe (5.11); inf if F_n <= 0
    min_normal_force: float  # N, min F_n at the stance toe (5.12)
    torso_p2p_deg: float  # peak-to-peak torso angle (5.9)
    max_torso_rate: float  # rad/s, max |dq_T| (5.14)
    #: |z - z*|_inf of the post-impact section point that ends the step (None: it did not end
    #: in an impact)
    section_distance: float | None
    #: m, deepest the swing toe went below its takeoff tread while set aside (0 on level ground)
    takeoff_depth: float
    #: s after the step's start when the swing toe cleared its takeoff tread (None: on level
    #: ground, or it never did)
    takeoff_cleared: float | None

    def to_dict(self) -> dict:
        return dict(self.__dict__)


@dataclass
class HeightChangeWalk:
    """What :func:`height_change_walk` returns."""

    height: float  # m, the height change (> 0 up)
    riser_x: float  # m, where the riser stands (the start's stance toe at x = 0)
    terrain: Terrain
    trajectory: Trajectory
    outcome: Outcome
    failure: str | None  # the simulator's failure cause
    failure_kind: str | None  # the terminal event that ended the walk
    failure_step: int | None  # the step it ended (0: the step onto the new level)
    failure_step_time: float | None  # s into that step
    # the first step walked on the new level (1: x_plus's step landed on it)
    change_step: int | None
    steps: list[StepFigures] = field(default_factory=list)

    @property
    def recovered(self) -> bool:
        """The walk completed and its last post-impact section point is closer to the fixed
        point than the one the height change gave (at t1). (Step by step the distance need
        not fall: the controller samples at 1 ms, not at the impact, so even a walk from the
        fixed point on level ground wanders about 0.005 from it.)"""
        d = [s.section_distance for s in self.steps]
        return (self.outcome == Outcome.COMPLETED and len(d) >= 2 and None not in d
                and d[-1] < d[0])

    def to_dict(self) -> dict:
        return {"height": self.height, "riser_x": self.riser_x, "outcome": self.outcome,
                "failure": self.failure, "failure_kind": self.failure_kind,
                "failure_step": self.failure_step, "failure_step_time": self.failure_step_time,
                "change_step": self.change_step, "recovered": self.recovered,
                "steps": [s.to_dict() for s in self.steps]}


def midway_riser(x_plus: np.ndarray) -> float:
    """The riser position (m, stance toe at 0, left leg in stance) midway between the toes of
    the post-impact state ``x_plus``: half the step just taken, so the step of ``x_plus``
    lands beyond it (the protocols of Secs. 5.2.3 and 6.1)."""
    chart = design_model().chart("left")
    swing, _ = D.swing_toe(np.asarray(x_plus, float), chart.P, chart.A, chart.c, np.zeros(2))
    return -0.5 * float(swing[0])


def height_change_walk(gait: Gait, x_plus: np.ndarray, height: float, steps: int = 1, *,
                       riser_ahead: float | None = None, controller=None,
                       options: SimOptions | None = None) -> HeightChangeWalk:
    """Walk the design model from the post-impact state ``x_plus`` (stance toe at x = 0 on
    level ground) onto ground ``height`` m higher or lower and ``steps`` steps on it (the
    thesis's optimisations, Secs. 5.2.3 and 6.1, evaluate one: [t1, t2] of Fig. 5.5).

    The riser stands ``riser_ahead`` m ahead of the stance toe; by default midway between
    the toes at x_plus (half the step just taken), so the step of x_plus lands beyond it.
    ``controller`` defaults to the rw controller of the gait (7.1); ``options`` to the
    simulator's (the friction limit, unloading test and step rule unchanged)."""
    model = design_model()
    x_plus = np.array(x_plus, float)
    anchor = np.zeros(2)
    if riser_ahead is None:
        riser_ahead = midway_riser(x_plus)
    ground = step(height, at=riser_ahead)
    ctrl = controller if controller is not None else RegularWalking(gait)
    opts = options if options is not None else SimOptions()
    tr = simulate(model, ctrl, DesignState(x_plus, anchor), terrain=ground, steps=1 + steps,
                  options=opts)
    return _evaluate(gait, tr, ground, float(height), float(riser_ahead))


def _evaluate(gait, tr: Trajectory, ground: Terrain, height, riser_x) -> HeightChangeWalk:
    model = design_model()
    xs, hs = ground.as_arrays()
    z_star = section_of(gait.fixed_point)
    # the last sample is the run's final record (no torques, no force): not a sample of a step
    n = len(tr.t) - 1
    walked = tr.steps_walked
    figures = []
    for k in range(walked):
        sel = np.flatnonzero(tr.step[:n] == k)
        fx, fn = tr.grf[sel, 0], tr.grf[sel, 1]
        ratio = (float(np.max(np.where(fn > 0.0, np.abs(fx) / np.where(fn > 0.0, fn, 1.0),
                                       math.inf))) if len(sel) else math.nan)
        qt, dqt = tr.q[sel, L.TORSO], tr.dq[sel, L.TORSO]
        end = tr.step_start_states[k + 1] if k + 1 < len(tr.step_start_states) else None
        depth, cleared = _takeoff_figures(model, tr, k, sel, xs, hs)
        figures.append(StepFigures(
            start_time=float(tr.step_start_times[k]),
            max_friction_ratio=ratio,
            min_normal_force=float(fn.min()) if len(sel) else math.nan,
            torso_p2p_deg=float(np.degrees(qt.max() - qt.min())) if len(sel) else 0.0,
            max_torso_rate=float(np.abs(dqt).max()) if len(sel) else 0.0,
            section_distance=(float(np.max(np.abs(section_of(end.x) - z_star)))
                              if end is not None else None),
            takeoff_depth=depth, takeoff_cleared=cleared))
    change = (next((k for k, s in enumerate(tr.step_start_states) if float(s.anchor[1]) == height),
                   None) if height != 0.0 else None)
    terminal = next((e for e in tr.events if e.get("terminal")), None)
    fail_step = fail_time = None
    if terminal is not None:
        fail_step = int(np.searchsorted(tr.step_start_times, terminal["t"], side="right") - 1)
        fail_time = float(terminal["t"] - tr.step_start_times[fail_step])
    return HeightChangeWalk(height, riser_x, ground, tr, tr.outcome, tr.failure,
                            terminal["kind"] if terminal is not None else None, fail_step,
                            fail_time, change, figures)


def _takeoff_figures(model, tr: Trajectory, k: int, sel, xs, hs):
    """(deepest, cleared-at) of step k's swing toe below its takeoff tread, from the samples."""
    start = tr.step_start_states[k]
    chart = model.chart(start.stance)
    swing, _ = D.swing_toe(start.x, chart.P, chart.A, chart.c, start.anchor)
    lo, hi, top, active = D.takeoff_tread(xs, hs, swing[0], start.anchor[0])
    if not active:
        return 0.0, None
    deepest = max(0.0, top - float(swing[1]))
    for i in sel:
        p, _ = D.swing_toe(design_state(tr.q[i], tr.dq[i]), chart.P, chart.A, chart.c,
                           start.anchor)
        if not (lo <= p[0] < hi and p[1] < top):
            return float(deepest), float(tr.t[i] - tr.step_start_times[k])
        deepest = max(deepest, top - float(p[1]))
    return float(deepest), None


#: the height changes the gait optimisation makes the design model walk (App. H.2.1's
#: step-to-step variation; the rigid design model with its friction limit takes about +/-2 cm
#: from the orbit, the detailed model the +/-5 cm of H.4, see docs/controllers.md)
ROBUSTNESS_HEIGHTS = (-0.02, 0.02)
#: steps walked on the new level
ROBUSTNESS_STEPS = 6
#: what a walk that fell counts as, in the friction figure (above any ratio a walk survives)
FELL_FRICTION = 10.0


def robustness_figures(gait: Gait, x_plus: np.ndarray) -> dict:
    """The gait's height-change figures from the post-impact state ``x_plus``: each of
    :data:`ROBUSTNESS_HEIGHTS` walked :data:`ROBUSTNESS_STEPS` steps (:func:`height_change_walk`,
    the riser midway between the toes), and ``height_change_friction``, the largest stance-toe
    |F_t/F_n| of any step of them, the post-impact instants included (the friction constraint
    (5.11) of the thesis's step-down optimisation), :data:`FELL_FRICTION` if any walk fell.
    (The return to the orbit is the spectral radius's business: 6 steps at 0.87 a step leave
    half of a deviation.)"""
    walks = [height_change_walk(gait, x_plus, h, ROBUSTNESS_STEPS) for h in ROBUSTNESS_HEIGHTS]
    worst = 0.0
    for w in walks:
        if w.outcome != Outcome.COMPLETED:
            worst = FELL_FRICTION
        else:
            worst = max(worst, max(s.max_friction_ratio for s in w.steps))
    return {"height_change_friction": float(worst),
            "height_change_walks": [{"height": w.height, "outcome": w.outcome,
                                     "failure": w.failure, "recovered": w.recovered,
                                     "max_friction_ratio": max(
                                         (s.max_friction_ratio for s in w.steps), default=None)}
                                    for w in walks]}

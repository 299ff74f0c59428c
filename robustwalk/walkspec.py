"""One walk, specified once: :class:`WalkSpec` (model, controller, terrain, sensing, the
outer-loop design, the reflexes' parameters, integration options, gait and steps, each typed
and checked when the spec is made) and the one function that walks it, :func:`run_walk` (the
run: trajectory, controller, terrain, gait, model), with :func:`walk` adding the walk's record
(what ``python -m robustwalk.walk`` prints). Every command, study and notebook that walks a
named controller from the gait's start goes through them.

The walk starts on the stored gait's fixed point (the design model's post-impact state; on the
detailed model through (3.28)), with the stance toe at x = 0 on the terrain there, whatever its
height. JSON fields: ``outcome``, ``failure``, ``steps``, ``distance``, ``mean_speed``,
``modes`` and ``torso_p2p_deg`` (SPEC; one entry per step walked: each completed step, and the
step a fall ended), and ``duration``, ``step_times`` (the start of every step and the end of
the last),
``last10_speed`` (speed over the last 10 steps), ``post_impact_change_last10`` (the largest
change, in the design coordinates (3.1) and rates, of the state at the start of a step from
one step to the next over the last 10 steps; on the design model these are exact post-impact
states, on the detailed model the reading at relabelling). The detailed model is integrated
at the simulator's default step (0.125 ms, see ``robustwalk.simulator``).
``impact_intensity_Ns``, ``impact_intensity_window_Ns`` and ``impact_peak_force_N``: one
entry per landing that began a step (steps 1..``steps``). ``impact_intensity_Ns`` is I_F by
the thesis's definition (N s; the vertical impulse of the rigid impact map (3.11) at the
reading before the touchdown; on the design model the rigid impact's own); the window figure
is ours (detailed model: the vertical impulse of the landing toe beyond the weight the other
toe leaves uncarried, over ``impact_window_s`` = 0.1 s after the touchdown; null where the run
ended inside the window, the last landing of a completed detailed walk); the peak vertical
force (N) is the window's (null on the design model). See ``robustwalk.impact_intensity``.

``rw+outer`` (App. H) reads its design from ``--gain FILE`` (default
``robustwalk/data/outer_design.json``; fields in ``robustwalk.controllers.outer``) and the JSON
adds ``outer_updates`` (the update u = [alpha^1, alpha^2], rad, in force in each step walked:
u(k) from the section of step k, applied in step k+1), ``outer_sections`` ([{k, xi, u}] of
each section used) and ``outer_delay`` (s).

``fsm`` (Ch. VII, ``robustwalk.controllers.fsm``) adds ``fsm_thetas`` (the reflexes'
parameter set, ``controllers.fsm.THETA_SETS``), ``fsm_transitions``: every switch event
the machine saw, ``{t, step, event ("toe", "shin", "impact"), source, target, guard, s, q_abs,
toe_x[, height_change][, lag, s_confirmed]}`` (the guard's equation and the encoder-derived
numbers it read; an early contact confirmed 3 ms later, ``fsm_logic`` choice (i), adds the
swing leg's lag and the phase at the confirmation), and
``mode_sequence``, the modes in the order they were entered (e.g. RW, RE, SU, RW).
"""

from __future__ import annotations

import dataclasses
import sys
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType

import numpy as np

from robustwalk import layout as L
from robustwalk.controllers.fsm import THETA_SETS
from robustwalk.controllers.interface import SENSING, Capability, Sensing
from robustwalk.controllers.outer_design import load_design
from robustwalk.controllers.outputs import design_state
from robustwalk.controllers.registry import (ALL_CONTROLLERS, REGISTRY, ControllerKind,
                                             make_controller)
from robustwalk.gait import load_gait
from robustwalk.gait.start import model_and_start
from robustwalk.impact_intensity import IMPACT_WINDOW, landing_intensities
from robustwalk.layout import DESIGN_NAMES
from robustwalk.models import MODELS, ModelName
from robustwalk.simulator import SimOptions, Trajectory, simulate
from robustwalk.simulator.options import INTEGRATORS, Integrator
from robustwalk import terrain as terrains
from robustwalk.terrain import Terrain

#: the longest walk a spec may ask for (steps); ``python -m robustwalk.walk`` records every
#: 1 ms sample (about 150 kB a step) and asks for at most :data:`WALK_COMMAND_MAX_STEPS`
MAX_STEPS = 100_000
WALK_COMMAND_MAX_STEPS = 1000
#: the control laws (``controllers.base``): computed torque, feedforward + PD (5.6)
LAWS = ("ct", "pd")
#: what a hand-made controller (a builder, not a registry name) takes: neither a design nor a
#: reflex set, which its builder owns
CUSTOM = ControllerKind(build=None, summary="a hand-made controller")


@dataclass(frozen=True)
class WalkSpec:
    """One walk (module docstring). Every field is checked when the spec is made; a bad one
    raises ValueError naming it.

    model: "design" (3.1)-(3.13) or "detailed" (3.14)-(3.26).
    controller: a name of ``controllers.registry.REGISTRY`` (``baseline``, ``rw``, ...), or a
        builder of a hand-made controller (a reflex harness, a machine with chosen step
        controllers): ``build(gait, *, model, sensing, law)`` returning a fresh controller.
    terrain: a spec ``robustwalk.terrain.parse_terrain`` reads (``flat``, ``step:H``,
        ``course:NAME``, ``random:SEED[:HMIN:HMAX[:RISERS]]``, a JSON profile's path) or a
        ``Terrain``.
    steps: steps to walk (the walk ends sooner if the robot falls).
    sensing: "exact" readings, or "realistic" (quantised encoders, numerical rates).
    law: "ct" or "pd" (5.6); None: the gait's on the design model, pd on the detailed one.
    gait: a gait file (None: the stored gait).
    gain: the outer-loop design of an outer-loop controller: an ``OuterDesign``, its record or
        its file (None: the shipped design); read and checked here, once.
    thetas: the fsm's reflex parameter set (``controllers.fsm.THETA_SETS``; None: the
        default, the detailed protocol's optima).
    controller_options: further options of the controller (reflex parameters, thresholds:
        the builder's keyword arguments).
    integrator: the detailed model's integrator (``simulator.INTEGRATORS``; None: the
        simulator's default), at its own default step unless ``dt`` or ``refine`` say.
    dt: the integration step (s), a whole fraction of the 1 ms sample period; None: the
        simulator's default (``SimOptions``).
    refine: the default integration step divided by this (the one way a verdict is checked
        at a finer step); not with ``dt``.
    after_last_step: s walked after the impact that ends the last step.
    options: the simulator's settings, ``dt`` and ``refine`` applied on top.
    """

    model: str = ModelName.DESIGN
    controller: str = "rw"
    terrain: str | Terrain = "flat"
    steps: int = 10
    sensing: str = Sensing.EXACT
    law: str | None = None
    gait: str | Path | None = None
    gain: object = None
    thetas: str | None = None
    controller_options: object = field(default_factory=dict)
    integrator: str | None = None
    dt: float | None = None
    refine: int = 1
    after_last_step: float = 0.0
    options: SimOptions = field(default_factory=SimOptions)

    def __post_init__(self):
        put = object.__setattr__.__get__(self)
        if self.model not in MODELS:
            raise ValueError(f"unknown model {self.model!r}: expected one of {', '.join(MODELS)}")
        put("model", ModelName(self.model))
        custom = callable(self.controller)
        kind = REGISTRY.get(self.controller) if not custom else CUSTOM
        if kind is None:
            raise ValueError(f"unknown controller {self.controller!r}: expected one of "
                             f"{', '.join(ALL_CONTROLLERS)}")
        if isinstance(self.terrain, str):
            terrains.parse_terrain(self.terrain)  # ValueError names what is wrong
        elif not isinstance(self.terrain, Terrain):
            raise ValueError(f"terrain must be a terrain spec or a Terrain, not "
                             f"{type(self.terrain).__name__}")
        if (isinstance(self.steps, bool) or not isinstance(self.steps, (int, np.integer))
                or not 1 <= self.steps <= MAX_STEPS):
            raise ValueError(f"steps must be an integer in 1..{MAX_STEPS}, not {self.steps!r}")
        put("steps", int(self.steps))
        if self.sensing not in SENSING:
            raise ValueError(f"unknown sensing {self.sensing!r}: expected one of "
                             f"{', '.join(SENSING)}")
        put("sensing", Sensing(self.sensing))
        if self.law is not None and self.law not in LAWS:
            raise ValueError(f"unknown law {self.law!r}: expected one of {', '.join(LAWS)}")
        if kind.takes_gain:
            put("gain", load_design(self.gain))  # DesignFileError (a ValueError), one line
        elif self.gain is not None:
            raise ValueError(f"controller {self.controller!r} takes no gain")
        if self.thetas is not None:
            if not kind.takes_thetas:
                raise ValueError(f"controller {self.controller!r} takes no thetas (the fsm's "
                                 f"reflex parameters)")
            if self.thetas not in THETA_SETS:
                raise ValueError(f"thetas must be one of {', '.join(THETA_SETS)}, not "
                                 f"{self.thetas!r}")
        put("controller_options", MappingProxyType(dict(self.controller_options)))
        if not isinstance(self.options, SimOptions):
            raise ValueError("options must be a SimOptions")
        if self.integrator is not None:
            if self.integrator not in INTEGRATORS:
                raise ValueError(f"unknown integrator {self.integrator!r}: expected one of "
                                 f"{', '.join(INTEGRATORS)}")
            put("integrator", Integrator(self.integrator))
        if self.dt is not None and self.refine != 1:
            raise ValueError("give dt or refine, not both")
        if not (isinstance(self.after_last_step, (int, float)) and self.after_last_step >= 0):
            raise ValueError(f"after_last_step must be a number of seconds >= 0, not "
                             f"{self.after_last_step!r}")
        self.sim_options()  # dt and refine are checked there

    def replace(self, **changes) -> "WalkSpec":
        """This spec with ``changes`` (checked again)."""
        return dataclasses.replace(self, **changes)

    def sim_options(self) -> SimOptions:
        """The simulator's settings of this walk: ``options`` with ``integrator``, ``refine``
        and ``dt``."""
        return (self.options.with_integrator(self.integrator).refined(self.model, self.refine)
                .with_step(self.model, self.dt))

    def ground(self) -> Terrain:
        if isinstance(self.terrain, Terrain):
            return self.terrain
        return terrains.parse_terrain(self.terrain)  # by the module: a study may swap it

    def make_controller(self, gait):
        """A fresh controller of this spec walking ``gait``."""
        if callable(self.controller):
            return self.controller(gait, model=self.model, sensing=self.sensing, law=self.law,
                                   **self.controller_options)
        kw = dict(self.controller_options)
        if self.thetas is not None:
            kw["thetas"] = self.thetas
        if REGISTRY[self.controller].takes_gain:
            kw["gain"] = self.gain
        return make_controller(self.controller, gait, model=self.model, sensing=self.sensing,
                               law=self.law, **kw)

    @property
    def controller_name(self) -> str:
        """The controller as records name it: its registry name, or ``custom:BUILDER``."""
        if callable(self.controller):
            return f"custom:{getattr(self.controller, '__name__', type(self.controller).__name__)}"
        return self.controller

    @property
    def terrain_name(self) -> str:
        """The terrain as records name it: the spec's string, or ``custom``."""
        return self.terrain if isinstance(self.terrain, str) else "custom"


@dataclass(frozen=True)
class Walk:
    """A walk's record (``summary``, the walk JSON) and its run (``run``)."""
    summary: dict
    run: "WalkRun"

    @property
    def outcome(self) -> str:
        return self.summary["outcome"]

    @property
    def failure(self) -> str | None:
        return self.summary["failure"]

    @property
    def trajectory(self) -> Trajectory:
        return self.run.trajectory

    def figure(self, title: str | None = None):
        """The walk's figure (:func:`robustwalk.plotting.walk_figure`): a stick-figure strip to
        scale, torso, s, stance spring, stance force."""
        from robustwalk.plotting import walk_figure

        g = self.run.controller.gait
        return walk_figure(self.trajectory, g.theta_plus, g.theta_minus,
                           terrain=self.run.terrain, title=title,
                           steps_walked=len(self.summary["modes"]))


@dataclass(frozen=True)
class WalkRun:
    """One simulated walk: the trajectory, and the controller, terrain, gait and simulator
    model that made it."""
    trajectory: Trajectory
    controller: object
    terrain: Terrain
    gait: object
    model: object


def run_walk(spec: WalkSpec, *, progress: bool = False) -> "WalkRun":
    """Walk ``spec`` from the stored gait's start (module docstring): the one function every
    walk of a named controller goes through. ``progress``: a bar on stderr."""
    ground = spec.ground()
    gait = load_gait(spec.gait)
    ctrl = spec.make_controller(gait)
    sim_model, start = model_and_start(spec.model, gait, ground)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=spec.steps, desc=f"{spec.model}/{spec.controller_name}", unit="step",
                   file=sys.stderr, leave=False)
    step_done = (lambda n: bar.update(1)) if bar is not None else None
    try:
        traj = simulate(sim_model, ctrl, start, terrain=ground, steps=spec.steps,
                        progress=step_done, options=spec.sim_options(),
                        after_last_step=spec.after_last_step)
    finally:
        if bar is not None:
            bar.close()
    return WalkRun(traj, ctrl, ground, gait, sim_model)


def walk(spec: WalkSpec | None = None, *, progress: bool = False, **fields) -> "Walk":
    """One walk and its record: ``spec``, or a :class:`WalkSpec` of ``fields``
    (``walk(model="detailed", controller="rw+outer", terrain="random:9000", steps=12)``).

    Returns a :class:`Walk`: ``summary`` (the JSON of ``python -m robustwalk.walk``), ``run``
    (trajectory, controller, terrain, gait), ``outcome`` and ``failure``. Raises ValueError
    for a bad field (``WalkSpec``)."""
    if spec is None:
        spec = WalkSpec(**fields)
    elif fields:
        spec = spec.replace(**fields)
    run = run_walk(spec, progress=progress)
    return Walk(walk_summary(run, spec), run)


def walk_summary(run: WalkRun, spec: WalkSpec) -> dict:
    """The JSON record of a walk of ``spec`` (the module docstring lists its fields)."""
    model, controller, dt = spec.model, spec.controller_name, spec.dt
    traj, ctrl = run.trajectory, run.controller
    # the reading at the start of each step after the first (post-impact / at relabelling)
    starts = np.array([design_state(np.asarray(r.q, float), np.asarray(r.dq, float))
                       for r in traj.step_start_readings[1:]])
    starts = starts if len(starts) else np.zeros((0, 12))
    # one entry per step walked: the completed ones, and the one a fall ended (a completed walk
    # stops at the impact that begins a step it does not walk)
    walked = traj.steps_walked
    times = list(traj.step_start_times)
    last = min(10, traj.steps)
    change = None
    change_by = None
    if len(starts) >= 2:
        d = np.abs(np.diff(starts[-(last + 1):], axis=0)) if last >= 1 else np.zeros((0, 12))
        change = float(d.max()) if d.size else None
        if d.size:
            names = list(DESIGN_NAMES) + ["d" + n for n in DESIGN_NAMES]
            change_by = {n: float(v) for n, v in zip(names, d.max(axis=0))}
    last10_speed = None
    if traj.steps >= 2 and last >= 1:
        k0 = traj.steps - last
        t0, t1 = times[k0], times[traj.steps]
        x0 = np.interp(t0, traj.t, traj.q[:, L.HIP_X])
        x1 = np.interp(t1, traj.t, traj.q[:, L.HIP_X])
        last10_speed = (x1 - x0) / (t1 - t0) if t1 > t0 else None
    result = {
        "model": model, "controller": controller, "terrain": spec.terrain_name,
        "sensing": spec.sensing,
        "law": ctrl.law,
        "dt": dt, **spec.sim_options().integration(model),
        "outcome": traj.outcome, "failure": traj.failure, "steps": traj.steps,
        "distance": traj.distance, "mean_speed": traj.mean_speed,
        "modes": list(traj.step_modes[:walked]),
        "torso_p2p_deg": traj.torso_p2p_deg()[:walked],
        "duration": traj.duration, "step_times": times,
        "last10_speed": last10_speed, "post_impact_change_last10": change,
        "post_impact_change_last10_by_coordinate": change_by,
        "events": [e for e in traj.events if e["kind"] not in ("impact", "relabel", "touchdown")],
    }
    # one entry per landing that began a step (steps 1..steps), robustwalk.impact_intensity
    landings = landing_intensities(traj)
    result["impact_intensity_Ns"] = [r["intensity_Ns"] for r in landings]
    result["impact_intensity_window_Ns"] = [r["window_Ns"] for r in landings]
    result["impact_peak_force_N"] = [r["peak_N"] for r in landings]
    result["impact_window_s"] = IMPACT_WINDOW if model == ModelName.DETAILED else None
    if Capability.FSM in ctrl.capabilities:
        result["fsm_thetas"] = ctrl.thetas
        result["fsm_transitions"] = list(ctrl.transitions)
        result["mode_sequence"] = traj.mode_sequence
    if Capability.OUTER_LOOP in ctrl.capabilities:
        result["outer_delay"] = ctrl.delay
        result["outer_updates"] = [np.asarray(u).tolist() for u in ctrl.applied[:walked]]
        result["outer_sections"] = [{"k": e["k"], "xi": e["xi"].tolist(), "u": e["u"].tolist()}
                                    for e in ctrl.log]
    return result

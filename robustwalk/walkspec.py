"""One walk of a controller on a model and a terrain: :func:`walk` (what
``python -m robustwalk.walk`` runs) and :func:`simulate_walk` (the trajectory alone).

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
force (N) is the window's (null on the design model). See ``robustwalk.impact``.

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

import json
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from robustwalk import layout as L
from robustwalk.controllers.registry import OUTER_LOOP_CONTROLLERS, make_controller
from robustwalk.controllers import outer
from robustwalk.controllers.outputs import design_state
from robustwalk.gait import load_gait
from robustwalk.gait.start import model_and_start
from robustwalk.impact import IMPACT_WINDOW, landing_intensities
from robustwalk.layout import DESIGN_NAMES
from robustwalk.simulator import SimOptions, Trajectory, simulate
from robustwalk.terrain import Terrain, parse_terrain

#: the longest walk (steps): every 1 ms sample is recorded (about 150 kB a step)
MAX_STEPS = 1000


class GainFileError(ValueError):
    """An outer-loop design file that cannot be used; the message is one line."""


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


def load_gain(path: str) -> dict:
    """An outer-loop gain file: JSON with a matrix K."""
    p = Path(path)
    if not p.is_file():
        raise GainFileError(f"gain file not found: {path}")
    try:
        with open(p) as fh:
            data = json.load(fh)
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise GainFileError(f"malformed gain file {path}: "
                            f"{exc.msg if hasattr(exc, 'msg') else exc}") from None
    if not isinstance(data, dict) or "K" not in data:
        raise GainFileError(f"gain file {path} has no K")
    K = np.asarray(data["K"], dtype=float) if _numeric(data["K"]) else None
    if K is None or K.ndim not in (1, 2) or not np.all(np.isfinite(K)):
        raise GainFileError(f"gain file {path}: K must be a finite numeric matrix")
    return data


def load_outer_gain(path: str | None) -> dict:
    """An outer-loop design file (``path``; None: the package's default), checked field by
    field (``controllers.outer.parse_design``); GainFileError with one line if it is not usable."""
    if path is None:
        if not outer.DEFAULT_DESIGN.is_file():
            raise GainFileError(f"rw+outer needs a design: none at {outer.DEFAULT_DESIGN}; make "
                                f"it with `{outer.MAKE_DESIGN}` or give --gain FILE")
        path = str(outer.DEFAULT_DESIGN)
    data = load_gain(path)
    try:
        outer.parse_design(data)
    except ValueError as exc:
        raise GainFileError(f"gain file {path}: {exc}") from None
    return data


def _numeric(v) -> bool:
    try:
        np.asarray(v, dtype=float)
        return True
    except (TypeError, ValueError):
        return False


@dataclass(frozen=True)
class WalkRun:
    """One simulated walk: the trajectory, and the controller, terrain, gait and simulator
    model that made it."""
    trajectory: Trajectory
    controller: object
    terrain: Terrain
    gait: object
    model: object


def simulate_walk(model: str = "design", controller: str = "rw", terrain: str = "flat",
                  steps: int = 10, sensing: str = "exact", law: str | None = None,
                  gait_path: str | None = None, progress: bool = False,
                  dt: float | None = None, gain=None,
                  options: SimOptions | None = None, thetas: str | None = None) -> WalkRun:
    """Simulate one walk from the stored gait's start; the arguments are :func:`walk`'s."""
    ter = parse_terrain(terrain)
    gait = load_gait(gait_path)
    extra = {"gain": gain} if gain is not None else {}
    if thetas is not None:
        extra["thetas"] = thetas
    ctrl = make_controller(controller, gait, model=model, sensing=sensing, law=law, **extra)
    sim_model, start = model_and_start(model, gait, ter)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=steps, desc=f"{model}/{controller}", unit="step", file=sys.stderr,
                   leave=False)
    step_done = (lambda n: bar.update(1)) if bar is not None else None
    try:
        traj = simulate(sim_model, ctrl, start, terrain=ter, steps=steps, progress=step_done,
                        options=(options or SimOptions()).with_step(model, dt))
    finally:
        if bar is not None:
            bar.close()
    return WalkRun(traj, ctrl, ter, gait, sim_model)


def walk(model: str = "design", controller: str = "rw", terrain: str = "flat",
         steps: int = 10, sensing: str = "exact", law: str | None = None,
         gait_path: str | None = None, progress: bool = False, dt: float | None = None,
         gain=None, options: SimOptions | None = None, thetas: str | None = None) -> Walk:
    """One walk of a controller on a model and a terrain, from the stored gait's start.

    Parameters
    ----------
    model : {"design", "detailed"}
        The design model (3.1)-(3.13) or the detailed model (3.14)-(3.26).
    controller : {"baseline", "rw", "rw-clamped", "fsm", "rw+outer", "rw+outer+re"}
        :func:`robustwalk.controllers.make_controller`'s names.
    terrain : str
        A terrain spec (:func:`robustwalk.terrain.parse_terrain`): ``flat``, ``step:H``,
        ``random:SEED``, ``course:NAME`` or the path of a JSON profile.
    steps : int
        Steps to walk (the run ends sooner if the robot falls).
    sensing : {"exact", "realistic"}
        Exact readings, or quantised encoders with numerical rates.
    law : {"ct", "pd"}, optional
        Computed torque or feedforward + PD (5.6); default: the gait's on the design model,
        pd on the detailed model.
    gait_path : str, optional
        A gait file (default: the stored gait).
    progress : bool
        A progress bar on stderr.
    dt : float, optional
        The integration step (s), a whole fraction of the 1 ms sample period; default, the
        simulator's (:class:`robustwalk.simulator.SimOptions`). Divide it to check a verdict.
    gain : dict or path, optional
        ``rw+outer``'s design (default: the package's ``robustwalk/data/outer_design.json``).
    options : SimOptions, optional
        The simulator's settings (default ``SimOptions()``); ``dt`` applies on top of them.
    thetas : {"optimised", "thesis"}, optional
        ``fsm``'s reflex parameters (``controllers.fsm.THETA_SETS``; default the stored
        optima); the other controllers take none.

    Returns
    -------
    Walk
        ``summary`` (the JSON of ``python -m robustwalk.walk``), ``run`` (trajectory,
        controller, terrain, gait), ``outcome`` and ``failure``.

    Raises
    ------
    ValueError
        A bad terrain, controller, model, law, integration step or gain.
    """
    run = simulate_walk(model, controller, terrain, steps, sensing, law, gait_path, progress,
                        dt, gain, options, thetas)
    return Walk(walk_summary(run, model=model, controller=controller, terrain=terrain,
                             sensing=sensing, dt=dt), run)


def walk_summary(run: WalkRun, *, model: str, controller: str, terrain: str, sensing: str,
                 dt: float | None) -> dict:
    """The JSON record of a walk (the module docstring lists its fields)."""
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
        "model": model, "controller": controller, "terrain": terrain, "sensing": sensing,
        "law": ctrl.law,
        "dt": dt, "outcome": traj.outcome, "failure": traj.failure, "steps": traj.steps,
        "distance": traj.distance, "mean_speed": traj.mean_speed,
        "modes": list(traj.step_modes[:walked]),
        "torso_p2p_deg": traj.torso_p2p_deg()[:walked],
        "duration": traj.duration, "step_times": times,
        "last10_speed": last10_speed, "post_impact_change_last10": change,
        "post_impact_change_last10_by_coordinate": change_by,
        "events": [e for e in traj.events if e["kind"] not in ("impact", "relabel", "touchdown")],
    }
    # one entry per landing that began a step (steps 1..steps), robustwalk.impact
    landings = landing_intensities(traj)
    result["impact_intensity_Ns"] = [r["intensity_Ns"] for r in landings]
    result["impact_intensity_window_Ns"] = [r["window_Ns"] for r in landings]
    result["impact_peak_force_N"] = [r["peak_N"] for r in landings]
    result["impact_window_s"] = IMPACT_WINDOW if model == "detailed" else None
    if hasattr(ctrl, "transitions"):
        result["fsm_thetas"] = ctrl.thetas
        result["fsm_transitions"] = list(ctrl.transitions)
        result["mode_sequence"] = traj.mode_sequence
    if controller in OUTER_LOOP_CONTROLLERS:
        result["outer_delay"] = ctrl.delay
        result["outer_updates"] = [np.asarray(u).tolist() for u in ctrl.applied[:walked]]
        result["outer_sections"] = [{"k": e["k"], "xi": e["xi"].tolist(), "u": e["u"].tolist()}
                                    for e in ctrl.log]
    return result

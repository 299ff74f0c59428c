"""``python -m robustwalk.walk``: one walk of a controller on a model and a terrain.

    python -m robustwalk.walk --model design|detailed --controller baseline|rw|fsm|rw+outer --terrain T
        --steps N [--gain FILE] [--sensing exact|realistic] [--law ct|pd] [--gait FILE]
        [--json [FILE]] [--plot FILE ...]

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
``impact_intensity_Ns`` and ``impact_peak_force_N``: one entry per landing that began a step
(steps 1..``steps``), the landing's impact intensity I_F (N s; on the detailed model the
vertical impulse of the landing toe beyond the weight the other toe leaves uncarried, over
``impact_window_s`` = 0.1 s after the touchdown; on the design model the rigid impact's
vertical impulse, whose peak force is null) and the peak vertical force (N); null where the
run ended inside the window (the last landing of a completed detailed walk);
``impact_intensity_rigid_Ns``, the thesis's estimator of it (the rigid impact map (3.11) at
the reading before the touchdown). See ``robustwalk.impact``.

``rw+outer`` (App. H) reads its design from ``--gain FILE`` (default
``robustwalk/data/outer_design.json``; fields in ``robustwalk.controllers.outer``) and the JSON
adds ``outer_updates`` (the update u = [alpha^1, alpha^2], rad, in force in each step walked:
u(k) from the section of step k, applied in step k+1), ``outer_sections`` ([{k, xi, u}] of
each section used) and ``outer_delay`` (s).

``fsm`` (Ch. VII, ``robustwalk.controllers.fsm``) adds ``fsm_transitions``: every switch event
the machine saw, ``{t, step, event ("toe", "shin", "impact"), source, target, guard, s, q_abs,
toe_x[, height_change]}`` (the guard's equation and the encoder-derived numbers it read), and
``mode_sequence``, the modes in the order they were entered (e.g. RW, RE, SU, RW).
"""

from __future__ import annotations

import dataclasses
import json
import sys
from pathlib import Path

import numpy as np

from lmi.cli import UsageError, emit_json, make_parser, positive_float, run_cli, save_figure
from robustwalk.controllers import ALL_CONTROLLERS, OUTER_LOOP_CONTROLLERS, make_controller
from robustwalk.controllers.outputs import design_state
from robustwalk.impact import IMPACT_WINDOW, landing_intensities
from robustwalk.layout import DESIGN_NAMES as _DESIGN_NAMES

#: the longest walk (steps): every 1 ms sample is recorded (about 150 kB a step)
MAX_STEPS = 1000


def load_gain(path: str) -> dict:
    """An outer-loop gain file: JSON with a matrix K."""
    p = Path(path)
    if not p.is_file():
        raise UsageError(f"gain file not found: {path}")
    try:
        with open(p) as fh:
            data = json.load(fh)
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise UsageError(f"malformed gain file {path}: {exc.msg if hasattr(exc, 'msg') else exc}")
    if not isinstance(data, dict) or "K" not in data:
        raise UsageError(f"gain file {path} has no K")
    K = np.asarray(data["K"], dtype=float) if _numeric(data["K"]) else None
    if K is None or K.ndim not in (1, 2) or not np.all(np.isfinite(K)):
        raise UsageError(f"gain file {path}: K must be a finite numeric matrix")
    return data


def load_outer_gain(path: str | None) -> dict:
    """An outer-loop design file (``path``; None: the package's default), checked field by
    field (``controllers.outer.parse_design``); UsageError with one line if it is not usable."""
    from robustwalk.controllers.outer import DEFAULT_DESIGN, MAKE_DESIGN, parse_design

    if path is None:
        if not DEFAULT_DESIGN.is_file():
            raise UsageError(f"rw+outer needs a design: none at {DEFAULT_DESIGN}; make it with "
                             f"`{MAKE_DESIGN}` or give --gain FILE")
        path = str(DEFAULT_DESIGN)
    data = load_gain(path)
    try:
        parse_design(data)
    except ValueError as exc:
        raise UsageError(f"gain file {path}: {exc}") from None
    return data


def _numeric(v) -> bool:
    try:
        np.asarray(v, dtype=float)
        return True
    except (TypeError, ValueError):
        return False


def sim_options(model: str, dt: float | None):
    """Simulator options with the integration step ``dt`` (s) on ``model``; the number of
    steps per sample period must be a whole number."""
    from robustwalk.simulator import SimOptions

    base = SimOptions()
    if dt is None:
        return base
    per_sample = base.sample_period / dt
    n = int(round(per_sample))
    if n < 1 or abs(per_sample - n) > 1e-6 * per_sample or n > 4096:
        raise UsageError(f"--dt must divide the {base.sample_period * 1e3:g} ms sample period into "
                         f"1 to 4096 equal steps, not {dt!r}")
    if model == "design":
        return dataclasses.replace(base, design_substeps=n)
    return dataclasses.replace(base, detailed_substeps=n)


def walk_trajectory(model: str = "design", controller: str = "rw", terrain: str = "flat",
                    steps: int = 10, sensing: str = "exact", law: str | None = None,
                    gait_path: str | None = None, progress: bool = False,
                    dt: float | None = None, gain=None):
    """Simulate one walk from the stored gait's start: (trajectory, controller, terrain, gait,
    simulator model). Arguments as :func:`run_walk`'s."""
    from robustwalk.gait import load_gait
    from robustwalk.gait.start import design_start, detailed_start
    from robustwalk.simulator import DesignModel, DetailedModel, simulate
    from robustwalk.terrain import parse_terrain

    ter = parse_terrain(terrain)
    gait = load_gait(gait_path)
    extra = {"gain": gain} if gain is not None else {}
    ctrl = make_controller(controller, gait, model=model, sensing=sensing, law=law, **extra)
    if model == "design":
        sim_model, start = DesignModel(), design_start(gait, ter)
    else:
        sim_model, start = DetailedModel(), detailed_start(gait, ter)[0]
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=steps, desc=f"{model}/{controller}", unit="step", file=sys.stderr,
                   leave=False)
    step_done = (lambda n: bar.update(1)) if bar is not None else None
    try:
        traj = simulate(sim_model, ctrl, start, terrain=ter, steps=steps, progress=step_done,
                        options=sim_options(model, dt))
    finally:
        if bar is not None:
            bar.close()
    return traj, ctrl, ter, gait, sim_model


def run_walk(model: str = "design", controller: str = "rw", terrain: str = "flat",
             steps: int = 10, sensing: str = "exact", law: str | None = None,
             gait_path: str | None = None, progress: bool = False, dt: float | None = None,
             gain=None):
    """Run one walk; returns (result dict, trajectory, controller, terrain object). ``dt``
    (s) is the integration step (a whole fraction of the 1 ms sample period); default, the
    simulator's. ``gain``: an outer-loop controller's design (dict or path; default the
    package's)."""
    traj, ctrl, ter, _, _ = walk_trajectory(model, controller, terrain, steps, sensing, law,
                                            gait_path, progress, dt, gain)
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
            names = [n for n in _DESIGN_NAMES] + ["d" + n for n in _DESIGN_NAMES]
            change_by = {n: float(v) for n, v in zip(names, d.max(axis=0))}
    last10_speed = None
    if traj.steps >= 2 and last >= 1:
        k0 = traj.steps - last
        t0, t1 = times[k0], times[traj.steps]
        x0 = np.interp(t0, traj.t, traj.q[:, 11])
        x1 = np.interp(t1, traj.t, traj.q[:, 11])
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
    result["impact_peak_force_N"] = [r["peak_N"] for r in landings]
    result["impact_intensity_rigid_Ns"] = [r["rigid_Ns"] for r in landings]
    result["impact_window_s"] = IMPACT_WINDOW if model == "detailed" else None
    if hasattr(ctrl, "transitions"):
        result["fsm_transitions"] = list(ctrl.transitions)
        result["mode_sequence"] = traj.mode_sequence
    if controller in OUTER_LOOP_CONTROLLERS:
        result["outer_delay"] = ctrl.delay
        result["outer_updates"] = [np.asarray(u).tolist() for u in ctrl.applied[:walked]]
        result["outer_sections"] = [{"k": e["k"], "xi": e["xi"].tolist(), "u": e["u"].tolist()}
                                    for e in ctrl.log]
    return result, traj, ctrl, ter


def _terrain_help() -> str:
    from robustwalk.terrain import COURSES, MAX_HEIGHT, MAX_RISER

    return (f"flat; step:H (a rise, H > 0, or drop of H metres at x = 1 m); course:NAME with "
            f"NAME one of {', '.join(COURSES)}; random:SEED (App. H.4, SEED >= 0); or the path "
            f"of a JSON profile [{{\"x\": start_m, \"h\": height_m}}, ...] of flat segments "
            f"joined by vertical risers (the first extends to -inf, the last to +inf). Risers up "
            f"to {MAX_RISER:g} m, heights within +/-{MAX_HEIGHT:g} m; the robot starts with its "
            f"stance toe at x = 0, on the ground there")


def main(argv=None) -> int:
    from lmi.cli import add_json_argument, number, output_file

    parser = make_parser("python -m robustwalk.walk",
                         "Walk a controller on a model and a terrain.")
    parser.add_argument("--model", default="design", help="design or detailed")
    parser.add_argument("--controller", default="rw", help=f"one of {', '.join(ALL_CONTROLLERS)}")
    parser.add_argument("--terrain", default="flat", help=_terrain_help())
    parser.add_argument("--steps", default=10,
                        type=number(int, 1, MAX_STEPS,
                                    why="every 1 ms sample is recorded, about 150 kB a step"),
                        help=f"number of steps, 1 to {MAX_STEPS}")
    parser.add_argument("--gain", metavar="FILE", default=None,
                        help="outer-loop design JSON (K, projection, nu_rad or nu_deg, section."
                             "delay, section.x_star), for rw+outer; default "
                             "robustwalk/data/outer_design.json")
    parser.add_argument("--sensing", default="exact",
                        help="exact or realistic (quantised encoders, numerical rates)")
    parser.add_argument("--law", default=None,
                        help="ct (computed torque) or pd (feedforward + PD, (5.6)); default: "
                             "the gait's on the design model, pd on the detailed model")
    parser.add_argument("--gait", metavar="FILE", default=None,
                        help="gait file (default: the stored gait; format: robustwalk.gait.record)")
    add_json_argument(parser)
    parser.add_argument("--plot", metavar="FILE", default=None, action="append",
                        type=output_file,
                        help="figure of the walk (.png, .pdf or .svg); may be repeated")
    parser.add_argument("--dt", type=positive_float, default=None, metavar="SECONDS",
                        help="integration step, a whole fraction of the 1 ms sample period "
                             "(default 1e-3 design, 1.25e-4 detailed); to check a verdict, divide it")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")

    def body(args) -> int:
        from robustwalk.jitcache import announce_compilation
        from robustwalk.gait import GaitFileError, load_gait
        from robustwalk.terrain import parse_terrain

        if args.model not in ("design", "detailed"):
            raise UsageError(f"unknown model {args.model!r}: expected design or detailed")
        if args.controller not in ALL_CONTROLLERS:
            raise UsageError(f"unknown controller {args.controller!r}: expected one of "
                             f"{', '.join(ALL_CONTROLLERS)}")
        if args.sensing not in ("exact", "realistic"):
            raise UsageError(f"unknown sensing {args.sensing!r}: expected exact or realistic")
        if args.law not in (None, "ct", "pd"):
            raise UsageError(f"unknown law {args.law!r}: expected ct or pd")
        plots = args.plot or []
        for plot in plots:
            if Path(plot).suffix.lower() not in (".png", ".pdf", ".svg"):
                raise UsageError(f"--plot needs a .png, .pdf or .svg file name, not {plot!r}")
        try:
            load_gait(args.gait)
        except GaitFileError as exc:
            raise UsageError(str(exc)) from None
        try:
            parse_terrain(args.terrain)
        except ValueError as exc:
            raise UsageError(str(exc)) from None
        gain = None
        if args.gain is not None:
            load_gain(args.gain)
            if args.controller not in OUTER_LOOP_CONTROLLERS:
                raise UsageError(f"gain not supported by controller {args.controller}")
        if args.controller in OUTER_LOOP_CONTROLLERS:
            gain = load_outer_gain(args.gain)
        sim_options(args.model, args.dt)
        announce_compilation()
        result, traj, ctrl, ter = run_walk(args.model, args.controller, args.terrain, args.steps,
                                           args.sensing, args.law, args.gait,
                                           progress=not args.no_progress, dt=args.dt, gain=gain)
        if plots:
            import matplotlib.pyplot as plt

            from robustwalk.plotting import walk_figure

            g = ctrl.gait
            fig = walk_figure(traj, g.theta_plus, g.theta_minus, terrain=ter,
                              title=f"{args.model} model, {args.controller}, {args.terrain}: "
                                    f"{result['outcome']} ({result['steps']} steps)",
                              steps_walked=len(result["modes"]))
            for plot in plots:
                save_figure(fig, plot, dpi=110)
            plt.close(fig)
        if args.json is not None:
            emit_json(result, args.json)
        else:
            print(f"{result['outcome']}"
                  f"{'' if result['failure'] is None else ' (' + result['failure'] + ')'}: "
                  f"{result['steps']} steps, {result['distance']:.3f} m, "
                  f"{result['mean_speed']:.3f} m/s mean speed")
        return 0

    return run_cli(parser, body, argv)


if __name__ == "__main__":
    raise SystemExit(main())

"""``python -m robustwalk.walk``, the walk command: one walk of a controller on a model and a
terrain, a shell over the walk library :mod:`robustwalk.walkspec` (``WalkSpec`` and ``walk``,
where the JSON fields are documented).

    python -m robustwalk.walk --model design|detailed --controller baseline|rw|fsm|rw+outer|...
    --terrain T
        --steps N [--gain FILE] [--sensing exact|realistic] [--law ct|pd] [--gait FILE]
        [--dt SECONDS] [--thetas detailed|design|thesis] [--json [FILE]] [--plot FILE ...]
"""

from __future__ import annotations

from pathlib import Path

from robustwalk.cli import (add_gain_argument, UsageError, add_json_argument, emit_json,
                            make_parser, number, output_file, positive_float, run_cli, save_figure)
from robustwalk.figure_style import PNG_DPI
from robustwalk.controllers.fsm import THETA_SETS
from robustwalk.controllers.registry import ALL_CONTROLLERS, OUTER_LOOP_CONTROLLERS, REGISTRY
from robustwalk.gait import load_gait
from robustwalk.simulator.options import INTEGRATORS, SimOptions
from robustwalk.walkspec import WALK_COMMAND_MAX_STEPS as MAX_STEPS
from robustwalk.walkspec import WalkSpec, walk


def _terrain_help() -> str:
    from robustwalk.terrain import COURSES, MAX_HEIGHT, MAX_RISER

    return (f"flat; step:H (a rise, H > 0, or drop of H metres at x = 1 m); course:NAME with "
            f"NAME one of {', '.join(COURSES)}; random:SEED (App. H.4, SEED >= 0); or the path "
            f"of a JSON profile [{{\"x\": start_m, \"h\": height_m}}, ...] of flat segments "
            f"joined by vertical risers (the first extends to -inf, the last to +inf). Risers up "
            f"to {MAX_RISER:g} m, heights within +/-{MAX_HEIGHT:g} m; the robot starts with its "
            f"stance toe at x = 0, on the ground there")


def main(argv=None) -> int:
    parser = make_parser("python -m robustwalk.walk",
                         "Walk a controller on a model and a terrain.")
    parser.add_argument("--model", default="design", help="design or detailed")
    parser.add_argument("--controller", default="rw", help=f"one of {', '.join(ALL_CONTROLLERS)}")
    parser.add_argument("--terrain", default="flat", help=_terrain_help())
    parser.add_argument("--steps", default=10,
                        type=number(int, 1, MAX_STEPS,
                                    why="every 1 ms sample is recorded, about 150 kB a step"),
                        help=f"number of steps, 1 to {MAX_STEPS}")
    add_gain_argument(parser, "that the outer-loop controllers walk")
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
                             "(default 1e-3 design; detailed: the integrator's, rk4 1.25e-4, "
                             "etdrk4 1e-3); to check a verdict, divide it")
    parser.add_argument("--integrator", default=None, choices=INTEGRATORS,
                        help="the detailed model's integrator (default "
                             f"{SimOptions().detailed_integrator}; rk4 is the reference), at "
                             "its own default step unless --dt is given")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    parser.add_argument("--thetas", default=None, choices=THETA_SETS,
                        help="fsm, rw+outer+fsm: the reflexes' Theta^SD, Theta^SU, Theta^RC: "
                             "chosen on the detailed model over scenario sets (detailed, the "
                             "default), on the "
                             "design model's one scenario each (design), or the thesis's "
                             "printed (5.15), (6.3), (6.10) (thesis)")

    def body(args) -> int:
        from robustwalk.jitcache import announce_compilation

        if args.thetas is not None and not REGISTRY[args.controller].takes_thetas:
            with_thetas = ", ".join(n for n, k in REGISTRY.items() if k.takes_thetas)
            raise UsageError(f"argument --thetas: goes with --controller {with_thetas}, not "
                             f"{args.controller}")
        if args.gain is not None and args.controller not in OUTER_LOOP_CONTROLLERS:
            raise UsageError(f"gain not supported by controller {args.controller}: --gain goes "
                             f"with {', '.join(OUTER_LOOP_CONTROLLERS)}")
        plots = args.plot or []
        for plot in plots:
            if Path(plot).suffix.lower() not in (".png", ".pdf", ".svg"):
                raise UsageError(f"argument --plot: needs a .png, .pdf or .svg file name, "
                                 f"not {plot!r}")
        try:
            spec = WalkSpec(model=args.model, controller=args.controller, terrain=args.terrain,
                            steps=args.steps, sensing=args.sensing, law=args.law, gait=args.gait,
                            gain=args.gain, thetas=args.thetas, dt=args.dt,
                            integrator=args.integrator)
            if args.gait is not None:
                load_gait(args.gait)  # a file that is not a gait: one line, before any walk
        except ValueError as exc:  # DesignFileError and GaitFileError are ValueErrors
            raise UsageError(str(exc)) from None
        announce_compilation()
        done = walk(spec, progress=not args.no_progress)
        result = done.summary
        if plots:
            import matplotlib.pyplot as plt

            fig = done.figure(title=f"{args.model} model, {args.controller}, {args.terrain}: "
                                    f"{result['outcome']} ({result['steps']} steps)")
            for plot in plots:
                save_figure(fig, plot, dpi=PNG_DPI)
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

"""``python -m robustwalk.gait --check [--gait FILE] [--json [FILE]]`` re-verifies a gait (by
default the stored one, package data ``robustwalk/data/gait.json``);
``python -m robustwalk.gait --optimize --out FILE | --overwrite-packaged`` regenerates it
(``robustwalk.gait``). The reflexes' Thetas have their own commands:
``robustwalk.reflexes.optimise_step_down``, ``optimise_step_up`` and ``optimise_recovery``."""

from __future__ import annotations

from robustwalk.cli import (CommandFailed, UsageError, add_json_argument, emit_json, make_parser,
                     number, output_file, run_cli, write_json)
from robustwalk.jitcache import announce_compilation
from robustwalk.gait.metrics import check
from robustwalk.gait.optimize import FREE, MAXITER, OptimizationFailed, optimize
from robustwalk.gait.record import GAIT_PATH, GaitFileError, load_gait
from robustwalk.gait.section import StepFailed

#: what the command prints without --json
SUMMARY = ("speed", "step_length", "period", "cost_of_transport", "energy_per_length",
           "spectral_radius", "fixed_point_residual", "max_torque", "max_friction_ratio",
           "min_normal_force", "min_mid_step_clearance")
#: COBYLA needs the number of free coefficients plus two evaluations to start
MIN_MAXITER = len(FREE) + 2
#: each evaluation solves a periodic orbit (about 0.1 s); three rounds at most
MAX_MAXITER = 10_000


def main(argv=None) -> int:
    parser = make_parser("python -m robustwalk.gait",
                         "Verify (--check) or regenerate (--optimize) the stored gait.",
                         exit_codes={3: "--optimize found no gait that meets every constraint"})
    grp = parser.add_mutually_exclusive_group(required=True)
    grp.add_argument("--check", action="store_true", help="re-verify a gait (the stored one "
                                                          "unless --gait)")
    grp.add_argument("--optimize", action="store_true",
                     help="regenerate the gait (2-5 min); needs --out or --overwrite-packaged")
    parser.add_argument("--gait", metavar="FILE", default=None,
                        help="--check: the gait file to check (default: the stored gait)")
    parser.add_argument("--out", metavar="FILE", default=None, type=output_file,
                        help="--optimize: where to write the new gait")
    parser.add_argument("--overwrite-packaged", action="store_true",
                        help="--optimize: replace the stored gait (package data "
                             "robustwalk/data/gait.json)")
    parser.add_argument("--maxiter", default=MAXITER,
                        type=number(int, MIN_MAXITER, MAX_MAXITER,
                                    why=f"COBYLA needs {MIN_MAXITER} evaluations to start; each "
                                        "one solves a periodic orbit"),
                        help=f"--optimize: COBYLA evaluations per round, {MIN_MAXITER} to "
                             f"{MAX_MAXITER:,}")
    add_json_argument(parser)

    def body(args) -> int:
        if args.check:
            if args.out is not None or args.overwrite_packaged:
                raise UsageError("argument --out/--overwrite-packaged: go with --optimize")
            try:
                gait = load_gait(args.gait)
            except GaitFileError as exc:
                raise UsageError(str(exc)) from None
            announce_compilation()
            result = check(gait)
        else:
            if args.gait is not None:
                raise UsageError("argument --gait: goes with --check (--optimize starts from "
                                 "its own hand-designed gait)")
            if (args.out is None) == (not args.overwrite_packaged):
                raise UsageError("argument --optimize: writes the new gait to --out FILE, or "
                                 "over the stored gait with --overwrite-packaged (one of the "
                                 "two)")
            announce_compilation()
            try:
                g = optimize(maxiter=args.maxiter, verbose=True)
            except (OptimizationFailed, StepFailed) as exc:
                raise CommandFailed(f"optimisation failed: {exc} (try a larger --maxiter)") \
                    from None
            target = args.out or GAIT_PATH
            write_json(target, g.to_dict())
            result = dict(g.figures)
            result["written"] = str(target)
        if args.json is not None:
            emit_json(result, args.json)
        else:
            for k in SUMMARY:
                print(f"{k:24s} {result[k]:.6g}")
            print(
                "eigenvalue moduli       ",
                " ".join(f"{m:.4f}" for m in result["eigenvalue_moduli"]),
            )
        return 0

    return run_cli(parser, body, argv)


if __name__ == "__main__":
    raise SystemExit(main())

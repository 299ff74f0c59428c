"""``python -m robustwalk.gait --check [--gait FILE] [--json [FILE]]`` re-verifies a gait (by
default the stored one, package data ``robustwalk/data/gait.json``);
``python -m robustwalk.gait --optimize [--out FILE]`` regenerates it (``robustwalk.gait``)."""

from __future__ import annotations

import json
from pathlib import Path

from lmi.cli import UsageError, emit_json, make_parser, run_cli, write_json
from robustwalk.gait.metrics import check
from robustwalk.gait.optimize import MAXITER, optimize
from robustwalk.gait.record import GAIT_PATH, load_gait

#: what the command prints without --json
SUMMARY = ("speed", "step_length", "period", "cost_of_transport", "energy_per_length",
           "spectral_radius", "fixed_point_residual", "max_torque", "max_friction_ratio",
           "min_normal_force", "min_mid_step_clearance")


def main(argv=None) -> int:
    parser = make_parser("python -m robustwalk.gait",
                         "Verify (--check) or regenerate (--optimize) the stored gait.")
    grp = parser.add_mutually_exclusive_group(required=True)
    grp.add_argument("--check", action="store_true", help="re-verify the stored gait")
    grp.add_argument("--optimize", action="store_true", help="regenerate the gait")
    parser.add_argument("--gait", metavar="FILE", default=None,
                        help="gait file to check (default: the package's)")
    parser.add_argument("--out", metavar="FILE", default=None,
                        help="--optimize: where to write the gait (default: the package data)")
    parser.add_argument("--maxiter", type=int, default=MAXITER,
                        help="--optimize: COBYLA function evaluations")
    parser.add_argument("--json", nargs="?", const="-", default=None, metavar="FILE",
                        help="write one JSON object to stdout, or to FILE")

    def body(args) -> int:
        if args.maxiter < 0:
            raise UsageError("--maxiter must be >= 0")
        if args.check:
            if args.gait is not None and not Path(args.gait).is_file():
                raise UsageError(f"gait file not found: {args.gait}")
            try:
                gait = load_gait(args.gait)
            except (json.JSONDecodeError, KeyError, ValueError) as exc:
                raise UsageError(f"bad gait file {args.gait}: {exc}")
            result = check(gait)
        else:
            g = optimize(maxiter=args.maxiter, verbose=True)
            write_json(args.out or GAIT_PATH, g.to_dict())
            result = dict(g.figures)
            result["written"] = str(args.out or GAIT_PATH)
        if args.json is not None:
            emit_json(result, args.json)
        else:
            for k in SUMMARY:
                print(f"{k:24s} {result[k]:.6g}")
            print("eigenvalue moduli       ", " ".join(f"{m:.4f}" for m in result["eigenvalue_moduli"]))
        return 0

    return run_cli(parser, body, argv)


if __name__ == "__main__":
    raise SystemExit(main())

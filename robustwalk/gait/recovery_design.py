"""``python -m robustwalk.gait.recovery_design --write [--maxfev N]`` re-runs the recovery
controller's protocol (the late-trip scan on the detailed model) and re-optimises Theta^RC on the
design model (Sec. 6.2.1, ``robustwalk.gait.recovery``), replacing package data
``robustwalk/data/recovery.json``; ``--check`` re-evaluates the stored Theta^RC from the stored
riser position ((5.9)-(5.14), (6.7)-(6.14)). Either prints a summary, or the whole result with
``--json [FILE]``."""

from __future__ import annotations

import json

from lmi.cli import UsageError, add_json_argument, emit_json, make_parser, number, run_cli, write_json
from robustwalk import announce_compilation
from robustwalk.controllers.recovery import RECOVERY_PATH, load_theta
from robustwalk.gait import recovery as R
from robustwalk.gait.record import load_gait

#: COBYLA needs the 8 variables plus one evaluations to start
MIN_MAXFEV = 10
MAX_MAXFEV = 100_000


def main(argv=None) -> int:
    parser = make_parser("python -m robustwalk.gait.recovery_design",
                         "Re-optimise (--write) or re-evaluate (--check) the recovery "
                         "controller's Theta^RC (Sec. 6.2.1) on the design model.")
    grp = parser.add_mutually_exclusive_group(required=True)
    grp.add_argument("--write", action="store_true",
                     help="scan for the late trip, optimise from rw's values and from (6.10), "
                          "replace the package data")
    grp.add_argument("--check", action="store_true", help="re-evaluate the stored Theta^RC")
    parser.add_argument("--maxfev", default=R.MAXFEV,
                        type=number(int, MIN_MAXFEV, MAX_MAXFEV,
                                    why="COBYLA needs 9 evaluations to start"),
                        help=f"--write: COBYLA evaluations per start, {MIN_MAXFEV} to "
                             f"{MAX_MAXFEV:,} (a few ms each)")
    add_json_argument(parser)

    def body(args) -> int:
        announce_compilation()
        gait = load_gait()
        if args.write:
            result = R.design(gait, args.maxfev)
            write_json(RECOVERY_PATH, result)
            result["written"] = str(RECOVERY_PATH)
        else:
            try:
                theta = load_theta()
                with open(RECOVERY_PATH) as fh:
                    riser_x = json.load(fh)["trip"]["riser_x"]
            except FileNotFoundError as exc:
                raise UsageError(str(exc)) from None
            t1, _ = R.protocol(gait, riser_x)
            result = R.report(gait, theta, t1)
            result["theta"] = theta.to_dict()
        if args.json is not None:
            emit_json(result, args.json)
        else:
            j = result["objective"]["J_deg"] if "objective" in result else result["J_deg"]
            print(f"feasible {result['feasible']}   J (5.9) = {j:.4g} deg")
            for c in result["constraints"]:
                print(f"  {c['equation']:7s} {c['name']:27s} margin {c['margin']:.6g}"
                      f"  {'met' if c['met'] else 'VIOLATED'}")
        return 0

    return run_cli(parser, body, argv)


if __name__ == "__main__":
    raise SystemExit(main())

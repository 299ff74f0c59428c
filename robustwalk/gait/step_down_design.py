"""``python -m robustwalk.gait.step_down_design --write [--maxfev N]`` re-optimises the step-down
controller's Theta^SD on the design model (Sec. 5.2.3, ``robustwalk.gait.step_down``) and
replaces package data ``robustwalk/data/step_down.json``; ``--check`` re-evaluates the stored
Theta^SD ((5.9)-(5.14)). Either prints a summary, or the whole result with ``--json [FILE]``."""

from __future__ import annotations

from lmi.cli import UsageError, add_json_argument, emit_json, make_parser, number, run_cli, write_json
from robustwalk import announce_compilation
from robustwalk.controllers.step_down import STEP_DOWN_PATH, load_theta
from robustwalk.gait import step_down as S
from robustwalk.gait.record import load_gait

#: COBYLA needs the 7 variables plus one evaluations to start
MIN_MAXFEV = 9
MAX_MAXFEV = 100_000


def stored_protocol() -> str:
    """The protocol the stored Theta^SD was optimised with (files before the option: design)."""
    import json

    with open(STEP_DOWN_PATH) as fh:
        return json.load(fh)["settings"].get("protocol", "design")


def main(argv=None) -> int:
    parser = make_parser("python -m robustwalk.gait.step_down_design",
                         "Re-optimise (--write) or re-evaluate (--check) the step-down "
                         "controller's Theta^SD (Sec. 5.2.3) on the design model.")
    grp = parser.add_mutually_exclusive_group(required=True)
    grp.add_argument("--write", action="store_true",
                     help="optimise from rw's values and from (5.15), replace the package data")
    grp.add_argument("--check", action="store_true", help="re-evaluate the stored Theta^SD")
    parser.add_argument("--maxfev", default=S.MAXFEV,
                        type=number(int, MIN_MAXFEV, MAX_MAXFEV,
                                    why="COBYLA needs 8 evaluations to start"),
                        help=f"--write: COBYLA evaluations per start, {MIN_MAXFEV} to "
                             f"{MAX_MAXFEV:,} (about 1 ms each)")
    parser.add_argument("--protocol", choices=S.PROTOCOLS, default=None,
                        help="--write: where x_s(t1) comes from: rw on the design model "
                             "(design, Fig. 5.5; default) or the detailed model's landing "
                             "mapped by (3.28) and (3.11) (detailed, as Sec. 6.2.1); --check "
                             "uses the stored file's")
    add_json_argument(parser)

    def body(args) -> int:
        announce_compilation()
        gait = load_gait()
        if args.write:
            result = S.design(gait, args.maxfev, protocol=args.protocol or "design")
            write_json(STEP_DOWN_PATH, result)
            result["written"] = str(STEP_DOWN_PATH)
        else:
            try:
                theta = load_theta()
            except FileNotFoundError as exc:
                raise UsageError(str(exc)) from None
            if args.protocol is not None:
                raise UsageError("--protocol is for --write; --check uses the stored file's")
            protocol = stored_protocol()
            result = S.report(gait, theta, S.make_drop(gait, protocol))
            result["theta"] = theta.to_dict()
            result["protocol"] = protocol
        if args.json is not None:
            emit_json(result, args.json)
        else:
            j = result["objective"]["J_deg"] if "objective" in result else result["J_deg"]
            print(f"feasible {result['feasible']}   J (5.9) = {j:.4g} deg")
            for c in result["constraints"]:
                print(f"  {c['equation']:7s} {c['name']:20s} margin {c['margin']:.6g}"
                      f"  {'met' if c['met'] else 'VIOLATED'}")
        return 0

    return run_cli(parser, body, argv)


if __name__ == "__main__":
    raise SystemExit(main())

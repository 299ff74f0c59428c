"""``python -m robustwalk.gait.step_down_design --write [--maxfev N]`` re-optimises the step-down
controller's Theta^SD on the design model (Sec. 5.2.3, ``robustwalk.gait.step_down``) and
replaces package data ``robustwalk/data/step_down.json``; ``--check`` re-evaluates the stored
Theta^SD ((5.9)-(5.14)). Either prints a summary, or the whole result with ``--json [FILE]``.

The command's frame (``--write``/``--check``/``--maxfev``/``--json``, the summary) is
:func:`theta_design_parser` and :func:`run_theta_design`, which the recovery controller's
command (``gait.recovery_design``) uses too."""

from __future__ import annotations

from lmi.cli import UsageError, add_json_argument, emit_json, make_parser, number, run_cli, write_json
from robustwalk.jitcache import announce_compilation
from robustwalk.controllers.step_down import STEP_DOWN_PATH, load_theta
from robustwalk.gait import step_down as S
from robustwalk.gait.record import load_gait

#: COBYLA needs the 7 variables plus one evaluations to start
MIN_MAXFEV = 9
MAX_MAXFEV = 100_000


def theta_design_parser(prog: str, target: str, symbol: str, write_help: str, maxfev: int,
                        min_maxfev: int, evaluation_time: str):
    """The parser of a Theta design command: ``--write`` (``write_help``) or ``--check`` (the
    stored ``symbol``), ``--maxfev`` from ``min_maxfev`` to :data:`MAX_MAXFEV` (default
    ``maxfev``; ``evaluation_time``: what one evaluation costs, for the help). ``target``:
    what is designed, e.g. "the step-down controller's Theta^SD (Sec. 5.2.3)". A command adds
    its own options to it; :func:`run_theta_design` adds ``--json`` last."""
    parser = make_parser(prog, f"Re-optimise (--write) or re-evaluate (--check) {target} on the "
                               "design model.")
    grp = parser.add_mutually_exclusive_group(required=True)
    grp.add_argument("--write", action="store_true", help=write_help)
    grp.add_argument("--check", action="store_true", help=f"re-evaluate the stored {symbol}")
    parser.add_argument("--maxfev", default=maxfev,
                        type=number(int, min_maxfev, MAX_MAXFEV,
                                    why=f"COBYLA needs {min_maxfev - 1} evaluations to start"),
                        help=f"--write: COBYLA evaluations per start, {min_maxfev} to "
                             f"{MAX_MAXFEV:,} ({evaluation_time} each)")
    return parser


def stored(load):
    """``load()`` of the package data; a missing file is a usage error (exit 2) whose message
    names the command that makes it."""
    try:
        return load()
    except FileNotFoundError as exc:
        raise UsageError(str(exc)) from None


def summary_lines(result: dict) -> list[str]:
    """The objective (5.9) and each constraint's margin, one line each."""
    j = result["objective"]["J_deg"] if "objective" in result else result["J_deg"]
    width = 1 + max(len(c["name"]) for c in result["constraints"])
    return [f"feasible {result['feasible']}   J (5.9) = {j:.4g} deg"] + [
        f"  {c['equation']:7s} {c['name']:{width}s} margin {c['margin']:.6g}"
        f"  {'met' if c['met'] else 'VIOLATED'}" for c in result["constraints"]]


def run_theta_design(parser, argv, path, write, check) -> int:
    """Run a Theta design command: ``--write`` stores ``write(gait, args)`` at ``path`` (package
    data), ``--check`` reports ``check(gait, args)``; either is printed as a summary
    (:func:`summary_lines`) or emitted whole with ``--json [FILE]``."""
    add_json_argument(parser)

    def body(args) -> int:
        announce_compilation()
        gait = load_gait()
        if args.write:
            result = write(gait, args)
            write_json(path, result)
            result["written"] = str(path)
        else:
            result = check(gait, args)
        if args.json is not None:
            emit_json(result, args.json)
        else:
            print("\n".join(summary_lines(result)))
        return 0

    return run_cli(parser, body, argv)


def stored_protocol() -> str:
    """The protocol the stored Theta^SD was optimised with (files before the option: design)."""
    import json

    with open(STEP_DOWN_PATH) as fh:
        return json.load(fh)["settings"].get("protocol", "design")


def write(gait, args) -> dict:
    return S.design(gait, args.maxfev, protocol=args.protocol or "design")


def check(gait, args) -> dict:
    theta = stored(load_theta)
    if args.protocol is not None:
        raise UsageError("--protocol is for --write; --check uses the stored file's")
    protocol = stored_protocol()
    result = S.report(gait, theta, S.make_drop(gait, protocol))
    result["theta"] = theta.to_dict()
    result["protocol"] = protocol
    return result


def main(argv=None) -> int:
    parser = theta_design_parser(
        "python -m robustwalk.gait.step_down_design",
        "the step-down controller's Theta^SD (Sec. 5.2.3)", "Theta^SD",
        "optimise from rw's values and from (5.15), replace the package data", S.MAXFEV,
        MIN_MAXFEV, "about 1 ms")
    parser.add_argument("--protocol", choices=S.PROTOCOLS, default=None,
                        help="--write: where x_s(t1) comes from: rw on the design model "
                             "(design, Fig. 5.5; default) or the detailed model's landing "
                             "mapped by (3.28) and (3.11) (detailed, as Sec. 6.2.1); --check "
                             "uses the stored file's")
    return run_theta_design(parser, argv, STEP_DOWN_PATH, write, check)


if __name__ == "__main__":
    raise SystemExit(main())

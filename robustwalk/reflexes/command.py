"""The frame the reflex optimisation commands share (``python -m
robustwalk.reflexes.optimise_step_down``, ``optimise_step_up``, ``optimise_recovery``):
``--write`` (re-optimise and store), ``--check`` (re-evaluate the stored Theta), ``--maxfev``,
``--json`` and the summary of the objective and the margins. Part of the command-line layer:
imported by those commands only."""

from __future__ import annotations

from robustwalk.cli import (UsageError, add_json_argument, emit_json, make_parser, number,
                            run_cli, write_json)
from robustwalk.gait import load_gait
from robustwalk.jitcache import announce_compilation


#: the most COBYLA evaluations per start an optimisation command takes
MAX_MAXFEV = 100_000


def optimisation_parser(prog: str, target: str, symbol: str, write_help: str, maxfev: int,
                        min_maxfev: int, evaluation_time: str):
    """The parser of a reflex optimisation command: ``--write`` (``write_help``) or ``--check`` (the
    stored ``symbol``), ``--maxfev`` from ``min_maxfev`` to :data:`MAX_MAXFEV` (default
    ``maxfev``; ``evaluation_time``: what one evaluation costs, for the help). ``target``:
    what is designed, e.g. "the step-down controller's Theta^SD (Sec. 5.2.3)". A command adds
    its own options to it; :func:`run_optimisation` adds ``--json`` last."""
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


def run_optimisation(parser, argv, path, write, check) -> int:
    """Run a reflex optimisation command: ``--write`` stores ``write(gait, args)`` at ``path``
    (package data), ``--check`` reports ``check(gait, args)``; either is printed as a summary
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

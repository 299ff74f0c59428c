"""The command-line layer of robustwalk's and the studies' commands: :mod:`lmi.cli` (SPEC's
contract: argument types, exit codes, atomic writes, JSON) with what the robot's compiled
kernels add. Only command modules import it (``tests/test_layering.py``).

What they add: numba's runtime callback that rebuilds Python objects for compiled code (a
walk's compiled loop returns to Python through it at every event; an exception raised there
becomes a SystemError or is lost) and llvmlite's code-generation callbacks (an exception is
printed and ignored) are places where Ctrl-C must wait (:data:`COMPILED_CODE_CALLBACKS`).
"""
from __future__ import annotations

import argparse
from typing import Callable

from lmi import cli as _lmi_cli
from lmi.cli import (EXIT_BAD_INPUT, EXIT_CODES, EXIT_FAILED, EXIT_INTERRUPTED,  # noqa: F401
                     EXIT_OK, EXIT_WRITE_FAILED, CommandFailed, OutputError, UsageError,
                     add_json_argument, add_solver_arguments, as_type, cache_directory,
                     check_cache_dir, check_output_dir, check_output_file, emit_json,
                     emit_report, json_target, json_text, make_output_dir, make_parser, number,
                     output_dir, output_file, positive_float, positive_int, save_figure,
                     to_jsonable, write_bytes, write_json, write_text)

#: module prefixes of the Python code C calls back while a walk's kernels run or compile
COMPILED_CODE_CALLBACKS = ("numba.core.serialize", "llvmlite.")

_lmi_cli.guard_start_up(("robustwalk", "studies"))


def run_cli(parser: argparse.ArgumentParser, body: Callable[[argparse.Namespace], int],
            argv: list[str] | None = None) -> int:
    """:func:`lmi.cli.run_cli`, with Ctrl-C held back inside the compiled kernels' callbacks."""
    return _lmi_cli.run_cli(parser, body, argv, unsafe_modules=COMPILED_CODE_CALLBACKS)


# --------------------------------------------------------------------------------------------
# The frame of the reflex-optimisation commands (``robustwalk.gait.step_down_design``,
# ``robustwalk.gait.recovery_design``): --write/--check/--maxfev/--json and the summary
# --------------------------------------------------------------------------------------------

#: the most COBYLA evaluations per start a Theta design command takes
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
    from robustwalk.gait.record import load_gait
    from robustwalk.jitcache import announce_compilation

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

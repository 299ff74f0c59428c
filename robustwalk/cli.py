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


def add_gain_argument(ap: argparse.ArgumentParser, role: str) -> None:
    """``--gain FILE``, the one flag every command reads the outer-loop design with (the JSON of
    ``python -m robustwalk.design``; ``controllers.outer_design.OuterDesign``); ``role`` says
    what this command does with it."""
    ap.add_argument("--gain", default=None, metavar="FILE",
                    help=f"the outer-loop design file (the JSON of python -m robustwalk.design) "
                         f"{role} (default: the shipped robustwalk/data/outer_design.json)")


def run_cli(parser: argparse.ArgumentParser, body: Callable[[argparse.Namespace], int],
            argv: list[str] | None = None) -> int:
    """:func:`lmi.cli.run_cli`, with Ctrl-C held back inside the compiled kernels' callbacks."""
    return _lmi_cli.run_cli(parser, body, argv, unsafe_modules=COMPILED_CODE_CALLBACKS)


# --------------------------------------------------------------------------------------------
# The frame of the reflex-optimisation commands (``robustwalk.reflexes.optimise_step_down``,
# ``robustwalk.reflexes.optimise_recovery``): --write/--check/--maxfev/--json and the summary
# --------------------------------------------------------------------------------------------

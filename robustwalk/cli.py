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
import contextlib
import contextvars
import sys
from typing import Callable

from lmi import cli as _lmi_cli
from lmi.cli import (EXIT_BAD_INPUT, EXIT_CODES, EXIT_FAILED, EXIT_INTERRUPTED,  # noqa: F401
                     EXIT_OK, EXIT_WRITE_FAILED, CommandFailed, OutputError, UsageError,
                     add_json_argument, add_solver_arguments, as_type, cache_directory,
                     check_cache_dir, check_output_dir, check_output_file, emit_json,
                     emit_report, interrupt_note, json_target, json_text, make_output_dir,
                     make_parser, number,
                     output_dir, output_file, positive_float, positive_int, save_figure,
                     to_jsonable, write_bytes, write_json, write_text,
                     write_text_if_changed)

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


#: the corner note a figure saved now carries (``figure_note``) and, per PNG saved, the layout
#: defects ``robustwalk.figure_check`` found in it (``studies.figures`` reports them)
_figure_note: contextvars.ContextVar = contextvars.ContextVar("figure_note", default=None)
FIGURE_DEFECTS: dict[str, list[str]] = {}


@contextlib.contextmanager
def figure_note(text: str | None):
    """Every figure :func:`save_paper_figure` saves inside the block carries ``text`` in its
    corner (``figure_style.mark_quick``: "quick: ``text``"); None: no note."""
    token = _figure_note.set(text)
    try:
        yield
    finally:
        _figure_note.reset(token)


def save_paper_figure(fig, stem) -> list[str]:
    """``stem``.png (at the paper style's 300 dpi) and ``stem``.pdf (vector) of a figure drawn
    in ``robustwalk.figure_style``, at its own size (no cropping: a column figure stays a
    column wide), written atomically; the figure is closed. The note of :func:`figure_note`
    is added first; the layout rules (``robustwalk.figure_check``) are read off the figure,
    any breach is written on stderr and kept in :data:`FIGURE_DEFECTS`. Returns the paths."""
    import matplotlib.pyplot as plt

    from robustwalk.figure_check import layout_defects
    from robustwalk.figure_style import PNG_DPI, mark_quick

    if _figure_note.get():
        mark_quick(fig, _figure_note.get())
    defects = layout_defects(fig)
    files = [str(save_figure(fig, f"{stem}.{ext}", dpi=PNG_DPI)) for ext in ("png", "pdf")]
    plt.close(fig)
    FIGURE_DEFECTS[files[0]] = defects
    if defects:
        sys.stderr.write(f"warning: {files[0]}: {len(defects)} layout defects: "
                         + "; ".join(defects) + "\n")
    return files

"""The command-line layer of every command of this distribution: SPEC's command-line contract,
in one place. Only command modules import it (``tests/test_layering.py``); libraries raise
``ValueError`` or their own named exceptions, and a command turns them into exit codes.

Why it lives in ``lmi``: SPEC has ``lmi`` import nothing else of ours, so that it can be tested
and reused alone; the layer every command shares must therefore be importable by ``lmi``
without bringing the robot along. It imports only the standard library and numpy, and knows
nothing of the robot: ``robustwalk.cli`` adds what the robot's compiled kernels need.

* Exit codes: 0 success; 2 bad input, reported in one line on stderr before any work is done;
  3 the work could not be done (a solver or optimiser failure, reported in this package's
  words); 130 interrupted (Ctrl-C), one line, no partial output.
* Output files are written atomically (:func:`write_bytes`): a temporary file in the target
  directory, flushed to disk (fsync), renamed over the target; mode 0644 less the umask. A run
  that fails or is interrupted leaves neither a partial file nor a temporary one.
* JSON: :func:`lmi.jsonable.to_jsonable`, one sanitiser and one policy (a non-finite float is
  ``null``).
* Ctrl-C while a command is still importing (before :func:`run_cli` takes SIGINT over): one
  line and exit 130 (:func:`guard_start_up`).
"""
from __future__ import annotations

import contextlib
import argparse
import math
import os
import signal
import sys
import tempfile
import threading
from pathlib import Path
from typing import Any, Callable

from .jsonable import json_text, to_jsonable  # noqa: F401  (the commands' JSON)

EXIT_OK, EXIT_WRITE_FAILED, EXIT_BAD_INPUT, EXIT_FAILED, EXIT_INTERRUPTED = 0, 1, 2, 3, 130
#: what every command's exit codes mean (``--help`` lists them)
EXIT_CODES = {
    EXIT_OK: "success",
    EXIT_WRITE_FAILED: "an output could not be written after all (e.g. the disk is full)",
    EXIT_BAD_INPUT: "bad input, one line on stderr, nothing done",
    EXIT_INTERRUPTED: "interrupted (Ctrl-C), no partial output",
}
#: permissions of every file written (before the umask), as a plain ``open`` would give
FILE_MODE = 0o644
#: whether a SIGINT arrived while run_cli watched for it
_state = {"interrupted": False, "interrupt_notes": []}


class UsageError(Exception):
    """Bad input from the user: one line on stderr, exit code 2."""


class CommandFailed(Exception):
    """The work could not be done (e.g. a solver failure): one line on stderr, exit ``code``."""

    def __init__(self, message: str, code: int = EXIT_FAILED):
        super().__init__(message)
        self.code = code


class OutputError(CommandFailed):
    """Writing an output failed although its path passed the checks (exit 1)."""

    def __init__(self, message: str):
        super().__init__(message, EXIT_WRITE_FAILED)


class Parser(argparse.ArgumentParser):
    """argparse whose own errors (unknown flag, bad value) are a :class:`UsageError`."""

    def error(self, message: str):
        raise UsageError(message)


class HelpFormatter(argparse.RawDescriptionHelpFormatter):
    """Keeps the description's and epilog's line breaks; shows each option's default."""

    def _get_help_string(self, action):
        text = action.help or ""
        if ("%(default)" in text or not action.option_strings
                or any(action.default is d for d in (None, False, argparse.SUPPRESS))):
            return text
        return text + " (default: %(default)s)"


def make_parser(prog: str, description: str, exit_codes: dict[int, str] | None = None,
                epilog: str = "") -> Parser:
    """The parser of a command; ``--help`` ends with ``epilog`` and the exit codes (the
    common ones and the command's own ``exit_codes``)."""
    codes = {**EXIT_CODES, **(exit_codes or {})}
    lines = [epilog] if epilog else []
    lines.append("exit codes:\n" + "\n".join(f"  {k:<4d} {codes[k]}" for k in sorted(codes)))
    return Parser(prog=prog, description=description, epilog="\n\n".join(lines),
                  formatter_class=HelpFormatter)


# --------------------------------------------------------------------------------------------
# Values and paths, checked while parsing: before any work
# --------------------------------------------------------------------------------------------

def number(kind: type = float, low: float | None = None, high: float | None = None, *,
           low_open: bool = False, why: str = ""):
    """argparse type: an integer (``kind=int``) or a finite number in [low, high] (low
    excluded if ``low_open``); ``why`` gives the reason for the bounds in the message."""
    def parse(text: str):
        try:
            val = kind(text)
        except ValueError:
            what = "an integer" if kind is int else "a number"
            raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}") from None
        if kind is float and not math.isfinite(val):
            raise argparse.ArgumentTypeError(f"expected a finite number, got {text}")
        below = low is not None and (val < low or (low_open and val == low))
        above = high is not None and val > high
        if below or above:
            show = (lambda v: str(int(v))) if kind is int else (lambda v: f"{v:g}")
            bounds = []
            if low is not None:
                bounds.append(f"{'>' if low_open else '>='} {show(low)}")
            if high is not None:
                bounds.append(f"<= {show(high)}")
            reason = f" ({why})" if why else ""
            raise argparse.ArgumentTypeError(f"must be {' and '.join(bounds)}{reason}, "
                                             f"got {text}")
        return val
    return parse


def positive_float(text: str) -> float:
    """argparse type: a positive finite number."""
    return number(float, 0.0, low_open=True)(text)


def positive_int(text: str) -> int:
    """argparse type: a positive integer."""
    return number(int, 1)(text)


def _writable_dir(directory: Path) -> str | None:
    """Why files cannot be created in ``directory``, or None if they can."""
    if not directory.exists():
        return f"directory {directory} does not exist"
    if not directory.is_dir():
        return f"{directory} is not a directory"
    if not os.access(directory, os.W_OK | os.X_OK):
        return f"directory {directory} is not writable"
    return None


def check_output_file(path: str) -> Path:
    """The file ``path`` can be written (atomically, through its directory): its directory
    exists and is writable, and the path is not a directory. Raises :class:`UsageError`."""
    p = Path(path)
    if not path:
        raise UsageError("empty output file name")
    if p.is_dir():
        raise UsageError(f"cannot write {path}: it is a directory, not a file name")
    problem = _writable_dir(p.parent)
    if problem is None and p.exists() and not p.is_file():
        problem = "it exists and is not a regular file"
    if problem:
        raise UsageError(f"cannot write {path}: {problem}")
    return p


def check_output_dir(path: str) -> Path:
    """``path`` is a writable directory, or one that can be created (its nearest existing
    ancestor is a writable directory). Raises :class:`UsageError`."""
    p = Path(path)
    if not path:
        raise UsageError("empty output directory name")
    if p.exists() and not p.is_dir():
        raise UsageError(f"cannot write into {path}: it is a file, not a directory")
    ancestor = p
    while not ancestor.exists() and ancestor != ancestor.parent:
        ancestor = ancestor.parent
    problem = _writable_dir(ancestor)
    if problem:
        raise UsageError(f"cannot write into {path}: {problem}")
    return p


def check_cache_dir(path: str) -> Path:
    """``path`` is a writable directory, or a new one whose parent is a writable directory: a
    cache is kept where the user pointed, and a mistyped path several levels deep is an error,
    not a tree of new directories. Raises :class:`UsageError`."""
    p = Path(path).expanduser()
    if not path:
        raise UsageError("empty cache directory name")
    if p.exists() and not p.is_dir():
        raise UsageError(f"cannot cache in {path}: it is a file, not a directory")
    problem = _writable_dir(p if p.exists() else p.parent)
    if problem:
        raise UsageError(f"cannot cache in {path}: {problem}")
    return p


def as_type(check, errors=(UsageError,)):
    """An argparse type from ``check(text)``: the text itself, or argparse's error with the
    message of any of ``errors`` the check raises."""
    def parse(text: str) -> str:
        try:
            check(text)
        except errors as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None
        return text
    return parse


#: argparse type of an output file (checked before any work)
output_file = as_type(check_output_file)
#: argparse type of an output directory, created when the first file is written into it
output_dir = as_type(check_output_dir)
#: argparse type of a cache directory (it or its parent exists)
cache_directory = as_type(check_cache_dir)
#: argparse type of ``--json [FILE]``: '-' (stdout) or an output file
json_target = as_type(lambda text: None if text == "-" else check_output_file(text))


def add_json_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--json", nargs="?", const="-", default=None, metavar="FILE",
                        type=json_target,
                        help="one JSON object on stdout (nothing else is printed there), or "
                             "in FILE")


def add_solver_arguments(parser: argparse.ArgumentParser) -> None:
    """``--solver`` and ``--no-scs``, as every command that solves Theorem H.1 takes them."""
    from .status import SOLVERS

    parser.add_argument("--solver", choices=SOLVERS, default="ipm",
                        help="the LMI solver: our structured interior-point method (the "
                             "fastest; it falls back to Clarabel, then SCS), or cvxpy's "
                             "statement of Theorem H.1 solved by Clarabel (falling back to SCS) "
                             "or by SCS")
    parser.add_argument("--no-scs", action="store_true", help="never fall back to SCS")


def make_output_dir(path: str | os.PathLike) -> Path:
    """Create an output directory checked by :func:`check_output_dir` (and its parents)."""
    p = Path(path)
    try:
        p.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"cannot create {p}: {exc.strerror}") from None
    return p


# --------------------------------------------------------------------------------------------
# Files
# --------------------------------------------------------------------------------------------

def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _write_atomic(path: str | os.PathLike, write: Callable) -> Path:
    """Write through ``write(binary file)`` to a temporary file next to ``path``, fsync it,
    give it mode 0644 less the umask and rename it over ``path``. The directory must exist
    (a missing one is a mistyped path, not something to create silently)."""
    path = Path(path)
    directory = path.parent
    if _state["interrupted"]:  # Ctrl-C came and its KeyboardInterrupt was lost: write nothing
        raise KeyboardInterrupt
    try:
        fd, tmp = tempfile.mkstemp(dir=directory, prefix=f".{path.name}.", suffix=".part")
    except OSError as exc:
        raise OutputError(f"cannot write {path}: {exc.strerror}") from None
    try:
        with os.fdopen(fd, "wb") as fh:
            write(fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, FILE_MODE & ~_umask())
        os.replace(tmp, path)
    except BaseException as exc:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        if isinstance(exc, OSError):
            raise OutputError(f"cannot write {path}: {exc.strerror or exc}") from None
        raise
    try:  # make the rename itself durable
        dir_fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return path
    try:
        os.fsync(dir_fd)
    except OSError:
        pass
    finally:
        os.close(dir_fd)
    return path


def write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically (see the module docstring)."""
    return _write_atomic(path, lambda fh: fh.write(data))


def write_text(path: str | os.PathLike, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    return write_bytes(path, text.encode("utf-8"))


def write_text_if_changed(path: str | os.PathLike, text: str) -> Path:
    """:func:`write_text` unless ``path`` holds ``text`` already: a rerun that changes nothing
    leaves the file, and its time stamp, alone."""
    try:
        if Path(path).read_text(encoding="utf-8") == text:
            return Path(path)
    except (OSError, UnicodeDecodeError):
        pass
    return write_text(path, text)


@contextlib.contextmanager
def interrupt_note(note: Callable[[], str]):
    """Should Ctrl-C interrupt the block, its one line says more: "interrupted (``note()``)",
    e.g. what the command kept and what it did not write (``note`` runs at the interrupt)."""
    try:
        yield
    except BaseException:
        if _state["interrupted"]:
            _state["interrupt_notes"].append(note())
        raise


def _interrupted_line() -> str:
    notes = list(_state["interrupt_notes"])
    _state["interrupt_notes"].clear()
    return "interrupted" + (f" ({'; '.join(notes)})" if notes else "")


def write_json(path: str | os.PathLike, obj: Any) -> Path:
    """Write ``obj`` as JSON (:func:`json_text`) to ``path`` atomically."""
    return write_text(path, json_text(obj))


def save_figure(fig, path: str | os.PathLike, **savefig_kw) -> Path:
    """Save a matplotlib figure atomically, in the format of the file's extension."""
    fmt = Path(path).suffix.lstrip(".").lower()
    return _write_atomic(path, lambda fh: fig.savefig(fh, format=fmt, **savefig_kw))


def emit_json(obj: Any, target: str | None) -> None:
    """``--json``: '-' prints one JSON object on stdout, a path is written atomically, None
    does nothing."""
    if target is None:
        return
    if target == "-":
        if _state["interrupted"]:  # as in _write_atomic
            raise KeyboardInterrupt
        sys.stdout.write(json_text(obj))
        sys.stdout.flush()
    else:
        write_json(target, obj)


def emit_report(obj: Any, target: str | None, summary: Callable[[Any], str]) -> None:
    """A command's result: JSON per ``--json`` (:func:`emit_json`), and ``summary(obj)`` for a
    reader on stdout unless the JSON goes there (``--json`` alone: nothing else on stdout)."""
    emit_json(obj, target)
    if target != "-":
        print(summary(obj))


# --------------------------------------------------------------------------------------------
# Running a command
# --------------------------------------------------------------------------------------------

def run_cli(parser: argparse.ArgumentParser, body: Callable[[argparse.Namespace], int],
            argv: list[str] | None = None, *, unsafe_modules: tuple[str, ...] = ()) -> int:
    """Parse ``argv`` and run ``body``; a :class:`UsageError` (argparse's own errors
    included) is one line and exit 2, a :class:`CommandFailed` one line and its code, Ctrl-C
    one line and exit 130 (the atomic writers have removed their temporary files by then).

    ``unsafe_modules``: prefixes of the modules whose code C calls back and whose exceptions
    C loses or mangles (a compiler's callbacks); Ctrl-C waits until the interpreter is out of
    them (:func:`_watch_interrupts`)."""
    previous = _watch_interrupts(unsafe_modules)
    try:
        args = parser.parse_args(argv)
        code = int(body(args) or 0)
        if _state["interrupted"]:  # the interrupt was lost on its way (see _watch_interrupts)
            raise KeyboardInterrupt
        return code
    except UsageError as exc:
        return _fail(parser.prog, f"error: {exc}", EXIT_BAD_INPUT)
    except CommandFailed as exc:
        return _fail(parser.prog, str(exc), exc.code)
    except BaseException:
        # Ctrl-C raises KeyboardInterrupt wherever Python is; raised inside a callback of
        # compiled code it may reach us wrapped in another exception, hence the flag
        if not _state["interrupted"]:
            raise
        return _fail(parser.prog, _interrupted_line(), EXIT_INTERRUPTED)
    finally:
        _state["interrupted"] = False
        _state["interrupt_notes"].clear()
        sys.settrace(None)  # a raise still pending
        for signum, handler in previous.items():
            signal.signal(signum, handler)


def _unsafe_to_interrupt(frame, unsafe_modules: tuple[str, ...]) -> bool:
    """Would a KeyboardInterrupt raised in ``frame`` be lost or do harm? Inside a module of
    ``unsafe_modules`` (see :func:`run_cli`), inside any import (a compiler may import
    modules while it works; an interrupted import leaves a half-made module behind and makes
    the interpreter end by SIGINT whatever the exit code), or inside ``tempfile`` (the atomic
    writer's temporary file would be left behind)."""
    # any frame on the stack counts: a callback's own calls are inside the C callback too,
    # and an exception raised there is printed as "Exception ignored" and lost
    while frame is not None:
        name = frame.f_globals.get("__name__", "")
        if unsafe_modules and name.startswith(unsafe_modules):
            return True
        if frame.f_code.co_filename.startswith("<frozen importlib"):
            return True
        if name == "tempfile":
            # inside mkstemp the temporary file exists before the atomic writer knows its
            # name: an interrupt there would leave it behind
            return True
        frame = frame.f_back
    return False


def _watch_interrupts(unsafe_modules: tuple[str, ...]) -> dict:
    """Handle SIGINT: note it, and raise KeyboardInterrupt as Python would, but never where
    it would be lost or do harm (:func:`_unsafe_to_interrupt`): there, a trace function raises
    it at the next call into a safe frame instead (compiled code may return to Python through
    a callback at every event, so waiting for a safe moment by the clock can miss it for
    seconds). Returns the handlers it replaced (none outside the main thread, where signals
    cannot be handled)."""
    if threading.current_thread() is not threading.main_thread():
        return {}

    previous = {}

    def raise_when_safe(frame, event, arg):
        if event == "call" and not _unsafe_to_interrupt(frame, unsafe_modules):
            sys.settrace(None)
            raise KeyboardInterrupt
        return None

    def interrupt(signum, frame):
        _state["interrupted"] = True
        if _unsafe_to_interrupt(frame, unsafe_modules):
            sys.settrace(raise_when_safe)
            return
        raise KeyboardInterrupt

    previous[signal.SIGINT] = signal.signal(signal.SIGINT, interrupt)
    return previous


def _fail(prog: str, message: str, code: int) -> int:
    sys.stderr.write(f"{prog}: {' '.join(str(message).split())}\n")
    return code


# --------------------------------------------------------------------------------------------
# Ctrl-C before run_cli
# --------------------------------------------------------------------------------------------

def _main_module_name() -> str | None:
    """The module ``python -m`` runs as the program (its ``__spec__``), or None for a script,
    ``-c``, a notebook or an interactive interpreter."""
    spec = getattr(sys.modules.get("__main__"), "__spec__", None)
    return getattr(spec, "name", None)


def _interrupted_while_starting(signum, frame):
    """One line and exit 130, as at any other time (nothing has been written yet)."""
    sys.stderr.write(f"python -m {_main_module_name()}: interrupted\n")
    os._exit(130)


def guard_start_up(packages: tuple[str, ...]) -> None:
    """Ctrl-C while a command of ``packages`` is still importing (compiled code and cvxpy
    take a second to load), before its :func:`run_cli` takes SIGINT over: one line and exit
    130. Only when the program is ``python -m`` of a module of ``packages`` and Python's own
    handler is in place: a program, test runner or notebook that imports a command module
    keeps its Ctrl-C."""
    name = _main_module_name()
    if (name is not None and name.split(".")[0] in packages
            and threading.current_thread() is threading.main_thread()
            and signal.getsignal(signal.SIGINT) is signal.default_int_handler):
        signal.signal(signal.SIGINT, _interrupted_while_starting)


guard_start_up(("lmi",))

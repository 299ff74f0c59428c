"""The command-line layer of every command of this distribution (``robustwalk``, ``lmi`` and
``studies``): SPEC's command-line contract, in one place.

Why it lives in ``lmi``: SPEC has ``lmi`` import nothing else of ours, so that it can be tested
and reused alone; the one layer that every command shares must therefore be importable by
``lmi`` without bringing the robot along. It imports only the standard library and numpy.
The library layers of ``robustwalk`` never import it (they neither parse arguments nor write
files); its command modules do, as do the studies.

* Exit codes: 0 success; 2 bad input, reported in one line on stderr before any work is done;
  3 the work could not be done (a solver or optimiser failure, reported in this package's
  words); 130 interrupted (Ctrl-C), one line, no partial output.
* Output files are written atomically (:func:`write_bytes`): a temporary file in the target
  directory, flushed to disk (fsync), renamed over the target; mode 0644 less the umask. A run
  that fails or is interrupted leaves neither a partial file nor a temporary one.
* JSON (:func:`to_jsonable`): one sanitiser, one policy. Numpy scalars and arrays become JSON
  numbers and lists, tuples lists, complex numbers ``[re, im]``, and a non-finite float
  (NaN, +/-inf) becomes ``null``: JSON has no such numbers, and "no value" is what they mean
  in every record written here.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
import tempfile
from pathlib import Path
from typing import Any, Callable

import numpy as np

EXIT_OK, EXIT_BAD_INPUT, EXIT_FAILED = 0, 2, 3
#: permissions of every file written (before the umask), as a plain ``open`` would give
FILE_MODE = 0o644


class UsageError(Exception):
    """Bad input from the user: one line on stderr, exit code 2."""


class CommandFailed(Exception):
    """The work could not be done (e.g. a solver failure): one line on stderr, exit ``code``."""

    def __init__(self, message: str, code: int = EXIT_FAILED):
        super().__init__(message)
        self.code = code


class Parser(argparse.ArgumentParser):
    """argparse whose own errors (unknown flag, bad value) are a :class:`UsageError`."""

    def error(self, message: str):
        raise UsageError(message)


def make_parser(prog: str, description: str) -> Parser:
    return Parser(prog=prog, description=description)


def add_json_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--json", nargs="?", const="-", default=None, metavar="FILE",
                        help="write one JSON object to stdout, or to FILE")


def positive_float(name: str):
    """argparse type: a positive finite number."""
    def parse(text: str) -> float:
        try:
            val = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be a number, got {text!r}") from None
        if not (math.isfinite(val) and val > 0):
            raise argparse.ArgumentTypeError(f"{name} must be positive and finite, got {text}")
        return val
    return parse


def positive_int(name: str):
    """argparse type: a positive integer."""
    def parse(text: str) -> int:
        try:
            val = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be an integer, got {text!r}") from None
        if val <= 0:
            raise argparse.ArgumentTypeError(f"{name} must be positive, got {val}")
        return val
    return parse


# --------------------------------------------------------------------------------------------
# JSON
# --------------------------------------------------------------------------------------------

def to_jsonable(obj: Any) -> Any:
    """``obj`` with every value JSON can hold as JSON holds it (see the module docstring)."""
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist())
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        x = float(obj)
        return x if math.isfinite(x) else None
    if isinstance(obj, (complex, np.complexfloating)):
        return [to_jsonable(obj.real), to_jsonable(obj.imag)]
    if isinstance(obj, Path):
        return str(obj)
    return obj


def json_text(obj: Any) -> str:
    """The JSON text of ``obj`` after :func:`to_jsonable` (strict: no NaN literals)."""
    return json.dumps(to_jsonable(obj), indent=1, allow_nan=False) + "\n"


# --------------------------------------------------------------------------------------------
# Files
# --------------------------------------------------------------------------------------------

def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _write_atomic(path: str | os.PathLike, write: Callable) -> Path:
    """Write through ``write(binary file)`` to a temporary file next to ``path``, fsync it,
    give it mode 0644 less the umask and rename it over ``path``."""
    path = Path(path)
    directory = path.parent
    fd, tmp = tempfile.mkstemp(dir=directory, prefix=f".{path.name}.", suffix=".part")
    try:
        with os.fdopen(fd, "wb") as fh:
            write(fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, FILE_MODE & ~_umask())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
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
        sys.stdout.write(json_text(obj))
        sys.stdout.flush()
    else:
        write_json(target, obj)


# --------------------------------------------------------------------------------------------
# Running a command
# --------------------------------------------------------------------------------------------

def run_cli(parser: argparse.ArgumentParser, body: Callable[[argparse.Namespace], int],
            argv: list[str] | None = None) -> int:
    """Parse ``argv`` and run ``body``; a :class:`UsageError` (argparse's own errors
    included) is one line and exit 2, a :class:`CommandFailed` one line and its code."""
    try:
        args = parser.parse_args(argv)
        return int(body(args) or 0)
    except UsageError as exc:
        return _fail(parser.prog, f"error: {exc}", EXIT_BAD_INPUT)
    except CommandFailed as exc:
        return _fail(parser.prog, str(exc), exc.code)


def _fail(prog: str, message: str, code: int) -> int:
    sys.stderr.write(f"{prog}: {' '.join(str(message).split())}\n")
    return code

"""Command-line plumbing shared by ``python -m lmi`` and the studies (not robot-specific)."""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
import tempfile
from pathlib import Path

EXIT_OK, EXIT_BAD_INPUT, EXIT_SOLVER = 0, 2, 3


class BadInput(Exception):
    """Bad command-line input: exit 2 with the message on one line."""


class OneLineParser(argparse.ArgumentParser):
    """argparse, but a usage error is one line on stderr and exit code 2."""

    def error(self, message: str):  # noqa: D401 - argparse API
        sys.stderr.write(f"{self.prog}: error: {message}\n")
        sys.exit(EXIT_BAD_INPUT)


def add_json_arg(ap: argparse.ArgumentParser) -> None:
    ap.add_argument("--json", nargs="?", const="-", default=None, metavar="FILE",
                    help="print one JSON object on stdout, or write it to FILE")


def positive_float(name: str):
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
    def parse(text: str) -> int:
        try:
            val = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be an integer, got {text!r}") from None
        if val <= 0:
            raise argparse.ArgumentTypeError(f"{name} must be positive, got {val}")
        return val
    return parse


def atomic_write_text(path: str | Path, text: str) -> None:
    """Write to a temporary file next to ``path`` and rename: never a half-written file."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w") as fh:
            fh.write(text)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def atomic_savefig(fig, path: str | Path) -> None:
    """Save a matplotlib figure through a temporary file (format from the suffix)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}.", suffix=path.suffix)
    os.close(fd)
    try:
        fig.savefig(tmp, format=path.suffix.lstrip("."), dpi=150, bbox_inches="tight")
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def emit_json(obj: dict, target: str | None) -> None:
    """``--json``: '-' prints on stdout, a path is written atomically, None does nothing."""
    if target is None:
        return
    text = json.dumps(obj, indent=1, allow_nan=False) + "\n"
    if target == "-":
        sys.stdout.write(text)
    else:
        atomic_write_text(target, text)


def fail(code: int, message: str) -> int:
    sys.stderr.write(message.replace("\n", " ") + "\n")
    return code

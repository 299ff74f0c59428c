"""Shared command-line plumbing: the SPEC contract (exit 2 with one line on bad input, JSON on
stdout or in a file written atomically, progress on stderr)."""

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


class UsageError(Exception):
    """Bad input from the user: reported as one line, exit code 2."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # argparse's own errors: one line, exit 2
        raise UsageError(message)


def make_parser(prog: str, description: str) -> argparse.ArgumentParser:
    return _Parser(prog=prog, description=description)


def _to_jsonable(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {str(k): _to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _to_jsonable(obj.tolist())
    if isinstance(obj, (np.floating, float)):
        x = float(obj)
        return x if math.isfinite(x) else None
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj


def atomic_write_text(path: str | os.PathLike, text: str) -> None:
    """Write to a temporary file next to ``path`` and rename it, so no half-written file remains."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w") as fh:
            fh.write(text)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def emit_json(obj: dict, destination: str | None) -> None:
    """One JSON object on stdout (destination '-' or None) or in the file ``destination``."""
    text = json.dumps(_to_jsonable(obj), indent=2) + "\n"
    if destination in (None, "-"):
        sys.stdout.write(text)
    else:
        atomic_write_text(destination, text)


def run_cli(parser: argparse.ArgumentParser, body: Callable[[argparse.Namespace], int],
            argv: list[str] | None = None) -> int:
    """Parse, run ``body`` and map :class:`UsageError` (and, with a parser from
    :func:`make_parser`, argparse's own errors) to exit code 2."""
    try:
        args = parser.parse_args(argv)
        return int(body(args) or 0)
    except UsageError as exc:
        sys.stderr.write(f"{parser.prog}: error: {exc}\n")
        return 2

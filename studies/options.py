"""The command-line options every study of many walks shares, one home: how a study walks
(``--model``, ``--integrator``, ``--sensing``, ``--gain``, ``--jobs``, ``--backend``,
``--scheduler``), its lists of names (``--controllers``) and riser-height ranges
(``--heights``). Imported by the study commands only."""

from __future__ import annotations

from robustwalk.cli import UsageError, add_gain_argument, number
from robustwalk.controllers.interface import SENSING
from robustwalk.models import MODELS
from robustwalk.simulator.options import INTEGRATORS
from robustwalk.terrain import parse_height_range


def parse_names(text: str, option: str, noun: str, known) -> list[str]:
    """A command-line list ``option`` (e.g. ``--controllers``): distinct names of ``known``,
    comma-separated (UsageError otherwise; ``noun`` names one in the message)."""
    names = [c.strip() for c in text.split(",")]
    if any(not c for c in names):
        raise UsageError(f"argument {option}: a comma-separated list of names, got {text!r}")
    for c in names:
        if c not in known:
            raise UsageError(f"argument {option}: unknown {noun} {c!r}: expected one of "
                             f"{', '.join(known)}")
    if len(set(names)) != len(names):
        raise UsageError(f"argument {option}: each {noun} once, got {text!r}")
    return names


def parse_controllers(text: str) -> list[str]:
    """``--controllers``: distinct known names, comma-separated (UsageError otherwise)."""
    from robustwalk.controllers.registry import ALL_CONTROLLERS as CONTROLLERS

    return parse_names(text, "--controllers", "controller", CONTROLLERS)


def height_range(text: str) -> tuple[float, float]:
    """argparse type of ``--heights HMIN:HMAX``."""
    import argparse

    try:
        return parse_height_range(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def check_gain(path: str) -> None:
    """A --gain that is not a readable design file is a usage error, before any walk."""
    from robustwalk.controllers.outer_design import DesignFileError, OuterDesign

    try:
        OuterDesign.load(path)
    except DesignFileError as exc:
        raise UsageError(f"argument --gain: {exc}") from None


def add_walk_arguments(ap) -> None:
    """How a study walks, the same on every study of many walks: --model, --integrator,
    --sensing, --gain, --jobs, --backend and --scheduler."""
    from poincare.parallel import add_backend_arguments

    ap.add_argument("--model", choices=MODELS, default="detailed", help="the robot model")
    ap.add_argument("--integrator", choices=INTEGRATORS, default=None,
                    help="the detailed model's integrator (default: the simulator's; a "
                         "directory holds one kind)")
    ap.add_argument("--sensing", choices=SENSING, default="exact",
                    help="the controllers' readings: exact, or quantised encoders and "
                         "numerical rates")
    add_gain_argument(ap, "that the outer-loop controllers walk")
    ap.add_argument("--jobs", type=number(int, 1, 256, why="joblib worker processes"),
                    default=1, help="parallel walks (joblib workers; dask: the LocalCluster's)")
    add_backend_arguments(ap, "the walks")

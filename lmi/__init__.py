"""Quasilinear H-infinity synthesis for saturated inputs (App. H.3, Theorem H.1).

Works on any discrete linear map xi(k+1) = A xi + B u + Bw w, y = C xi + D u + E w
given as JSON (see :mod:`lmi.system`); it imports nothing else of this project.

Units: the map is used as given (for the robot: states in rad and rad/s, u in rad
(Bezier-coefficient changes), w in m). The saturation level ``nu`` is in the units
of u (rad) everywhere inside this package; only the command line takes degrees.

The names below are imported on first use: importing a submodule alone (the command-line
layer :mod:`lmi.cli`, which every command of the distribution uses) does not load cvxpy.
"""
import os as _os
import signal as _signal
import sys as _sys
from importlib import import_module


def _interrupted_while_starting(signum, frame):
    """Ctrl-C while ``python -m lmi`` is still importing (cvxpy takes a second), before its
    ``run_cli`` takes SIGINT over: one line and exit 130, nothing written. This package imports
    nothing of the project, so it has its own copy of robustwalk's start-up handler."""
    argv = getattr(_sys, "orig_argv", [])
    module = next((a for m, a in zip(argv, argv[1:]) if m == "-m"), "lmi")
    _sys.stderr.write(f"python -m {module}: interrupted\n")
    _os._exit(130)


if _sys.argv[:1] == ["-m"] and _signal.getsignal(_signal.SIGINT) is _signal.default_int_handler:
    _signal.signal(_signal.SIGINT, _interrupted_while_starting)

_HOME = {
    "LinearMap": "system", "SystemError_": "system", "load_system": "system",
    "example_system_path": "system",
    "quasilinear_gains_for_loop": "qlc", "solve_fixed_point": "qlc",
    "fixed_point_residual": "qlc",
    "TheoremH1": "synthesis", "design": "synthesis", "SynthesisError": "synthesis",
    "verify_design": "verify",
    "simulate_saturated": "simulate", "l2_ratios": "simulate",
    "bench_solve": "bench",
}

__all__ = list(_HOME)


def __getattr__(name: str):
    if name in _HOME:
        return getattr(import_module(f".{_HOME[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

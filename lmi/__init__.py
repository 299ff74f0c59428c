"""Quasilinear H-infinity synthesis for saturated inputs (App. H.3, Theorem H.1).

Works on any discrete linear map xi(k+1) = A xi + B u + Bw w, y = C xi + D u + E w
given as JSON (see :mod:`lmi.system`); it imports nothing else of this project.

Units: the map is used as given (for the robot: states in rad and rad/s, u in rad
(Bezier-coefficient changes), w in m). The saturation level ``nu`` is in the units
of u (rad) everywhere inside this package; only the command line takes degrees.

The names below are imported on first use: importing a submodule alone (the command-line
layer :mod:`lmi.cli`, which every command of the distribution uses) does not load cvxpy.
"""
from importlib import import_module

_HOME = {
    "LinearMap": "system", "MapFileError": "system", "load_system": "system",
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

"""Quasilinear H-infinity synthesis for saturated inputs (App. H.3, Theorem H.1).

Works on any discrete linear map xi(k+1) = A xi + B u + Bw w, y = C xi + D u + E w
given as JSON (see :mod:`lmi.system`); it imports nothing else of this project.

Units: the map is used as given (for the robot: states in rad and rad/s, u in rad
(Bezier-coefficient changes), w in m). The saturation level ``nu`` is in the units
of u (rad) everywhere inside this package; only the command line takes degrees.
"""
from .system import LinearMap, SystemError_, load_system, example_system_path
from .qlc import quasilinear_gains_for_loop, solve_fixed_point, fixed_point_residual
from .synthesis import TheoremH1, design, SynthesisError
from .verify import verify_design
from .simulate import simulate_saturated, l2_ratios
from .bench import bench_solve

__all__ = [
    "LinearMap", "SystemError_", "load_system", "example_system_path",
    "quasilinear_gains_for_loop", "solve_fixed_point", "fixed_point_residual",
    "TheoremH1", "design", "SynthesisError", "verify_design",
    "simulate_saturated", "l2_ratios", "bench_solve",
]

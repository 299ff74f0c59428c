"""Where the detailed model's time goes (``python -m robustwalk.bench``'s profile): the cost of
one right-hand side, how many an integrator evaluates per simulated second, and the share of
wall time outside the compiled sample loop."""

from __future__ import annotations

import time

import numba as nb
import numpy as np

from robustwalk.models import detailed as Dm
from robustwalk.simulator import SimOptions, simulate


def best_of(fn, repeats):
    """(wall time, result) of the fastest of ``repeats`` calls of ``fn``."""
    best = None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        wall = time.perf_counter() - t0
        if best is None or wall < best[0]:
            best = (wall, out)
    return best


def make_fresh(controller):
    """A copy of ``controller`` in its initial state (a controller keeps state between
    samples; each timed walk starts from the same one)."""
    import copy

    return copy.deepcopy(controller)



@nb.njit(cache=True)
def _repeat_rhs(x, u, P, xs, hs, ex, ey, n):
    """n evaluations of the detailed model's right-hand side (3.15)-(3.16) at x."""
    acc = 0.0
    for _ in range(n):
        dx, _ = Dm.dynamics(x, u, P, xs, hs, ex, ey, True)
        acc += dx[0]
    return acc


def detailed_profile(walking, duration: float = 1.0, repeats: int = 3,
                     options: SimOptions = SimOptions()) -> dict:
    """Where the detailed model's time goes, walking flat ground under rw from the stored
    gait's start: microseconds per right-hand side (``models.detailed.dynamics``, timed in a
    compiled loop at the start state), right-hand sides per simulated second (counted on the
    same walk run through the models' Python sources with only the right-hand side compiled,
    so every evaluation the integrator makes is seen: RK stages, analyses, touchdown
    bisection, contact refinement), and the share of wall time outside the compiled sample
    loop (the simulator's Python: events, relabelling, recording, controller hooks).
    ``walking``: (model, state, controller), the walk profiled. ``options``: the integration
    profiled (the detailed model's default integrator unless
    given)."""
    import dataclasses

    from numba.core.registry import CPUDispatcher

    from robustwalk import _fastloop as F
    from robustwalk.models import detailed as Dm_
    from robustwalk.models import detailed_dynamics as Ddyn
    from robustwalk.models import exponential_step as Exp

    model, state, ctrl = walking
    xs, hs = np.array([-1e9]), np.array([0.0])
    ex = ey = np.zeros(0)
    u = np.zeros(4)
    n = 2000
    _repeat_rhs(state.x, u, model.P, xs, hs, ex, ey, 1)
    wall, _ = best_of(lambda: _repeat_rhs(state.x, u, model.P, xs, hs, ex, ey, n), repeats)
    us_per_rhs = 1e6 * wall / n

    # count: the models' and the sample loop's period functions run as Python (each module
    # that calls the equations of motion by its own global name is patched)
    count = [0]
    compiled_eom = Ddyn.equations_of_motion
    modules = (Ddyn, Exp, Dm_, F)

    def counting_eom(*args):
        count[0] += 1
        return compiled_eom(*args)

    swapped = {}
    for module in modules:
        for name, value in list(vars(module).items()):
            if isinstance(value, CPUDispatcher) and name != "equations_of_motion":
                swapped[(module, name)] = value
    try:
        for (module, name), value in swapped.items():
            setattr(module, name, value.py_func)
        for module in modules:
            if hasattr(module, "equations_of_motion"):
                module.equations_of_motion = counting_eom
        counted = simulate(model, make_fresh(ctrl), state, duration=duration,
                           options=dataclasses.replace(options, compiled=False))
    finally:
        for (module, name), value in swapped.items():
            setattr(module, name, value)
        for module in modules:
            if hasattr(module, "equations_of_motion"):
                module.equations_of_motion = compiled_eom
    rhs_per_s = count[0] / counted.duration

    # share outside the compiled stretches, timed around each stretch call
    inside = [0.0]
    real = F.stretches_for

    def timed(fn):
        def call(*args):
            t0 = time.perf_counter()
            try:
                return fn(*args)
            finally:
                inside[0] += time.perf_counter() - t0
        return call

    def timed_stretches(kernel):
        return tuple(timed(fn) for fn in real(kernel))

    simulate(model, make_fresh(ctrl), state, duration=duration, options=options)  # compiled
    F.stretches_for = timed_stretches
    try:
        t0 = time.perf_counter()
        walked = simulate(model, make_fresh(ctrl), state, duration=2 * duration, options=options)
        total = time.perf_counter() - t0
    finally:
        F.stretches_for = real
    return {**options.integration("detailed"),
            "us_per_rhs": us_per_rhs, "rhs_per_simulated_s": rhs_per_s,
            "rhs_share_of_wall": us_per_rhs * 1e-6 * rhs_per_s * walked.duration / total,
            "outside_compiled_loop_share": 1.0 - inside[0] / total,
            "realtime_factor": walked.duration / total,
            "counted_on_s": counted.duration, "counted_outcome": counted.outcome,
            "note": " ".join(detailed_profile.__doc__.split("\n\n")[0].split())}

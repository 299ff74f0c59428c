"""The Poincare section and map of the design model's walking, and its fixed point.

Poincare section. The map is taken from one post-impact state to the next. After the impact
map (3.11) the new stance spring is at rest, ``q_Bsp_st = 0`` and ``dq_Bsp_st = 0``; the other
ten components are free (the old stance spring's deflection, set to rest by the impact, absorbs
the geometric condition that the new swing toe was on the ground). The section coordinates are

    z = (q_LA_st, q_mLS_st, q_LA_sw, q_mLS_sw, q_T, and their five rates).

P(z) simulates one step of the design model (the controller sampled from the step's start,
zero-order hold) from the post-impact state of z and returns the z of the next post-impact
state.

Impact-compatible virtual constraints. For a candidate gait the first two Bezier coefficients
of each output and theta+/- are not free: they are set from the post-impact state so that the
outputs and their rates are zero right after impact (y = 0, dy = 0), and s runs exactly from 0
to 1 over the step,

    theta+ = theta(x+),  theta- = pi - q_LA_sw(x+) - q_T(x+)  (the pre-impact stance leg),
    alpha_i,0 = h_0,i(x+),  alpha_i,1 = alpha_i,0 + dh_0,i(x+) / (M s_dot(x+)),  M = 5.

So the fixed point solves F(z) = P(z; c(z)) - z = 0, with c(z) those coefficients; Newton
shooting with a forward-difference Jacobian and step halving. Stability is the Jacobian of
P(., c) with the coefficients frozen (the controller's parameters do not follow the state),
by central differences.
"""

from __future__ import annotations

import sys

import numpy as np

from robustwalk import layout as L
from robustwalk.bezier import start_coefficients, theta_of, theta_rate_of
from robustwalk.controllers.regular import RegularWalking
from robustwalk.gait.record import Gait
from robustwalk.simulator import DesignModel, DesignState, SimOptions, simulate
from robustwalk.simulator.outcomes import Outcome

SECTION = np.array([0, 1, 3, 4, 5, 6, 7, 9, 10, 11])  # indices of z in x (12)
SECTION_NAMES = ("q_LA_st", "q_mLS_st", "q_LA_sw", "q_mLS_sw", "q_T",
                 "dq_LA_st", "dq_mLS_st", "dq_LA_sw", "dq_mLS_sw", "dq_T")
OUTPUT_ROWS = (1, 2, 3)  # rows of alpha the rw controller uses
ROW_COORD = {0: L.S_MLS_ST, 1: L.S_LA_SW, 2: L.S_MLS_SW, 3: L.S_T}
#: relative step of the map's Jacobian (see :func:`map_jacobian`)
JACOBIAN_STEP = 1e-5


class StepFailed(Exception):
    """A step of the map did not end in an impact (a fall, or no impact in time)."""


def state_from_section(z: np.ndarray) -> np.ndarray:
    """The post-impact design state (3.1) of section coordinates z (stance spring at rest)."""
    x = np.zeros(12)
    x[SECTION] = z
    return x


def section_of(x: np.ndarray) -> np.ndarray:
    """The section coordinates z of a post-impact design state."""
    return np.asarray(x, float)[SECTION].copy()


def compatible(gait: Gait, x_plus: np.ndarray) -> Gait:
    """The gait with theta+/- and alpha_i,0..1 set from the post-impact state (see module)."""
    g = gait.copy()
    q, dq = x_plus[:6], x_plus[6:]
    th_p = theta_of(q[L.S_LA_ST], q[L.S_T])
    th_m = theta_of(q[L.S_LA_SW], q[L.S_T])  # the swing leg is the next step's stance leg
    sdot = theta_rate_of(dq[L.S_LA_ST], dq[L.S_T]) / (th_m - th_p)
    g.theta_plus, g.theta_minus = th_p, th_m
    for r in OUTPUT_ROWS:
        j = ROW_COORD[r]
        g.alpha[r, 0], g.alpha[r, 1] = start_coefficients(q[j], dq[j], sdot)
    return g


_MODEL = None


def design_model() -> DesignModel:
    """The design model with the nominal symmetric robot (one instance per process)."""
    global _MODEL
    if _MODEL is None:
        _MODEL = DesignModel()
    return _MODEL


def one_step(gait: Gait, x_plus: np.ndarray, record: bool = False, controller=None,
             max_duration: float = 1.5):
    """Simulate one step of the design model from the post-impact state ``x_plus``."""
    ctrl = controller if controller is not None else RegularWalking(gait)
    opts = SimOptions(record=record)
    return simulate(design_model(), ctrl, DesignState(np.array(x_plus, float)), steps=1,
                    duration=max_duration, options=opts)


def poincare(gait: Gait, z: np.ndarray, record: bool = False):
    """P(z): the next post-impact section point, and the step's trajectory."""
    tr = one_step(gait, state_from_section(z), record=record)
    if tr.outcome != Outcome.COMPLETED or tr.steps < 1:
        raise StepFailed(tr.failure or "no impact")
    return section_of(tr.final_state.x), tr


def _residual(gait: Gait, z: np.ndarray):
    g = compatible(gait, state_from_section(z))
    z1, _ = poincare(g, z)
    return z1 - z


def fixed_point(gait: Gait, z0: np.ndarray, tol: float = 1e-10, max_iter: int = 25,
                h: float = 1e-7, J0: np.ndarray | None = None, verbose: bool = False):
    """Newton shooting on F(z) = P(z; c(z)) - z. Returns (z*, |F(z*)|_inf, dF/dz)."""
    z = np.array(z0, float)
    F = _residual(gait, z)
    J = J0
    for it in range(max_iter):
        err = np.max(np.abs(F))
        if verbose:
            print(f"  newton {it}: |F| = {err:.3e}", file=sys.stderr)
        if err < tol:
            break
        if J is None or it > 0 and err > 1e-6:
            J = np.empty((len(z), len(z)))
            for k in range(len(z)):
                dz = np.zeros_like(z)
                dz[k] = h * max(1.0, abs(z[k]))
                J[:, k] = (_residual(gait, z + dz) - F) / dz[k]
        step = np.linalg.solve(J, -F)
        lam = 1.0
        for _ in range(12):
            try:
                Fn = _residual(gait, z + lam * step)
                if np.max(np.abs(Fn)) < (1.0 - 0.3 * lam) * err or np.max(np.abs(Fn)) < tol:
                    break
            except StepFailed:
                pass
            lam *= 0.5
        else:
            if err < 1e-8:  # at the map's noise floor (event location to 1e-12 s)
                break
            raise StepFailed("Newton shooting stalled")
        z = z + lam * step
        F = Fn
    return z, float(np.max(np.abs(F))), J


def map_jacobian(gait: Gait, z: np.ndarray, h: float = JACOBIAN_STEP) -> np.ndarray:
    """dP/dz at z with the controller's coefficients frozen, by central differences with
    steps h max(1, |z_k|). The sampled controller makes P slightly kinked (an impact crossing a
    sample instant), at the 1e-7 scale of z: steps much below 1e-6 see the kinks, not the
    slope (the test checks the spectral radius over a range of steps)."""
    J = np.empty((len(z), len(z)))
    for k in range(len(z)):
        dz = np.zeros_like(z)
        dz[k] = h * max(1.0, abs(z[k]))
        J[:, k] = (poincare(gait, z + dz)[0] - poincare(gait, z - dz)[0]) / (2.0 * dz[k])
    return J

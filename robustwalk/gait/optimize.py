"""Sec. 5.1.1's parameter optimisation of the regular-walking gait.

Decision variables: alpha_i,2..alpha_i,5 of the three outputs (q_LA_sw, q_mLS_sw, q_T), 12
numbers (alpha_i,0..1 and theta+/- follow the post-impact state, ``gait.section``). Cost:
actuator energy per step length, ``J = (1/L_step) int sum_j u_j^2 dt`` (N^2 m^2 s / m).
Constraints: ``gait.constraints``, the robustness ones (spectral radius, +/-2 cm height
changes walked, ``gait.robustness``) included. COBYLA (derivative-free, trust region: the
map's kinks at sample instants and the failures of far-off trial gaits upset gradient
methods), the fixed point re-solved inside every evaluation. It starts from a
hand-designed gait walked to its orbit (:func:`hand_gait`, :func:`settle`).
"""

from __future__ import annotations

import math
import sys

import numpy as np

from robustwalk import layout as L
from robustwalk.bezier import N_COEFF, basis_matrix, phase, theta_of
from robustwalk.controllers.regular import RegularWalking
from robustwalk.gait import constraints as C
from robustwalk.gait.metrics import analyse, orbit_figures, tabulate_feedforward
from robustwalk.gait.record import Gait
from robustwalk.gait.robustness import robustness_figures
from robustwalk.gait.section import (OUTPUT_ROWS, StepFailed, compatible, design_model,
                                     fixed_point, map_jacobian, poincare, section_of,
                                     state_from_section)
from robustwalk.simulator import DesignState, SimOptions, simulate
from robustwalk.simulator.outcomes import Outcome

#: the free coefficients (row, k) of alpha
FREE = [(r, k) for r in OUTPUT_ROWS for k in range(2, N_COEFF)]
#: COBYLA's default evaluation budget per round
MAXITER = 400


class OptimizationFailed(RuntimeError):
    """The optimiser found no gait that meets every constraint."""


def hand_gait() -> tuple[Gait, np.ndarray]:
    """The hand-designed starting gait (step about 0.45 m, torso lean -0.1 rad) and a
    post-impact state near its orbit."""
    alpha = np.array([[4.7] * 6,
                      [3.012, 3.05, 3.25, 3.45, 3.57, 3.472],
                      [4.7, 10.0, 18.0, 18.0, 6.0, 4.7],
                      [-0.1] * 6])
    g = Gait(-0.23, 0.23, alpha)
    x = np.zeros(12)
    x[:6] = [3.4716, 4.7, 0.0, 3.012, 4.7, -0.1]
    x[6 + L.S_LA_ST] = -1.0
    x[6 + L.S_LA_SW] = 5 * (3.05 - 3.012) / 0.46
    return g, x


def settle(gait: Gait, x: np.ndarray, steps: int = 40) -> np.ndarray:
    """Walk ``steps`` steps with fixed coefficients; the last post-impact state."""
    tr = simulate(design_model(), RegularWalking(gait), DesignState(x), steps=steps,
                  options=SimOptions(record=False))
    if tr.outcome != Outcome.COMPLETED:
        raise StepFailed(f"hand gait fell: {tr.failure}")
    return tr.final_state.x


def fit_stance_row(tr, gait: Gait) -> np.ndarray:
    """Least-squares Bezier fit of q_mLS_st(s) along the orbit: row 0, for the baseline."""
    q = tr.q[:-1]
    s = np.array([phase(theta_of(a, b), gait.theta_plus, gait.theta_minus)[0]
                  for a, b in zip(q[:, L.LA], q[:, L.TORSO])])
    coef, *_ = np.linalg.lstsq(basis_matrix(s), q[:, L.MLS], rcond=None)
    return coef


def finalize(gait: Gait, z: np.ndarray, resid_newton: float) -> Gait:
    """Set the coefficients from z, tabulate u*, fit row 0, compute and store every figure."""
    g = compatible(gait, state_from_section(z))
    g.fixed_point = state_from_section(z)
    _, tr = poincare(g, z, record=True)
    fig = orbit_figures(g, tr)
    g.feedforward = tabulate_feedforward(fig)
    g.alpha[0] = fit_stance_row(tr, g)
    g.figures = analyse(g)
    g.figures["newton_residual"] = resid_newton
    g.figures["limits"] = C.limits()
    g.figures["cost_definitions"] = {
        "energy_per_length": "int sum_j u_j^2 dt / step_length (N^2 m^2 s/m), the optimised cost",
        "cost_of_transport": "int sum_j |u_j dq_mj| dt / (m_robot g step_length), m_robot = 57.66 "
                             "kg"}
    return g


def spectral_radius(gait: Gait, z: np.ndarray) -> float:
    """Spectral radius of the Poincare map's Jacobian at z (coefficients frozen)."""
    return float(np.abs(np.linalg.eigvals(map_jacobian(gait, z))).max())


def _with_free(gait: Gait, phi: np.ndarray) -> Gait:
    g = gait.copy()
    for v, (r, k) in zip(phi, FREE):
        g.alpha[r, k] = v
    return g


def optimize(gait: Gait | None = None, z0: np.ndarray | None = None, maxiter: int = MAXITER,
             verbose: bool = True) -> Gait:
    """Sec. 5.1.1's parameter optimisation (see the module docstring). Raises
    :class:`OptimizationFailed` when no evaluated design meets every constraint."""
    from scipy.optimize import minimize

    if gait is None:
        gait, x0 = hand_gait()
        x0 = settle(gait, x0)
        z0 = section_of(x0)
    z0 = np.array(z0, float)
    z_star, res, J = fixed_point(gait, z0, verbose=verbose)
    phi0 = np.array([gait.alpha[r, k] for r, k in FREE])
    scale = np.array([0.1 if r in (1, 3) else 3.0 for r, _ in FREE])
    n_cons = len(C.CONSTRAINTS)
    cache = {"z": z_star, "J": J}
    memo = {}
    fixed_points = {}  # xi -> its fixed point, to restart the final Newton solve there
    best = {"J": math.inf, "xi": None}  # the best feasible design evaluated

    def evaluate(xi):
        key = tuple(np.round(xi, 12))
        if key in memo:
            return memo[key]
        g = _with_free(gait, phi0 + scale * xi)
        try:
            try:
                z, r, Jn = fixed_point(g, cache["z"], tol=1e-9, J0=cache["J"])
            except (StepFailed, np.linalg.LinAlgError):  # retry with a fresh Jacobian
                try:
                    z, r, Jn = fixed_point(g, cache["z"], tol=1e-9)
                except (StepFailed, np.linalg.LinAlgError):
                    z, r, Jn = fixed_point(g, z_star, tol=1e-9)
            gc = compatible(g, state_from_section(z))
            _, tr = poincare(gc, z, record=True)
            fig = orbit_figures(gc, tr)
            fig["spectral_radius"] = spectral_radius(gc, z)
            fig.update(robustness_figures(gc, state_from_section(z)))
            cache["z"], cache["J"] = z, Jn
            cons = C.optimiser_margins(fig)
            out = (fig["energy_per_length"], cons)
            fixed_points[key] = z
            if cons.min() >= 0.0 and out[0] < best["J"]:
                best["J"], best["xi"] = out[0], np.array(xi, float)
        except (StepFailed, np.linalg.LinAlgError, StopIteration):
            out = (1e3, -10.0 * np.ones(n_cons))  # worse than any real violation
        memo[key] = out
        return out

    it = [0]

    def callback(xi):
        # report only what was evaluated (evaluating here would warm-start from elsewhere)
        it[0] += 1
        key = tuple(np.round(xi, 12))
        if verbose and key in memo:
            f, c = memo[key]
            print(f"opt iter {it[0]}: J = {f:.4f}, min constraint = {c.min():.4f}",
                  file=sys.stderr)

    # COBYLA's trust region can shrink to its tolerance just outside the feasible set (the
    # hand-designed start violates the constraints); a restart from there with a fresh,
    # smaller trust region recovers feasibility. At most three rounds.
    bounds = [(-5.0, 5.0)] * len(phi0)

    def energy_round(xi0, rhobeg):
        return minimize(lambda xi: evaluate(xi)[0] / 10.0, xi0, method="COBYLA",
                        constraints=[{"type": "ineq", "fun": lambda xi: evaluate(xi)[1]}],
                        bounds=bounds, options={"maxiter": maxiter, "rhobeg": rhobeg, "tol": 1e-4},
                        callback=callback)

    xi_start, rhobeg, nfev = np.zeros(len(phi0)), 0.5, 0
    for _round in range(3):
        res = energy_round(xi_start, rhobeg)
        nfev += int(res.nfev)
        if evaluate(res.x)[1].min() >= 0.0:
            break
        xi_start, rhobeg = np.array(res.x, float), 0.5 * rhobeg
    if best["xi"] is None:
        # no feasible design yet: find one by minimising the squared constraint violation
        # alone (COBYLA's merit function trades violation against energy and, from far
        # outside, can stall there), then optimise the energy from it
        res = minimize(lambda xi: float(np.sum(np.minimum(evaluate(xi)[1], 0.0) ** 2)),
                       xi_start, method="COBYLA", bounds=bounds,
                       options={"maxiter": maxiter, "rhobeg": 0.5, "tol": 1e-6})
        nfev += int(res.nfev)
        if best["xi"] is not None:
            res = energy_round(best["xi"], 0.1)
            nfev += int(res.nfev)
    res.nfev = nfev
    # COBYLA may stop slightly outside the feasible set; the answer is then the best feasible
    # design it evaluated (every evaluation solved its own periodic orbit).
    xi = np.array(res.x, float)
    f_end, c_end = evaluate(xi)
    if c_end.min() < 0.0:
        if best["xi"] is None:
            raise OptimizationFailed(f"no design among the {nfev} evaluated meets every "
                                     f"constraint")
        xi = best["xi"]
    g = _with_free(gait, phi0 + scale * xi)
    z, r, _ = fixed_point(g, fixed_points[tuple(np.round(xi, 12))], tol=1e-12, verbose=verbose)
    out = finalize(g, z, r)
    out.figures["optimizer"] = {"method": "COBYLA", "evaluations": int(res.nfev),
                                "success": bool(res.success), "message": str(res.message),
                                "returned": "final iterate" if c_end.min() >= 0.0
                                else "best feasible evaluation"}
    return out

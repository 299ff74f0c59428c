"""Figures of a gait's periodic orbit, and the verification of a stored gait.

Reported per orbit: speed, step length, period, the optimised cost (actuator energy per step
length, ``int sum_j u_j^2 dt / L_step``), the cost of transport
``int sum_j |u_j dq_mj| dt / (m g L_step)`` with m the robot without the boom, the peak torque,
friction ratio and normal force at the stance toe, the swing toe's mid-step clearance and its
touchdown velocity, the impact impulse; and, for a stored gait, the fixed-point residual and
the eigenvalues of the map's Jacobian.
"""

from __future__ import annotations

import numpy as np

from robustwalk import layout as L
from robustwalk.bezier import phase, theta_of
from robustwalk.gait import constraints as C
from robustwalk.gait.record import Gait
from robustwalk.gait.robustness import robustness_figures
from robustwalk.gait.section import JACOBIAN_STEP, design_model, map_jacobian, poincare, section_of
from robustwalk.models import design as D

#: values of s at which the feedforward torques u*(s) of (5.6) are tabulated
FF_POINTS = 51


def orbit_figures(gait: Gait, tr) -> dict:
    """Speed, step length, period, costs and constraint figures of one recorded step (the
    private ``_s``, ``_u`` are the samples' phase and torques)."""
    model = design_model()
    period = tr.step_start_times[1]
    impact = next(e for e in tr.events if e["kind"] == "impact")
    step_length = impact["anchor"][0] - 0.0
    sel = tr.t < period
    t, q, dq, u, grf = tr.t[sel], tr.q[sel], tr.dq[sel], tr.u[sel], tr.grf[sel]
    dt = np.diff(np.append(t, period))
    energy = float(np.sum((u ** 2).sum(axis=1) * dt))
    rates = np.stack([dq[:, L.MLS], dq[:, L.MLA], dq[:, L.LEG_BLOCK + L.MLS],
                      dq[:, L.LEG_BLOCK + L.MLA]], axis=1)
    work = float(np.sum(np.abs(u * rates).sum(axis=1) * dt))
    mass = model.params.robot_mass
    mass = mass() if callable(mass) else mass
    cot = work / (mass * model.params.gravity * step_length)
    fn = grf[:, 1]
    ratio = np.abs(grf[:, 0]) / np.maximum(fn, 1e-9)
    # swing-toe height along the step
    chart = model.chart("left")
    idx = L.DESIGN_FROM_DETAILED
    heights, s_vals = [], []
    for k in range(len(t)):
        x = np.concatenate([q[k, idx], dq[k, idx]])
        p, _ = D.swing_toe(x, chart.P, chart.A, chart.c, np.zeros(2))
        heights.append(p[1])
        th = theta_of(q[k, L.LA], q[k, L.TORSO])
        s_vals.append(phase(th, gait.theta_plus, gait.theta_minus)[0])
    heights, s_vals = np.array(heights), np.array(s_vals)
    toe_v = D.swing_toe(x, chart.P, chart.A, chart.c, np.zeros(2))[1]  # last sample
    mid = (s_vals >= C.CLEARANCE_S[0]) & (s_vals <= C.CLEARANCE_S[1])
    return {
        "speed": step_length / period,
        "step_length": step_length,
        "period": period,
        "mean_hip_speed": float((q[-1, L.HIP_X] - q[0, L.HIP_X]) / t[-1]) if len(t) > 1 else 0.0,
        "energy_per_length": energy / step_length,
        "cost_of_transport": cot,
        "max_torque": float(np.abs(u).max()),
        "max_torque_per_motor": np.abs(u).max(axis=0).tolist(),
        "max_friction_ratio": float(ratio.max()),
        "min_normal_force": float(fn.min()),
        "min_mid_step_clearance": float(heights[mid].min()) if mid.any() else -1.0,
        "impulse": list(impact["impulse"]),
        "touchdown_velocity": [float(toe_v[0]), float(toe_v[1])],
        "max_stance_spring": float(q[:, L.BSP].max()),
        "torso_p2p_deg": float(np.degrees(q[:, L.TORSO].max() - q[:, L.TORSO].min())),
        "_s": s_vals, "_u": u,
    }


def tabulate_feedforward(fig: dict, n: int = FF_POINTS) -> np.ndarray:
    """u*(s) on n points of s in [0, 1] from the orbit's samples (for the PD law (5.6))."""
    s, u = fig["_s"], fig["_u"]
    order = np.argsort(s, kind="stable")
    s, u = s[order], u[order]
    grid = np.linspace(0.0, 1.0, n)
    return np.stack([np.interp(grid, s, u[:, j]) for j in range(4)])


def analyse(gait: Gait, h_jac: float = JACOBIAN_STEP) -> dict:
    """Fixed-point residual, eigenvalues and orbit figures of a gait as stored."""
    z = section_of(gait.fixed_point)
    z1, tr = poincare(gait, z, record=True)
    resid = float(np.max(np.abs(z1 - z)))
    J = map_jacobian(gait, z, h=h_jac)
    eig = np.linalg.eigvals(J)
    eig = eig[np.argsort(-np.abs(eig))]
    fig = orbit_figures(gait, tr)
    out = {k: v for k, v in fig.items() if not k.startswith("_")}
    out.update({"fixed_point_residual": resid, "spectral_radius": float(np.abs(eig).max()),
                "eigenvalues": [[float(e.real), float(e.imag)] for e in eig],
                "eigenvalue_moduli": np.abs(eig).tolist(), "jacobian_step": h_jac})
    out.update(robustness_figures(gait, gait.fixed_point))
    return out


def check(gait: Gait) -> dict:
    """Re-verify a gait: fixed-point residual, Jacobian eigenvalues, figures, constraints."""
    fig = analyse(gait)
    fig["constraints_satisfied"] = C.satisfied(fig)
    fig["constraint_margins"] = C.margins(fig)
    fig["stable"] = fig["spectral_radius"] < 1.0
    fig["law"] = gait.law
    return fig

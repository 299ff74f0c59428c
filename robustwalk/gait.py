"""The regular-walking gait: a periodic orbit of the design model under the ``rw`` controller,
found by Newton shooting on the Poincare map and optimised as in Sec. 5.1.1.

``python -m robustwalk.gait --check [--json [FILE]]`` re-verifies the stored gait (package data
``robustwalk/data/gait.json``); ``python -m robustwalk.gait --optimize [--out FILE]``
regenerates it.

Poincare section. The map is taken from one post-impact state to the next. After the impact
map (3.11) the new stance spring is at rest, ``q_Bsp_st = 0`` and ``dq_Bsp_st = 0``; the other
ten components are free (the old stance spring's deflection, set to rest by the impact, absorbs
the geometric condition that the new swing toe was on the ground). The section coordinates are

    z = (q_LA_st, q_mLS_st, q_LA_sw, q_mLS_sw, q_T, and their five rates).

P(z) simulates one step of the design model (1 ms zero-order hold, started on a sample) from
the post-impact state of z and returns the z of the next post-impact state.

Impact-compatible virtual constraints. For a candidate gait the first two Bezier coefficients
of each output and theta+/- are not free: they are set from the post-impact state so that the
outputs and their rates are zero right after impact (y = 0, dy = 0), and s runs exactly from 0
to 1 over the step,

    theta+ = theta(x+),  theta- = pi - q_LA_sw(x+) - q_T(x+)  (the pre-impact stance leg),
    alpha_i,0 = h_0,i(x+),  alpha_i,1 = alpha_i,0 + dh_0,i(x+) / (M s_dot(x+)),  M = 5.

So the fixed point solves F(z) = P(z; c(z)) - z = 0, with c(z) those coefficients; Newton
shooting with a forward-difference Jacobian and step halving. Stability is the Jacobian of
P(., c) with the coefficients frozen (the controller's parameters do not follow the state),
by central differences; its eigenvalues are stored.

Optimisation (Sec. 5.1.1). Decision variables: alpha_i,2..alpha_i,5 of the three outputs
(q_LA_sw, q_mLS_sw, q_T), 12 numbers. Cost: actuator energy per step length,
``J = (1/L_step) int sum_j u_j^2 dt`` (N^2 m^2 s / m). Constraints on the periodic orbit:
average speed L_step / T_step in [0.95, 1.05] m/s (the issue's 1.0 +/- 0.1, with margin);
stance-toe friction |F_t / F_n| <= 0.5 and F_n >= 20 N at every sample; every commanded motor
torque |u_j| <= 8 N m (the thesis reports up to about +/-10 N m; the controller saturates at
10); the swing toe at least 2 cm above the ground for s in [0.35, 0.65] (a 2 cm obstacle at
mid-step); a valid impact (positive vertical impulse, the old stance toe lifting off); a gentle
touchdown, the swing toe's velocity just before impact at most 0.3 m/s horizontally and
0.5 m/s downwards (a rigid impact does not care, the detailed model's compliant ground with
friction does: a toe landing at 2 m/s forward slides).
COBYLA (derivative-free, trust region: the map's kinks at sample instants and the failures of
far-off trial gaits upset gradient methods), the fixed point re-solved inside every evaluation.
"""

from __future__ import annotations

import json
import math
import sys
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from robustwalk import layout as L
from robustwalk.bezier import N_COEFF, bezier, phase
from robustwalk.controllers.regular import ALPHA_VC_RW, RegularWalking
from robustwalk.simulator import DesignModel, DesignState, SimOptions, simulate

GAIT_PATH = Path(__file__).parent / "data" / "gait.json"
SECTION = np.array([0, 1, 3, 4, 5, 6, 7, 9, 10, 11])  # indices of z in x (12)
SECTION_NAMES = ("q_LA_st", "q_mLS_st", "q_LA_sw", "q_mLS_sw", "q_T",
                 "dq_LA_st", "dq_mLS_st", "dq_LA_sw", "dq_mLS_sw", "dq_T")
OUTPUT_ROWS = (1, 2, 3)  # rows of alpha the rw controller uses
ROW_COORD = {0: L.S_MLS_ST, 1: L.S_LA_SW, 2: L.S_MLS_SW, 3: L.S_T}

# design limits of the optimisation (see the module docstring)
SPEED_RANGE = (0.95, 1.05)
FRICTION_LIMIT = 0.5
MIN_NORMAL_FORCE = 20.0
TORQUE_LIMIT = 8.0
CLEARANCE = 0.02
CLEARANCE_S = (0.35, 0.65)
TOUCHDOWN_VX = 0.3  # m/s, |horizontal swing-toe velocity| just before impact
TOUCHDOWN_VY = 0.5  # m/s, downward swing-toe velocity just before impact
FF_POINTS = 51


@dataclass
class Gait:
    """A gait: the rw controller's virtual constraints and the fixed point they walk."""

    theta_plus: float
    theta_minus: float
    alpha: np.ndarray  # (4, 6) rows (mLS_st, LA_sw, mLS_sw, T); row 0 is used by baseline only
    vc: tuple = ALPHA_VC_RW
    law: str = "ct"
    feedforward: np.ndarray = field(default_factory=lambda: np.zeros((4, 0)))
    fixed_point: np.ndarray = field(default_factory=lambda: np.zeros(12))
    figures: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        d = {"description": "regular-walking gait of the design model under the rw controller "
                            "(Sec. 7.1), impact-compatible Bezier virtual constraints, computed "
                            "torque; see robustwalk.gait",
             "theta_plus": float(self.theta_plus), "theta_minus": float(self.theta_minus),
             "alpha_rows": ["q_mLS_st (baseline only)", "q_LA_sw", "q_mLS_sw", "q_T"],
             "alpha": np.asarray(self.alpha).tolist(), "vc": list(self.vc), "law": self.law,
             "feedforward": np.asarray(self.feedforward).tolist(),
             "fixed_point": np.asarray(self.fixed_point).tolist(),
             "fixed_point_names": list(L.DESIGN_NAMES) + ["d" + n for n in L.DESIGN_NAMES]}
        d.update(self.figures)
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "Gait":
        known = {"theta_plus", "theta_minus", "alpha", "vc", "law", "feedforward", "fixed_point",
                 "description", "alpha_rows", "fixed_point_names"}
        ff = np.asarray(d.get("feedforward", []), float)
        return cls(theta_plus=float(d["theta_plus"]), theta_minus=float(d["theta_minus"]),
                   alpha=np.asarray(d["alpha"], float).reshape(4, N_COEFF),
                   vc=tuple(d.get("vc", ALPHA_VC_RW)), law=d.get("law", "ct"),
                   feedforward=ff.reshape(4, -1) if ff.size else np.zeros((4, 0)),
                   fixed_point=np.asarray(d.get("fixed_point", np.zeros(12)), float),
                   figures={k: v for k, v in d.items() if k not in known})

    def copy(self) -> "Gait":
        return Gait.from_dict(self.to_dict())

    @property
    def initial_state(self) -> DesignState:
        return DesignState(np.array(self.fixed_point, float))


def load_gait(path: str | Path | None = None) -> Gait:
    """The stored gait (package data) or one from ``path``."""
    p = Path(path) if path is not None else GAIT_PATH
    with open(p) as fh:
        return Gait.from_dict(json.load(fh))


# --------------------------------------------------------------------------------------------
# section and map
# --------------------------------------------------------------------------------------------

def state_from_section(z: np.ndarray) -> np.ndarray:
    x = np.zeros(12)
    x[SECTION] = z
    return x


def section_of(x: np.ndarray) -> np.ndarray:
    return np.asarray(x, float)[SECTION].copy()


def compatible(gait: Gait, x_plus: np.ndarray) -> Gait:
    """The gait with theta+/- and alpha_i,0..1 set from the post-impact state (see module)."""
    g = Gait(gait.theta_plus, gait.theta_minus, np.array(gait.alpha, float), gait.vc, gait.law,
             gait.feedforward, gait.fixed_point, dict(gait.figures))
    q, dq = x_plus[:6], x_plus[6:]
    th_p = math.pi - q[L.S_LA_ST] - q[L.S_T]
    th_m = math.pi - q[L.S_LA_SW] - q[L.S_T]
    sdot = -(dq[L.S_LA_ST] + dq[L.S_T]) / (th_m - th_p)
    g.theta_plus, g.theta_minus = th_p, th_m
    for r in OUTPUT_ROWS:
        j = ROW_COORD[r]
        g.alpha[r, 0] = q[j]
        g.alpha[r, 1] = q[j] + dq[j] / ((N_COEFF - 1) * sdot)
    return g


_MODEL = None


def design_model() -> DesignModel:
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


class StepFailed(Exception):
    pass


def poincare(gait: Gait, z: np.ndarray, record: bool = False):
    """P(z): the next post-impact section point, and the step's trajectory."""
    tr = one_step(gait, state_from_section(z), record=record)
    if tr.outcome != "completed" or tr.steps < 1:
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


JACOBIAN_STEP = 1e-5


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


# --------------------------------------------------------------------------------------------
# orbit figures and constraints
# --------------------------------------------------------------------------------------------

def orbit_figures(gait: Gait, tr) -> dict:
    """Speed, step length, period, costs and constraint margins of one recorded step."""
    from robustwalk.models import design as D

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
    heights, s_vals = [], []
    for k in range(len(t)):
        x = np.concatenate([q[k, [L.LA, L.MLS, L.BSP, 5 + L.LA, 5 + L.MLS, L.TORSO]],
                            dq[k, [L.LA, L.MLS, L.BSP, 5 + L.LA, 5 + L.MLS, L.TORSO]]])
        p, _ = D.swing_toe(x, chart.P, chart.A, chart.c, np.zeros(2))
        heights.append(p[1])
        th = math.pi - q[k, L.LA] - q[k, L.TORSO]
        s_vals.append(phase(th, gait.theta_plus, gait.theta_minus)[0])
    heights, s_vals = np.array(heights), np.array(s_vals)
    toe_v = D.swing_toe(x, chart.P, chart.A, chart.c, np.zeros(2))[1]  # last sample
    mid = (s_vals >= CLEARANCE_S[0]) & (s_vals <= CLEARANCE_S[1])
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


def fit_stance_row(tr, gait: Gait) -> np.ndarray:
    """Least-squares Bezier fit of q_mLS_st(s) along the orbit: row 0, for the baseline."""
    q = tr.q[:-1]
    s = np.array([phase(math.pi - a - b, gait.theta_plus, gait.theta_minus)[0]
                  for a, b in zip(q[:, L.LA], q[:, L.TORSO])])
    basis = np.stack([math.comb(5, k) * s ** k * (1 - s) ** (5 - k) for k in range(6)], axis=1)
    coef, *_ = np.linalg.lstsq(basis, q[:, L.MLS], rcond=None)
    return coef


# --------------------------------------------------------------------------------------------
# verification and optimisation
# --------------------------------------------------------------------------------------------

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
    return out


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
    g.figures["limits"] = {"speed_range": list(SPEED_RANGE), "friction_ratio": FRICTION_LIMIT,
                           "min_normal_force": MIN_NORMAL_FORCE, "torque_design": TORQUE_LIMIT,
                           "torque_saturation": 10.0, "clearance": CLEARANCE,
                           "clearance_s": list(CLEARANCE_S), "touchdown_vx": TOUCHDOWN_VX,
                           "touchdown_vy": TOUCHDOWN_VY}
    g.figures["cost_definitions"] = {
        "energy_per_length": "int sum_j u_j^2 dt / step_length (N^2 m^2 s/m), the optimised cost",
        "cost_of_transport": "int sum_j |u_j dq_mj| dt / (m_robot g step_length), m_robot = 57.66 kg"}
    return g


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
    if tr.outcome != "completed":
        raise StepFailed(f"hand gait fell: {tr.failure}")
    return tr.final_state.x


def detailed_start(gait: Gait, lift: float = 1.0e-3, ground_sink: float = 6.0e-4):
    """A detailed-model state (3.28) on the gait: the design model is walked from the fixed
    point until the new swing toe is ``lift`` above the ground (the design impact leaves it a
    few mm below, see ``models.design.advance``; a compliant ground would kick it), then mapped
    to the detailed model with the hip lowered by the stance toe's static ground penetration."""
    from robustwalk.models import design as D
    from robustwalk.simulator import design_to_detailed_state

    model = design_model()
    chart = model.chart("left")
    ctrl = RegularWalking(gait)
    state = DesignState(np.array(gait.fixed_point, float))
    t = 0.0
    for _ in range(100):
        p, _ = D.swing_toe(state.x, chart.P, chart.A, chart.c, state.anchor)
        if p[1] >= lift:
            break
        tr = simulate(model, ctrl, state, duration=1e-3, options=SimOptions(record=False))
        if tr.outcome != "completed" or tr.steps:
            raise StepFailed("could not lift the swing toe")
        state = tr.final_state
        t += 1e-3
    det = design_to_detailed_state(state, model)
    det.x[L.HIP_Y] -= ground_sink
    return det, t


FREE = [(r, k) for r in OUTPUT_ROWS for k in range(2, N_COEFF)]


def _with_free(gait: Gait, phi: np.ndarray) -> Gait:
    g = gait.copy()
    for v, (r, k) in zip(phi, FREE):
        g.alpha[r, k] = v
    return g


def optimize(gait: Gait | None = None, z0: np.ndarray | None = None, maxiter: int = 400,
             verbose: bool = True) -> Gait:
    """Sec. 5.1.1's parameter optimisation (see the module docstring)."""
    from scipy.optimize import minimize

    if gait is None:
        gait, x0 = hand_gait()
        x0 = settle(gait, x0)
        z0 = section_of(x0)
    z0 = np.array(z0, float)
    z_star, res, J = fixed_point(gait, z0, verbose=verbose)
    phi0 = np.array([gait.alpha[r, k] for r, k in FREE])
    scale = np.array([0.1 if r in (1, 3) else 3.0 for r, _ in FREE])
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
            cache["z"], cache["J"] = z, Jn
            cons = np.array([
                fig["speed"] - SPEED_RANGE[0], SPEED_RANGE[1] - fig["speed"],
                FRICTION_LIMIT - fig["max_friction_ratio"],
                (fig["min_normal_force"] - MIN_NORMAL_FORCE) / 100.0,
                TORQUE_LIMIT - fig["max_torque"],
                (fig["min_mid_step_clearance"] - CLEARANCE) * 10.0,
                fig["impulse"][1] / 10.0,
                TOUCHDOWN_VX - abs(fig["touchdown_velocity"][0]),
                TOUCHDOWN_VY + fig["touchdown_velocity"][1],
            ])
            out = (fig["energy_per_length"], cons)
            fixed_points[key] = z
            if cons.min() >= 0.0 and out[0] < best["J"]:
                best["J"], best["xi"] = out[0], np.array(xi, float)
        except (StepFailed, np.linalg.LinAlgError, StopIteration):
            out = (1e3, -10.0 * np.ones(9))  # worse than any real violation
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
    xi_start, rhobeg, nfev = np.zeros(len(phi0)), 0.5, 0
    for _round in range(3):
        res = minimize(lambda xi: evaluate(xi)[0] / 10.0, xi_start, method="COBYLA",
                       constraints=[{"type": "ineq", "fun": lambda xi: evaluate(xi)[1]}],
                       bounds=[(-5.0, 5.0)] * len(phi0),
                       options={"maxiter": maxiter, "rhobeg": rhobeg, "tol": 1e-4},
                       callback=callback)
        nfev += int(res.nfev)
        if evaluate(res.x)[1].min() >= 0.0:
            break
        xi_start, rhobeg = np.array(res.x, float), 0.5 * rhobeg
    res.nfev = nfev
    # COBYLA may stop slightly outside the feasible set; the answer is then the best feasible
    # design it evaluated (every evaluation solved its own periodic orbit).
    xi = np.array(res.x, float)
    f_end, c_end = evaluate(xi)
    if c_end.min() < 0.0:
        if best["xi"] is None:
            raise StepFailed("the optimiser found no design that meets every constraint")
        xi = best["xi"]
    g = _with_free(gait, phi0 + scale * xi)
    z, r, _ = fixed_point(g, fixed_points[tuple(np.round(xi, 12))], tol=1e-12, verbose=verbose)
    out = finalize(g, z, r)
    out.figures["optimizer"] = {"method": "COBYLA", "evaluations": int(res.nfev),
                                "success": bool(res.success), "message": str(res.message),
                                "returned": "final iterate" if c_end.min() >= 0.0
                                else "best feasible evaluation"}
    return out


def check(gait: Gait | None = None) -> dict:
    """Re-verify a gait: fixed-point residual, Jacobian eigenvalues, figures, constraints."""
    gait = gait if gait is not None else load_gait()
    fig = analyse(gait)
    fig["constraints_satisfied"] = bool(
        SPEED_RANGE[0] - 1e-9 <= fig["speed"] <= SPEED_RANGE[1] + 1e-9
        and fig["max_friction_ratio"] <= FRICTION_LIMIT + 1e-6
        and fig["min_normal_force"] >= MIN_NORMAL_FORCE - 1e-6
        and fig["max_torque"] <= TORQUE_LIMIT + 1e-6
        and fig["min_mid_step_clearance"] >= CLEARANCE - 1e-6
        and fig["impulse"][1] > 0.0
        and abs(fig["touchdown_velocity"][0]) <= TOUCHDOWN_VX + 1e-6
        and -fig["touchdown_velocity"][1] <= TOUCHDOWN_VY + 1e-6)
    fig["stable"] = fig["spectral_radius"] < 1.0
    fig["law"] = gait.law
    return fig


def main(argv=None) -> int:
    from lmi.cli import UsageError, emit_json, make_parser, run_cli, write_json

    parser = make_parser("python -m robustwalk.gait",
                         "Verify (--check) or regenerate (--optimize) the stored gait.")
    grp = parser.add_mutually_exclusive_group(required=True)
    grp.add_argument("--check", action="store_true", help="re-verify the stored gait")
    grp.add_argument("--optimize", action="store_true", help="regenerate the gait")
    parser.add_argument("--gait", metavar="FILE", default=None,
                        help="gait file to check (default: the package's)")
    parser.add_argument("--out", metavar="FILE", default=None,
                        help="--optimize: where to write the gait (default: the package data)")
    parser.add_argument("--maxiter", type=int, default=400,
                        help="--optimize: COBYLA function evaluations")
    parser.add_argument("--json", nargs="?", const="-", default=None, metavar="FILE",
                        help="write one JSON object to stdout, or to FILE")

    def body(args) -> int:
        if args.maxiter < 0:
            raise UsageError("--maxiter must be >= 0")
        if args.check:
            if args.gait is not None and not Path(args.gait).is_file():
                raise UsageError(f"gait file not found: {args.gait}")
            try:
                gait = load_gait(args.gait)
            except (json.JSONDecodeError, KeyError, ValueError) as exc:
                raise UsageError(f"bad gait file {args.gait}: {exc}")
            result = check(gait)
        else:
            g = optimize(maxiter=args.maxiter, verbose=True)
            write_json(args.out or GAIT_PATH, g.to_dict())
            result = dict(g.figures)
            result["written"] = str(args.out or GAIT_PATH)
        if args.json is not None:
            emit_json(result, args.json)
        else:
            for k in ("speed", "step_length", "period", "cost_of_transport", "energy_per_length",
                      "spectral_radius", "fixed_point_residual", "max_torque",
                      "max_friction_ratio", "min_normal_force", "min_mid_step_clearance"):
                print(f"{k:24s} {result[k]:.6g}")
            print("eigenvalue moduli       ", " ".join(f"{m:.4f}" for m in result["eigenvalue_moduli"]))
        return 0

    return run_cli(parser, body, argv)


if __name__ == "__main__":
    raise SystemExit(main())

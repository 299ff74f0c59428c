"""The step-down controller's optimisation on the design model, Sec. 5.2.3, (5.9)-(5.14).

``python -m robustwalk.reflexes.optimise_step_down --write`` (the command,
``reflexes.optimise_step_down``) regenerates package data ``robustwalk/data/step_down.json``;
``--check`` re-evaluates the stored Theta^SD.

Protocol (Fig. 5.5). The robot is at the rw gait's fixed point (post-impact, t0) on the
platform; the riser stands midway between the toes (``gait.robustness``), H = -0.20 m below.
rw walks the step [t0, t1): its swing toe lands on the lower tread at t1, the impact that
reveals the drop. x_s(t1) does not depend on Theta^SD, so it is computed once. The step-down
controller (``controllers.step_down``) walks [t1, t2], t2 the impact that ends the next step,
by the reflex designs' rule (``reflexes.surface``): on S^H alone (the lower tread, no
platform to scuff), the landing spring free at t1's impact, (5.11)-(5.12) read after the
post-impact transient. rw takes over after t2 (the measured walks).

``--protocol detailed-landing`` (:func:`detailed_drop`) takes x_s(t1) from the detailed model's
rw landing instead, as Sec. 6.2.1 does for RC (the step itself still on the design model);
``--protocol detailed`` walks the whole design on the detailed model over a scenario set
(``reflexes.detailed_protocol``).

Objective (5.9): J = max q_T - min q_T over the samples of [t1, t2] (rad; reported in deg).
Constraints, each a margin >= 0 when met (SI units; COBYLA sees margin / unit):

* (5.10) p_2^h(t2) > 0: the swing toe ahead of the stance toe at t2 (m);
* (5.11) max |F_1^T / F_1^N| < mu_s = 0.5 over [t1, t2] after the post-impact transient
  (stance toe; a sample with F_N <= 0 counts as ratio :data:`RATIO_CAP`);
* (5.12) min F_1^N > C = 200 N over the same samples;
* (5.13) s(t2) > 1 - delta, delta = 0.05 (s unclipped, (5.4), at the last sample before the
  impact);
* (5.14) max |dq_T| < gamma = 250 deg/s over [t1, t2];
* ours: the step ends in an impact (``completed``, margin 0 or -1): a walk that falls
  measures the rest on its samples until the fall.

Strict inequalities are met as >= 0 margins (the rounding is far below any figure's scale).

Optimiser: COBYLA (derivative-free, as the gait's; the thesis used fmincon), from a start
(``--start rw``: rw's values; ``thesis``: (5.15) as printed), with a bounded evaluation
budget; the best feasible point evaluated is kept, else the least infeasible one (and the
file says ``feasible: false``). No constraint is loosened.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass

import numpy as np

from robustwalk import layout as L
from robustwalk.bezier import theta_of
from robustwalk.controllers.outputs import design_state
from robustwalk.controllers.regular import RegularWalking
from robustwalk.controllers.step_down import THETA_THESIS, StepDown, ThetaSD
from robustwalk.gait.record import Gait, load_gait
from robustwalk.gait.robustness import midway_riser
from robustwalk.gait.section import design_model
from robustwalk.reflexes.theta_search import (STARTS, cobyla_search, constraint_report,
                                          optimise_from_starts, margins_of, scaled_margins_of,
                                          start_of)
from robustwalk.models import design as D
from robustwalk.reflexes import surface
from robustwalk.simulator import DesignState, SimOptions, simulate
from robustwalk.terrain import step
from robustwalk.simulator.outcomes import Outcome

# --- the settings of Sec. 5.2.3 -----------------------------------------------------------------
H = -0.20  # m, the step-down
GAMMA_QT = math.radians(250.0)  # rad/s (250 deg/s), (5.14)
C_MIN = 200.0  # N, (5.12)
DELTA = 0.05  # (5.13)
MU_S = 0.5  # (5.11)
#: the friction figure of a sample whose stance toe is not pressed on the ground (F_N <= 0)
RATIO_CAP = 10.0
#: the simulation of [t0, t1] (rw's own step): friction limit off, the unloading test on
APPROACH_OPTIONS = SimOptions(friction_limit=math.inf)


def step_constraints(mu_s: float, c_min: float, delta: float, gamma_qt: float) -> tuple:
    """(5.10)-(5.14) on the figures of :func:`step_figures`, with the settings ``mu_s``,
    ``c_min`` (N), ``delta`` and ``gamma_qt`` (rad/s) (Sec. 5.2.3's here, Sec. 6.2.1's for
    RC): rows (name, equation, margin of the figures, unit COBYLA sees)."""
    return (
        ("swing_toe_ahead", "(5.10)", lambda f: f["p2h_t2"], 0.1),
        ("friction", "(5.11)", lambda f: mu_s - f["max_friction_ratio"], 0.1),
        ("normal_force", "(5.12)", lambda f: f["min_normal_force"] - c_min, 100.0),
        ("no_premature_impact", "(5.13)", lambda f: f["s_t2"] - (1.0 - delta), 0.05),
        ("torso_rate", "(5.14)", lambda f: gamma_qt - f["max_torso_rate"], 1.0),
        ("no_added_unloading", "ours", lambda f: min(f["added_unloading_margin"], 1e3), 100.0),
    )


#: (name, equation, margin of the figures, unit COBYLA sees)
CONSTRAINTS = step_constraints(MU_S, C_MIN, DELTA, GAMMA_QT) + (
    ("completed", "ours", lambda f: 0.0 if f["completed"] else -1.0, 1.0),
)


def settings() -> dict:
    return {"H": H, "gamma_qT_deg_s": 250.0, "C": C_MIN, "delta": DELTA, "mu_s": MU_S,
            "riser": "midway between the toes at the fixed point (gait.robustness)",
            "model": "design", "law": "the gait's (computed torque)",
            "friction_limit": "off ((5.11) is a constraint)", **surface_settings()}


def surface_settings() -> dict:
    """The rule of ``reflexes.surface``, as the stored files state it."""
    return {"walked_on": "S^H alone (terrain.flat at the landing tread)",
            "landing_spring": surface.LANDING_SPRING,
            "transient": "leading samples no stance torque in +/-u_max could load to C",
            "u_max_N_m": surface.U_MAX}


#: where x_s(t1) comes from: "design" (rw on the design model from the fixed point, Fig. 5.5)
#: or "detailed-landing" (:func:`detailed_drop`)
PROTOCOLS = ("design", "detailed-landing")


@dataclass
class Drop:
    """The walk [t0, t1] under rw, and what it leaves at t1."""

    terrain: object  # the walk to t1
    riser_x: float
    t1_state: DesignState  # post-impact state at t1 (on the lower tread)
    t1: float
    trajectory: object
    protocol: str = "design"
    height: float = H  # m, the lower tread: S^H of [t1, t2]


def drop(gait: Gait, height: float = H) -> Drop:
    """rw from the fixed point to the impact on the tread ``height`` lower (t1), the impact by
    the reflex rule (``reflexes.surface``)."""
    x_plus = np.array(gait.fixed_point, float)
    model = surface.reflex_model()
    riser = midway_riser(x_plus)
    ground = step(height, at=riser)
    tr = simulate(model, RegularWalking(gait), DesignState(x_plus, np.zeros(2)), terrain=ground,
                  steps=1, options=APPROACH_OPTIONS)
    if tr.outcome != Outcome.COMPLETED or float(tr.final_state.anchor[1]) != height:
        raise RuntimeError(f"rw did not reach the lower tread: {tr.outcome} {tr.failure}")
    return Drop(ground, riser, tr.final_state, float(tr.t[-1]), tr, height=height)


def detailed_drop(gait: Gait, height: float = H, steps_before: int = 3) -> Drop:
    """x_s(t1) from the detailed model, as Sec. 6.2.1 takes x_s(t1^RC) "from the detailed model
    simulation data": rw (the detailed model's: law (5.6), (A), the 7.3 modifications) walks
    from the gait onto ``step(height)`` (riser at ``terrain.FIRST_RISER_X``, the measured
    walks' terrain) until its toe lands on the lower tread. The last 1 ms reading before that
    touchdown, relabelled (3.27), is read as a design state by (3.28) (``models.detailed
    .to_design``: cable stretch, the spring pulley's rate and the ground's deflection dropped,
    the stance toe pinned where it is), and the impact of the reflex rule
    (``reflexes.surface.landing``) maps it to the post-impact state on the lower tread. Why the
    impact map and not a later reading: the compliant landing has no instant at which it is over
    (the toe bounces for about 65 ms, ``robustwalk.impact_intensity``), while the design model's
    SD step must start from a post-impact state with the new stance toe pinned."""
    from robustwalk.controllers.registry import make_controller
    from robustwalk.kinematics import height_change_estimate
    from robustwalk.gait.start import detailed_start
    from robustwalk.kinematics import toe_position
    from robustwalk.simulator import DetailedModel
    from robustwalk.terrain import FIRST_RISER_X

    ground = step(height, at=FIRST_RISER_X)
    start, _ = detailed_start(gait, ground)
    tr = simulate(DetailedModel(), make_controller("rw", gait, model="detailed"), start,
                  terrain=ground, steps=steps_before)
    k = next((k for k, r in enumerate(tr.step_start_readings)
              if k > 0 and height_change_estimate(r.q, None, r.stance) < -0.05), None)
    if k is None:
        raise RuntimeError(f"rw on the detailed model did not land on the lower tread in "
                           f"{steps_before} steps ({tr.outcome} {tr.failure})")
    t_td = max(e["t"] for e in tr.events
               if e["kind"] == "touchdown" and e["t"] <= tr.step_start_times[k])
    i = int(np.searchsorted(tr.t, t_td)) - 1  # the last reading before the touchdown
    stance = "left" if tr.stance[i] == 0 else "right"
    q, dq = np.ascontiguousarray(tr.q[i]), np.ascontiguousarray(tr.dq[i])
    anchor = np.asarray(toe_position(q, surface.reflex_model().chart(stance).P, 0), float)
    st, _ = surface.landing(L.to_design(q, dq), stance, anchor, height)
    return Drop(ground, FIRST_RISER_X, st, float(tr.t[i]), tr, protocol="detailed-landing",
                height=height)


def make_drop(gait: Gait, protocol: str = "design", height: float = H) -> Drop:
    """x_s(t1) by ``protocol`` (:data:`PROTOCOLS`)."""
    if protocol == "design":
        return drop(gait, height)
    if protocol == "detailed-landing":
        return detailed_drop(gait, height)
    raise ValueError(f"unknown protocol {protocol!r}: expected one of {', '.join(PROTOCOLS)}")


def step_figures(gait: Gait, tr, c_min: float, k: int = 0) -> dict:
    """The figures of (5.9)-(5.14) on step ``k`` of a design-model trajectory; (5.11)-(5.12)
    on the samples after the impact's transient for the bound ``c_min`` (N) of (5.12)
    (``reflexes.surface``, rule 3)."""
    n = len(tr.t) - 1  # the run's final record carries no force
    sel = np.flatnonzero(tr.step[:n] == k)
    n_transient, unloading = surface.transient(tr, sel, c_min)
    loaded = sel[n_transient:]  # (5.11)-(5.12) where they can be met (reflexes.surface)
    fx, fn = tr.grf[loaded, 0], tr.grf[loaded, 1]
    ratio = np.where(fn > 0.0, np.abs(fx) / np.where(fn > 0.0, fn, 1.0), RATIO_CAP)
    qt, dqt = tr.q[sel, L.TORSO], tr.dq[sel, L.TORSO]
    completed = tr.steps > k
    last = sel[-1]
    th = theta_of(tr.q[last, L.LA], tr.q[last, L.TORSO])
    s_t2 = (th - gait.theta_plus) / (gait.theta_minus - gait.theta_plus)
    start = tr.step_start_states[k]
    if completed:
        p2h = float(tr.step_start_states[k + 1].anchor[0] - start.anchor[0])
    else:
        chart = design_model().chart(start.stance)
        p, _ = D.swing_toe(design_state(tr.q[last], tr.dq[last]), chart.P, chart.A, chart.c,
                           start.anchor)
        p2h = float(p[0] - start.anchor[0])
    return {"J_rad": float(qt.max() - qt.min()), "torso_p2p_deg": math.degrees(qt.max() - qt.min()),
            "max_friction_ratio": float(min(ratio.max(), RATIO_CAP)),
            "min_normal_force": float(fn.min()), "max_torso_rate": float(np.abs(dqt).max()),
            "max_torso_rate_deg_s": math.degrees(float(np.abs(dqt).max())),
            "s_t2": float(s_t2), "p2h_t2": p2h, "completed": bool(completed),
            "duration": float(tr.t[last] - tr.step_start_times[k]),
            "transient_samples": n_transient,
            "added_unloading_margin": unloading,
            "failure": None if completed else tr.failure}


def margins(fig: dict) -> dict:
    return margins_of(fig, CONSTRAINTS)


def feasible(fig: dict) -> bool:
    return all(v >= 0.0 for v in margins(fig).values())


def evaluate(gait: Gait, theta: ThetaSD, d: Drop, record: bool = True) -> tuple[dict, object]:
    """Walk [t1, t2] with Theta^SD from x_s(t1); the figures and the trajectory."""
    tr = surface.walk_step(StepDown(gait, theta), d.t1_state, d.height)
    return step_figures(gait, tr, C_MIN), tr


def scaled_margins(fig: dict) -> np.ndarray:
    return scaled_margins_of(fig, CONSTRAINTS)


#: default evaluation budget per start (an evaluation is about 1 ms; see the module docstring)
MAXFEV = 300
#: COBYLA's initial trust region, per component of Theta^SD: 0.1 rad on the torso
#: coefficients, 0.5 N m/rad, 0.05 N m s/rad, 0.5 rad
RHOBEG_SCALE = np.array([0.1, 0.1, 0.1, 0.1, 0.5, 0.05, 0.5])


def start_theta(gait: Gait, name: str) -> ThetaSD:
    """The start ``name`` of :data:`STARTS`: rw's values or (5.15)."""
    return start_of(gait, name, THETA_THESIS)


def optimise_from(gait: Gait, start: ThetaSD, maxfev: int = MAXFEV, d: Drop | None = None) -> dict:
    """COBYLA on (5.9)-(5.14) from ``start`` (``reflexes.theta_search``: variables scaled by
    :data:`RHOBEG_SCALE`, so rhobeg = 1; k_vc, k_vd >= 0, a shock absorber). The best feasible
    point evaluated, else the least infeasible (largest smallest scaled margin; ties keep the
    earliest, the start)."""
    d = d if d is not None else drop(gait)
    found = cobyla_search(start, lambda th: evaluate(gait, th, d)[0], scaled_margins,
                          RHOBEG_SCALE, maxfev)
    return found.result(distinct_outcomes=len({json.dumps(f, sort_keys=True)
                                               for f in found.evaluated}))


def report(gait: Gait, theta: ThetaSD, d: Drop | None = None) -> dict:
    """Theta^SD's objective and every constraint's value and margin."""
    d = d if d is not None else drop(gait)
    return constraint_report(evaluate(gait, theta, d)[0], CONSTRAINTS)


def optimise(gait: Gait | None = None, maxfev: int = MAXFEV, starts=STARTS,
           protocol: str = "design") -> dict:
    """Every start optimised from x_s(t1) by ``protocol``; the best result, with each start's,
    as stored."""
    gait = gait if gait is not None else load_gait()
    d = make_drop(gait, protocol)
    kept, runs = optimise_from_starts(gait, starts, THETA_THESIS,
                                      lambda th0: optimise_from(gait, th0, maxfev, d),
                                      lambda th: evaluate(gait, th, d)[0], CONSTRAINTS, maxfev)
    return {"description": "Theta^SD (5.8) of the step-down controller, optimised on the design "
                           "model, Sec. 5.2.3 (robustwalk.reflexes.theta_sd)",
            "command": "python -m robustwalk.reflexes.optimise_step_down --write",
            "settings": {**settings(), "protocol": protocol},
            **kept, **runs,
            "t1": {"time": d.t1, "state": d.t1_state.x.tolist(),
                   "anchor": d.t1_state.anchor.tolist(), "riser_x": d.riser_x},
            "thesis_theta": THETA_THESIS.to_dict()}

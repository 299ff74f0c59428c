"""The step-up controller's optimisation on the design model (Sec. 6.1, (6.1)-(6.2) with the
objective and constraints (5.9)-(5.14) of Sec. 5.2.3).

``python -m robustwalk.reflexes.optimise_step_up --write`` regenerates package data
``robustwalk/data/step_up.json``; ``--check`` re-evaluates the stored Theta^SU.

Protocol (Fig. 6.1). The robot starts at t0 on rw's periodic orbit (the gait's fixed point,
stance toe at x = 0); a riser H = 0.10 m high stands midway between the toes, so the step
[t0, t1] lands on the tread. Over [t0, t1] rw with the swing-leg modification that clears a
10 cm obstacle (``controllers.step_up.StepUpApproach``), the impact at t1 by the reflex rule
(``reflexes.surface``); x_s(t1) does not depend on Theta^SU, so it is computed once
(:func:`approach`). Over [t1, t2] SU with Theta^SU and our (6.4) swing rows
(``controllers.step_up.StepUp``), walked by the rule of ``reflexes.surface``: on S^H alone
(the upper tread; the swing toe starts on the lower one and lands on S^H once it has risen
above it), (5.11)-(5.12) read after the post-impact transient. t2 is the impact that ends
the step. Over the samples of [t1, t2] (``reflexes.theta_sd.step_figures``):

* (5.9)  J = max q_T - min q_T (reported in deg);
* (5.10) p_2^h(t2) > 0; (5.11) max |F_1^T / F_1^N| < mu_s = 0.5; (5.12) min F_1^N > C = 200 N;
* (5.13) s(t2) > 1 - delta, delta = 0.07 (Sec. 6.1's value);
* (5.14) max |dq_T| < gamma_qT = 180 deg/s (Sec. 6.1's value);
* (6.2)  q_LS_st(t2) < 5 deg;
* ours: the step ends in an impact (``completed``).

Optimiser: ``reflexes.theta_search`` (COBYLA from rw's values and from (6.3), the best run
kept; no constraint loosened), as the step-down and recovery designs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from robustwalk import layout as L
from robustwalk.controllers.regular import RegularWalking
from robustwalk.controllers.step_up import THETA_SU_THESIS, StepUp, StepUpApproach, ThetaSU
from robustwalk.gait.record import Gait, load_gait
from robustwalk.gait.robustness import midway_riser
from robustwalk.reflexes import surface
from robustwalk.reflexes.theta_sd import APPROACH_OPTIONS, step_constraints, step_figures
from robustwalk.reflexes.theta_search import (STARTS, cobyla_search, constraint_report,
                                              optimise_from_starts, margins_of,
                                              scaled_margins_of)
from robustwalk.simulator import DesignState, simulate
from robustwalk.terrain import step
from robustwalk.simulator.outcomes import Outcome

#: Sec. 6.1's settings
HEIGHT = 0.10  # m, H
DELTA = 0.07  # (5.13)
GAMMA_QT = math.radians(180.0)  # rad/s, (5.14)
MIN_NORMAL = 200.0  # N, C of (5.12)
MU_S = 0.5  # (5.11)
QLS_END_MAX = math.radians(5.0)  # rad, (6.2)
#: the command that regenerates the stored optimum
COMMAND = "python -m robustwalk.reflexes.optimise_step_up --write"

#: (name, equation, margin of the figures, unit COBYLA sees)
CONSTRAINTS = step_constraints(MU_S, MIN_NORMAL, DELTA, GAMMA_QT) + (
    ("stance_leg_shape_end", "(6.2)", lambda f: QLS_END_MAX - f["qLS_st_t2"],
     math.radians(5.0)),
    ("completed", "ours", lambda f: 0.0 if f["completed"] else -1.0, 1.0),
)
#: default evaluation budget per start (an evaluation is one design-model step, a few ms)
MAXFEV = 300
#: COBYLA's initial trust region per component of Theta^SU (the compliance's, as Theta^SD's)
RHOBEG_SCALE = np.array([0.5, 0.05, 0.5])


@dataclass
class Approach:
    """The walk [t0, t1] onto the tread and what it leaves at t1 (``t1`` None: it did not
    land on the tread)."""

    trajectory: object
    riser_x: float
    height: float
    t1: DesignState | None

    @property
    def failure_kind(self) -> str | None:
        """The terminal event that ended the walk before the tread (None: it landed)."""
        if self.t1 is not None:
            return None
        ev = next((e for e in self.trajectory.events if e.get("terminal")), None)
        return ev["kind"] if ev is not None else str(self.trajectory.outcome)


def approach(gait: Gait, height: float = HEIGHT, *, modified: bool = True) -> Approach:
    """rw (with the approach row unless ``modified=False``) from the fixed point onto a riser
    ``height`` high midway between the toes, to the impact on the tread (t1)."""
    x_plus = np.array(gait.fixed_point, float)
    model = surface.reflex_model()
    riser = midway_riser(x_plus)
    ctrl = StepUpApproach(gait) if modified else RegularWalking(gait)
    tr = simulate(model, ctrl, DesignState(x_plus, np.zeros(2)), terrain=step(height, at=riser),
                  steps=1, options=APPROACH_OPTIONS)
    on_tread = tr.outcome == Outcome.COMPLETED and float(tr.final_state.anchor[1]) == height
    return Approach(tr, riser, float(height), tr.final_state if on_tread else None)


def su_figures(gait: Gait, tr) -> dict:
    """The figures of (5.9)-(5.14) (``theta_sd.step_figures``) and (6.2) of the SU step."""
    f = step_figures(gait, tr, MIN_NORMAL, 0)
    n = len(tr.t) - 1
    last = np.flatnonzero(tr.step[:n] == 0)[-1]
    f["qLS_st_t2"] = float(tr.q[last, L.LS])
    f["qLS_st_t2_deg"] = math.degrees(f["qLS_st_t2"])
    return f


def evaluate(gait: Gait, theta: ThetaSU | None, a: Approach, *,
             swing_modification: bool = True) -> tuple[dict, object]:
    """Walk [t1, t2] with Theta^SU from x_s(t1) (rw with ``theta=None``); the figures and the
    trajectory."""
    if a.t1 is None:
        raise ValueError(f"the approach did not land on the tread: {a.failure_kind}")
    ctrl = (StepUp(gait, theta, swing_modification=swing_modification)
            if theta is not None else RegularWalking(gait))
    tr = surface.walk_step(ctrl, a.t1, a.height)
    return su_figures(gait, tr), tr


def margins(fig: dict) -> dict:
    return margins_of(fig, CONSTRAINTS)


def scaled_margins(fig: dict) -> np.ndarray:
    return scaled_margins_of(fig, CONSTRAINTS)


def optimise_from(gait: Gait, start: ThetaSU, a: Approach, maxfev: int = MAXFEV) -> dict:
    """COBYLA on (5.9)-(5.14), (6.2) from ``start`` (``reflexes.theta_search``)."""
    return cobyla_search(start, lambda th: evaluate(gait, th, a)[0], scaled_margins,
                         RHOBEG_SCALE, maxfev).result()


def report(gait: Gait, theta: ThetaSU, a: Approach | None = None) -> dict:
    """Theta^SU's objective and every constraint's value and margin."""
    a = a if a is not None else approach(gait)
    return constraint_report(evaluate(gait, theta, a)[0], CONSTRAINTS)


def settings() -> dict:
    return {"height": HEIGHT, "delta": DELTA, "gamma_qT_deg_s": 180.0, "C": MIN_NORMAL,
            "mu_s": MU_S, "qLS_st_end_max_deg": 5.0, "model": "design",
            "riser": "midway between the toes at the fixed point (gait.robustness)",
            "approach": "rw with the approach row (controllers.step_up.StepUpApproach)",
            "friction_limit": "off ((5.11) is a constraint)",
            "walked_on": "S^H alone (terrain.flat at the upper tread)",
            "landing_spring": surface.LANDING_SPRING,
            "transient": "leading samples no stance torque in +/-u_max could load to C",
            "u_max_N_m": surface.U_MAX}


def optimise(gait: Gait | None = None, maxfev: int = MAXFEV, starts=STARTS) -> dict:
    """Every start optimised from x_s(t1); the best result, with each start's, as stored."""
    gait = gait if gait is not None else load_gait()
    a = approach(gait)
    if a.t1 is None:
        raise RuntimeError(f"the approach did not land on the tread: {a.failure_kind}")
    kept, runs = optimise_from_starts(gait, starts, THETA_SU_THESIS,
                                      lambda th0: optimise_from(gait, th0, a, maxfev),
                                      lambda th: evaluate(gait, th, a)[0], CONSTRAINTS, maxfev)
    rw_fig, _ = evaluate(gait, None, a)
    return {"description": "Theta^SU (6.1) of the step-up controller, optimised on the design "
                           "model for H = 0.10 m, Sec. 6.1 (robustwalk.reflexes.theta_su)",
            "command": COMMAND, "settings": settings(), **kept,
            "rw_report": {"figures": rw_fig, "margins": margins(rw_fig)}, **runs,
            "t1": {"state": a.t1.x.tolist(), "anchor": a.t1.anchor.tolist(),
                   "stance": a.t1.stance, "riser_x": a.riser_x},
            "thesis_theta": THETA_SU_THESIS.to_dict()}

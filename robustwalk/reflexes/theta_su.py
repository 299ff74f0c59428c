"""The step-up controller's optimisation on the design model (Sec. 6.1, (6.1)-(6.2) with the
objective and constraints (5.9)-(5.14) of Sec. 5.2.3).

It lives in the gait layer: it runs the simulator, which the controllers may not import
(``tests/test_layering.py``). Regenerate ``robustwalk/data/step_up.json`` with
``python -m robustwalk.gait --step-up --overwrite-packaged`` (or ``--out FILE``).

The protocol (Fig. 6.1). The robot starts at t0 on rw's periodic orbit (the gait's fixed
point, stance toe at x = 0); a riser H = 0.10 m high stands midway between the toes
(``gait.robustness.height_change_walk``'s default), so the step [t0, t1] lands on the tread.
Over [t0, t1] rw with the swing-leg modification that clears a 10 cm obstacle
(``controllers.step_up.StepUpApproach``); at t1 (the impact on the tread) SU with Theta^SU
and our (6.4) swing rows (``controllers.step_up.StepUp``); t2 is the impact that ends that
step. Over the samples of [t1, t2] (the post-impact instant at t1 included, the pre-impact
state at t2 the last):

* (5.9)  J = max q_T - min q_T (reported in deg, minimised in deg);
* (5.10) p_2^h(t2) > 0: the swing toe ahead of the stance toe at the end of the step
  (horizontal, m);
* (5.11) max |F_1^T / F_1^N| < mu_s = 0.5 (stance toe);
* (5.12) min F_1^N > C = 200 N;
* (5.13) s(t2) > 1 - delta, delta = 0.07 (Sec. 6.1's value);
* (5.14) max |dq_T| < gamma_qT = 180 deg/s (Sec. 6.1's value), over [t1, t2];
* (6.2)  q_LS_st(t2) < 5 deg.

A walk that ends before t2 (a fall) is scored on the samples it walked, with (5.13) and (5.10)
at its last sample, and the extra margin ``reached_t2`` = -1 (else +1), so it is never
feasible. COBYLA (scipy) minimises J over Theta^SU, each constraint's margin divided by its
unit so that all are of order one, from the thesis's (6.3), with a bounded number of
evaluations; the best feasible point is stored, or, when none is feasible, the point of least
total violation, marked ``feasible: false``. No limit is loosened.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
import time
from pathlib import Path

import numpy as np
from scipy.optimize import minimize

from robustwalk import layout as L
from robustwalk.controllers.outputs import design_state
from robustwalk.controllers.regular import RegularWalking
from robustwalk.controllers.step_up import (STEP_UP_PATH, THETA_RW, THETA_SU_THESIS, StepUp,
                                            StepUpApproach, SwitchAtStep, ThetaSU)
from robustwalk.gait.record import Gait
from robustwalk.gait.robustness import height_change_walk
from robustwalk.gait.section import design_model
from robustwalk.models import design as D
from robustwalk.simulator.outcomes import Outcome

#: Sec. 6.1's settings
HEIGHT = 0.10  # m, H
DELTA = 0.07  # (5.13)
GAMMA_QT = math.radians(180.0)  # rad/s, (5.14)
MIN_NORMAL = 200.0  # N, C of (5.12)
MU_S = 0.5  # (5.11)
QLS_END_MAX = math.radians(5.0)  # rad, (6.2)
#: COBYLA's evaluation budget (one evaluation is one design-model walk of two steps, about
#: 6 ms) and its first trust radius in the scaled variables
MAXFEV = 1500
RHOBEG = 0.2
#: the command that regenerates the stored optimum
COMMAND = "python -m robustwalk.gait --step-up --overwrite-packaged"

#: (name, equation, unit COBYLA sees the margin in)
CONSTRAINTS = (
    ("swing_toe_ahead", "(5.10)", 0.1),
    ("friction_ratio", "(5.11)", 0.1),
    ("normal_force", "(5.12)", 100.0),
    ("phase_end", "(5.13)", 0.05),
    ("torso_rate", "(5.14)", 1.0),
    ("stance_leg_shape_end", "(6.2)", math.radians(5.0)),
    ("reached_t2", "the step [t1, t2] ends in an impact", 1.0),
)
#: Theta^SU is searched as Theta / SCALE (rw's values (7.1)), so each coordinate is near one
SCALE = np.array(THETA_RW.as_tuple())


def step_up_controller(gait: Gait, theta: ThetaSU | None, *, swing_modification: bool = True,
                       approach: bool = True, **kw):
    """The controller of the protocol: [t0, t1] rw (with the approach modification unless
    ``approach=False``), then SU with ``theta`` (rw itself with ``theta=None``)."""
    first = StepUpApproach(gait, **kw) if approach else RegularWalking(gait, **kw)
    then = (StepUp(gait, theta, swing_modification=swing_modification, **kw)
            if theta is not None else RegularWalking(gait, **kw))
    return SwitchAtStep(first, then, at=1)


def evaluate(gait: Gait, theta: ThetaSU | None, height: float = HEIGHT, *,
             controller=None) -> dict:
    """Walk the protocol and return the objective, the figures and every constraint's margin
    (SI units, >= 0 met). ``theta=None``: rw over [t1, t2] (and ``controller`` overrides)."""
    ctrl = controller if controller is not None else step_up_controller(gait, theta)
    walk = height_change_walk(gait, gait.fixed_point, height, 1, controller=ctrl)
    tr = walk.trajectory
    n = len(tr.t) - 1  # the last record is the run's final state (no force)
    sel = np.flatnonzero(tr.step[:n] == 1) if walk.change_step == 1 else np.array([], int)
    reached = walk.outcome == Outcome.COMPLETED and walk.change_step == 1
    out = {"height": float(height), "outcome": walk.outcome, "failure": walk.failure,
           "failure_kind": walk.failure_kind, "failure_step": walk.failure_step,
           "landed_on_tread": walk.change_step == 1, "reached_t2": bool(reached),
           "riser_x": walk.riser_x}
    if len(sel) == 0:
        # never reached [t1, t2]: every figure at its worst
        out.update(J_deg=math.inf, torso_p2p_deg=math.inf, swing_toe_ahead=-1.0,
                   max_friction_ratio=math.inf, min_normal_force=-math.inf, phase_end=0.0,
                   max_torso_rate=math.inf, stance_leg_shape_end=math.inf)
    else:
        fx, fn = tr.grf[sel, 0], tr.grf[sel, 1]
        ratio = np.where(fn > 0.0, np.abs(fx) / np.where(fn > 0.0, fn, 1.0), math.inf)
        qt, dqt = tr.q[sel, L.TORSO], tr.dq[sel, L.TORSO]
        last = sel[-1]
        model = design_model()
        start = tr.step_start_states[1]
        chart = model.chart(start.stance)
        toe, _ = D.swing_toe(design_state(tr.q[last], tr.dq[last]), chart.P, chart.A, chart.c,
                             start.anchor)
        p2p = float(np.degrees(qt.max() - qt.min()))
        out.update(J_deg=p2p, torso_p2p_deg=p2p,
                   swing_toe_ahead=float(toe[0] - start.anchor[0]),
                   max_friction_ratio=float(ratio.max()), min_normal_force=float(fn.min()),
                   phase_end=float(ctrl.phase_of(tr.q[last])),
                   max_torso_rate=float(np.abs(dqt).max()),
                   stance_leg_shape_end=float(tr.q[last, L.LS]))
    out["stance_leg_shape_end_deg"] = math.degrees(out["stance_leg_shape_end"])
    out["margins"] = {
        "swing_toe_ahead": out["swing_toe_ahead"],  # (5.10) p_2^h(t2) > 0
        "friction_ratio": MU_S - out["max_friction_ratio"],  # (5.11)
        "normal_force": out["min_normal_force"] - MIN_NORMAL,  # (5.12)
        "phase_end": out["phase_end"] - (1.0 - DELTA),  # (5.13)
        "torso_rate": GAMMA_QT - out["max_torso_rate"],  # (5.14)
        "stance_leg_shape_end": QLS_END_MAX - out["stance_leg_shape_end"],  # (6.2)
        "reached_t2": 1.0 if reached else -1.0,
    }
    out["feasible"] = bool(reached and all(v > 0.0 for v in out["margins"].values()))
    return out


def _violation(ev: dict) -> float:
    return sum(max(0.0, -ev["margins"][name]) / unit for name, _eq, unit in CONSTRAINTS)


def optimize(gait: Gait, start: ThetaSU = THETA_SU_THESIS, maxfev: int = MAXFEV,
             rhobeg: float = RHOBEG) -> dict:
    """COBYLA on Theta^SU / SCALE from ``start``; returns the record stored in step_up.json."""
    cache: dict[tuple, dict] = {}
    evaluate(gait, start)  # compile / load the kernels outside the timing
    t0 = time.perf_counter()

    def ev(z):
        key = tuple(np.round(np.asarray(z, float), 14))
        if key not in cache:
            cache[key] = evaluate(gait, ThetaSU(*(np.asarray(z) * SCALE)))
            cache[key]["theta"] = [float(v) for v in np.asarray(z) * SCALE]
        return cache[key]

    def clip(v):
        return float(np.clip(v, -1e3, 1e3))

    cons = [{"type": "ineq", "fun": (lambda z, name=name, unit=unit:
                                     clip(ev(z)["margins"][name] / unit))}
            for name, _eq, unit in CONSTRAINTS]
    z0 = np.array(start.as_tuple()) / SCALE
    res = minimize(lambda z: clip(ev(z)["J_deg"]), z0, method="COBYLA", constraints=cons,
                   options={"maxiter": maxfev, "rhobeg": rhobeg, "tol": 1e-6})
    wall = time.perf_counter() - t0
    evals = list(cache.values())
    feasible = [e for e in evals if e["feasible"]]
    best = (min(feasible, key=lambda e: e["J_deg"]) if feasible
            else min(evals, key=lambda e: (_violation(e), e["J_deg"])))
    rw = evaluate(gait, None, controller=step_up_controller(gait, None, approach=False))
    start_ev = evaluate(gait, start)
    return {
        "description": "Theta^SU (6.1) of the step-up controller, optimised on the design model "
                       "for H = 0.10 m (Sec. 6.1); robustwalk.reflexes.theta_su",
        "command": COMMAND,
        "theta": best["theta"],
        "theta_names": ["k_vc", "k_vd", "q_mLS_vr"],
        "theta_units": ["N m/rad (motor)", "N m s/rad (motor)", "rad (motor)"],
        "feasible": best["feasible"],
        "J_deg": best["J_deg"],
        "figures": {k: v for k, v in best.items() if k not in ("margins", "theta")},
        "constraints": [{"name": name, "equation": eq, "margin": best["margins"][name],
                         "met": best["margins"][name] > 0.0} for name, eq, _u in CONSTRAINTS],
        "settings": {"height": HEIGHT, "delta": DELTA, "gamma_qT_deg_s": 180.0,
                     "C_N": MIN_NORMAL, "mu_s": MU_S, "qLS_st_end_max_deg": 5.0,
                     "start": list(start.as_tuple()), "start_source": "(6.3)",
                     "scale": SCALE.tolist(), "rhobeg": rhobeg, "maxfev": maxfev,
                     "method": "scipy COBYLA"},
        "evaluations": len(evals),
        "cobyla_nfev": int(res.nfev),
        "cobyla_message": str(res.message),
        "feasible_evaluations": len(feasible),
        "wall_time_s": wall,  # the COBYLA run, kernels already compiled
        "ms_per_evaluation": 1e3 * wall / max(1, len(evals)),
        "start_evaluation": {k: v for k, v in start_ev.items() if k != "theta"},
        "rw_without_modifications": {k: v for k, v in rw.items() if k != "theta"},
    }


def write_record(record: dict, path: Path | str | None = None) -> Path:
    """Write ``record`` as JSON atomically (a temporary name, then rename)."""
    target = Path(path or STEP_UP_PATH)
    fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=target.name, suffix=".tmp")
    try:
        with os.fdopen(fd, "w") as f:
            json.dump(record, f, indent=1, default=_json_default)
            f.write("\n")
        os.replace(tmp, target)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return target


def _json_default(v):
    if isinstance(v, (np.floating, np.integer)):
        return v.item()
    raise TypeError(type(v))

"""The recovery controller's optimisation on the design model, Sec. 6.2.1, (6.6)-(6.14) with
the objective and constraints (5.9)-(5.14) of Sec. 5.2.3.

``python -m robustwalk.reflexes.optimise_recovery --write`` regenerates package data
``robustwalk/data/recovery.json``; ``--check`` re-evaluates the stored Theta^RC.

Protocol (Fig. 6.5).

1. *The late trip, detailed model.* rw (``make_controller("rw", model="detailed")``) starts at
   the gait's detailed start (``gait.start.detailed_start``, stance toe at x = 0) and walks
   into a riser :data:`OBSTACLE_H` = 10 cm high at x = ``riser_x``. The trip is the first
   ``shin_contact`` of the swing leg (t0); it is *late* when the landing gate of (6.5) holds
   there, s >= s_early and q_LA_sw + q_T >= q_early (``controllers.fsm_logic.landing_gate``,
   s unclipped (5.4), from the recorded sample at the contact). The riser's place is chosen by
   :func:`scan` (:data:`SCAN_XS`, 0.90 to 1.15 m by 1 cm, the third step's landing region, the
   first two steps leave the start's transient): the positions whose trip is late and whose
   trip step ends on the lower tread (the new stance toe within :data:`TREAD_TOL` of height
   0, behind the riser) form a band; the protocol's riser is the scanned position nearest the
   band's middle (:func:`protocol_riser_x`). The rule looks only at the trip, never at what
   any controller does after it.
2. *x_s(t1).* t1 is the touchdown on the lower tread that ends the trip step. The detailed
   model's touchdown is compliant (it lasts milliseconds, and here the new stance toe bounces);
   the design model's is a rigid impact. So x_s(t1) is the impact of the reflex rule
   (``reflexes.surface.landing``, the landing spring free) of the detailed reading at the last
   sample before that touchdown, read as a design state with ``models.detailed.to_design``
   (3.28) and its stance toe pinned where the detailed one is (as ``impact.rigid_estimate``).
   The impact's validity (positive vertical impulse, the old stance toe lifting) is recorded.
3. *[t1, t2], design model*, by the rule of ``reflexes.surface``: RC
   (``controllers.recovery.Recovery``) walks one step from x_s(t1) on two switching surfaces
   alone, as Sec. 6.2.1 defines the step's end: (a) the top of the wide obstacle, S^H at
   H = 10 cm (t2a: the swing toe touches it, having risen above it); (b) the ground, H = 0
   (t2b: the swing toe, past a thin obstacle, touches the ground). (5.11)-(5.12) are read
   after the post-impact transient.

Objective (5.9): J = max q_T - min q_T over the samples of [t1, t2b] (rad; reported in deg).
Constraints, each a margin >= 0 when met (SI units; COBYLA sees margin / unit), the Sec. 6.2.1
settings:

* (5.10)-(5.14) on [t1, t2b], figures as ``reflexes.theta_sd.step_figures``: (5.10) p_2^h(t2b) > 0;
  (5.11) max |F_t/F_n| < mu_s = 0.6 (a sample with F_n <= 0 counts as 10); (5.12)
  min F_n > C = 300 N; (5.13) s(t2b) > 1 - delta, delta = 0.1; (5.14) max |dq_T| < 240 deg/s;
* (6.7) |dq_T(t2b)| < 115 deg/s; (6.8) q_T(t2b) > -10 deg; (6.9) dq_T(t2a) <= 0 (scenario a);
* ours: each scenario's step ends in an impact on its surface (margin 0 or -1): a walk that
  falls is measured on its samples up to the fall.

(6.11)-(6.14) are not constraints: the thesis states them as the criteria by which the swing
leg is tuned by hand *after* Theta^RC is optimised ("the swing leg trajectories are then
tuned"), so they are reported (:data:`HAND_TUNING`, ``hand_tuning`` in the stored file), not
imposed: (6.11) min dq_LA_sw > 0 over s1 <= s < s2; (6.12) min dq_LA_sw > -340 deg/s over
s < s1; (6.13) the swing toe more than 0.10 m above the stance toe over s1 < s < s2; (6.14)
20 deg < q_LS_sw(t2b) < 26 deg. s1^RC = :data:`S1_RC`, s2^RC = :data:`S2_RC` (the thesis gives
no values; see their comments).

"t2" figures are read at the last sample before the impact (as ``step_figures``' s(t2)).
Optimiser: COBYLA from rw's values and from (6.10) as printed, variables scaled by
:data:`RHOBEG_SCALE` (rhobeg = 1), k_vc >= 0 and k_vd >= 0 held as constraints; the best
feasible point evaluated is kept, else the least infeasible one (largest smallest scaled
margin), and the file says ``feasible: false``. No constraint is loosened.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from robustwalk import layout as L
from robustwalk.bezier import theta_of
from robustwalk.controllers.registry import make_controller
from robustwalk.controllers import outputs as O
from robustwalk.controllers.fsm_logic import S_EARLY, Thresholds, landing_gate
from robustwalk.controllers.regular import RegularWalking
from robustwalk.controllers.recovery import THETA_RC_THESIS, Recovery, ThetaRC
from robustwalk.gait.record import Gait, load_gait
from robustwalk.gait.section import design_model
from robustwalk.gait.start import detailed_start
from robustwalk.reflexes import surface
from robustwalk.reflexes.theta_sd import step_constraints, step_figures
from robustwalk.reflexes.theta_search import (STARTS, cobyla_search, constraint_report,
                                          optimise_from_starts, margins_of, scaled_margins_of,
                                          start_of)
from robustwalk.kinematics import toe_position
from robustwalk.simulator import DesignState, DetailedModel, SimOptions, simulate
from robustwalk.terrain import step

# --- the settings of Sec. 6.2.1 -----------------------------------------------------------------
OBSTACLE_H = 0.10  # m, the obstacle tripped over (scenario a's tread)
DELTA = 0.1  # (5.13)
GAMMA_QT = math.radians(240.0)  # rad/s, (5.14)
C_MIN = 300.0  # N, (5.12)
MU_S = 0.6  # (5.11)
GAMMA_QT_RC = math.radians(115.0)  # rad/s, (6.7)
GAMMA_QT_END = math.radians(-10.0)  # rad, (6.8)
GAMMA_DQLA_SW = math.radians(-340.0)  # rad/s, (6.12)
TOE_CLEARANCE = 0.10  # m, (6.13)
Q_LS_SW_BAND = (math.radians(20.0), math.radians(26.0))  # rad, (6.14)
#: s1^RC, s2^RC of (6.11)-(6.13) (ours; the thesis prints no values). The obstacle stands a
#: few cm ahead of the stance toe (the foot slid down its face), so the swing toe must be up
#: (6.13) from where it passes the stance toe: on the stored orbit at s = 0.455
#: (``gait.section.one_step`` from the fixed point; a test holds it), s1 = 0.45. Up to
#: s2 = s_early = 0.66, where the gait starts to lower the foot (``fsm_logic`` (d)).
S1_RC = 0.45
S2_RC = S_EARLY
#: rad/s: the swing-leg rate a window (6.11)-(6.12) scores when a walk fell before it
EMPTY_WINDOW_RATE = -10.0

# --- the late trip (detailed model) -------------------------------------------------------------
#: riser positions scanned for the late trip (m; stance toe at 0 at the start)
SCAN_XS = tuple(round(0.90 + 0.01 * i, 2) for i in range(26))
#: steps walked by rw in a trip walk: the trip happens in the third (index 2)
TRIP_STEPS = 4
#: m: a landing within this of height 0 is on the lower tread (the riser's corner is 10 cm up)
TREAD_TOL = 0.005


@dataclass
class Trip:
    """One detailed-model rw walk into the riser and its first swing-shin contact."""

    riser_x: float
    trajectory: object
    controller: object
    contact: dict | None  # the first swing shin_contact: t, step, s, q_abs, late

    @property
    def trip_step(self) -> int | None:
        return None if self.contact is None else self.contact["step"]

    def landing(self) -> dict | None:
        """Where the trip step ended: the new stance toe at the start of the next step."""
        k = self.trip_step
        tr = self.trajectory
        if k is None or k + 1 >= len(tr.step_start_readings):
            return None
        r = tr.step_start_readings[k + 1]
        p = toe_position(np.asarray(r.q, float), _packed(r.stance), 0)
        return {"t1": float(tr.step_start_times[k + 1]), "x": float(p[0]), "y": float(p[1])}

    @property
    def on_lower_tread(self) -> bool:
        land = self.landing()
        return (land is not None and abs(land["y"]) < TREAD_TOL and land["x"] < self.riser_x)


def _packed(stance: str):
    return L.pack(DetailedModel().params, first=stance)


def trip_walk(gait: Gait, riser_x: float, steps: int = TRIP_STEPS, factor: int = 1,
              controller=None) -> Trip:
    """rw (or ``controller``) on the detailed model from the detailed start into a 10 cm riser
    at ``riser_x``; ``factor`` divides the integration step."""
    ground = step(OBSTACLE_H, at=riser_x)
    ctrl = controller if controller is not None else make_controller("rw", gait,
                                                                     model="detailed")
    start, _ = detailed_start(gait, ground)
    opts = SimOptions().refined("detailed", factor)
    tr = simulate(DetailedModel(), ctrl, start, terrain=ground, steps=steps, options=opts)
    return Trip(float(riser_x), tr, ctrl, first_swing_shin_contact(tr, ctrl))


def first_swing_shin_contact(tr, ctrl) -> dict | None:
    """The first swing-shin contact (t0 of Fig. 6.5) and the (6.5) test at the sample that
    recorded it: s unclipped (5.4), q_abs = q_LA_sw + q_T."""
    ev = next((e for e in tr.events if e["kind"] == "shin_contact" and e["leg"] == "swing"),
              None)
    if ev is None:
        return None
    i = min(int(np.searchsorted(tr.t, ev["t"] - 1e-9)), len(tr.t) - 1)
    q = tr.q[i]
    th = theta_of(q[L.LA], q[L.TORSO])  # (5.5): theta of the stance leg
    thp, thm = ctrl.params[O.K_THP], ctrl.params[O.K_THM]
    s = (th - thp) / (thm - thp)
    q_abs = float(q[L.LEG_BLOCK + L.LA] + q[L.TORSO])
    return {"t": float(ev["t"]), "sample": i, "step": int(tr.step[i]), "s": float(s),
            "q_abs": q_abs,
            "late": bool(landing_gate(float(s), q_abs, Thresholds.for_gait(thp, thm)))}


def scan(gait: Gait, xs=SCAN_XS) -> list[dict]:
    """The trip of each riser position in ``xs`` (rw, detailed model)."""
    rows = []
    for x in xs:
        trip = trip_walk(gait, x)
        rows.append({"riser_x": float(x), "contact": trip.contact, "landing": trip.landing(),
                     "on_lower_tread": trip.on_lower_tread,
                     "late": bool(trip.contact is not None and trip.contact["late"])})
    return rows


def protocol_riser_x(rows: list[dict]) -> float:
    """The scanned position nearest the middle of the band of late trips that end on the
    lower tread (the earlier of two equally near)."""
    band = [r["riser_x"] for r in rows if r["late"] and r["on_lower_tread"]]
    if not band:
        raise RuntimeError("no scanned riser position gives a late trip onto the lower tread")
    mid = 0.5 * (min(band) + max(band))
    return min(band, key=lambda x: (abs(x - mid), x))


@dataclass
class T1:
    """x_s(t1) on the design model, and where it came from."""

    riser_x: float
    state: DesignState  # post-impact design state at t1 (the new stance toe on the tread)
    t1: float  # s, the detailed touchdown's sample time (the relabelling)
    impulse: tuple  # N s, the rigid impact's impulse on the new stance toe
    valid: bool  # impulse up, old stance toe lifting
    trip: Trip


def t1_state(trip: Trip) -> T1:
    """The reflex rule's impact (``reflexes.surface.landing``) of the last detailed reading
    before the touchdown that ends the trip step (module docstring, step 2)."""
    if not trip.on_lower_tread:
        raise RuntimeError(f"the trip at riser x = {trip.riser_x} does not end on the lower tread")
    tr = trip.trajectory
    k = trip.trip_step
    i = int(np.flatnonzero(tr.step == k)[-1])
    stance = "left" if int(tr.stance[i]) == 0 else "right"
    q, dq = np.asarray(tr.q[i], float), np.asarray(tr.dq[i], float)
    anchor = np.asarray(toe_position(q, _packed(stance), 0), float)
    anchor[1] = 0.0  # the stance toe on the tread (its ground penetration dropped)
    state, info = surface.landing(L.to_design(q, dq), stance, anchor, 0.0)
    impulse = tuple(float(v) for v in info["impulse"])
    valid = impulse[1] > 0.0 and float(info["old_stance_toe_velocity"][1]) >= 0.0
    return T1(trip.riser_x, state, float(tr.step_start_times[k + 1]), impulse, bool(valid),
              trip)


#: the switching surfaces of the two scenarios (m): (a) the wide obstacle's top, (b) the ground
SURFACES = {"a": OBSTACLE_H, "b": 0.0}


# --- figures and margins ----------------------------------------------------------------------

#: (name, equation, margin of the figures, unit COBYLA sees)
CONSTRAINTS = step_constraints(MU_S, C_MIN, DELTA, GAMMA_QT) + (
    ("torso_rate_t2b", "(6.7)", lambda f: GAMMA_QT_RC - abs(f["dqT_t2b"]), 1.0),
    ("torso_angle_t2b", "(6.8)", lambda f: f["qT_t2b"] - GAMMA_QT_END, 0.1),
    ("torso_pitching_forward_t2a", "(6.9)", lambda f: -f["dqT_t2a"], 1.0),
    ("landed_on_top_a", "ours", lambda f: 0.0 if f["landed_a"] else -1.0, 1.0),
    ("landed_b", "ours", lambda f: 0.0 if f["landed_b"] else -1.0, 1.0),
)
#: the swing leg's hand-tuning criteria (6.11)-(6.14), reported, not imposed (module
#: docstring): rows as :data:`CONSTRAINTS`'
HAND_TUNING = (
    ("swing_leg_advancing", "(6.11)", lambda f: f["min_dqLA_sw_mid"], 1.0),
    ("swing_leg_backward_rate", "(6.12)", lambda f: f["min_dqLA_sw_early"] - GAMMA_DQLA_SW, 1.0),
    ("toe_clearance", "(6.13)", lambda f: f["min_toe_height_mid"] - TOE_CLEARANCE, 0.05),
    ("swing_leg_shape_t2b_low", "(6.14)", lambda f: f["qLS_sw_t2b"] - Q_LS_SW_BAND[0], 0.05),
    ("swing_leg_shape_t2b_high", "(6.14)", lambda f: Q_LS_SW_BAND[1] - f["qLS_sw_t2b"], 0.05),
)


def _landed(tr) -> bool:
    """The step ended in an impact on its surface."""
    return tr.steps >= 1


def recovery_figures(gait: Gait, tr_a, tr_b) -> dict:
    """The figures of (5.9)-(5.14) and (6.7)-(6.14) of the two scenario walks."""
    f = step_figures(gait, tr_b, C_MIN, 0)
    n = len(tr_b.t) - 1
    sel = np.flatnonzero(tr_b.step[:n] == 0)
    last = sel[-1]
    q, dq = tr_b.q[sel], tr_b.dq[sel]
    th = theta_of(q[:, L.LA], q[:, L.TORSO])
    s = (th - gait.theta_plus) / (gait.theta_minus - gait.theta_plus)
    dla = dq[:, L.LEG_BLOCK + L.LA]
    start = tr_b.step_start_states[0]
    P = _design_packed(start.stance)
    toe_h = np.array([toe_position(qi, P, 1)[1] for qi in q]) - float(start.anchor[1])
    early, mid = s < S1_RC, (s >= S1_RC) & (s < S2_RC)
    mid_open = (s > S1_RC) & (s < S2_RC)
    # an empty window (a walk that fell before it) scores as the worst of the step
    f.update(
        qT_t2b=float(tr_b.q[last, L.TORSO]), dqT_t2b=float(tr_b.dq[last, L.TORSO]),
        min_dqLA_sw_mid=float(dla[mid].min()) if mid.any() else EMPTY_WINDOW_RATE,
        min_dqLA_sw_early=float(dla[early].min()) if early.any() else EMPTY_WINDOW_RATE,
        min_toe_height_mid=float(toe_h[mid_open].min()) if mid_open.any() else -1.0,
        qLS_sw_t2b=float(tr_b.q[last, L.LEG_BLOCK + L.LS]),
        landed_b=_landed(tr_b), failure_b=tr_b.failure)
    na = len(tr_a.t) - 1
    sel_a = np.flatnonzero(tr_a.step[:na] == 0)
    f.update(dqT_t2a=float(tr_a.dq[sel_a[-1], L.TORSO]), landed_a=_landed(tr_a),
             t2a=float(tr_a.t[sel_a[-1]]), failure_a=tr_a.failure)
    f["completed"] = bool(f["landed_a"] and f["landed_b"])
    return f


def _design_packed(stance: str):
    return L.pack(design_model().params, first=stance)


def margins(fig: dict) -> dict:
    return margins_of(fig, CONSTRAINTS)


def scaled_margins(fig: dict) -> np.ndarray:
    return scaled_margins_of(fig, CONSTRAINTS)


def evaluate(gait: Gait, theta: ThetaRC, t1: T1, *, controller=None) -> tuple[dict, dict]:
    """Walk [t1, t2a] and [t1, t2b] with Theta^RC from x_s(t1) (``controller``, a factory
    ``gait -> controller``, overrides: rw for the comparison); the figures and the two
    trajectories."""
    trs = {}
    for name, height in SURFACES.items():
        ctrl = controller(gait) if controller is not None else Recovery(gait, theta)
        trs[name] = surface.walk_step(ctrl, t1.state, height)
    return recovery_figures(gait, trs["a"], trs["b"]), trs


# --- the optimisation ---------------------------------------------------------------------------

#: default evaluation budget per start (an evaluation is two design-model steps, a few ms)
MAXFEV = 300
#: COBYLA's initial trust region per component of Theta^RC: 0.1 rad on the torso coefficients,
#: 0.5 N m/rad, 0.05 N m s/rad, 0.5 rad (as the step-down controller's)
RHOBEG_SCALE = np.array([0.1, 0.1, 0.1, 0.1, 0.1, 0.5, 0.05, 0.5])


def start_theta(gait: Gait, name: str) -> ThetaRC:
    """The start ``name`` of :data:`STARTS`: rw's values or (6.10)."""
    return start_of(gait, name, THETA_RC_THESIS)


def optimise_from(gait: Gait, start: ThetaRC, t1: T1, maxfev: int = MAXFEV) -> dict:
    """COBYLA on (5.9)-(5.14), (6.7)-(6.14) from ``start`` (``reflexes.theta_search``: variables
    scaled by :data:`RHOBEG_SCALE`, rhobeg = 1; k_vc, k_vd >= 0). The best feasible point
    evaluated, else the least infeasible (largest smallest scaled margin; ties keep the
    earliest)."""
    return cobyla_search(start, lambda th: evaluate(gait, th, t1)[0], scaled_margins,
                         RHOBEG_SCALE, maxfev).result()


def report(gait: Gait, theta: ThetaRC, t1: T1) -> dict:
    """Theta^RC's objective and every constraint's value and margin, and the hand-tuning
    criteria (6.11)-(6.14)."""
    fig = evaluate(gait, theta, t1)[0]
    return {**constraint_report(fig, CONSTRAINTS), "hand_tuning": hand_tuning_report(fig)}


def hand_tuning_report(fig: dict) -> list[dict]:
    """(6.11)-(6.14) of figures ``fig``: each criterion's margin and whether it is met."""
    m = margins_of(fig, HAND_TUNING)
    return [{"name": n, "equation": eq, "margin": m[n], "met": m[n] >= 0.0}
            for n, eq, _f, _u in HAND_TUNING]


def settings() -> dict:
    return {"obstacle_h": OBSTACLE_H, "delta": DELTA, "gamma_qT_deg_s": 240.0, "C": C_MIN,
            "mu_s": MU_S, "gamma_qT_rc_deg_s": 115.0, "gamma_qT_end_deg": -10.0,
            "gamma_dqLAsw_deg_s": -340.0, "toe_clearance": TOE_CLEARANCE,
            "qLS_sw_t2b_band_deg": [20.0, 26.0], "s1_rc": S1_RC, "s2_rc": S2_RC,
            "model": "design",
            "trip": "rw on the detailed model into a 10 cm riser (reflexes.theta_rc.scan)",
            "friction_limit": "off ((5.11) is a constraint)",
            "walked_on": "S^H alone: (a) terrain.flat(0.10), (b) terrain.flat(0)",
            "landing_spring": surface.LANDING_SPRING,
            "transient": "leading samples no stance torque in +/-u_max could load to C",
            "u_max_N_m": surface.U_MAX,
            "hand_tuning": "(6.11)-(6.14) reported, not imposed"}


def protocol(gait: Gait, riser_x: float | None = None) -> tuple[T1, list | None]:
    """x_s(t1) of the protocol; the scan too when ``riser_x`` is not given."""
    rows = None
    if riser_x is None:
        rows = scan(gait)
        riser_x = protocol_riser_x(rows)
    return t1_state(trip_walk(gait, riser_x)), rows


def optimise(gait: Gait | None = None, maxfev: int = MAXFEV, starts=STARTS) -> dict:
    """The scan, every start optimised, and the best result, as stored."""
    gait = gait if gait is not None else load_gait()
    t1, rows = protocol(gait)
    kept, runs = optimise_from_starts(gait, starts, THETA_RC_THESIS,
                                      lambda th0: optimise_from(gait, th0, t1, maxfev),
                                      lambda th: evaluate(gait, th, t1)[0], CONSTRAINTS, maxfev)
    rw_fig, _ = evaluate(gait, None, t1, controller=RegularWalking)
    return {"description": "Theta^RC (6.6) of the recovery controller, optimised on the design "
                           "model, Sec. 6.2.1 (robustwalk.reflexes.theta_rc)",
            "command": "python -m robustwalk.reflexes.optimise_recovery --write",
            "settings": settings(), **kept,
            "hand_tuning": hand_tuning_report(kept["figures"]),
            "rw_report": {"figures": rw_fig, "margins": margins(rw_fig)}, **runs,
            "trip": {"riser_x": t1.riser_x, "contact": t1.trip.contact,
                     "landing": t1.trip.landing(), "scan": rows},
            "t1": {"time": t1.t1, "state": t1.state.x.tolist(),
                   "anchor": t1.state.anchor.tolist(), "stance": t1.state.stance,
                   "impulse": list(t1.impulse), "valid_impact": t1.valid},
            "thesis_theta": THETA_RC_THESIS.to_dict()}

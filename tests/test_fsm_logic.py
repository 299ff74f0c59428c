"""The finite-state machine of Figs. 6.7 and 7.2 (``controllers.fsm_logic``): every arc, the
boundaries of its switching surfaces, the thesis's own mode sequences, and random event
sequences. Pure logic, synthetic events: no simulator, no model."""

from __future__ import annotations

import ast
import json
import math
from functools import partial
from pathlib import Path

import numpy as np
import pytest

from robustwalk.controllers import fsm_logic as F
from robustwalk.controllers.fsm_logic import Arc, Contact, FsmState, Impact

ROOT = Path(__file__).resolve().parents[1]
#: the stored gait's theta+ and theta- (rad, (5.4)), read off its file
GAIT = json.loads((ROOT / "robustwalk" / "data" / "gait.json").read_text())
TH = F.Thresholds.for_gait(GAIT["theta_plus"], GAIT["theta_minus"], trailing_shin=True)
#: the thesis's reading of a shin closure behind the stance toe, the fsm's default
TH_THESIS = F.Thresholds.for_gait(GAIT["theta_plus"], GAIT["theta_minus"])
DH, SE, QE, CF = TH.delta_h, TH.s_early, TH.q_early, TH.c_fail
step, transition, replay = (partial(f, th=TH) for f in (F.step, F.transition, F.replay))
accepts_touchdown, landing_gate, toe_contact_counts = (
    partial(f, th=TH) for f in (F.accepts_touchdown, F.landing_gate, F.toe_contact_counts))
S_LATE, S_MID = 0.85, 0.40  # well inside / outside s >= s_early
Q_OK, Q_BACK = QE + 0.06, QE - 0.06  # swing leg advanced / held back
TRIP_X = 0.10  # the swing toe's position at the trip of a reflex-mode start state


def impact(h, s=S_LATE, q=Q_OK, x=0.30):
    return Impact(height_change=h, s=s, q_abs=q, toe_x=x)


def contact(switch, s=S_LATE, q=Q_OK, x=TRIP_X, front=math.inf):
    return Contact(switch, s=s, q_abs=q, toe_x=x, shin_front=front)


def start(mode):
    return FsmState(mode, trip_toe_x=TRIP_X if mode in F.REFLEX_MODES else None)


# -- the arc table: (from, event, guard, to), written out independently of the machine's list --
_STEP_MODE_ROWS = [  # for every step mode M; "=" is M itself
    (impact(0.0), "impact", F.RW_73, "RW"),
    (impact(-0.08), "impact", F.SD_74, "SD"),
    (impact(+0.08), "impact", F.SU_75, "SU"),
    (impact(0.0, s=S_MID), "impact", F.EARLY_IMPACT, "RC"),
    (contact("shin"), "shin", F.LATE_TRIP_65, "RL"),
    (contact("shin", s=S_MID), "shin", F.EARLY_TRIP_615, "RE"),
    (contact("toe", s=S_MID), "toe", F.EARLY_TRIP_615, "RE"),
    (contact("toe"), "toe", F.LANDING_318, "="),
    (contact("shin", s=S_MID, front=-0.05), "shin", F.TRAILING_SHIN, "="),
]
ARC_TABLE = [(m, ev, Arc(m, kind, guard, m if to == "=" else to))
             for m in ("RW", "SD", "SU", "RC") for ev, kind, guard, to in _STEP_MODE_ROWS]
ARC_TABLE += [
    # rapid elevation (Fig. 6.7): its impact, with the toe 20 cm past the trip unless stuck
    ("RE", impact(0.0, x=TRIP_X + 0.005), Arc("RE", "impact", F.RE_RC_616, "RC")),  # (6.16)
    ("RE", impact(0.0), Arc("RE", "impact", F.RW_73_NOT_616, "RW")),  # over a thin obstacle
    ("RE", impact(+0.10), Arc("RE", "impact", F.SU_75, "SU")),  # on top of the obstacle
    ("RE", impact(-0.10), Arc("RE", "impact", F.SD_74, "SD")),
    ("RE", impact(0.0, s=S_MID), Arc("RE", "impact", F.RE_EARLY_IMPACT, "RC")),
    ("RE", contact("toe", s=S_MID), Arc("RE", "toe", F.ABSORBED, "RE")),
    ("RE", contact("shin"), Arc("RE", "shin", F.ABSORBED, "RE")),
    # rapid lowering: RC follows whatever the landing
    ("RL", impact(+0.10, s=S_MID), Arc("RL", "impact", F.RL_IMPACT, "RC")),
    ("RL", contact("toe"), Arc("RL", "toe", F.ABSORBED, "RL")),
    ("RL", contact("shin", s=S_MID), Arc("RL", "shin", F.ABSORBED, "RL")),
]


#: choice (i): an early contact confirmed 3 ms later, a block (RE) or a graze (the mode kept)
BLOCK, GRAZED = TH.block_lag, 0.5 * TH.block_lag
CONFIRM_TABLE = [(m, contact(sw, s=S_MID), lag, Arc(m, sw, guard, to))
                 for m in F.CONFIRMED_MODES for sw in ("shin", "toe")
                 for lag, guard, to in ((BLOCK, F.EARLY_TRIP_615, "RE"), (GRAZED, F.GRAZE, m))]


@pytest.mark.parametrize("source,event,lag,arc", CONFIRM_TABLE,
                         ids=[f"{a.source}-{a.kind}-{a.target}-{i}" for i, (_, _, _, a) in
                              enumerate(CONFIRM_TABLE)])
def test_each_confirmation(source, event, lag, arc):
    """(i): the early trip of ``step`` is RE only if the leg was held back."""
    _, first = step(start(source), event)
    assert F.is_early_trip(first)
    new, taken = F.confirm_trip(start(source), event, lag, TH)
    assert taken == arc and taken in F.ARCS and new.mode == arc.target
    assert (new.trip_toe_x == event.toe_x) if new.mode == "RE" else new == start(source)


def test_a_confirmation_is_only_for_an_early_trip_and_its_boundary_is_a_block():
    assert F.held_back(TH.block_lag, TH) and not F.held_back(math.nextafter(TH.block_lag, 0), TH)
    with pytest.raises(ValueError, match="early trip"):
        F.confirm_trip(start("RW"), contact("shin"), BLOCK, TH)  # a late trip: RL, no confirming
    with pytest.raises(ValueError, match="early trip"):
        F.confirm_trip(start("RE"), contact("shin", s=S_MID), BLOCK, TH)  # absorbed
    with pytest.raises(ValueError, match="early trip"):
        F.confirm_trip(start("SD"), contact("toe", s=S_MID), BLOCK, TH)  # SD acts at once
    with pytest.raises(ValueError):
        F.Thresholds.for_gait(GAIT["theta_plus"], GAIT["theta_minus"], confirm_time=-1e-3)


@pytest.mark.parametrize("source,event,arc", ARC_TABLE,
                         ids=[f"{a.source}-{a.kind}-{a.target}-{i}" for i, (_, _, a) in
                              enumerate(ARC_TABLE)])
def test_each_arc(source, event, arc):
    new, taken = step(start(source), event)
    assert taken == arc
    assert new.mode == arc.target and taken in F.ARCS
    assert transition(start(source), event) == new


def test_the_table_is_every_arc_of_the_machine():
    tested = {arc for _, _, arc in ARC_TABLE}
    assert len(tested) == len(ARC_TABLE)  # no arc listed twice
    tested |= {arc for _, _, _, arc in CONFIRM_TABLE}
    assert tested == F.ARCS, (f"untested arcs: {sorted(F.ARCS - tested)}; "
                              f"arcs the machine lacks: {sorted(tested - F.ARCS)}")
    # every mode can be left and reached; the figures' arcs are there
    assert {a.source for a in F.ARCS} == {a.target for a in F.ARCS} == set(F.MODES)
    edges = {(a.source, a.target) for a in F.ARCS}
    for e in [("RE", "SU"), ("RE", "RC"), ("RL", "RC"), ("RC", "SU"), ("SD", "SD"),
              ("SU", "SU"), ("SD", "RE"), ("RW", "RL"), ("RC", "RW")]:
        assert e in edges


# -- the boundaries of the surfaces ----------------------------------------------------------
def test_height_boundaries_are_the_thesis_ones():
    up, down = math.nextafter(DH, 1.0), math.nextafter(-DH, -1.0)
    assert transition(start("RW"), impact(DH)).mode == "RW"  # (7.3): |h| <= dH
    assert transition(start("RW"), impact(-DH)).mode == "RW"
    assert transition(start("RW"), impact(up)).mode == "SU"  # (7.5): h > dH
    assert transition(start("RW"), impact(down)).mode == "SD"  # (7.4): h < -dH
    # from RE at exactly +/-dH, stuck: (6.16)'s |h| <= dH holds
    stuck = dict(x=TRIP_X)
    assert transition(start("RE"), impact(DH, **stuck)).mode == "RC"
    assert transition(start("RE"), impact(-DH, **stuck)).mode == "RC"
    assert transition(start("RE"), impact(up, **stuck)).mode == "SU"
    assert transition(start("RE"), impact(down, **stuck)).mode == "SD"


def test_phase_and_leg_angle_boundaries():
    below_s, below_q = math.nextafter(SE, 0.0), math.nextafter(QE, 0.0)
    rw = start("RW")
    # (6.5) s >= s_early and q_abs >= q_early: late; else (6.15) early
    assert transition(rw, contact("shin", s=SE, q=QE)).mode == "RL"
    assert transition(rw, contact("shin", s=below_s)).mode == "RE"
    assert transition(rw, contact("shin", q=below_q)).mode == "RE"
    assert transition(rw, contact("shin", s=S_LATE, q=Q_BACK)).mode == "RE"  # leg held back
    # the toe: a landing at the gate, an early trip just below it
    assert transition(rw, contact("toe", s=SE, q=QE)).mode == "RW"
    assert transition(rw, contact("toe", s=below_s)).mode == "RE"
    assert transition(rw, contact("toe", q=below_q)).mode == "RE"
    # the impact surfaces share the gate
    assert transition(rw, impact(0.0, s=SE, q=QE)).mode == "RW"
    assert transition(rw, impact(0.0, s=below_s)).mode == "RC"
    assert transition(rw, impact(0.0, q=below_q)).mode == "RC"


def test_re_lands_on_the_phase_alone_and_a_held_back_leg_that_moved_on_is_rw():
    """Choice (h): RE's impact does not read q_abs; the stuck test and the heights do."""
    re = FsmState("RE", trip_toe_x=0.0)
    assert transition(re, impact(0.0, q=Q_BACK, x=0.3)).mode == "RW"
    assert transition(re, impact(0.0, q=Q_BACK, x=0.005)).mode == "RC"  # stuck
    assert transition(re, impact(0.08, q=Q_BACK)).mode == "SU"
    assert transition(re, impact(0.0, s=math.nextafter(SE, 0.0))).mode == "RC"


def test_advance_boundary_of_616():
    re = FsmState("RE", trip_toe_x=0.0)  # so that the advance is exactly the toe's x
    assert transition(re, impact(0.0, x=CF)).mode == "RW"  # |dp| < c_fail fails
    assert transition(re, impact(0.0, x=math.nextafter(CF, 0.0))).mode == "RC"
    assert transition(re, impact(0.0, x=-0.5 * CF)).mode == "RC"  # |dp|: slid back
    assert transition(re, impact(0.0, x=-CF)).mode == "RW"


def test_accepts_touchdown_is_the_toe_contact_landing():
    rng = np.random.default_rng(7)
    for _ in range(500):
        s = float(rng.choice([SE, math.nextafter(SE, 0.0), rng.uniform(0.0, 1.3)]))
        q = float(rng.choice([QE, math.nextafter(QE, 0.0), rng.uniform(QE - 0.2, QE + 0.2)]))
        for m in F.STEP_MODES:
            landing = step(start(m), contact("toe", s=s, q=q))[1].guard != F.EARLY_TRIP_615
            assert accepts_touchdown(start(m), s, q) == landing
            assert accepts_touchdown(start(m), s, q) == landing_gate(s, q)
        # choice (h): RE lands on (3.18) as printed, the leg held back or not
        assert accepts_touchdown(start("RE"), s, q) == (s >= SE)
        assert accepts_touchdown(start("RL"), s, q)  # RL lowers the foot to its landing


# -- the thesis's own sequences --------------------------------------------------------------
def modes_of(events, state=None):
    return [s.mode for s, _ in replay(events, state)]


def test_sequences_of_the_thesis():
    # Fig. 7.5, first stair: early trip, the elevated foot lands on top -> RE -> SU
    assert modes_of([contact("shin", s=S_MID, x=0.1), impact(0.1, x=0.35), impact(0.0)]) == \
        ["RE", "SU", "RW"]
    # Fig. 7.5, second stair: stuck (6.16) -> RC, whose step lands on top -> SU
    assert modes_of([contact("shin", s=S_MID, x=0.1), impact(0.0, x=0.105), impact(0.1),
                     impact(0.0)]) == ["RE", "RC", "SU", "RW"]
    # Fig. 6.5 scenario a: late trip, lowered in front of the obstacle, RC steps onto it
    assert modes_of([contact("shin"), impact(0.0), impact(0.1), impact(0.0)]) == \
        ["RL", "RC", "SU", "RW"]
    # Sec. 7.4.3, Fig. 7.9: two step-downs in a row; and an RE inside a step-down phase
    assert modes_of([impact(-0.09), impact(-0.09), impact(0.0)]) == ["SD", "SD", "RW"]
    assert modes_of([impact(-0.08), contact("shin", s=S_MID), impact(-0.105)]) == \
        ["SD", "RE", "SD"]
    # Sec. 7.4.4: up, one step on top, down; a trip at the end of the step-down step that
    # the elevation could not clear -> RC instead of RW
    assert modes_of([impact(0.105), impact(0.0), impact(-0.105),
                     contact("toe", s=S_LATE, q=Q_BACK, x=0.3), impact(0.0, x=0.31),
                     impact(0.0)]) == ["SU", "RW", "SD", "RE", "RC", "RW"]
    # Sec. 7.4.1: a 7 cm bump cleared by the elevation -> RW
    assert modes_of([contact("shin", s=S_MID, x=0.0), impact(0.0, x=0.2)]) == ["RE", "RW"]


# -- random sequences: the machine is total and stays in its modes ---------------------------
def random_events(rng, n):
    heights = [0.0, DH, -DH, math.nextafter(DH, 1.0), math.nextafter(-DH, -1.0), 0.1, -0.1]
    phases = [0.0, 0.3, SE, math.nextafter(SE, 0.0), 0.9, 1.2]
    angles = [QE, math.nextafter(QE, 0.0), Q_OK, Q_BACK, 3.35]
    xs = [0.0, 0.01, 0.1, 0.1 + CF, 0.3]
    for _ in range(n):
        s = float(rng.choice(phases)) if rng.random() < 0.6 else float(rng.uniform(0, 1.3))
        q = float(rng.choice(angles)) if rng.random() < 0.6 else float(rng.uniform(3.1, 3.4))
        x = float(rng.choice(xs))
        r = rng.random()
        if r < 0.4:
            h = float(rng.choice(heights)) if rng.random() < 0.6 else float(rng.normal(0, 0.07))
            yield Impact(h, s, q, x)
        else:
            front = float(rng.choice([-0.2, 0.2, math.inf]))  # choice (j): shin behind or not
            yield Contact("toe" if r < 0.7 else "shin", s, q, x, front)


def test_random_sequences_stay_defined_and_cover_every_arc():
    rng = np.random.default_rng(20261215)
    state, seen = FsmState(), set()
    for ev in random_events(rng, 20000):
        new, arc = step(state, ev)
        if F.needs_confirmation(arc, TH) and rng.random() < 0.5:  # (i): block or graze
            new, arc = F.confirm_trip(state, ev, float(rng.uniform(0.0, 2.0 * TH.block_lag)),
                                      TH)
        assert new.mode in F.MODES and arc in F.ARCS
        assert arc.source == state.mode and arc.target == new.mode and arc.kind == ev.kind
        assert (new.trip_toe_x is not None) == (new.mode in F.REFLEX_MODES)
        if isinstance(ev, Impact):
            assert new.mode in F.STEP_MODES  # an impact always begins a step mode
        elif state.mode in F.REFLEX_MODES:
            assert new == state  # a running reflex absorbs contacts
        seen.add(arc)
        state = new
    assert seen == F.ARCS


def test_replay_is_deterministic_and_pure():
    evs = list(random_events(np.random.default_rng(3), 300))
    a, b = replay(evs), replay(evs)
    assert a == b
    s0 = FsmState("RE", trip_toe_x=0.1)
    step(s0, impact(0.0))
    assert s0 == FsmState("RE", trip_toe_x=0.1)
    with pytest.raises(AttributeError):
        s0.mode = "RW"  # frozen


def test_bad_states_and_events_are_refused():
    for bad in (lambda: FsmState("TR"), lambda: FsmState("RE"),
                lambda: FsmState("RW", trip_toe_x=0.1),
                lambda: Contact("knee", 0.5, 3.3, 0.0),
                lambda: Contact("toe", float("nan"), 3.3, 0.0),
                lambda: Impact(float("inf"), 0.9, 3.3, 0.0),
                lambda: F.Thresholds(q_early=QE, delta_h=0.0),
                lambda: F.Thresholds(q_early=QE, s_early=float("nan"))):
        with pytest.raises(ValueError):
            bad()
    with pytest.raises(TypeError):
        step(FsmState(), "touchdown")


def test_thresholds_are_parameters():
    th = F.Thresholds(q_early=QE, delta_h=0.03)
    assert F.transition(start("RW"), impact(0.04), th).mode == "SU"
    assert transition(start("RW"), impact(0.04)).mode == "RW"


# -- the choices and where they come from ----------------------------------------------------
def test_gait_numbers_and_q_early():
    gait = GAIT
    assert QE == pytest.approx(3.2231, abs=1e-4)  # the number the module docstring gives
    # (6.5): from q_early the next step starts at s <= S_NEXT_MAX (its theta is pi - q_abs)
    thp, thm = gait["theta_plus"], gait["theta_minus"]
    assert (math.pi - QE - thp) / (thm - thp) == pytest.approx(F.S_NEXT_MAX)
    assert math.degrees(QE) == pytest.approx(184.67, abs=0.01)
    # rw's desired q_abs = q_LA_sw + q_T from s_early to its tangent's end s_extend stays
    # above q_early (a landing on a drop is no early trip), by 2 deg at least
    from robustwalk.controllers.regular import S_EXTEND_RW
    alpha = np.array(gait["alpha"])
    k = np.arange(6)
    binom = np.array([math.comb(5, i) for i in k])

    def b(row, s):
        return float(np.sum(row * binom * s ** k * (1 - s) ** (5 - k)))

    def desired(row, s):
        if s <= 1.0:
            return b(row, s)
        return row[5] + 5 * (row[5] - row[4]) * (min(s, S_EXTEND_RW) - 1.0)

    q_abs = [desired(alpha[1], s) + desired(alpha[3], s)
             for s in np.linspace(SE, S_EXTEND_RW + 0.2, 300)]
    assert min(q_abs) - QE > math.radians(2.0)
    # and at the nominal impact the gait lands with its own theta+ (next s = 0)
    assert desired(alpha[1], 1.0) + desired(alpha[3], 1.0) == pytest.approx(math.pi - thp,
                                                                             abs=1e-3)


def test_one_s_early_for_the_controllers_and_the_machine():
    from robustwalk.controllers import base
    assert base.S_EARLY is F.S_EARLY


def test_imports_nothing_but_numpy_and_the_allowed():
    tree = ast.parse((ROOT / "robustwalk" / "controllers" / "fsm_logic.py").read_text())
    mods = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            mods |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            mods.add(node.module)
    allowed = {"__future__", "enum", "math", "dataclasses", "typing", "numpy",
               "robustwalk.controllers.outer_section", "robustwalk.params"}
    assert mods <= allowed, mods - allowed


def test_a_toe_closure_counts_only_off_its_footprint():
    """Choice (g): the swing toe's re-touch of the place it left is the end of the double
    support; a closure counts once the step is older than double_support_time and the toe has
    moved more than lift_travel forward: both."""
    late = F.DOUBLE_SUPPORT_TIME + 1e-6
    far = F.LIFT_TRAVEL + 1e-6
    assert toe_contact_counts(far, late)
    assert not toe_contact_counts(F.LIFT_TRAVEL, late)
    assert not toe_contact_counts(far, F.DOUBLE_SUPPORT_TIME)
    assert not toe_contact_counts(0.15, 0.035)  # a long step's re-touch, 35 ms in
    assert not toe_contact_counts(0.02, 0.3)
    assert F.toe_contact_counts(0.02, 0.02, F.Thresholds(q_early=QE, lift_travel=0.01,
                                                         double_support_time=0.01))
    with pytest.raises(ValueError):
        F.Thresholds(q_early=QE, lift_travel=-0.01)
    with pytest.raises(ValueError):
        F.Thresholds(q_early=QE, double_support_time=-0.01)
    with pytest.raises(ValueError):
        toe_contact_counts(float("nan"), 0.1)


def test_early_trips_are_confirmed_outside_a_step_down_and_never_at_confirm_time_zero():
    """(i): RW, SU and RC confirm an early trip; SD acts at once (the toe on the platform it
    leaves); a late trip or a landing is never confirmed; confirm_time = 0 is the thesis's."""
    at_once = F.Thresholds.for_gait(GAIT["theta_plus"], GAIT["theta_minus"], confirm_time=0.0)
    for mode in F.STEP_MODES:
        for sw in ("shin", "toe"):
            _, arc = step(start(mode), contact(sw, s=S_MID))
            assert F.needs_confirmation(arc, TH) == (mode in F.CONFIRMED_MODES)
            assert not F.needs_confirmation(arc, at_once)
        for ev in (contact("shin"), contact("toe")):
            assert not F.needs_confirmation(step(start(mode), ev)[1], TH)
    assert set(F.CONFIRMED_MODES) == set(F.STEP_MODES) - {"SD"}


# -- choice (j): the trailing shin ------------------------------------------------------------
def test_trailing_shin_boundary_is_the_stance_toe():
    """A shin closure without G is an early trip unless the whole swing shin is behind the
    stance toe (shin_front < 0); at 0 the shin reaches the stance toe: a trip."""
    behind = step(start("RW"), contact("shin", s=S_MID, front=math.nextafter(0.0, -1.0)))[1]
    at = step(start("RW"), contact("shin", s=S_MID, front=0.0))[1]
    assert behind.guard == F.TRAILING_SHIN and at.guard == F.EARLY_TRIP_615


def test_trailing_shin_is_for_the_shin_and_the_early_contact_only():
    # a toe behind the stance toe (SD's trailing toe on the platform it leaves) is still a trip
    assert step(start("SD"), contact("toe", s=S_MID, front=-0.3))[1].guard == F.EARLY_TRIP_615
    # a late shin closure is rapid lowering wherever the shin is
    assert step(start("RW"), contact("shin", front=-0.3))[1].guard == F.LATE_TRIP_65
    # in a reflex mode it is absorbed like any contact
    assert step(start("RE"), contact("shin", s=S_MID, front=-0.3))[1].guard == F.ABSORBED


def test_the_thesis_reading_of_a_trailing_shin_is_the_default():
    assert TH_THESIS.trailing_shin is False
    arc = F.step(start("RW"), contact("shin", s=S_MID, front=-0.3), TH_THESIS)[1]
    assert arc.guard == F.EARLY_TRIP_615
    with pytest.raises(ValueError, match="trailing_shin"):
        F.Thresholds.for_gait(GAIT["theta_plus"], GAIT["theta_minus"], trailing_shin=1)
    with pytest.raises(ValueError, match="shin_front"):
        Contact("shin", s=S_MID, q_abs=Q_OK, toe_x=0.0, shin_front=math.nan)

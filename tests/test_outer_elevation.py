"""``rw+outer+re`` (App. H.5): the outer loop with the trip reflex's rapid elevation and no other
reflex (``controllers.outer_elevation``)."""

import numpy as np
import pytest

from robustwalk.controllers import fsm_logic as FL
from robustwalk.controllers.registry import make_controller
from robustwalk.controllers.outer_elevation import NOT_WALKED, WALKED_MODES, restricted
from robustwalk.gait import load_gait
from robustwalk.gait.start import detailed_start
from robustwalk.simulator import DetailedModel, simulate
from robustwalk.terrain import parse_terrain

#: H.4 ground at 2-6.5 cm on which rw+outer+re elevates once within 10 steps
TRIP_TERRAIN = "random:9017:0.02:0.065"
#: and on which, in 30 steps, every early shin closure is a trailing shin's (choice (j))
TRAILING_TERRAIN = "random:9003:0.02:0.065"


@pytest.fixture(scope="module")
def gait():
    return load_gait()


def _walk(gait, name, terrain, steps):
    ter = parse_terrain(terrain)
    ctrl = make_controller(name, gait, model="detailed")
    return simulate(DetailedModel(), ctrl, detailed_start(gait, ter)[0], terrain=ter,
                    steps=steps), ctrl


TH = FL.Thresholds.for_gait(0.2, 0.6)
RW = FL.FsmState("RW")


@pytest.mark.parametrize("event, walked_mode", [
    (FL.Impact(0.10, 0.9, 3.4, 0.4), "RW"),  # (7.5) -> SU: not walked, RW
    (FL.Impact(-0.10, 0.9, 3.4, 0.4), "RW"),  # (7.4) -> SD: RW
    (FL.Impact(0.0, 0.3, 3.0, 0.1), "RW"),  # early impact -> RC: RW
    (FL.Impact(0.0, 0.9, 3.4, 0.4), "RW"),  # (7.3) -> RW
    (FL.Contact("shin", 0.9, 3.4, 0.3), "RW"),  # (6.5) late trip -> RL: kept
    (FL.Contact("shin", 0.3, 3.0, 0.1), "RE"),  # (6.15) early trip: walked
    (FL.Contact("toe", 0.3, 3.0, 0.1), "RE"),
])
def test_only_rw_and_re_are_walked(event, walked_mode):
    state, arc = restricted(*FL.step(RW, event, TH), RW)
    assert state.mode == walked_mode and arc.target == walked_mode
    full = FL.step(RW, event, TH)[1]
    assert (NOT_WALKED in arc.guard) == (full.target not in WALKED_MODES)


def test_re_impact_onto_a_higher_tread_walks_rw():
    re = FL.FsmState("RE", trip_toe_x=0.1)
    state, arc = restricted(*FL.step(re, FL.Impact(0.08, 0.9, 3.4, 0.4), TH), re)
    assert state == FL.FsmState("RW") and arc.source == "RE" and arc.target == "RW"


def test_flat_ground_walks_bit_identically_to_rw_outer(gait):
    """No trip is read on flat ground, so the two controllers send the same torques: the same
    compiled law on the same numbers, hence identical floats in one process."""
    a, ca = _walk(gait, "rw+outer", "flat", 8)
    b, cb = _walk(gait, "rw+outer+re", "flat", 8)
    assert a.outcome == b.outcome == "completed"
    assert set(b.mode_sequence) == {"RW"}
    assert np.array_equal(a.t, b.t) and np.array_equal(a.q, b.q)
    assert np.array_equal(np.array(ca.applied), np.array(cb.applied))


def test_a_confirmed_block_elevates_and_nothing_else_is_walked(gait):
    """On rough ground: only RW and RE steps; each RE began at a confirmed block ((6.15) with
    the swing leg held back, choice (i)); and until the first trip the walk is rw+outer's."""
    b, cb = _walk(gait, "rw+outer+re", TRIP_TERRAIN, 10)
    assert set(b.mode_sequence) <= set(WALKED_MODES) and "RE" in b.mode_sequence
    trips = [t for t in cb.transitions if t["target"] == "RE" and t["source"] == "RW"]
    assert trips and all(t["guard"] == FL.EARLY_TRIP_615 for t in trips)
    assert all(t["lag"] >= FL.BLOCK_LAG for t in trips)
    assert len([e for e in cb.elevations if e is not None]) == len(trips)
    a, _ = _walk(gait, "rw+outer", TRIP_TERRAIN, 10)
    n = int(np.searchsorted(a.t, trips[0]["t"]))
    # the same compiled law on the same numbers up to the first trip: identical floats
    assert np.array_equal(a.q[:n], b.q[:n])


def test_a_trailing_shin_is_walked_as_rw_outer_walks_it(gait):
    """Choice (j): the trailing shin's closures behind the stance toe keep RW without a
    confirmation, so the walk is rw+outer's, bit for bit (the same compiled law on the same
    numbers, no wake-up)."""
    a, _ = _walk(gait, "rw+outer", TRAILING_TERRAIN, 30)
    b, cb = _walk(gait, "rw+outer+re", TRAILING_TERRAIN, 30)
    trailing = [t for t in cb.transitions if t["guard"] == FL.TRAILING_SHIN]
    assert len(trailing) >= 5 and set(b.mode_sequence) == {"RW"}
    assert np.array_equal(a.t, b.t) and np.array_equal(a.q, b.q)


def test_the_thesis_reading_is_selectable(gait):
    from robustwalk.controllers.outer_elevation import outer_loop_elevation

    th = FL.Thresholds.for_gait(gait.theta_plus, gait.theta_minus)
    ctrl = outer_loop_elevation(gait, None, thresholds=th)
    assert ctrl.thresholds.trailing_shin is False
    assert make_controller("rw+outer+re", gait, model="detailed").thresholds.trailing_shin

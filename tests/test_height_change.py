"""The design model at a height change: the new swing toe's takeoff tread is set aside until
the toe clears it ((3.11) assumes it left the ground, (3.12)'s S^H is the new level); nothing
changes on level ground; risers are still the real ground."""

import math

import numpy as np
import pytest

from robustwalk import layout as L
from robustwalk.controllers.regular import RegularWalking
from robustwalk.gait import load_gait
from robustwalk.gait import section
from robustwalk.gait.robustness import height_change_walk
from robustwalk.models import design as D
from robustwalk.simulator import DesignModel, DesignState, SimOptions, simulate
from robustwalk.terrain import flat, from_profile, step
from robustwalk.walkspec import walk

#: the swing leg blocked by the ground (the design model's trips)
TRIP_ENDS = ("scuff", "premature_touchdown", "riser_contact")


@pytest.fixture(scope="module")
def gait():
    return load_gait()


def _terminal(tr):
    return [e for e in tr.events if e.get("terminal")]


# --- level ground: nothing changes ------------------------------------------------------------

def test_the_takeoff_tread_is_set_aside_only_at_a_height_change():
    xs, hs = step(-0.05, at=1.0).as_arrays()
    assert D.takeoff_tread(*flat().as_arrays(), -0.39, 0.0)[D.TAKEOFF_ACTIVE] == 0.0
    assert D.takeoff_tread(xs, hs, 0.6, 0.99)[D.TAKEOFF_ACTIVE] == 0.0  # both toes on top
    assert D.takeoff_tread(xs, hs, 1.2, 1.6)[D.TAKEOFF_ACTIVE] == 0.0  # both below
    lo, hi, top, active = D.takeoff_tread(xs, hs, 0.78, 1.19)  # the step off the edge
    assert (lo, hi, top, active) == (-math.inf, 1.0, 0.0, 1.0)
    # a tread is the run of segments of one height around the toe
    ground = from_profile([{"x": 0.0, "h": 0.0}, {"x": 0.5, "h": 0.02}, {"x": 0.8, "h": 0.02},
                           {"x": 1.1, "h": 0.0}])
    assert D.takeoff_tread(*ground.as_arrays(), 0.9, 1.3).tolist() == [0.5, 1.1, 0.02, 1.0]


def test_the_fixed_point_maps_to_itself_as_stored(gait):
    z = section.section_of(gait.fixed_point)
    z1, _ = section.poincare(gait, z)
    assert np.max(np.abs(z1 - z)) == pytest.approx(gait.figures["fixed_point_residual"],
                                                   abs=1e-12)


def test_a_level_step_is_walked_as_on_flat_ground(gait):
    walk = height_change_walk(gait, gait.fixed_point, 0.0, 3)
    tr = simulate(DesignModel(), RegularWalking(gait), DesignState(np.array(gait.fixed_point)),
                  terrain=flat(), steps=4)
    np.testing.assert_array_equal(walk.trajectory.t, tr.t)
    np.testing.assert_array_equal(walk.trajectory.q, tr.q)
    assert walk.trajectory.events == tr.events
    assert all(s.takeoff_depth == 0.0 and s.takeoff_cleared is None for s in walk.steps)


def test_on_level_ground_a_toe_driven_deeper_after_the_impact_is_still_a_scuff(gait):
    """The rule for a toe the impact left below the ground stands on level ground: driven
    deeper (the stance leg pitched forward 1 rad/s faster), it scuffs at once."""
    x = np.array(gait.fixed_point, float)
    x[6 + L.S_LA_ST] += 1.0
    tr = simulate(DesignModel(), RegularWalking(gait), DesignState(x), steps=1)
    assert [e["kind"] for e in _terminal(tr)] == ["scuff"] and tr.failure == "tripping"
    assert _terminal(tr)[0]["t"] < 0.01


# --- at a height change -----------------------------------------------------------------------

@pytest.mark.parametrize("height", [-0.05, -0.02, 0.02, 0.05])
def test_the_step_after_a_height_change_is_walked(gait, height):
    """2 and 5 cm down and up: the step on the new level is walked past, its swing toe having
    started in the tread it left and cleared it. The drops are walked without the friction
    limit: with it, rw slips at the first sample after the impact, before the swing toe's
    question arises (next test)."""
    options = SimOptions(friction_limit=math.inf) if height < 0.0 else None
    walk = height_change_walk(gait, gait.fixed_point, height, 2, options=options)
    assert walk.change_step == 1
    assert walk.outcome == "completed", (walk.failure_kind, walk.failure_step)
    after = walk.steps[1]
    assert after.takeoff_depth > 0.003 and after.takeoff_cleared is not None
    assert after.section_distance is not None and after.min_normal_force > 0.0


@pytest.mark.parametrize("height, s_extend", [(-0.05, 1.2), (-0.05, 1.0), (-0.02, 1.0)])
def test_a_drop_rw_cannot_take_slips_on_the_new_level(gait, height, s_extend):
    """A 5 cm drop slips at the first sample on the new level (the rigid impact leaves the
    stance toe with |F_t/F_n| > 1); a 2 cm one too when rw clamps its outputs at s = 1."""
    ctrl = RegularWalking(gait, s_extend=s_extend)
    walk = height_change_walk(gait, gait.fixed_point, height, 2, controller=ctrl)
    assert (walk.outcome, walk.failure, walk.failure_kind) == ("fell", "slipping",
                                                               "friction_exceeded")
    assert walk.failure_step == 1 and walk.failure_step_time < 1e-3
    assert walk.steps[1].max_friction_ratio > 1.0


def test_rw_walks_a_2cm_drop_with_its_outputs_continued_past_the_end_of_the_step(gait):
    walk = height_change_walk(gait, gait.fixed_point, -0.02, 6)
    assert walk.outcome == "completed"
    assert max(s.max_friction_ratio for s in walk.steps) < 1.0


def test_the_compiled_and_python_paths_agree_at_a_height_change(gait):
    ground = step(-0.01)
    runs = [simulate(DesignModel(), RegularWalking(gait), DesignState(np.array(gait.fixed_point)),
                     terrain=ground, steps=4, options=SimOptions(compiled=compiled))
            for compiled in (True, False)]
    assert runs[0].outcome == "completed" and runs[0].steps == 4
    np.testing.assert_array_equal(runs[0].q, runs[1].q)
    assert runs[0].events == runs[1].events


@pytest.mark.parametrize("terrain", ["step:-0.20", "step:-0.10", "step:-0.01", "step:0.01",
                                     "step:0.10", "step:0.125"])
def test_walks_onto_another_level_end_honestly(terrain):
    """Through the change: completed, or a physical end -- the stance toe unloaded or the
    friction limit on the new level, or a real riser contact (the toe at the face, below its
    top) -- never a trip over the tread the swing toe left."""
    done = walk(model="design", controller="rw", terrain=terrain, steps=10)
    result, tr, ground = done.summary, done.trajectory, done.run.terrain
    ends = _terminal(tr)
    if result["outcome"] == "completed":
        assert result["steps"] == 10
        return
    (end,) = ends
    if end["kind"] == "riser_contact":
        model = DesignModel()
        st = tr.final_state
        chart = model.chart(st.stance)
        toe, _ = D.swing_toe(st.x, chart.P, chart.A, chart.c, st.anchor)
        x_r, _, h_high = ground.risers()
        assert toe[0] == pytest.approx(x_r[0], abs=1e-9) and toe[1] < h_high[0]
    else:
        assert end["kind"] in ("stance_toe_unloaded", "friction_exceeded")
        assert tr.step_start_states[-1].anchor[1] == ground.heights[-1]  # on the new level
    assert end["kind"] not in ("scuff", "premature_touchdown")


def test_a_wall_is_still_a_trip(gait):
    """A 30 cm wall in the first swing, and one in the step after a 2 cm step-up (whose swing
    toe started set aside in the tread below): riser contacts, trips."""
    fixed = DesignState(np.array(gait.fixed_point))
    tr = simulate(DesignModel(), RegularWalking(gait), fixed, terrain=step(0.3, at=0.3),
                  steps=3)
    assert [e["kind"] for e in _terminal(tr)] == ["riser_contact"] and tr.failure == "tripping"
    up_then_wall = from_profile([{"x": -1.0, "h": 0.0}, {"x": 0.19, "h": 0.02},
                                 {"x": 0.55, "h": 0.32}])
    walk = simulate(DesignModel(), RegularWalking(gait), fixed, terrain=up_then_wall, steps=3)
    assert walk.steps == 1 and walk.step_start_states[1].anchor[1] == 0.02
    assert [e["kind"] for e in _terminal(walk)] == ["riser_contact"]
    assert walk.failure == "tripping"

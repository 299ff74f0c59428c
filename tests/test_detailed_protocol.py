"""The reflex designs' detailed protocol (``robustwalk.reflexes.detailed_protocol``): the
scenario rule, the figures' substitutes, the stored optima and their regeneration."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from robustwalk.controllers.fsm import SCHEDULE_FULL
from robustwalk.controllers.fsm_logic import Mode
from robustwalk.reflexes import detailed_protocol as D
from robustwalk.reflexes import detailed_search as DS


def test_scenario_terrain_is_the_riser_it_names():
    step = D.Scenario(0.10, 0.92).terrain()
    assert step.height(0.91) == 0.0 and step.height(0.93) == pytest.approx(0.10)
    assert step.height(3.0) == pytest.approx(0.10)  # a step: the tread continues
    thin = D.Scenario(0.10, 0.92, D.THIN_WIDTH).terrain()
    assert thin.height(0.93) == pytest.approx(0.10)
    assert thin.height(0.92 + D.THIN_WIDTH + 0.005) == 0.0  # the ground beyond it
    drop = D.Scenario(-0.20, 1.0).terrain()
    assert drop.height(1.01) == pytest.approx(-0.20)
    assert D.Scenario(0.10, 0.92, D.THIN_WIDTH).shape == "b" and step and \
        D.Scenario(0.10, 0.92).shape == "a"


def test_the_rule_never_meets_the_sweeps_or_the_courses():
    """The design positions are even centimetres, the sweeps' odd ones; no course is used."""
    from studies.blind_steps import DEFAULT_RISERS

    lo, hi, dx = DEFAULT_RISERS
    sweep = set(np.round(np.arange(lo, hi + 0.5 * dx, dx), 4))
    assert not sweep & set(D.POSITIONS)
    import inspect

    assert "COURSES" not in inspect.getsource(D).replace("``terrain.COURSES``", "")
    assert len(D.candidate_scenarios(Mode.SD)) == len(D.SD_DROPS) * len(D.POSITIONS)
    assert len(D.candidate_scenarios(Mode.RC)) == 2 * len(D.RC_RISES) * len(D.POSITIONS)
    with pytest.raises(ValueError, match="SD, SU or RC"):
        D.candidate_scenarios("RE")


def test_schedules_are_full_from_the_smallest_designed_height():
    assert SCHEDULE_FULL["detailed"][Mode.SD] == min(D.SD_DROPS)
    assert SCHEDULE_FULL["detailed"][Mode.SU] == min(D.SU_RISES)


@pytest.mark.parametrize("modes, reflex, want", [
    (["RW", "RW", "RW", "SD", "SD->RW", "RW"], "SD", 3),
    (["RW", "RW", "RW", "SU", "RW"], "SU", 3),
    (["RW", "RW", "RW", "RC", "SU", "RW"], "SU", None),  # SU after RC: an RC scenario
    (["RW", "RW", "RW", "RC", "SU", "RW"], "RC", 3),
    (["RW", "RW", "RW", "RW"], "SD", None),
])
def test_entered_at(modes, reflex, want):
    assert D.entered_at(modes, reflex) == want


def test_force_window_and_settling():
    x = np.r_[np.zeros(3), np.ones(5) * 10.0]
    np.testing.assert_allclose(D._window_mean(x, 2), [0, 0, 5, 10, 10, 10, 10])
    assert D._window_mean(np.array([4.0]), 20)[0] == 4.0
    fn = np.r_[5.0, 0.0, 0.0, np.ones(30)]  # a bounce, then pressed
    assert D._settled(fn, 20, 100) == 3
    assert D._settled(np.zeros(50), 20, 30) == 30  # never pressed: at most ``most``


def test_longest_run():
    assert D._longest_run(np.array([1, 1, 0, 1, 1, 1, 0], bool)) == 3
    assert D._longest_run(np.zeros(4, bool)) == 0


def test_spread_keeps_the_ends():
    assert D.spread(list(range(11)), 3) == [0, 5, 10]
    assert D.spread([1, 2], 3) == [1, 2]


def test_a_fall_never_meets_completed():
    assert D.FALL_MARGIN_MIN > 0.0


def test_sampled_stage_is_seeded_and_boxed():
    from robustwalk.controllers.step_up import ThetaSU

    start = ThetaSU(0.2, 0.02, 2.0)
    scale = D.DESIGNS[Mode.SU].rhobeg_scale
    a, b = DS.sample_points(start, scale, 8), DS.sample_points(start, scale, 8)
    assert [t.vector().tolist() for t in a] == [t.vector().tolist() for t in b]
    v = np.array([t.vector() for t in a])
    span = DS.SAMPLE_SPAN * np.asarray(scale)
    assert (v >= np.maximum(start.vector() - span, [0.0, 0.0, -np.inf])).all()
    assert (v <= start.vector() + span).all()


def test_rank_prefers_feasible_then_completed():
    def fig(j, completed, margin):
        return {"J_rad": j, "completed": completed, "scenarios": [{}] * 3, "m": margin}

    def scaled(f):
        return np.array([f["m"]])

    assert DS.rank_key(fig(0.2, 3, 0.1), scaled) > DS.rank_key(fig(0.1, 3, -0.1), scaled)
    assert DS.rank_key(fig(0.1, 3, 0.1), scaled) > DS.rank_key(fig(0.2, 3, 0.1), scaled)
    assert DS.rank_key(fig(0.1, 3, -5.0), scaled) > DS.rank_key(fig(0.1, 2, -0.1), scaled)


@pytest.fixture(scope="module")
def stored():
    return {m: DS.load(m) for m in D.ORDER}


@pytest.mark.parametrize("reflex", D.ORDER)
def test_stored_optimum_records_its_set_and_margins(stored, reflex):
    s = stored[reflex]
    assert s["settings"]["model"] == "detailed" and s["settings"]["protocol"] == "detailed"
    assert s["reflex"] == reflex and set(s["other_thetas"]) == set(D.ORDER) - {reflex}
    assert s["scenarios"], "an empty set"
    names = [c["name"] for c in s["constraints"]]
    for sc in s["scenarios"]:
        assert set(sc["figures"]["margins"]) == set(names)
        assert sc["reflex_step"] is not None
    # the report's margin of each constraint is the worst over the set
    for c in s["constraints"]:
        assert c["margin"] == pytest.approx(
            min(sc["figures"]["margins"][c["name"]] for sc in s["scenarios"]))
    mean_j = np.mean([sc["figures"]["J_rad"] for sc in s["scenarios"]])
    assert s["objective"]["J_rad"] == pytest.approx(mean_j)
    cls = D.design_of(reflex).theta_class()
    assert cls.from_dict(s["theta"]).vector().tolist() == pytest.approx(s["theta_vector"])
    json.dumps(s)


@pytest.mark.slow
@pytest.mark.parametrize("reflex", D.ORDER)
def test_stored_optimum_regenerates(reflex):
    """``--check``: the stored Theta re-walked over its stored scenarios gives its verdicts
    and its objective within the stated tolerance (held to what any CPU meets, not to the
    digits)."""
    out = DS.check(reflex=reflex, jobs=2)
    assert out["verdicts_same"] and out["objective_within_tolerance"] and out["regenerated"]
    assert math.isfinite(out["J_deg"])

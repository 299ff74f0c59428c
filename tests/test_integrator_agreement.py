"""The integrator-agreement study's comparison: verdicts, fall times and post-impact states
held against the reference's, terrain by terrain."""

from studies.integrator_agreement import compare, summarise


def _record(seed, outcome, cause, fall, q, dq, sim=4.0, wall=1.0):
    return {"terrain_seed": seed, "controller": "rw", "outcome": outcome, "cause": cause,
            "fall_time_s": fall, "sim_time_s": sim, "wall_s": wall,
            "post_impact": [{"t": 0.4, "q": q, "dq": dq}]}


def test_a_verdict_agrees_only_with_the_same_outcome_and_cause():
    ref = _record(1, "fell", "slipping", 2.90, [0.0, 1.0], [0.0, 0.0])
    same = compare(ref, _record(1, "fell", "slipping", 2.91, [0.001, 1.0], [0.0, -0.02]))
    assert same["agree"] and abs(same["fall_time_diff_s"] - 0.01) < 1e-12
    assert same["post_impact_max_position_diff"] == 0.001
    assert same["post_impact_max_rate_diff"] == 0.02
    other = compare(ref, _record(1, "fell", "other", 2.93, [0.0, 1.0], [0.0, 0.0]))
    assert not other["agree"] and other["verdict"] == ["fell", "other"]
    survived = compare(ref, _record(1, "completed", None, None, [0.0, 1.0], [0.0, 0.0]))
    assert not survived["agree"] and survived["fall_time_diff_s"] is None


def test_the_summary_counts_agreements_names_disagreements_and_measures_speed():
    ref = [_record(i, "completed", None, None, [0.0], [0.0]) for i in range(3)]
    walked = [_record(0, "completed", None, None, [0.0], [0.1], sim=8.0, wall=0.5),
              _record(1, "completed", None, None, [0.0], [0.3], sim=8.0, wall=0.5),
              _record(2, "fell", "tripping", 3.0, [0.0], [0.2], sim=3.0, wall=0.5)]
    rows = [compare(r, w) for r, w in zip(ref, walked)]
    s = summarise(rows, walked)
    assert s["terrains"] == 3 and s["agree"] == 2
    assert [d["terrain_seed"] for d in s["disagreements"]] == [2]
    assert abs(s["post_impact_max_rate_diff"]["median"] - 0.2) < 1e-12
    assert abs(s["realtime_factor"] - 19.0 / 1.5) < 1e-12
    assert summarise([], [])["realtime_factor"] is None

"""``studies.recheck``: which walks a paired comparison rests on, and walking them again."""

import json

from studies import random_terrain
from studies.recheck import recheck, to_check


def _run(outcome):
    return {"outcome": outcome, "cause": None if outcome == "completed" else "tripping"}


def test_the_discordant_terrains_of_every_pair_are_checked_for_every_controller():
    summary = {"controllers": ["a", "b", "c"], "terrain_seeds": [1, 2, 3, 4]}
    runs = {("a", 1): _run("fell"), ("b", 1): _run("fell"), ("c", 1): _run("fell"),
            ("a", 2): _run("fell"), ("b", 2): _run("completed"), ("c", 2): _run("completed"),
            ("a", 3): _run("completed"), ("b", 3): _run("completed"), ("c", 3): _run("fell"),
            ("a", 4): _run("completed"), ("b", 4): _run("completed"), ("c", 4): _run("completed")}
    # terrain 1: all fall (concordant); 2: a against b, c; 3: c against a, b; 4: none fall
    assert to_check(summary, runs) == [("a", 2), ("b", 2), ("c", 2), ("a", 3), ("b", 3),
                                       ("c", 3)]
    assert to_check(summary, runs, falls=True)[-3:] == [("a", 1), ("b", 1), ("c", 1)]


def test_recheck_walks_the_study_again_and_recounts(tmp_path):
    out = tmp_path / "study"
    random_terrain.run_study(2, seed=5, controllers=["rw", "rw-clamped"], model="design", out=out,
                             progress=False)
    report = recheck(out, factor=2, falls=True, progress=False)
    summary = json.loads((out / "summary.json").read_text())
    falls = sum(r["counts"]["failures"] for r in summary["controllers"].values())
    assert report["rechecked"] == falls and report["factor"] == 2
    for w in report["walks"]:
        assert w["refined"][0] in ("completed", "fell")
    assert [p["terrains"] for p in report["paired_refined"]] == [2]
    only = recheck(out, factor=2, falls=True, progress=False, controllers=["rw"])
    assert {w["controller"] for w in only["walks"]} <= {"rw"} and only["paired_refined"] == []
    import pytest

    with pytest.raises(ValueError, match="fsm"):
        recheck(out, factor=2, progress=False, controllers=["fsm"])

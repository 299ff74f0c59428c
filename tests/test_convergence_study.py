"""The convergence study on a reduced set: the verdicts it compares are the simulator's own."""

import json

import pytest

from studies import convergence


@pytest.mark.slow
def test_reduced_convergence_study_agrees(capsys):
    """A step-up that trips and a step-down that completes: the same verdict, distance within
    1 cm and post-impact states within the study's tolerances at the default step and half of it."""
    code = convergence.main(
        ["--terrains", "step:0.10,step:-0.10", "--factors", "1,2", "--steps", "6", "--json"]
    )
    assert code == 0
    out = json.loads(capsys.readouterr().out)
    assert out["all_agree"] and out["all_states_agree"]
    rows = {r["terrain"]: r for r in out["terrains"]}
    assert rows["step:0.10"]["outcome"]["1"] == "fell"
    assert rows["step:0.10"]["failure"]["1"] == "tripping"
    assert rows["step:-0.10"]["outcome"]["1"] == "completed"
    for r in rows.values():
        assert abs(r["distance"]["1"] - r["distance"]["2"]) < 0.01


def test_convergence_rejects_bad_input(capsys):
    assert convergence.main(["--terrains", "nowhere"]) == 2
    assert convergence.main(["--factors", "2,4"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and all("error" in line for line in err)


def test_walk_dt_sets_the_integration_step():
    """``walk --dt`` reaches the simulator; a step that does not divide 1 ms is refused."""
    from robustwalk.simulator import SimOptions

    opts = SimOptions()
    assert opts.with_step("detailed", 1.25e-4 / 16).detailed_substeps == 128
    assert opts.with_step("design", 2.5e-4).design_substeps == 4
    assert opts.refined("detailed", 16) == opts.with_step("detailed", 1.25e-4 / 16)
    assert opts.refined("design", 4).integration_step("design") == pytest.approx(2.5e-4)
    with pytest.raises(ValueError):
        opts.with_step("detailed", 3e-4)
    with pytest.raises(ValueError):
        opts.refined("detailed", 0)

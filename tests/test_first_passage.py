"""``studies.first_passage``: the steps it counts on long rough ground, its terrains, and a
tiny study that is the same serially and on two workers (the estimator is
``tests/test_study_statistics.py``'s)."""

import json

import numpy as np
import pytest

import studies.first_passage as fp
from robustwalk.terrain import parse_terrain, random_spec, random_terrain


def test_counted_steps_of_a_censored_and_a_fallen_walk():
    # stance toe at each step's start; first riser at 1.0, last at 3.0
    toes = [0.0, 0.4, 0.8, 1.2, 1.6, 2.0, 2.4, 2.8, 3.2, 3.6]
    # k0 = 2 (its landing, toes[3] = 1.2, is past the first riser); cut off before toes[8]
    assert fp.rough_steps(toes, 1.0, 3.0, fell=False) == 6
    # fell in the step begun at toes[5]: steps 2..5 counted, the fatal one included
    assert fp.rough_steps(toes[:6], 1.0, 3.0, fell=True) == 4
    # fell on the run-in, before any landing past the first riser: one step
    assert fp.rough_steps([0.0, 0.4], 1.0, 3.0, fell=True) == 1
    # never reached the rough ground and not fallen: nothing counted
    assert fp.rough_steps([0.0, 0.4], 1.0, 3.0, fell=False) == 0


def test_long_terrains_have_their_risers_and_a_replayable_spec():
    spec = random_spec(30000, (0.02, 0.065), 100)
    assert spec == "random:30000:0.02:0.065:100"
    ground = parse_terrain(spec)
    assert ground == random_terrain(30000, n_steps=100, step_height_range=(0.02, 0.065))
    x, _, _ = ground.risers()
    change = np.diff(ground.heights)
    assert x.size == 100 and np.all((np.abs(change) >= 0.02) & (np.abs(change) <= 0.065))
    # 12 risers keep H.4's spec
    assert random_spec(5) == "random:5" and random_spec(5, (0.02, 0.065)) == "random:5:0.02:0.065"
    for bad in ("random:5:0.02:0.065:0", "random:5:0.02:0.065:x"):
        with pytest.raises(ValueError, match="RISERS"):
            parse_terrain(bad)


def _tiny_studies(capsys, controllers: str, option: str, values) -> list[dict]:
    """The summaries of two design-model walks on 4 risers per controller, once per value of
    ``option``."""
    args = ["--runs", "2", "--risers", "4", "--model", "design", "--controllers", controllers,
            "--no-progress", "--json", "-"]
    runs = []
    for value in values:
        assert fp.main(args + [option, value]) == 0
        runs.append(json.loads(capsys.readouterr().out))
    return runs


@pytest.mark.slow  # two loky workers start and load the compiled kernels
def test_a_tiny_study_is_the_same_on_two_workers(tmp_path, capsys):
    runs = _tiny_studies(capsys, "rw,baseline", "--jobs", ("1", "2"))
    one, two = ({k: v for k, v in r.items() if k != "timing"} for r in runs)
    assert one == two
    for c, e in one["controllers"].items():
        mine = [w for w in one["walks"] if w["controller"] == c]
        assert e["falls"] == sum(w["fell"] for w in mine)
        assert e["steps"] == sum(w["rough_steps"] for w in mine)


@pytest.mark.parametrize("argv, message", [
    (["--controllers", "rw+inner"], "unknown controller 'rw+inner'"),
    (["--heights", "0.02"], "--heights: bad riser heights"),
    (["--risers", "0"], ">= 1"),
    (["--scheduler", "tcp://127.0.0.1:1"], "dask backend only"),
])
def test_bad_input_exits_2_with_one_line(argv, message, capsys):
    assert fp.main(argv + ["--no-progress"]) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1


def test_refine_walks_the_same_terrains_at_a_finer_step_and_says_so(capsys):
    coarse, fine = _tiny_studies(capsys, "rw", "--refine", ("1", "4"))
    assert (coarse["refine"], fine["refine"]) == (1, 4)
    # the same terrains, and on these short ones the same verdicts and counted steps
    assert [w["terrain"] for w in coarse["walks"]] == [w["terrain"] for w in fine["walks"]]
    assert ([(w["fell"], w["rough_steps"]) for w in coarse["walks"]]
            == [(w["fell"], w["rough_steps"]) for w in fine["walks"]])
    assert "step / 4" in fp.format_table(fine) and "step /" not in fp.format_table(coarse)

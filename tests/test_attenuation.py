"""The attenuation study on the robot (``studies.attenuation``): its terrain, its disturbance
sequences, its ratio, and that its results depend on nothing but the sequences and the
controllers (not on ``--jobs``).

The study runs here are short (3 sequences x 4 steps) and on the design model; rw and baseline
stand for the controllers to compare (``rw+outer`` once it exists).
"""

from __future__ import annotations

import csv
import io
import json
import math

import numpy as np
import pytest

import studies.attenuation as study
from robustwalk.gait import load_gait

ARGS = ["--sequences", "3", "--steps", "4", "--model", "design", "--controllers",
        "rw,baseline", "--seed", "11", "--no-progress"]


def _run(argv, capsys):
    code = study.main(argv)
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """The same short study with --jobs 1 and --jobs 2: (report on stdout, attenuation.json)
    of each."""
    got = {}
    for jobs in (1, 2):
        out = tmp_path_factory.mktemp(f"jobs{jobs}")
        assert study.main([*ARGS, "--jobs", str(jobs), "--out", str(out / "res"),
                           "--json", str(out / "report.json")]) == 0
        got[jobs] = (json.loads((out / "report.json").read_text()),
                     json.loads((out / "res" / "attenuation.json").read_text()), out / "res")
    return got


# --------------------------------------------------------------------------------------------
# terrain and sequences
# --------------------------------------------------------------------------------------------

def test_the_terrain_has_each_riser_half_a_step_ahead_of_its_stance_toe():
    """w = (+2, -3, +1) cm, step 0.4 m: treads at 0 (the start's, to -inf), 2, -1, 0 cm;
    risers at 0.2, 0.6, 1.0 m by default (half a step ahead of the nominal toes 0, 0.4, 0.8),
    and at toe + 0.2 m for given toes."""
    w = [0.02, -0.03, 0.01]
    ground = study.height_sequence_terrain(w, 0.4)
    x, _, _ = ground.risers()
    np.testing.assert_allclose(x, [0.2, 0.6, 1.0])
    np.testing.assert_allclose(ground.heights, [0.0, 0.02, -0.01, 0.0], atol=1e-15)
    assert ground.height(-50.0) == 0.0 and ground.height(0.0) == 0.0
    np.testing.assert_allclose([ground.height(t) for t in (0.19, 0.21, 0.59, 0.61, 0.99, 1.01,
                                                           50.0)],
                               [0.0, 0.02, 0.02, -0.01, -0.01, 0.0, 0.0], atol=1e-15)
    moved = study.height_sequence_terrain(w, 0.4, toes=[0.0, 0.43, 0.79])
    np.testing.assert_allclose(moved.risers()[0], [0.2, 0.63, 0.99])
    np.testing.assert_allclose(moved.heights, ground.heights)
    with pytest.raises(ValueError, match="one stance toe per height change"):
        study.height_sequence_terrain(w, 0.4, toes=[0.0, 0.4])


def test_sequence_i_is_the_ith_spawned_child_and_does_not_depend_on_n():
    """Sequence i: ``steps`` draws uniform in [-lambda, lambda] from SeedSequence(seed).spawn
    (n)[i]; the first sequences of a larger study are the same."""
    three = study.draw_sequences(5, 3, 4, 0.05)
    ten = study.draw_sequences(5, 10, 4, 0.05)
    child = np.random.SeedSequence(5).spawn(3)[2]
    np.testing.assert_array_equal(three[2], np.random.default_rng(child).uniform(-0.05, 0.05, 4))
    for a, b in zip(three, ten):
        np.testing.assert_array_equal(a, b)
    assert all(np.all(np.abs(s) <= 0.05) for s in ten)


def test_two_controllers_walk_the_same_sequences_with_the_risers_on_their_own_landings(runs):
    """Each sequence's drawn w is the same for both controllers and is the one spawned for it;
    each riser of the final walk stands half a nominal step ahead of the stance toe that
    crosses it (to the tolerance), every landing is on its own tread (w walked = w drawn),
    and the runs' toes and risers were recorded."""
    _, result, _ = runs[1]
    L = float(load_gait().figures["step_length"])
    assert result["step_length_m"] == L
    drawn = study.draw_sequences(11, 3, 4, result["lambda"])
    by = {(r["sequence"], r["controller"]): r for r in result["runs"]}
    assert sorted(by) == [(i, c) for i in range(3) for c in ("baseline", "rw")]
    for i in range(3):
        a, b = by[(i, "rw")], by[(i, "baseline")]
        assert a["w_drawn"] == b["w_drawn"] == drawn[i].tolist()
        for r in (a, b):
            toes, risers = np.array(r["toes_m"]), np.array(r["risers_m"])
            k = min(len(toes), len(risers))
            assert np.all(np.abs(risers[:k] - toes[:k] - 0.5 * L) <= study.RISER_TOLERANCE)
            assert r["placement_settled"]
            np.testing.assert_allclose(r["w_walked"], r["w_drawn"][:len(r["w_walked"])],
                                       atol=1e-12)
            assert r["clearance_min_m"] > 0.05


# --------------------------------------------------------------------------------------------
# the ratio
# --------------------------------------------------------------------------------------------

def test_the_ratio_is_the_l2_norms_of_the_recorded_y_and_w(runs):
    """y(k) = eta(k+1) - eta*(k+1) (eta* the flat walk's, per step), the ratio
    sqrt(sum y^2) / sqrt(sum w^2) over the steps with both, computed here by hand."""
    _, result, _ = runs[1]
    for r in result["runs"]:
        star = result["eta_star"][r["controller"]]
        assert r["y"] == pytest.approx([e - s for e, s in zip(r["eta"], star)], abs=1e-15)
        n = min(len(r["y"]), len(r["w_walked"]))
        assert r["pairs"] == n
        if r["outcome"] == "completed":
            assert n == 4 == len(r["y"]) == len(r["w_walked"])
        if n == 0:
            continue
        by_hand = (math.sqrt(sum(v * v for v in r["y"][:n]))
                   / math.sqrt(sum(v * v for v in r["w_walked"][:n])))
        assert r["ratio"] == pytest.approx(by_hand, rel=1e-12)
        assert r["y_mean"] == pytest.approx(sum(r["y"][:n]) / n, rel=1e-12)


def test_l2_ratio_by_hand():
    """y = (3, 4), w = (0.5, 0, 9) over 2 pairs: 5 / 0.5 = 10; no disturbance: no ratio."""
    assert study.l2_ratio([3.0, 4.0], [0.5, 0.0, 9.0]) == (10.0, 5.0, 0.5, 2)
    assert study.l2_ratio([1.0], [0.0])[0] is None


def test_the_summary_counts_falls_by_cause_and_ratios_of_completed_runs(runs):
    report, result, _ = runs[1]
    for name, e in report["controllers"].items():
        mine = [r for r in result["runs"] if r["controller"] == name]
        completed = [r for r in mine if r["outcome"] == "completed"]
        done = [r["ratio"] for r in completed if not r["section_missed"]]
        assert e["runs"] == 3 and e["completed"] == len(completed)
        assert e["falls"] == 3 - len(completed) == sum(e["falls_by_cause"].values())
        assert e["ratio_runs"] == len(done) and e["section_missed"] == len(completed) - len(done)
        if done:
            assert e["ratio_median"] == pytest.approx(float(np.median(done)))
            assert e["ratio_max"] == pytest.approx(max(done))
        else:
            assert e["ratio_median"] is None and e["ratio_max"] is None


# --------------------------------------------------------------------------------------------
# --jobs, files, command line
# --------------------------------------------------------------------------------------------

def _without_timing(result: dict) -> dict:
    out = {k: v for k, v in result.items() if k not in ("timing", "files", "out")}
    out["runs"] = [{k: v for k, v in r.items() if k != "wall_s"} for r in result.get("runs", [])]
    return out


def test_jobs_1_and_jobs_2_give_the_same_results(runs):
    assert _without_timing(runs[1][1]) == _without_timing(runs[2][1])
    assert _without_timing(runs[1][0]) == _without_timing(runs[2][0])
    assert (runs[1][2] / "runs.csv").read_text() == (runs[2][2] / "runs.csv").read_text()


def test_the_files_and_the_json_report(runs):
    report, result, out = runs[1]
    for field in ("controllers", "sequences", "steps", "lambda", "seed", "model", "delay",
                  "gamma_min", "eta_star", "step_length_m", "files", "timing"):
        assert field in report, field
    assert "runs" not in report and len(result["runs"]) == 6
    for name in ("rw", "baseline"):
        for field in ("runs", "falls", "falls_by_cause", "completed", "ratio_median",
                      "ratio_max", "ratio_quantiles", "clearance_min_m"):
            assert field in report["controllers"][name], field
    rows = list(csv.DictReader(io.StringIO((out / "runs.csv").read_text())))
    assert [(int(r["sequence"]), r["controller"]) for r in rows] == [
        (r["sequence"], r["controller"]) for r in result["runs"]]
    for ext in ("png", "pdf"):
        assert (out / f"attenuation.{ext}").stat().st_size > 1000


def test_a_gain_file_brings_its_gamma(tmp_path, capsys):
    """--gain: the design file is read by its one reader (``OuterDesign``) and its gamma_min
    is reported and compared (rw ignores the gain: it has no outer loop)."""
    from robustwalk.controllers.outer_design import OuterDesign

    record = {**OuterDesign.load().record, "gamma_min": 3.3, "nu_deg": 5.14}
    gain = tmp_path / "gain.json"
    gain.write_text(json.dumps(record))
    code, out, err = _run(["--sequences", "1", "--steps", "2", "--model", "design",
                           "--no-progress", "--gain", str(gain), "--out", str(tmp_path / "o"),
                           "--json"], capsys)
    assert code == 0, err
    report = json.loads(out)
    assert report["gamma_min"] == 3.3 and report["gain_nu_deg"] == 5.14
    assert "fraction_below_gamma" in report["controllers"]["rw"]


def test_help_exits_0(capsys):
    with pytest.raises(SystemExit) as info:
        study.main(["--help"])
    assert info.value.code == 0
    text = " ".join(capsys.readouterr().out.split())
    assert "(default: 50)" in text and "(default: 20)" in text and "exit codes:" in text


@pytest.mark.parametrize("extra, words", [
    (["--controllers", "rw,rw"], "each controller once"),
    (["--controllers", "nope"], "unknown controller 'nope'"),
    (["--lambda", "0"], "> 0"),
    (["--sequences", "x"], "expected an integer"),
    (["--model", "toy"], "invalid choice"),
])
def test_bad_input_exits_2_with_one_line(extra, words, tmp_path, capsys):
    code, out, err = _run(["--out", str(tmp_path / "o"), *extra], capsys)
    assert code == 2 and out == "" and err.count("\n") == 1 and words in err, err
    assert not (tmp_path / "o").exists()


def test_a_malformed_gain_file_exits_2(tmp_path, capsys):
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    code, out, err = _run(["--gain", str(bad), "--out", str(tmp_path / "o")], capsys)
    assert code == 2 and "malformed gain file" in err and err.count("\n") == 1
    assert not (tmp_path / "o").exists()

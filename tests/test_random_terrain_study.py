"""The App. H.4 random-terrain study (``studies.random_terrain``): its terrains, its completion
rule, its statistics, and that its results depend on nothing but the terrains and controllers
(not on ``--jobs``, nor on being interrupted and resumed).

Most study runs here use the design model, whose H.4 walks end within a few steps; the
generator's own ranges for seeds 0-19 are in ``test_terrain.py``.
"""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path

import numpy as np
import pytest

import studies.random_terrain as study
import studies.statistics as stats
from robustwalk.terrain import parse_terrain, random_terrain, step
import studies.per_step as per_step


def _run(argv, capsys):
    code = study.main(argv)
    out, err = capsys.readouterr()
    return code, out, err


def _study(out: Path, runs: int, capsys, *extra) -> dict:
    """The study's report (``--json -``: summary.json's content, the invocation's timing and
    where it is stored); summary.json holds the report less those two."""
    code, report, err = _run(["--runs", str(runs), "--seed", "9000", "--model", "design",
                              "--no-progress", "--out", str(out), "--json", "-", *extra],
                             capsys)
    assert code == 0, err
    report = json.loads(report)
    stored = json.loads((out / "summary.json").read_text())
    assert stored == {k: v for k, v in report.items() if k not in ("timing", "out")}
    return report


def _without_timing(summary: dict) -> dict:
    """What two studies of the same runs share: not the invocation's timing, where they are
    stored, or the stored walks' own wall times."""
    return {k: v for k, v in summary.items() if k not in ("timing", "out", "walks_wall_s_total")}


# --------------------------------------------------------------------------------------------
# terrains and seeds
# --------------------------------------------------------------------------------------------

def test_run_i_walks_the_h4_terrain_of_seed_plus_i():
    """Run i of a study with --seed S is random:S+i; for the 150 terrains of a thesis-sized
    study each has H.4's 12 risers of 1.5-5 cm and treads of 35-65 cm, flat after the last."""
    seeds = study.terrain_seeds(9000, 150)
    assert seeds == list(range(9000, 9150))
    for s in seeds:
        ground = parse_terrain(f"random:{s}")
        assert ground == random_terrain(s) == random_terrain(s)
        x, _, _ = ground.risers()
        change = np.diff(ground.heights)
        assert x.size == 12 and np.all((np.abs(change) >= 0.015) & (np.abs(change) <= 0.05))
        assert np.all((np.diff(x) >= 0.35) & (np.diff(x) <= 0.65))
        assert ground.height(x[-1] + 50.0) == ground.heights[-1]


# --------------------------------------------------------------------------------------------
# Wilson interval
# --------------------------------------------------------------------------------------------

def test_wilson_interval_of_57_failures_in_150_runs():
    """By hand, n = 150, k = 57 (the thesis's 38 %), z = 1.959964, z^2 = 3.841459:
    p = 0.38; centre = p + z^2/2n = 0.38 + 0.012805 = 0.392805;
    half = z sqrt(p(1-p)/n + z^2/4n^2) = 1.959964 sqrt(0.0015707 + 0.0000427) = 0.078725;
    scale = 1 + z^2/n = 1.025610; interval = (0.314080, 0.471530) / 1.025610
    = (0.30624, 0.45976)."""
    lo, hi = stats.wilson_interval(57, 150)
    assert lo == pytest.approx(0.30624, abs=1e-5)
    assert hi == pytest.approx(0.45976, abs=1e-5)


def test_wilson_interval_at_the_ends():
    """k = 0: (0, z^2/(n + z^2)) = (0, 3.841459/153.841459 = 0.024970); k = n mirrors it;
    no runs: no interval."""
    assert stats.wilson_interval(0, 150) == pytest.approx([0.0, 0.024970], abs=1e-6)
    assert stats.wilson_interval(150, 150) == pytest.approx([1 - 0.024970, 1.0], abs=1e-6)
    assert stats.wilson_interval(0, 0) is None


def test_summary_counts_stalled_and_numerical_as_other():
    def rec(controller, outcome, cause):
        return {"controller": controller, "outcome": outcome, "cause": cause}

    records = ([rec("rw", "completed", None)] * 5 + [rec("rw", "fell", "slipping")] * 2
               + [rec("rw", "fell", "numerical"), rec("rw", "fell", "stalled"),
                  rec("rw", "fell", "other")] + [rec("baseline", "fell", "tripping")] * 2)
    s = study.summarise(records, ["rw", "baseline"])
    rw = s["rw"]
    assert rw["counts"]["runs"] == 10 and rw["counts"]["failures"] == 5
    assert rw["failure_rate"] == 0.5 and rw["slipping"] == 0.2 and rw["other"] == 0.3
    assert rw["numerical"] == 0.1 and rw["stalled"] == 0.1 and rw["tripping"] == 0.0
    assert rw["ci95"]["failure_rate"] == stats.wilson_interval(5, 10)
    assert rw["ci95"]["other"] == stats.wilson_interval(3, 10)
    assert s["baseline"]["failure_rate"] == 1.0 and s["baseline"]["tripping"] == 1.0


# --------------------------------------------------------------------------------------------
# the completion rule
# --------------------------------------------------------------------------------------------

def test_a_run_completes_at_the_fifth_step_onto_the_flat():
    """On flat floor, judged against a terrain whose only riser is at x = 1 m: the run
    completes at the step whose start is the fifth with the stance toe beyond 1 m (the design
    model's stance-toe anchor, read independently of the study's kinematics)."""
    from robustwalk.controllers.registry import make_controller
    from robustwalk.gait import load_gait
    from robustwalk.gait.start import design_start
    from robustwalk.simulator import DesignModel
    from robustwalk.simulator import simulate

    gait = load_gait()
    model = DesignModel()
    traj = simulate(model, make_controller("rw", gait, model="design"), design_start(gait),
                    steps=12)
    assert traj.outcome == "completed"
    anchors = [float(s.anchor[0]) for s in traj.step_start_states]
    beyond = [k for k in range(1, len(anchors)) if anchors[k] > 1.0]
    verdict = study.judge(traj, step(0.02, at=1.0), model.params)
    assert verdict["outcome"] == "completed" and verdict["cause"] is None
    assert verdict["steps"] == beyond[4]
    # judged against a riser too far to reach in 12 steps, the walk needs more steps
    assert study.judge(traj, step(0.02, at=20.0), model.params) is None


@pytest.fixture
def one_millimetre_drop(monkeypatch):
    """Replace the H.4 terrain of every run by a 1 mm drop at x = 1 m, which the design model
    walks (it cannot take H.4's 1.5-5 cm): a run that completes."""
    import robustwalk.terrain as terrain_module

    ground = terrain_module.from_profile([{"x": 0.0, "h": 0.0}, {"x": 1.0, "h": -0.001}])
    monkeypatch.setattr(terrain_module, "parse_terrain", lambda spec: ground)
    return ground


def test_a_completed_walk_is_recorded_at_its_fifth_flat_step(one_millimetre_drop):
    record = study.walk_run(0, terrain_seed=0, controller="rw", model="design")
    assert record["outcome"] == "completed" and record["cause"] is None
    assert record["steps_requested"] == math.ceil(1.0 / study.STEP_LENGTH_LOWER) + 5
    # 0.39 m steps from x = 0: the toe is beyond 1 m from the third step start on
    assert record["steps"] == 7
    assert record["fall_time_s"] is None and record["fall_riser"] is None
    assert 0.9 <= record["step_speed_mps"] <= 1.1  # the gait's speed (Sec. 5.1.1)
    assert 2.0 < record["distance_m"] < 3.5


def test_a_walk_too_short_to_complete_is_given_more_steps(one_millimetre_drop, monkeypatch):
    monkeypatch.setattr(study, "STEP_LENGTH_LOWER", 2.0)  # 1 + 5 = 6 steps: one too few
    record = study.walk_run(0, terrain_seed=0, controller="rw", model="design")
    assert record["outcome"] == "completed" and record["steps"] == 7
    assert record["steps_requested"] == 12
    monkeypatch.setattr(study, "MAX_WALK_STEPS", 6)  # and if it may not walk longer: stalled
    record = study.walk_run(0, terrain_seed=0, controller="rw", model="design")
    assert (record["outcome"], record["cause"], record["steps"]) == ("fell", "stalled", 6)


# --------------------------------------------------------------------------------------------
# the study: stored, resumable, independent of --jobs
# --------------------------------------------------------------------------------------------

def test_an_interrupted_study_resumed_gives_the_same_results(tmp_path, capsys):
    straight = tmp_path / "straight"
    whole = _study(straight, 4, capsys)
    assert whole["timing"]["walked_now"] == 4

    resumed = tmp_path / "resumed"
    _study(resumed, 2, capsys)  # stopped half way
    again = _study(resumed, 4, capsys)
    assert again["timing"]["walked_now"] == 2 and again["timing"]["stored_before"] == 2
    assert _without_timing(again) == _without_timing(whole)
    assert (resumed / "runs.csv").read_text() == (straight / "runs.csv").read_text()

    # a walk lost in an interruption (its file never written) is walked again, alone
    (resumed / "runs" / "design" / "rw" / "9001.json").unlink()
    third = _study(resumed, 4, capsys)
    assert third["timing"]["walked_now"] == 1
    assert _without_timing(third) == _without_timing(whole)
    assert (resumed / "runs.csv").read_text() == (straight / "runs.csv").read_text()
    rows = (straight / "runs.csv").read_text().splitlines()
    assert len(rows) == 5 and [r.split(",")[1] for r in rows[1:]] == ["9000", "9001", "9002",
                                                                        "9003"]


@pytest.mark.slow
def test_a_study_killed_by_ctrl_c_and_run_again_equals_one_straight_through(tmp_path, capsys):
    """SIGINT while the walks run (exit 130, the finished walks kept), then the same command
    again: the same summary and rows as a study never interrupted."""
    import os
    import re
    import signal
    import subprocess
    import sys
    import time

    root = Path(__file__).resolve().parents[1]
    killed = tmp_path / "killed"
    argv = ["--runs", "60", "--seed", "9000", "--model", "design", "--out", str(killed)]
    proc = subprocess.Popen([sys.executable, "-m", "studies.random_terrain", *argv], cwd=root,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            env={**os.environ, "PYTHONPATH": str(root)})
    os.set_blocking(proc.stderr.fileno(), False)
    err = b""
    deadline = time.monotonic() + 120
    started = re.compile(rb"\| [1-9]\d*/60 ")  # a walk is stored
    while not started.search(err) and proc.poll() is None and time.monotonic() < deadline:
        err += proc.stderr.read() or b""
        time.sleep(0.02)
    assert proc.poll() is None, err.decode()
    proc.send_signal(signal.SIGINT)
    os.set_blocking(proc.stderr.fileno(), True)
    err += proc.communicate(timeout=60)[1] or b""
    assert proc.returncode == 130
    stored = list((killed / "runs" / "design" / "rw").glob("*.json"))
    # it says what it kept, and that it did not rebuild the summary
    assert (f"({len(stored)} of 60 walks stored in {killed}; runs.csv and summary.json not "
            "rebuilt; the same command again walks the rest)").encode() in err, err.decode()
    assert 1 <= len(stored) < 60 and not (killed / "summary.json").exists()
    assert not [p for p in killed.rglob("*") if p.name.startswith(".")]  # no temporaries

    resumed = _study(killed, 60, capsys)
    assert resumed["timing"]["stored_before"] == len(stored)
    straight = _study(tmp_path / "straight", 60, capsys)
    assert _without_timing(resumed) == _without_timing(straight)
    assert (killed / "runs.csv").read_text() == (tmp_path / "straight" / "runs.csv").read_text()


def test_a_rerun_that_walks_nothing_leaves_the_files_byte_for_byte(tmp_path, capsys):
    _study(tmp_path, 2, capsys)
    files = [tmp_path / "summary.json", tmp_path / "runs.csv"]
    before = [(f.read_bytes(), f.stat().st_mtime_ns) for f in files]
    again = _study(tmp_path, 2, capsys, "--jobs", "1")
    assert again["timing"]["walked_now"] == 0 and again["timing"]["stored_before"] == 2
    assert [(f.read_bytes(), f.stat().st_mtime_ns) for f in files] == before
    assert "timing" not in json.loads(files[0].read_text())


def test_the_progress_bar_counts_this_invocations_walks_only(tmp_path, capsys):
    _study(tmp_path, 2, capsys)
    code, _, err = _run(["--runs", "3", "--seed", "9000", "--model", "design", "--out",
                         str(tmp_path)], capsys)
    assert code == 0, err
    assert "random terrain (2 stored before)" in err and "1/1 " in err and "/3 " not in err


def test_a_run_stored_under_another_protocol_is_walked_again(tmp_path, capsys):
    _study(tmp_path, 1, capsys)
    path = tmp_path / "runs" / "design" / "rw" / "9000.json"
    record = json.loads(path.read_text())
    record["protocol"]["gait_sha256"] = "0" * 16  # stored with another gait
    record["outcome"] = "completed"
    path.write_text(json.dumps(record))
    summary = _study(tmp_path, 1, capsys)
    assert summary["timing"]["walked_now"] == 1
    assert json.loads(path.read_text())["protocol"] == study.protocol("design", "rw")
    assert summary["controllers"]["rw"]["counts"]["completed"] == 0

    record = json.loads(path.read_text())
    del record["fall_tread"]  # stored before the record had this field
    path.write_text(json.dumps(record))
    assert _study(tmp_path, 1, capsys)["timing"]["walked_now"] == 1
    path.write_text(path.read_text()[:40])  # a truncated file (not from the atomic writer)
    assert _study(tmp_path, 1, capsys)["timing"]["walked_now"] == 1
    assert _study(tmp_path, 1, capsys)["timing"]["walked_now"] == 0


@pytest.mark.slow  # two loky workers start and load the compiled kernels: about 10 s
def test_jobs_1_and_jobs_2_agree(tmp_path, capsys):
    one = _study(tmp_path / "one", 3, capsys, "--jobs", "1")
    two = _study(tmp_path / "two", 3, capsys, "--jobs", "2")
    assert _without_timing(one) == _without_timing(two)
    rows = [(tmp_path / d / "runs.csv").read_text() for d in ("one", "two")]
    assert rows[0] == rows[1]


@pytest.mark.slow  # a loopback dask LocalCluster starts two workers that load the kernels
def test_a_dask_cluster_gives_the_loky_study(tmp_path, capsys):
    """Three terrains, three controllers, serially on loky and on a dask LocalCluster (two
    worker processes): the same summary and the same rows."""
    pytest.importorskip("distributed")
    kw = ("--controllers", "rw,rw+outer,rw+outer+re")
    loky = _study(tmp_path / "loky", 3, capsys, *kw)
    dask = _study(tmp_path / "dask", 3, capsys, *kw, "--backend", "dask", "--jobs", "2")
    assert dask["timing"]["backend"] == "dask"
    assert _without_timing(loky) == _without_timing(dask)
    rows = [(tmp_path / d / "runs.csv").read_text() for d in ("loky", "dask")]
    assert rows[0] == rows[1]


def test_realistic_sensing_is_part_of_the_protocol(tmp_path, capsys):
    """A directory walked with exact readings is walked again with realistic ones (quantised
    encoders, numerical rates), and the summary says which."""
    exact = _study(tmp_path, 1, capsys)
    real = _study(tmp_path, 1, capsys, "--sensing", "realistic")
    assert exact["sensing"] == "exact" and real["sensing"] == "realistic"
    assert real["timing"]["walked_now"] == 1
    stored = json.loads(next((tmp_path / "runs").rglob("*.json")).read_text())
    assert stored["protocol"]["sensing"] == "realistic"


def test_every_pair_is_tested_with_its_power(tmp_path, capsys):
    """Three controllers give three pairs, in --controllers order, each with the exact
    McNemar p and the power at its observed discordance (``studies.statistics``)."""
    summary = _study(tmp_path, 2, capsys, "--controllers", "rw,baseline,rw-clamped")
    pairs = [(p["a"], p["b"]) for p in summary["paired"]]
    assert pairs == [("rw", "baseline"), ("rw", "rw-clamped"), ("baseline", "rw-clamped")]
    for p in summary["paired"]:
        n, ab, ba = p["terrains"], p["a_fails_b_survives"], p["b_fails_a_survives"]
        assert p["mcnemar_exact_p"] == stats.mcnemar_exact(ab, ba)
        assert p["power_at_observed"] == stats.mcnemar_power(n, ab / n, ba / n)


def test_rows_say_where_and_how_each_run_ended(tmp_path, capsys):
    """Design-model walks of H.4 terrains end early (it cannot take a 1.5 cm change):
    each row is a fall with a simulator cause, at a riser the hip passed and the tread under
    the stance toe, at a time within the walk."""
    summary = _study(tmp_path, 2, capsys, "--controllers", "rw,baseline")
    import csv

    rows = list(csv.DictReader((tmp_path / "runs.csv").open()))
    assert [(r["run"], r["controller"]) for r in rows] == [("0", "rw"), ("0", "baseline"),
                                                           ("1", "rw"), ("1", "baseline")]
    for r in rows:
        ground = parse_terrain(f"random:{r['terrain_seed']}")
        x, _, _ = ground.risers()
        if r["outcome"] == "fell":
            assert r["cause"] in ("falling_back", "tripping", "slipping", "stalled", "numerical",
                                  "other")
            riser, tread = int(r["fall_riser"]), int(r["fall_tread"])
            hip, toe = float(r["fall_hip_x_m"]), float(r["fall_toe_x_m"])
            edges = np.concatenate(([-np.inf], x, [np.inf]))
            assert edges[riser] <= hip < edges[riser + 1]  # passed `riser` risers
            assert edges[tread] <= toe < edges[tread + 1]  # on tread `tread`
            assert abs(hip - toe) < 1.0  # hip and toe are a leg apart
            assert 0.0 < float(r["fall_time_s"]) < 200.0
            if riser:
                assert float(r["fall_riser_change_m"]) == pytest.approx(
                    ground.heights[riser] - ground.heights[riser - 1])
            else:
                assert r["fall_riser_change_m"] == ""
        assert math.isfinite(float(r["step_speed_mps"]))
    for name in ("rw", "baseline"):
        e = summary["controllers"][name]
        assert e["counts"]["runs"] == 2
        assert set(e["ci95"]) == {"failure_rate", "falling_back", "tripping", "slipping", "other"}
        assert e["failure_rate"] == pytest.approx(e["counts"]["failures"] / 2)


@pytest.mark.slow
def test_detailed_model_study_is_the_same_with_two_jobs(tmp_path, capsys):
    """Two H.4 terrains on the detailed model, serially and with two workers."""
    args = ["--runs", "2", "--seed", "9000", "--no-progress"]
    for jobs, out in (("1", tmp_path / "one"), ("2", tmp_path / "two")):
        code, _, err = _run(args + ["--jobs", jobs, "--out", str(out)], capsys)
        assert code == 0, err
    one = json.loads((tmp_path / "one" / "summary.json").read_text())
    two = json.loads((tmp_path / "two" / "summary.json").read_text())
    assert one["model"] == "detailed" and _without_timing(one) == _without_timing(two)
    rows = [(tmp_path / d / "runs.csv").read_text() for d in ("one", "two")]
    assert rows[0] == rows[1]


# --------------------------------------------------------------------------------------------
# bad input: one line, exit 2, before any work
# --------------------------------------------------------------------------------------------

BAD = [
    (["--controllers", "rw+inner"], "unknown controller 'rw+inner'"),
    (["--controllers", "rw,,baseline"], "comma-separated"),
    (["--controllers", "rw,rw"], "each controller once"),
    (["--runs", "0"], ">= 1"),
    (["--runs", "100000"], "<= 10000"),
    (["--runs", "two"], "expected an integer"),
    (["--seed", "-1"], ">= 0"),
    (["--seed", "1.5"], "expected an integer"),
    (["--jobs", "0"], ">= 1"),
    (["--backend", "spark"], "invalid choice: 'spark'"),
    (["--scheduler", "tcp://127.0.0.1:1"], "dask backend only"),
    (["--model", "toy"], "invalid choice"),
]


@pytest.mark.parametrize("extra, words", BAD)
def test_bad_input_exits_2_with_one_line(extra, words, tmp_path, capsys):
    out = tmp_path / "out"
    code, stdout, err = _run(["--out", str(out), *extra], capsys)
    assert code == 2 and stdout == "" and "Traceback" not in err
    assert err.count("\n") == 1 and words in err, err
    assert not out.exists()


def test_out_onto_a_file_exits_2(tmp_path, capsys):
    a_file = tmp_path / "f"
    a_file.write_text("")
    code, _, err = _run(["--runs", "1", "--model", "design", "--out", str(a_file)], capsys)
    assert code == 2 and "not a directory" in err and err.count("\n") == 1
    assert a_file.read_text() == ""


def test_every_stored_run_keeps_its_per_step_record(tmp_path, capsys):
    """One value per step in each column, for the steps 0..k of the run (k: the step a fall
    ended in); the height changes are those of the terrain under the stance toes, the last
    step's speed the row's step_speed_mps; no touchdown bounces on the rigid design model."""
    _study(tmp_path, 2, capsys)
    for seed in (9000, 9001):
        record = json.loads((tmp_path / "runs" / "design" / "rw" / f"{seed}.json").read_text())
        steps = record["per_step"]
        assert set(steps) == set(per_step.PER_STEP_DECIMALS)
        last = record["steps"] if record["outcome"] == "fell" else record["steps"] - 1
        assert steps["step"] == list(range(last + 1))
        ground = parse_terrain(f"random:{seed}")
        toe = steps["toe_x_m"]
        expected = [0.0] + [ground.height(b) - ground.height(a) for a, b in zip(toe, toe[1:])]
        assert steps["height_change_m"] == pytest.approx(expected, abs=1e-5)
        assert steps["same_sign_run"] == per_step.same_sign_runs(steps["height_change_m"])[0]
        assert steps["hip_speed_mps"][-1] == pytest.approx(record["step_speed_mps"], abs=1e-5)
        assert steps["td_liftoffs"] == [None] * (last + 1)
        assert steps["start_s"] == sorted(steps["start_s"]) and steps["start_s"][0] == 0.0


# --------------------------------------------------------------------------------------------
# the paired comparison (exact McNemar)
# --------------------------------------------------------------------------------------------

def test_exact_mcnemar_by_hand():
    """b = 7, c = 1: the two-sided binomial p of 7 in 8 at 1/2 is 2 (C(8,0) + C(8,1)) / 2^8
    = 2 * 9 / 256 = 0.0703125; symmetric in b, c; b = c gives 1; no discordant pair gives 1;
    b = 5, c = 0: 2 / 2^5 = 0.0625."""
    assert stats.mcnemar_exact(7, 1) == pytest.approx(0.0703125, abs=1e-12)
    assert stats.mcnemar_exact(1, 7) == pytest.approx(0.0703125, abs=1e-12)
    assert stats.mcnemar_exact(3, 3) == 1.0
    assert stats.mcnemar_exact(0, 0) == 1.0
    assert stats.mcnemar_exact(5, 0) == pytest.approx(0.0625, abs=1e-12)


def test_paired_counts_discordant_terrains_and_the_table_shows_them():
    """Ten terrains: a fails alone on 7, b alone on 1, both on 1, neither on 1."""
    outcomes = ([("fell", "completed")] * 7 + [("completed", "fell")] + [("fell", "fell")]
                + [("completed", "completed")])
    records = []
    for seed, (oa, ob) in enumerate(outcomes):
        for name, outcome in (("a", oa), ("b", ob)):
            records.append({"controller": name, "terrain_seed": seed, "outcome": outcome})
    (p,) = study.paired(records, ["a", "b"])
    assert p == {"a": "a", "b": "b", "terrains": 10, "a_fails_b_survives": 7,
                 "b_fails_a_survives": 1, "both_fail": 1, "both_survive": 1,
                 "mcnemar_exact_p": pytest.approx(0.0703125, abs=1e-12),
                 "power_at_observed": stats.mcnemar_power(10, 0.7, 0.1),
                 "terrains_for_80pct_power": stats.runs_for_power(0.7, 0.1)}
    assert study.paired(records, ["a"]) == []
    summary = {"controllers": {}, "paired": [p], "model": "design", "seed": 0, "runs": 10,
               "timing": {"walked_now": 0, "stored_before": 20, "wall_s": 0.0}}
    table = study.format_table(summary)
    assert ("paired: on the same 10 terrains, a failed where b did not on 7, b where a did not "
            "on 1, both failed on 1 and neither on 1; no significant difference at the 5 % "
            "level (exact McNemar p = 0.07); were the observed rates the true ones, 10 "
            "terrains would find the difference with probability 48 %, 18 would find it with "
            "80 %.") in table
    # significant, and the one tie a single terrain gives
    strong = {**p, "terrains": 30, "both_survive": 21, "mcnemar_exact_p": 0.01,
              "power_at_observed": 0.9}
    assert "b fails less often (exact McNemar p = 0.01, below 0.05); were" in \
        stats.paired_sentence(strong)
    tie = {"a": "rw", "b": "rw+outer", "terrains": 1, "a_fails_b_survives": 0,
           "b_fails_a_survives": 0, "both_fail": 1, "both_survive": 0, "mcnemar_exact_p": 1.0,
           "power_at_observed": 0.0, "terrains_for_80pct_power": None}
    assert stats.paired_sentence(tie) == (
        "paired: on the same 1 terrain, rw failed where rw+outer did not on 0, rw+outer where "
        "rw did not on 0, both failed on 1 and neither on 0; no terrain tells them apart "
        "(exact McNemar p = 1).")


def test_a_two_controller_study_has_the_paired_section(tmp_path, capsys):
    """Two controllers on the same two design-model terrains: the paired counts agree with
    the runs' outcomes; a one-controller study has no paired section."""
    summary = _study(tmp_path / "two", 2, capsys, "--controllers", "rw,baseline")
    (p,) = summary["paired"]
    rows = list(csv.DictReader(io.StringIO((tmp_path / "two" / "runs.csv").read_text())))
    fell = {(r["controller"], r["terrain_seed"]): r["outcome"] != "completed" for r in rows}
    seeds = sorted({s for _, s in fell})
    assert p["a"] == "rw" and p["b"] == "baseline" and p["terrains"] == 2
    assert p["a_fails_b_survives"] == sum(fell[("rw", s)] and not fell[("baseline", s)]
                                          for s in seeds)
    assert p["b_fails_a_survives"] == sum(fell[("baseline", s)] and not fell[("rw", s)]
                                          for s in seeds)
    assert p["mcnemar_exact_p"] == stats.mcnemar_exact(p["a_fails_b_survives"],
                                                       p["b_fails_a_survives"])
    assert "paired" not in _study(tmp_path / "one", 1, capsys)


def test_a_height_range_is_part_of_the_protocol_and_the_terrains(tmp_path):
    """``--heights`` walks random:SEED:HMIN:HMAX; the range is in each run's protocol (so a
    directory's runs of another range are walked again) and in the summary; H.4's own range
    leaves the protocol as it was."""
    from robustwalk.terrain import H4_HEIGHTS

    out = tmp_path / "study"
    rough = study.run_study(1, seed=9000, controllers=["rw"], model="design", out=out,
                            progress=False, heights=(0.02, 0.065))
    assert rough.summary["terrains"] == ["random:9000:0.02:0.065"]
    assert rough.summary["heights_m"] == [0.02, 0.065]
    record = json.loads(study.run_path(out, "design", "rw", 9000).read_text())
    assert record["protocol"]["heights_m"] == [0.02, 0.065]
    assert "heights_m" not in study.protocol("design", "rw", H4_HEIGHTS)
    assert study.load_run(study.run_path(out, "design", "rw", 9000),
                          study.protocol("design", "rw")) is None  # another range: walk again
    h4 = study.run_study(1, seed=9000, controllers=["rw"], model="design", out=out,
                         progress=False)
    assert h4.summary["terrains"] == ["random:9000"] and h4.summary["timing"]["walked_now"] == 1

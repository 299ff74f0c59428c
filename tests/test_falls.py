"""The fall analysis: the per-step record each stored run of
``studies.random_terrain`` keeps, and ``studies.falls``, which reads a study's stored runs.

The record is checked on a short detailed-model walk over a blind 3 cm step-down and on a
hand-made trajectory whose touchdown bounces are counted by hand; the analysis on hand-made
stored runs whose counts, medians and quartiles are worked out in the docstrings.
"""

from __future__ import annotations

import json
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

import studies.falls as falls
import studies.random_terrain as study
from robustwalk.terrain import step
import studies.per_step as step_record


def _run(argv, capsys):
    code = falls.main(argv)
    out, err = capsys.readouterr()
    return code, out, err


def _one_line_error(code, out, err, words):
    assert code == 2 and out == "" and "Traceback" not in err, err
    assert err.count("\n") == 1 and words in err, err


# --------------------------------------------------------------------------------------------
# the per-step record
# --------------------------------------------------------------------------------------------

def test_same_sign_rows_skip_flat_steps_and_restart_at_a_change_of_sign():
    """(0, -2, 0, -3, +1, +2, -1, -1) cm: the second step on a tread neither ends nor breaks a
    row of drops; lengths (0, 1, 0, 2, 1, 2, 1, 2), sums (0, -2, 0, -5, 1, 3, -1, -2) cm."""
    lengths, sums = step_record.same_sign_runs([0.0, -0.02, 0.0, -0.03, 0.01, 0.02, -0.01, -0.01])
    assert lengths == [0, 1, 0, 2, 1, 2, 1, 2]
    assert sums == pytest.approx([0.0, -0.02, 0.0, -0.05, 0.01, 0.03, -0.01, -0.02])
    assert step_record.same_sign_runs([]) == ([], [])


def _hand_made_landing():
    """A right toe lands at t = 10.5 ms while the left is in stance; the step is relabelled at
    11 ms (sample 11 on: right in stance, its switch in column 0). Its switch, by sample
    (1 ms): closed 11-13, open 14-16, closed 17-20, open 21, closed 22-200; the normal force
    peaks at 900 N at sample 12. So 2 lift-offs and 4 ms airborne in the 100 ms window
    (samples 11-110), the lift-off at 150 ms outside it."""
    n = 200
    t = np.arange(n) * 1e-3
    stance = np.where(np.arange(n) >= 11, 1, 0).astype(np.int8)
    step_of = np.where(np.arange(n) >= 11, 1, 0).astype(np.int32)
    landing_closed = np.ones(n, bool)
    landing_closed[:11] = False
    landing_closed[14:17] = False
    landing_closed[21] = False
    landing_closed[150:153] = False  # after the window
    switches = np.zeros((n, 4), bool)
    grf = np.zeros((n, 4))
    force = np.where(landing_closed, 500.0, 0.0)
    force[12] = 900.0
    force[150:153] = 0.0
    after = np.arange(n) >= 11
    switches[after, 0] = landing_closed[after]  # the new stance toe, after relabelling
    grf[after, 1] = force[after]
    switches[~after, 0] = True  # the old stance toe (left) before relabelling
    grf[~after, 1] = 600.0
    switches[~after, 1] = landing_closed[~after]
    grf[~after, 3] = force[~after]
    events = [{"t": 0.0105, "kind": "touchdown"}, {"t": 0.011, "kind": "relabel"},
              {"t": 0.03, "kind": "touchdown"}]  # the old stance toe set down again: later
    return SimpleNamespace(model="detailed", t=t, stance=stance, step=step_of,
                           switches=switches, grf=grf, events=events,
                           step_start_times=[0.0, 0.011])


def test_touchdown_bounces_are_counted_on_the_landing_toe():
    traj = _hand_made_landing()
    liftoffs, airborne, peak = step_record.touchdown_contact(traj, 1, len(traj.t) - 1)
    assert liftoffs == 2 and airborne == pytest.approx(0.004) and peak == 900.0
    # the run ended at sample 15, in the first bounce: one lift-off, 2 ms so far
    assert step_record.touchdown_contact(traj, 1, 15) == (1, pytest.approx(0.002), 900.0)
    assert step_record.touchdown_contact(traj, 0, len(traj.t) - 1) is None  # the stored start
    traj.model = "design"  # a rigid impact pins the toe: nothing to count
    assert step_record.touchdown_contact(traj, 1, len(traj.t) - 1) is None


@pytest.fixture(scope="module")
def step_down_walk():
    """rw on the detailed model over a blind 3 cm step-down 1 m ahead, 5 steps."""
    from robustwalk.controllers.registry import make_controller
    from robustwalk.gait import load_gait
    from robustwalk.gait.start import detailed_start
    from robustwalk.simulator import DetailedModel, simulate

    ground = step(-0.03)
    gait = load_gait()
    model = DetailedModel()
    traj = simulate(model, make_controller("rw", gait, model="detailed"),
                    detailed_start(gait, ground)[0], terrain=ground, steps=5)
    return traj, ground, model


def test_the_step_down_is_on_the_step_that_lands_past_the_riser(step_down_walk):
    traj, ground, model = step_down_walk
    # as for a completed run: the steps before the last one begun, which the walk ended at
    last = traj.steps - 1
    end = int(np.searchsorted(traj.step, traj.steps))
    rec = step_record.step_records(traj, ground, model.params, last, end)
    assert rec["step"] == list(range(last + 1))
    assert len(set(map(len, rec.values()))) == 1
    toe = np.array(rec["toe_x_m"])
    down = int(np.argmax(toe > 1.0))  # the first step whose new stance toe is past the riser
    assert down >= 1 and toe[down - 1] < 1.0
    expected = [0.0] * len(toe)
    expected[down] = -0.03
    assert rec["height_change_m"] == pytest.approx(expected, abs=1e-9)
    assert rec["same_sign_run"] == [1 if k == down else 0 for k in rec["step"]]
    assert rec["same_sign_change_m"] == pytest.approx(expected, abs=1e-9)
    assert rec["start_s"] == pytest.approx(traj.step_start_times[:last + 1], abs=1e-4)
    assert all(0.5 < v < 2.0 for v in rec["hip_speed_mps"])
    assert all(-0.5 < v < 0.5 for v in rec["torso_rad"])
    assert rec["td_liftoffs"][0] is None and rec["td_peak_force_n"][0] is None
    for k in rec["step"][1:]:
        assert rec["td_liftoffs"][k] >= 0 and 0.0 <= rec["td_airborne_s"][k] <= 0.1
        assert rec["td_peak_force_n"][k] > 500.0  # a 60 kg robot landing
        assert (rec["td_airborne_s"][k] > 0) == (rec["td_liftoffs"][k] > 0)


# --------------------------------------------------------------------------------------------
# the analysis, on hand-made stored runs
# --------------------------------------------------------------------------------------------

#: (seed, outcome, cause, height changes (m), mean hip speeds (m/s), lift-offs) of each step
HAND_MADE = [
    (1, "completed", None, [0.0, 0.0, -0.02, -0.03, 0.0], [0.9, 1.0, 1.1, 1.2, 0.9],
     [None, 2, 1, 3, 2]),
    (2, "fell", "slipping", [0.0, -0.02, -0.04, -0.03], [0.9, 1.05, 1.15, 1.3],
     [None, 2, 1, 3]),
    (3, "fell", "falling_back", [0.0, 0.03, 0.02], [0.9, 0.8, 0.5], [None, 2, 1]),
    (4, "fell", "slipping", [0.0, 0.02, -0.05], [0.9, 0.95, 1.4], [None, 0, 2]),
]


def _record(seed, outcome, cause, changes, speeds, liftoffs, version=study.PROTOCOL_VERSION,
            gait="a" * 16):
    # copies: a test that edits a record must not edit HAND_MADE for the tests after it
    changes, speeds, liftoffs = list(changes), list(speeds), list(liftoffs)
    n = len(changes)
    lengths, sums = step_record.same_sign_runs(changes)
    per_step = {
        "step": list(range(n)), "start_s": [0.4 * k for k in range(n)],
        "toe_x_m": [0.39 * k for k in range(n)], "height_change_m": changes,
        "same_sign_run": lengths, "same_sign_change_m": sums, "hip_speed_mps": speeds,
        "hip_rate_start_mps": [s + 0.2 for s in speeds], "torso_rad": [-0.1] * n,
        "torso_rate_radps": [0.0] * n, "td_liftoffs": liftoffs,
        "td_airborne_s": [None if v is None else 0.01 * v for v in liftoffs],
        "td_peak_force_n": [None if v is None else 4000.0 for v in liftoffs],
        "td_impact_ns": [None if v is None else 19.0 for v in liftoffs],
        "td_impact_window_ns": [None if v is None else 22.0 for v in liftoffs],
    }
    return {"run": seed, "terrain_seed": seed, "controller": "rw", "model": "detailed",
            "outcome": outcome, "cause": cause, "steps": n - 1 if cause else n,
            "per_step": per_step,
            "protocol": {"version": version, "model": "detailed", "controller": "rw",
                         "gait_sha256": gait, "flat_steps": study.FLAT_STEPS}}


def _store(directory: Path, records) -> Path:
    folder = directory / "runs" / "detailed" / "rw"
    folder.mkdir(parents=True, exist_ok=True)
    for r in records:
        (folder / f"{r['terrain_seed']}.json").write_text(json.dumps(r))
    return directory


@pytest.fixture
def hand_made_study(tmp_path) -> Path:
    return _store(tmp_path / "study", [_record(*r) for r in HAND_MADE])


def test_where_the_hand_made_runs_fall(hand_made_study):
    """Fall steps: run 2's step 3 (drop after drops, the third in a row), run 3's step 2 (a rise
    after a rise, the second), run 4's step 2 (a drop after a rise, the first). Steps taken
    (landings, step 0 excluded): drops 2 + 2 + 2 = 6, flat 2, rises 1 + 1 + 1 = 3."""
    runs, older = falls.load_runs(hand_made_study, "detailed", "rw")
    assert [r["terrain_seed"] for r in runs] == [1, 2, 3, 4] and older == 0
    a = falls.analyse(runs)
    assert (a["runs"], a["completed"], a["failures"]) == (4, 1, 3)
    assert a["causes"]["slipping"] == 2 and a["causes"]["falling_back"] == 1
    assert a["causes"]["tripping"] == 0
    assert a["steps"] == {"fall": 3, "survived": 8}
    w = a["where"]
    assert w["fall_step"] == {"drop": 2, "flat": 0, "rise": 1}
    assert w["previous_then_fall"]["drop"] == {"drop": 1, "flat": 0, "rise": 0}
    assert w["previous_then_fall"]["rise"] == {"drop": 1, "flat": 0, "rise": 1}
    assert w["streak_at_fall"] == {"drop 1": 1, "drop 3": 1, "rise 2": 1}
    assert w["steps_by_streak"] == {"none": 1, "drop 1": 3, "drop 2": 3, "drop 3": 1, "rise 1": 2,
                                    "rise 2": 1}
    assert w["steps_by_sign"] == {"drop": 6, "flat": 2, "rise": 3}
    assert w["falls_per_step"] == pytest.approx({"drop": 2 / 6, "flat": 0.0, "rise": 1 / 3})
    assert sum(w["riser_ahead"].values()) == 3
    assert a["step_length_m"] == pytest.approx(0.39)
    assert a["per_cause"]["slipping"]["where"]["fall_step"] == {"drop": 2, "flat": 0, "rise": 0}
    assert set(a["per_cause"]) == {"slipping", "falling_back"}


def test_speed_and_touchdown_medians_of_the_hand_made_runs(hand_made_study):
    """Mean hip speed, fall steps (0.5, 1.3, 1.4): median 1.3, quartiles at positions 0.5 and
    1.5 of the sorted values, 0.9 and 1.35; the steps before them (1.15, 0.8, 0.95): median
    0.95; survived (0.8, 0.9, 0.95, 1.0, 1.05, 1.1, 1.15, 1.2): median 1.025, quartiles at
    positions 1.75 and 5.25, 0.9375 and 1.1125. Lift-offs, fall steps (3, 1, 2): median 2;
    survived (0, 1, 1, 2, 2, 2, 2, 3): median 2, q1 1, q3 2, 7 of 8 with a lift-off; on flat
    ground (2, 2) 2, after drops (1, 3, 2, 1) 1.5, after rises (2, 0) 1."""
    a = falls.analyse(falls.load_runs(hand_made_study, "detailed", "rw")[0])
    speed = a["state"]["hip_speed_mps"]
    assert speed["fall"] == pytest.approx({"n": 3, "median": 1.3, "q1": 0.9, "q3": 1.35})
    assert speed["before_fall"]["median"] == pytest.approx(0.95)
    assert speed["survived"] == pytest.approx({"n": 8, "median": 1.025, "q1": 0.9375,
                                               "q3": 1.1125})
    assert a["state"]["hip_rate_start_mps"]["fall"]["median"] == pytest.approx(1.5)
    assert a["state"]["torso_rad"]["survived"]["median"] == pytest.approx(-0.1)
    td = a["touchdown"]
    assert td["td_liftoffs"]["fall"]["median"] == 2.0
    assert td["td_liftoffs"]["survived"] == {"n": 8, "median": 2.0, "q1": 1.0, "q3": 2.0}
    assert td["td_liftoffs"]["survived_flat"]["median"] == 2.0
    assert td["td_liftoffs"]["survived_drop"]["median"] == 1.5
    assert td["td_liftoffs"]["survived_rise"]["median"] == 1.0
    assert td["td_liftoffs_counts"]["fall"] == {"0": 0, "1": 1, "2": 1, "3": 1}
    assert td["with_liftoff_fraction"]["survived"] == pytest.approx(7 / 8)
    assert td["td_airborne_s"]["fall"]["median"] == pytest.approx(0.02)
    slipping = a["per_cause"]["slipping"]
    assert slipping["failures"] == 2
    assert slipping["state"]["hip_speed_mps"]["fall"]["median"] == pytest.approx(1.35)
    assert slipping["touchdown"]["td_liftoffs"]["fall"]["median"] == 2.5


def test_describe_of_nothing_is_none():
    assert falls.describe([]) == {"n": 0, "median": None, "q1": None, "q3": None}
    assert falls.describe([None, 2.0]) == {"n": 1, "median": 2.0, "q1": 2.0, "q3": 2.0}


# --------------------------------------------------------------------------------------------
# the command
# --------------------------------------------------------------------------------------------

def test_json_report_and_figure(hand_made_study, tmp_path, capsys):
    fig = tmp_path / "fig"
    code, out, err = _run([str(hand_made_study), "--json", "--out", str(fig)], capsys)
    assert code == 0, err
    report = json.loads(out)
    assert report["failures"] == 3 and report["older_protocol_runs"] == 0
    assert sorted(p.name for p in fig.iterdir()) == ["falls.pdf", "falls.png", "falls_steps.csv"]
    assert (fig / "falls.png").stat().st_size > 10_000
    rows = (fig / "falls_steps.csv").read_text().splitlines()
    assert len(rows) == 1 + 5 + 4 + 3 + 3  # header, every step of every run
    code, out, err = _run([str(hand_made_study)], capsys)
    assert code == 0 and "slipping 2" in out and "falling_back 1" in out


def test_older_runs_are_left_out_and_counted(hand_made_study, capsys):
    _store(hand_made_study, [_record(9, "fell", "tripping", [0.0, 0.02], [0.9, 0.8],
                                     [None, 1], version=study.PROTOCOL_VERSION - 1)])
    code, out, err = _run([str(hand_made_study), "--json"], capsys)
    assert code == 0, err
    report = json.loads(out)
    assert report["older_protocol_runs"] == 1 and report["runs"] == 4


def test_bad_input_exits_2_with_one_line(tmp_path, capsys):
    _one_line_error(*_run([str(tmp_path / "missing")], capsys), "does not exist")
    (tmp_path / "a_file").write_text("")
    _one_line_error(*_run([str(tmp_path / "a_file")], capsys), "not a directory")
    empty = tmp_path / "empty"
    empty.mkdir()
    _one_line_error(*_run([str(empty)], capsys), "no stored runs")
    _one_line_error(*_run([str(empty), "--controller", "nope"], capsys), "invalid choice")
    old = _store(tmp_path / "old", [_record(*HAND_MADE[1], version=study.PROTOCOL_VERSION - 1)])
    _one_line_error(*_run([str(old)], capsys), "older protocol")
    mixed = _store(tmp_path / "mixed", [_record(*HAND_MADE[0]),
                                        _record(*HAND_MADE[1], gait="b" * 16)])
    _one_line_error(*_run([str(mixed)], capsys), "2 gaits")
    broken = _store(tmp_path / "broken", [_record(*HAND_MADE[0])])
    (broken / "runs" / "detailed" / "rw" / "2.json").write_text('{"run": ')
    _one_line_error(*_run([str(broken)], capsys), "cannot read stored run")
    short = _record(*HAND_MADE[0])
    short["per_step"]["td_liftoffs"].pop()
    _one_line_error(*_run([str(_store(tmp_path / "short", [short]))], capsys),
                    "one value per step")
    _one_line_error(*_run([str(old), "--json", str(tmp_path / "no" / "x.json")], capsys),
                    "does not exist")


def test_the_figure_legend_hides_no_bar_and_its_layout_is_clean(hand_made_study):
    from robustwalk.figure_check import layout_defects

    runs, _ = falls.load_runs(hand_made_study, "detailed", "rw")
    fig = falls.falls_figure(falls.step_rows(runs), falls.analyse(runs), "hand-made")
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    ax_a, _, ax_c = fig.axes
    (legend,) = fig.legends  # one, under the panels
    box = legend.get_window_extent(renderer)
    for ax in (ax_a, ax_c):
        bars = [p for p in ax.patches if p.get_height() > 0]
        assert bars
        assert not any(box.overlaps(p.get_window_extent(renderer)) for p in bars)
    assert layout_defects(fig) == []


def test_the_speed_a_streak_builds_is_read_off_the_survived_steps(hand_made_study):
    """Survived steps by streak (hand-made runs): none (1.0); drop 1 (1.1, 1.05); drop 2 (1.2,
    0.9 on the flat that stays in the streak, 1.15); rise 1 (0.8, 0.95); the fall steps' streaks
    (drop 3, rise 2) have none."""
    w = falls.analyse(falls.load_runs(hand_made_study, "detailed", "rw")[0])["where"]
    speed = w["speed_by_streak"]
    assert speed["none"]["median"] == pytest.approx(1.0)
    assert speed["drop 1"] == pytest.approx({"n": 2, "median": 1.075, "q1": 1.0625,
                                             "q3": 1.0875})
    assert speed["drop 2"]["n"] == 3 and speed["drop 2"]["median"] == pytest.approx(1.15)
    assert speed["rise 1"]["median"] == pytest.approx(0.875)
    assert speed["drop 3"]["n"] == 0 and speed["rise 2"]["n"] == 0

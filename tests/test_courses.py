"""The blind courses (``robustwalk.terrain.COURSES``) and ``python -m studies.courses``: where
the trip courses' risers stand (a contract of the course, measured on rw's flat walk), the
completion rule, and the command-line contract (exit 2 on bad input, the JSON fields, atomic
files, the figure)."""

from __future__ import annotations

import json
from types import SimpleNamespace

import numpy as np
import pytest

import studies.course_placement as P
import studies.courses as study
from robustwalk.controllers.fsm_logic import S_EARLY, q_early_for
from robustwalk.gait import load_gait
from robustwalk.simulator import compress_modes, mode_sequence_of
from robustwalk.terrain import COURSES, from_profile

#: q_early of the stored gait (``fsm_logic.q_early_for``)
Q_EARLY = q_early_for(load_gait().theta_plus, load_gait().theta_minus)


def _run(argv, capsys):
    code = study.main(argv)
    out, err = capsys.readouterr()
    return code, out, err


# --------------------------------------------------------------------------------------------
# the meeting of a swing leg and a riser, on synthetic paths
# --------------------------------------------------------------------------------------------

def _straight_swing(n=101, knee_ahead=0.2):
    """A synthetic swing: toe along y = 0.05 from x = 0 to 0.5 m as s goes 0 -> 1, the knee
    0.45 m above it and ``knee_ahead`` ahead (> 0: a shin sloping back to the toe)."""
    s = np.linspace(0.0, 1.0, n)
    toe = np.column_stack((0.5 * s, np.full(n, 0.05)))
    knee = toe + np.array([knee_ahead, 0.45])
    return P.SwingPath(s, np.zeros(n), toe, knee, stance_toe_x=0.0)


def test_a_corner_above_the_toe_is_met_by_the_shin_one_below_by_the_toe():
    path = _straight_swing()  # toe samples 5 mm apart
    # a 10 cm corner at x = 0.3: the shin's front at x = 0.3 is below 10 cm once the toe is
    # within 0.2 * 0.05 / 0.45 = 2.2 cm behind it
    i, part = P.first_meeting(path, 0.3, 0.10)
    behind = 0.2 * 0.05 / 0.45
    assert part == "shin"
    assert 0.3 - behind < path.toe[i, 0] <= 0.3 - behind + 0.005 + 1e-9
    # a shin leaning forward (knee behind the toe) cannot meet a corner ahead: the toe runs
    # into the face, at the first sample at or past it
    lean = _straight_swing(knee_ahead=-0.05)
    i, part = P.first_meeting(lean, 0.3, 0.10)
    assert part == "toe" and path.toe[i, 0] == pytest.approx(0.3)
    assert P.first_meeting(lean, 0.3, 0.03) is None  # a rise below the toe's path
    assert P.first_meeting(path, 0.6, 0.10) is None  # beyond the landing: never met


def test_place_riser_meets_at_the_target_phase_and_moves_it_monotonically():
    path = _straight_swing(1001)
    xs = [P.place_riser(path, 0.10, s) for s in (0.3, 0.5, 0.7)]
    assert xs == sorted(xs)
    for x, target in zip(xs, (0.3, 0.5, 0.7)):
        assert P.meeting_phase(path, x, 0.10) == pytest.approx(target, abs=0.003)
    with pytest.raises(ValueError):
        P.place_riser(path, 0.10, 1.5)


# --------------------------------------------------------------------------------------------
# the completion rule and the mode sequence, on synthetic records
# --------------------------------------------------------------------------------------------

def test_steps_past_counts_completed_steps_begun_beyond_the_last_riser():
    toes = [0.0, 0.39, 0.78, 1.17, 1.56, 1.95, 2.34, 2.73]
    # steps 3..6 began beyond 1.0 m and were completed (step 7 is the last one begun)
    assert study.steps_past(toes, 1.0, completed_steps=7) == 4
    assert study.steps_past(toes, 1.0, completed_steps=8) == 5
    assert study.steps_past(toes, 5.0, completed_steps=8) == 0
    assert study.steps_past(toes, -1.0, completed_steps=3) == 2  # the start is not a step


def test_event_step_is_the_first_swing_to_reach_the_first_riser():
    reach = [0.39, 0.78, 0.98, 1.17, 1.56]
    assert study.event_step(reach, 1.0) == 2  # 2 cm short of it: the shin meets the corner
    assert study.event_step(reach, 1.1) == 3
    assert study.event_step(reach, 9.0) == 4  # never reached: the last step walked


def test_mode_sequence_compresses_the_mode_events():
    traj = SimpleNamespace(step_modes=["RW", "RW", "SU"],
                           mode_changes=[{"mode": "RE"}, {"mode": "RE"}, {"mode": "SU"},
                                         {"mode": "RW"}])
    assert mode_sequence_of(traj.step_modes, traj.mode_changes) == ["RW", "RE", "SU", "RW"]
    assert compress_modes(["RW", "RW", "RE", "RC", "RC", "SU"]) == ["RW", "RE", "RC", "SU"]


# --------------------------------------------------------------------------------------------
# the courses' risers stand where the procedure puts them
# --------------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def placement():
    return P.placement_table()


def test_trip_courses_stand_where_rw_flat_walk_meets_them_in_the_phase_window(placement):
    """The table in terrain.COURSES is the procedure's output, and each meeting is in its
    window: late s >= s_early with the leg past q_early; early s < s_early (6.5), (6.15)."""
    for name, row in placement.items():
        course = from_profile(COURSES[name])
        assert course.risers()[0][0] == pytest.approx(row["riser_x_m"], abs=1e-9), name
        assert course.risers()[2][0] - course.risers()[1][0] == pytest.approx(row["height_m"])
        assert row["phase"] == pytest.approx(row["target_phase"], abs=0.01)
        if row["target"] == "late_phase":
            assert row["phase"] >= S_EARLY + 0.1
            assert row["q_abs_minus_q_early_rad"] > 0.1
        else:
            assert row["phase"] < S_EARLY - 0.03
        # the landing before it stays on the run-in, clear of the riser
        assert row["ahead_of_stance_toe_m"] > 0.05
    stairs = from_profile(COURSES["two_stairs"])
    assert np.diff(stairs.risers()[0]) == pytest.approx([0.40])
    assert np.diff(stairs.heights).tolist() == pytest.approx([0.10, 0.10])


@pytest.mark.parametrize("name", list(P.TRIP_COURSES))
def test_on_the_course_rw_meets_the_riser_in_the_placed_phase(name, placement):
    """Walked on the course itself, rw's swing leg closes its first switch at the riser (shin
    or toe) at the phase the procedure placed (measured: equal to 1e-3; 0.005 is 2 mm of toe
    travel)."""
    from robustwalk.bezier import phase, theta_of
    from robustwalk import layout as L

    row = placement[name]
    traj, _, gait, _ = study._simulate(f"course:{name}", "rw", "detailed", "exact", None, 4)
    first = next(e for e in traj.events if e["kind"] == "shin_contact"
                 or (e["kind"] == "touchdown" and e["t"] < traj.step_start_times[3]
                     and abs(e["swing_toe_x"] - row["riser_x_m"]) < 0.01))
    i = int(np.searchsorted(traj.t, first["t"]))
    s = phase(theta_of(traj.q[i, L.LA], traj.q[i, L.TORSO]), gait.theta_plus,
              gait.theta_minus)[0]
    assert traj.step[i] == P.PLACEMENT.crossing_step
    assert s == pytest.approx(row["phase"], abs=0.005)


# --------------------------------------------------------------------------------------------
# the command
# --------------------------------------------------------------------------------------------

@pytest.mark.parametrize("argv, words", [
    (["--courses", "nowhere"], "unknown course 'nowhere'"),
    (["--courses", "bump7,bump7"], "each course once"),
    (["--courses", "bump7,"], "comma-separated"),
    (["--controller", "nobody"], "unknown controller 'nobody'"),
    (["--steps-after", "0"], "--steps-after"),
    (["--steps-after", "x"], "--steps-after"),
    (["--dt", "3e-4"], "--dt must divide"),
    (["--model", "toy"], "--model"),
    (["--sensing", "psychic"], "--sensing"),
])
def test_bad_input_exits_2_with_one_line(argv, words, capsys, tmp_path):
    code, out, err = _run(argv + ["--out", str(tmp_path / "o")], capsys)
    assert code == 2
    assert out == ""
    assert len(err.strip().splitlines()) == 1 and words in err
    assert not (tmp_path / "o").exists()


def test_help_lists_options_and_exit_codes(capsys):
    with pytest.raises(SystemExit) as exc:
        study.main(["--help"])
    assert exc.value.code == 0
    text = capsys.readouterr().out
    for word in ("--courses", "--controller", "--steps-after", "--sensing", "--dt", "--out",
                 "--json", "--no-progress", "exit codes"):
        assert word in text


def test_a_short_course_writes_json_csv_and_its_figure(tmp_path, capsys):
    """stepup12_5 with rw trips on the riser and falls in step 3 (a short real walk): the
    verdict, the JSON fields, the files, and nothing half-written."""
    out = tmp_path / "out"
    code, stdout, err = _run(["--courses", "stepup12_5", "--controller", "rw", "--out", str(out),
                              "--json", "--no-progress"], capsys)
    assert code == 0, err
    result = json.loads(stdout)
    (r,) = result["courses"]
    for field in ("course", "outcome", "failure", "modes", "mode_sequence",
                  "steps_after_last_obstacle", "torso_p2p_deg", "min_stance_force_N",
                  "stance_unloaded_s", "impact_after_step_down_Ns", "event_step"):
        assert field in r
    assert (r["course"], r["outcome"], r["failure"]) == ("stepup12_5", "fell", "tripping")
    assert r["steps"] == 3 and r["steps_after_last_obstacle"] == 0
    assert r["modes"] == ["RW"] * 4 and r["mode_sequence"] == ["RW"]
    assert r["torso_p2p_deg"] > result["flat_reference"]["torso_p2p_deg"]
    assert result["flat_reference"]["outcome"] == "completed"
    assert result["protocol"]["controller"] == "rw" and result["protocol"]["steps_after"] == 5
    assert json.loads((out / "summary.json").read_text())["courses"][0]["outcome"] == "fell"
    rows = (out / "courses.csv").read_text().splitlines()
    assert rows[0].split(",")[:3] == ["course", "outcome", "failure"] and len(rows) == 2
    for ext in ("png", "pdf"):
        assert (out / f"stepup12_5.{ext}").stat().st_size > 1000
    assert not [p for p in out.iterdir() if p.name.startswith(".")]  # no temporary files


def test_bump7_with_rw_completes_five_steps_after_the_bump():
    r = study.walk_course("bump7", controller="rw")
    assert r["outcome"] == "completed" and r["failure"] is None
    assert r["steps_after_last_obstacle"] >= study.STEPS_AFTER
    assert r["step_down_impacts"][0]["intensity_Ns"] is not None


def test_fsm_meets_the_early_trip_course_with_rapid_elevation_then_step_up():
    """The early-trip course is what its placement says to the FSM too: it trips early, RE
    lifts the foot onto the 10 cm top and SU takes the next step (Fig. 6.9), and the course
    completes (measured at h and h/16 alike, docs/studies.md)."""
    r = study.walk_course("stepup10_early", controller="fsm")
    assert r["mode_sequence"][:3] == ["RW", "RE", "SU"]
    assert r["outcome"] == "completed"
    assert r["steps_after_last_obstacle"] >= study.STEPS_AFTER

"""The figures of the package, each drawn from tiny inputs: what they show, their labels in
words with units, their legends naming only what is drawn, integer ticks on counted axes.
(``test_figure_layout`` holds them to the layout rules.)"""


import matplotlib

matplotlib.use("Agg", force=True)

import numpy as np
import pytest

from studies import appendix_h as A


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    import matplotlib.pyplot as plt

    plt.close("all")


def _labels(fig):
    return [(ax.get_xlabel(), ax.get_ylabel()) for ax in fig.axes]


def test_fig_h9_h10_bars_by_cause_and_intervals(tmp_path, study_summary):
    s = study_summary({"rw": (10, 1, 2, 1, 0), "rw+outer": (10, 0, 1, 1, 0),
                  "rw+outer+re": (10, 0, 0, 0, 0)})
    fig = A.failure_figure(s, ["rw", "rw+outer", "rw+outer+re"], "tiny")
    bars = fig.axes[0]
    assert bars.get_ylabel() == "failure rate (%)"
    assert [t.get_text().split("\n") for t in bars.get_xticklabels()] == [
        ["rw", "40.0 %", "4/10"], ["rw+outer", "20.0 %", "2/10"],
        ["rw+outer", "+re", "0.0 %", "0/10"]]
    # the causes that occurred, and the interval: other never occurred
    legend = [t.get_text() for t in fig.legends[0].get_texts()]
    assert legend == [A.CAUSE_LABELS[c] for c in ("falling_back", "tripping", "slipping")] + [
        "Wilson 95 % interval"]
    # the stacked bar of rw reaches its failure rate, 40 %
    tops = [p.get_y() + p.get_height() for p in bars.patches]
    assert max(tops) == pytest.approx(40.0)
    assert bars.get_ylim()[1] <= 100.0
    from robustwalk.cli import save_paper_figure

    files = save_paper_figure(fig, tmp_path / "fig_h10")
    assert [f[-3:] for f in files] == ["png", "pdf"]


def test_fig_h9_without_failures_is_a_line_of_text(study_summary):
    fig = A.failure_figure(study_summary({"rw": (1, 0, 0, 0, 0), "rw+outer": (1, 0, 0, 0, 0)}),
                           ["rw", "rw+outer"])
    (ax,) = fig.axes
    assert not ax.axison and not fig.legends
    assert [t.get_text() for t in ax.texts] == [
        "no failure: rw, rw+outer completed all 1 terrain"]


@pytest.fixture(scope="module")
def rough_walk():
    from robustwalk.walkspec import walk

    return walk(model="detailed", controller="rw", terrain="random:9000", steps=4)


def test_fig_h8_terrain_hip_and_toes(rough_walk, tmp_path):
    from robustwalk.params import MabelParams

    run = rough_walk.run
    fig = A.fig_h8(run.trajectory, run.terrain, MabelParams().symmetric(), "tiny")
    assert _labels(fig) == [("", "hip height (cm)"), ("x (m)", "height (cm)")]
    (legend,) = fig.legends  # one legend, each entry once
    assert [t.get_text() for t in legend.get_texts()] == [
        "hip", "ground", "swing toe", "stance toe at each step's start"]
    from robustwalk.cli import save_paper_figure

    save_paper_figure(fig, tmp_path / "fig_h8")
    assert (tmp_path / "fig_h8.pdf").stat().st_size > 1000


def test_walk_strip_spaces_its_stick_figures():
    from robustwalk.plotting import STICK_SPACING, stick_samples

    hip = np.linspace(0.0, 3.0, 3001)  # 3 m of travel
    picked = stick_samples(hip)
    assert picked[0] == 0 and picked[-1] == 3000
    gaps = np.diff(hip[picked])
    assert np.all(gaps[:-1] >= STICK_SPACING - 1e-12)
    assert len(picked) <= 40
    # a long walk is thinned to the cap
    assert len(stick_samples(np.linspace(0.0, 100.0, 10001), max_figures=40)) <= 41
    assert stick_samples(np.zeros(0)) == []


def test_walk_figure_panels_in_degrees_with_words_and_units(rough_walk):
    from robustwalk.figure_check import layout_defects

    fig = rough_walk.figure(title="tiny")
    panels = fig.axes[1:]
    assert [ax.get_ylabel() for ax in panels] == ["torso pitch (deg)", "$s$ (1)",
                                                 "deflection (deg)", "force (N)"]
    assert [ax.get_title(loc="left") for ax in panels] == [
        "(a) torso pitch", "(b) phase variable $s$ (5.4)", "(c) stance spring deflection",
        "(d) stance toe's normal force"]
    # the step lines are in the legend; every mode tag of this short walk is written
    legend = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert legend[-1] == "step start (mode at the top of (a))"
    assert len(panels[0].texts) == len(rough_walk.summary["modes"])
    assert layout_defects(fig) == []


def test_walk_strip_ends_on_the_last_sample_without_overlap():
    from robustwalk.plotting import STICK_SPACING, stick_samples

    hip = np.concatenate([np.linspace(0.0, 1.0, 101), np.full(50, 1.0 + 0.1 * STICK_SPACING)])
    picked = stick_samples(hip)
    assert picked[-1] == len(hip) - 1
    assert np.all(np.diff(hip[picked]) >= 0.5 * STICK_SPACING)


def test_course_figure_has_a_legend_for_every_line(rough_walk):
    from robustwalk.plotting import course_figure

    run = rough_walk.run
    fig = course_figure(run.trajectory, run.gait.theta_plus, run.gait.theta_minus, run.terrain,
                        "tiny")
    texts = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert texts == ["torso", "stance leg", "swing leg", "ground", "last sample",
                     "swing-toe path", "stance toe at a step's start", "step start"]
    # the torso is drawn in the one torso colour of the walk strips
    from robustwalk.figure_style import PART_COLOURS

    assert fig.axes[0].get_legend().get_lines()[0].get_color() == PART_COLOURS["torso"]


def test_fig_h5_says_gamma_units_and_marks_the_design(tmp_path):
    from studies.tradeoff import draw_fig_h5, write_outputs

    result = {"points": [{"nu_deg": nu, "gamma_min": g, "status": "optimal", "verified": True,
                          "solve_time_s": 0.1}
                         for nu, g in ((0.2, 50.0), (1.0, 45.0), (5.14, 30.0))]}
    fig = draw_fig_h5(result, "(rad/s)/m", design_point=(5.14, 29.8))
    (ax,) = fig.axes
    assert ax.get_ylabel() == r"$\gamma_{\min}$ ((rad/s)/m)"
    star = [ln for ln in ax.get_lines() if ln.get_marker() == "*"]
    assert len(star) == 1 and list(star[0].get_xydata()[0]) == [5.14, 29.8]
    files = write_outputs(result, tmp_path, "(rad/s)/m", stem="fig_h5")
    assert {f.split("/")[-1] for f in files} >= {"fig_h5.png", "fig_h5.pdf"}


@pytest.fixture(scope="module")
def linear_runs():
    from lmi.record import load_linear_design
    from robustwalk.controllers.outer import shipped_design
    from studies import linear_verification as LV

    return LV.run_study(load_linear_design(str(shipped_design())), runs=3, steps=12, seed=0)


def test_fig_h6_h7_robot_gain_units_and_integer_runs(linear_runs, tmp_path):
    from robustwalk.controllers.outer import shipped_design
    from studies import linear_verification as LV
    from studies.tradeoff import gamma_unit_of

    unit = gamma_unit_of(shipped_design())
    assert unit == "(rad/s)/m"
    h6, h7 = LV.draw_fig_h6(linear_runs, unit), LV.draw_fig_h7(linear_runs, unit)
    assert unit in h6.axes[0].get_ylabel() and unit in h7.axes[0].get_ylabel()
    h7.canvas.draw()
    assert all(float(t).is_integer() for t in h7.axes[0].get_xticks())
    LV.write_figures(linear_runs, tmp_path, unit)
    assert (tmp_path / "fig_h7.pdf").is_file() and (tmp_path / "fig_h6.png").is_file()


def test_fig_h6_draws_equal_inputs_as_one_named_line(linear_runs):
    import copy

    from studies import linear_verification as LV

    # the shipped design's rows of K are equal: u_1 = u_2 at every step, one line
    u = linear_runs["_arrays"]["u_cl"][0]
    assert np.all(np.abs(np.degrees(u[:, 0] - u[:, 1])) <= LV.EQUAL_INPUTS_DEG)
    inputs = [ln for ln in LV.draw_fig_h6(linear_runs).axes[1].get_lines()
              if ln.get_label().startswith("$u")]
    assert [ln.get_label() for ln in inputs] == ["$u_1$ = $u_2$ (within 0.01 deg)"]
    # unequal inputs: two lines, the second thinner and dashed over the first
    apart = copy.deepcopy(linear_runs)
    apart["_arrays"]["u_cl"][0][:, 1] *= 0.5
    inputs = [ln for ln in LV.draw_fig_h6(apart).axes[1].get_lines()
              if ln.get_label().startswith("$u")]
    assert [ln.get_label() for ln in inputs] == ["$u_1$", "$u_2$"]
    assert inputs[0].get_linewidth() > inputs[1].get_linewidth()


def test_fig_h8_draws_a_rapid_elevation_in_its_own_colour(rough_walk):
    import dataclasses

    from robustwalk.params import MabelParams

    traj = rough_walk.run.trajectory
    k = 2
    t_mid = float(np.mean(traj.t[traj.step == k]))
    marked = dataclasses.replace(traj, events=traj.events + [
        {"t": t_mid, "kind": "mode", "mode": "RE"}])
    assert A.elevated_steps(traj) == set() and A.elevated_steps(marked) == {k}
    fig = A.fig_h8(marked, rough_walk.run.terrain, MabelParams().symmetric(), "tiny")
    legend = [t.get_text() for t in fig.legends[0].get_texts()]
    assert legend == ["hip", "ground", "swing toe", "swing toe, rapid elevation",
                      "stance toe at each step's start"]
    from robustwalk.figure_style import PURPLE

    purple = [ln for ln in fig.axes[1].get_lines() if ln.get_color() == PURPLE]
    assert len(purple) == 1
    assert len(purple[0].get_xdata()) == int(np.sum(traj.step == k))  # step k's path


def test_attenuation_figure_bands_units_and_integer_steps():
    from studies import attenuation, attenuation_figure

    def run(seq, controller, y, outcome="completed"):
        return {"sequence": seq, "controller": controller, "outcome": outcome,
                "section_missed": False, "ratio": float(np.linalg.norm(y)) / 0.1, "y": y}

    y = np.array([[0.0, 1.0, 2.0], [1.0, 2.0, 3.0], [2.0, 3.0, 4.0]])
    runs = [run(i, "rw", list(y[i])) for i in range(3)]
    runs += [run(0, "rw+outer", [0.5, 0.5]), run(1, "rw+outer", [0.0], "fell")]
    k, med, lo, hi, have = attenuation_figure.y_band(runs[:3])
    assert list(k) == [0, 1, 2] and np.allclose(med, [1.0, 2.0, 3.0])
    assert np.allclose(lo, [0.2, 1.2, 2.2]) and np.allclose(hi, [1.8, 2.8, 3.8])
    assert list(have) == [3, 3, 3]
    # a shorter run counts where it has steps
    assert list(attenuation_figure.y_band([runs[0], runs[3]])[4]) == [2, 2, 1]
    result = {"controllers": {"rw": {}, "rw+outer": {}}, "runs": runs, "gamma_min": 29.8,
              "model": "design", "steps": 3, "lambda": 0.05}
    fig = attenuation.attenuation_figure(result)
    left, right = fig.axes
    assert "((rad/s)/m)" in left.get_ylabel() and "(rad/s)" in right.get_ylabel()
    legend = [t.get_text() for t in fig.legends[0].get_texts()]
    # fewer runs than a band needs: each run drawn
    assert "rw: each of 3 runs" in legend and "rw+outer: each of 1 run" in legend
    assert "rw+outer: fell" in legend
    assert not right.collections
    many = runs[:3] + [run(i, "rw", list(y[i % 3] + i)) for i in range(3, 8)]
    fig = attenuation.attenuation_figure({**result, "runs": many})
    assert "rw: median, 10-90 % of 8 runs" in [t.get_text() for t in fig.legends[0].get_texts()]
    assert len(fig.axes[1].collections) == 1  # the band
    fig.canvas.draw()
    for ax in fig.axes:
        ticks = [t for t in ax.get_xticks() if ax.get_xlim()[0] <= t <= ax.get_xlim()[1]]
        assert ticks and all(float(t).is_integer() for t in ticks)


def test_single_changes_figure_draws_equal_inputs_once():
    from studies import single_changes

    k = list(range(4))
    u = np.radians(np.column_stack([[0.0, 1.0, 0.5, 0.2]] * 2))  # equal rows of K: u1 = u2
    y = np.array([[0.0], [0.3], [0.1], [0.0]])
    responses = [single_changes.Response(h, k, u, y, 0.9 * u, 0.8 * y, 1.2 * y, "completed")
                 for h in (-0.03, 0.03)]
    fig = single_changes.figure(responses, {"variant": None})
    axes = np.array(fig.axes).reshape(2, 2)
    assert axes[0, 0].get_ylabel() == "$\\eta$ (rad/s)" and axes[1, 0].get_ylabel() == "input (deg)"
    for ax in axes[1]:
        assert [ln.get_label() for ln in ax.get_lines()] == ["robot $u_1$ = $u_2$",
                                                            "linear $u_1$ = $u_2$"]
    # unequal inputs: both, the second thinner and dashed over the first
    apart = [single_changes.Response(h, k, u * [1.0, 0.5], y, 0.9 * u * [1.0, 0.5], 0.8 * y,
                                     1.2 * y, "completed") for h in (-0.03, 0.03)]
    fig = single_changes.figure(apart, {"variant": None})
    lines = np.array(fig.axes).reshape(2, 2)[1, 0].get_lines()
    by_label = {ln.get_label(): ln for ln in lines}
    for source in ("robot", "linear"):
        first, second = by_label[f"{source} $u_1$"], by_label[f"{source} $u_2$"]
        assert list(lines).index(second) > list(lines).index(first)
        assert second.get_linewidth() < first.get_linewidth()
        assert second.get_linestyle() == "--" and first.get_linestyle() == "-"

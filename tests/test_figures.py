"""The App. H figures and the walk figures, each drawn from tiny inputs: the files exist, every
axis says its unit, every line has a legend entry, counted axes have integer ticks."""


import matplotlib

matplotlib.use("Agg", force=True)

import numpy as np
import pytest

from studies import appendix_h as A
from studies.statistics import wilson_interval


def _summary(counts_by_controller: dict) -> dict:
    """A ``studies.random_terrain`` summary with these counts (runs, falls by cause)."""
    out = {}
    for name, (runs, fb, tr, sl, other) in counts_by_controller.items():
        fails = fb + tr + sl + other
        counts = {"runs": runs, "completed": runs - fails, "failures": fails,
                  "falling_back": fb, "tripping": tr, "slipping": sl, "other": other,
                  "stalled": 0, "numerical": 0}
        out[name] = {"failure_rate": fails / runs, "falling_back": fb / runs,
                     "tripping": tr / runs, "slipping": sl / runs, "other": other / runs,
                     "ci95": {"failure_rate": wilson_interval(fails, runs)}, "counts": counts}
    return {"controllers": out}


def _labels(fig):
    return [(ax.get_xlabel(), ax.get_ylabel()) for ax in fig.axes]


def test_fig_h9_h10_bars_intervals_and_pies(tmp_path):
    s = _summary({"rw": (10, 1, 2, 1, 0), "rw+outer": (10, 0, 1, 1, 0),
                  "rw+outer+re": (10, 0, 0, 0, 0)})
    fig = A.failure_figure(s, ["rw", "rw+outer", "rw+outer+re"], "tiny")
    bars = fig.axes[0]
    assert bars.get_ylabel() == "failure rate (%)"
    assert [t.get_text() for t in bars.get_xticklabels()] == ["rw", "rw+outer", "rw+outer+re"]
    legend = [t.get_text() for t in fig.legends[0].get_texts()]
    assert legend == [A.CAUSE_LABELS[c] for c in A.CAUSES] + ["Wilson 95 %"]
    # the stacked bar of rw reaches its failure rate, 40 %
    tops = [p.get_y() + p.get_height() for p in bars.patches]
    assert max(tops) == pytest.approx(40.0)
    titles = [ax.get_title() for ax in fig.axes[1:]]
    assert titles[0].startswith("(b) rw") and "no failure" in "".join(
        t.get_text() for t in fig.axes[3].texts)
    from studies.figures import save_both

    files = save_both(fig, tmp_path / "fig_h10")
    assert [f[-3:] for f in files] == ["png", "pdf"]


@pytest.fixture(scope="module")
def rough_walk():
    from robustwalk.walkspec import walk

    return walk(model="detailed", controller="rw", terrain="random:9000", steps=4)


def test_fig_h8_terrain_hip_and_toes(rough_walk, tmp_path):
    from robustwalk.params import MabelParams

    run = rough_walk.run
    fig = A.fig_h8(run.trajectory, run.terrain, MabelParams().symmetric(), "tiny")
    assert _labels(fig) == [("", "height (cm)"), ("x (m)", "height (cm)")]
    legends = [[t.get_text() for t in ax.get_legend().get_texts()] for ax in fig.axes]
    assert legends == [["ground", "hip"],
                       ["ground", "swing toe", "stance toe at each step's start"]]
    from studies.figures import save_both

    save_both(fig, tmp_path / "fig_h8")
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


def test_walk_figure_panels_leave_room_for_their_labels(rough_walk):
    fig = rough_walk.figure(title="tiny")
    panels = fig.axes[1:]
    assert [ax.get_ylabel() for ax in panels] == ["torso q_T (deg)", "s", "q_Bsp_st (rad)",
                                                 "F_n stance (N)"]
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()

    def label_boxes(ax):
        low, top = ax.get_ylim()
        return [t.get_window_extent(renderer) for t, v in
                zip(ax.get_yticklabels(), ax.get_yticks()) if low <= v <= top and t.get_text()]

    for upper, lower in zip(panels, panels[1:]):
        # the lower panel's highest tick label stays below the upper panel's lowest one
        assert max(b.y1 for b in label_boxes(lower)) < min(b.y0 for b in label_boxes(upper))


def test_course_figure_has_a_legend_for_every_line(rough_walk):
    from robustwalk.plotting import course_figure

    run = rough_walk.run
    fig = course_figure(run.trajectory, run.gait.theta_plus, run.gait.theta_minus, run.terrain,
                        "tiny")
    texts = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert texts == ["swing-toe path", "torso", "stance leg", "swing leg", "stance toe",
                     "last sample", "ground"]


def test_fig_h5_says_gamma_units(tmp_path):
    from studies.tradeoff import write_outputs

    result = {"points": [{"nu_deg": nu, "gamma_min": g, "status": "optimal", "verified": True,
                          "solve_time_s": 0.1}
                         for nu, g in ((0.2, 50.0), (1.0, 45.0), (5.14, 30.0))]}
    files = write_outputs(result, tmp_path, "(rad/s)/m", stem="fig_h5")
    assert {f.split("/")[-1] for f in files} >= {"fig_h5.png", "fig_h5.pdf"}


def test_fig_h6_h7_robot_gain_units_styles_and_integer_runs(tmp_path, monkeypatch):
    import matplotlib.pyplot as plt

    from lmi.record import load_linear_design
    from robustwalk.controllers.outer import shipped_design
    from studies import linear_verification as LV
    from studies.tradeoff import gamma_unit_of

    design = shipped_design()
    g = load_linear_design(str(design))
    res = LV.run_study(g, runs=3, steps=12, seed=0)
    unit = gamma_unit_of(design)
    assert unit == "(rad/s)/m"
    made = []
    real_close = plt.close
    monkeypatch.setattr(plt, "close", lambda fig=None: made.append(fig))
    LV.write_figures(res, tmp_path, unit)
    h6, h7 = made
    real_close(h6)
    real_close(h7)
    assert unit in h6.axes[0].get_ylabel() and unit in h7.axes[0].get_ylabel()
    widths = [line.get_linewidth() for line in h6.axes[1].lines[:2]]
    assert widths[0] > widths[1]  # u1 drawn under a thinner dashed u2: both visible
    assert all(float(t).is_integer() for t in h7.axes[0].get_xticks())
    assert (tmp_path / "fig_h7.pdf").is_file() and (tmp_path / "fig_h6.png").is_file()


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
    legend = [t.get_text() for t in fig.axes[1].get_legend().get_texts()]
    assert legend == ["ground", "swing toe", "swing toe, rapid elevation",
                      "stance toe at each step's start"]
    purple = [ln for ln in fig.axes[1].get_lines() if ln.get_color() == "tab:purple"]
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
    assert [t.get_text() for t in right.get_legend().get_texts()] == [
        "rw: median, 10-90 % of 3 runs", "rw+outer: median, 10-90 % of 1 run"]
    assert "rw+outer: fell" in [t.get_text() for t in left.get_legend().get_texts()]
    fig.canvas.draw()
    for ax in (left, right):
        ticks = [t for t in ax.get_xticks() if ax.get_xlim()[0] <= t <= ax.get_xlim()[1]]
        assert ticks and all(float(t).is_integer() for t in ticks)


def test_single_changes_figure_shows_both_inputs_when_they_are_equal():
    from studies import single_changes

    k = list(range(4))
    u = np.radians(np.column_stack([[0.0, 1.0, 0.5, 0.2]] * 2))  # equal rows of K: u1 = u2
    y = np.array([[0.0], [0.3], [0.1], [0.0]])
    responses = [single_changes.Response(h, k, u, y, 0.9 * u, 0.8 * y, 1.2 * y, "completed")
                 for h in (-0.03, 0.03)]
    fig = single_changes.figure(responses, {"variant": None})
    axes = np.array(fig.axes).reshape(2, 2)
    assert axes[0, 0].get_ylabel() == "y: eta (rad/s)" and axes[1, 0].get_ylabel() == "u (deg)"
    for ax in axes[1]:
        lines = ax.get_lines()
        assert len(lines) == 4 and len({(ln.get_color(), ln.get_linestyle()) for ln in lines}) == 4
        by_label = {ln.get_label(): ln for ln in lines}
        for source in ("robot", "linear"):
            first, second = by_label[f"{source} $u_1$"], by_label[f"{source} $u_2$"]
            # u2 lies on u1 here: it is drawn later, thinner and dashed, so both show
            assert lines.index(second) > lines.index(first)
            assert second.get_linewidth() < first.get_linewidth()
            assert second.get_linestyle() == "--" and first.get_linestyle() == "-"
    assert [t.get_text() for t in axes[1, 0].get_legend().get_texts()] == [
        "robot $u_1$", "linear $u_1$", "robot $u_2$", "linear $u_2$"]

"""Every figure of the package drawn in the paper style and held to the layout rules of
``robustwalk.figure_check`` (no overlapping or clipped text, no legend over data, every axis
labelled with its unit, percentages to 100 %), from the least data that draws it (one terrain,
one run) and from full-size synthetic data (2000 terrains); and the rules themselves, each
shown to catch the defect it names."""

import matplotlib

matplotlib.use("Agg", force=True)

import numpy as np
import pytest

from robustwalk import figure_style as S
from robustwalk.figure_check import has_unit, layout_defects
from studies import appendix_h as A

CONTROLLERS = ("rw", "rw+outer", "rw+outer+re", "rw+outer+fsm")


#: the study summaries every study figure is drawn from: nothing failed, one terrain each,
#: and 2000 terrains with every cause (one controller failing on almost all of them)
SUMMARIES = {
    "one terrain, none failed": {c: (1, 0, 0, 0, 0) for c in CONTROLLERS},
    "one terrain": {"rw": (1, 0, 1, 0, 0), "rw+outer": (1, 0, 0, 0, 0),
                    "rw+outer+re": (1, 0, 0, 0, 0), "rw+outer+fsm": (1, 1, 0, 0, 0)},
    "2000 terrains": {"rw": (2000, 400, 500, 150, 3), "rw+outer": (2000, 100, 300, 40, 1),
                      "rw+outer+re": (2000, 90, 310, 30, 0),
                      "rw+outer+fsm": (2000, 1990, 2, 3, 5)},
}


def assert_clean(fig):
    defects = layout_defects(fig)
    import matplotlib.pyplot as plt

    plt.close(fig)
    assert defects == []


def assert_paper_size(fig):
    assert fig.get_figwidth() in (S.ONE_COLUMN_IN, S.TWO_COLUMN_IN)


@pytest.mark.parametrize("case", SUMMARIES)
@pytest.mark.parametrize("controllers", [CONTROLLERS[:2], CONTROLLERS], ids=["H.9", "H.10"])
def test_failure_figure_layout(case, controllers, study_summary):
    s = study_summary(SUMMARIES[case])
    fig = A.failure_figure(s, controllers, "Fig. H.10 on the robot: risers 2-6.5 cm")
    assert_paper_size(fig)
    legend = [t.get_text() for leg in fig.legends for t in leg.get_texts()]
    occurred = {A.CAUSE_LABELS[k] for c in controllers for k, v in A.cause_counts(s, c).items()
                if v}
    assert set(legend) - {"Wilson 95 % interval"} == occurred  # no cause that never occurred
    assert_clean(fig)


@pytest.mark.parametrize("case", SUMMARIES)
def test_roughness_figure_layout(case, tmp_path, study_summary):
    from studies.random_terrain import TerrainStudy
    from studies.roughness import DEFAULT_LEVELS, RoughnessStudy, draw_figure

    s = study_summary(SUMMARIES[case])
    result = RoughnessStudy(list(DEFAULT_LEVELS), [TerrainStudy(s, tmp_path)] * 4)
    fig = draw_figure(result)
    assert_paper_size(fig)
    assert [t.get_text() for t in fig.axes[0].get_xticklabels()] == ["1.5-5", "1.95-6.5",
                                                                     "2.4-8", "2.85-9.5"]
    assert_clean(fig)


@pytest.mark.parametrize("points", [1, 30])
def test_fig_h5_layout(points):
    from studies.tradeoff import draw_fig_h5, nu_grid

    nus = nu_grid(points) if points > 1 else [5.14]
    result = {"points": [{"nu_deg": float(nu), "gamma_min": 40.0 / (1 + 0.1 * nu)}
                         for nu in nus]}
    fig = draw_fig_h5(result, "(rad/s)/m", design_point=(5.14, 26.2))
    assert_paper_size(fig)
    assert_clean(fig)


@pytest.fixture(scope="module", params=[1, 2000], ids=["1 run", "2000 runs"])
def linear_runs(request):
    from lmi.record import load_linear_design
    from robustwalk.controllers.outer import shipped_design
    from studies import linear_verification as LV

    return LV.run_study(load_linear_design(str(shipped_design())), runs=request.param,
                        steps=100, seed=0)


def test_fig_h6_h7_layout(linear_runs):
    from studies import linear_verification as LV

    for draw in (LV.draw_fig_h6, LV.draw_fig_h7):
        fig = draw(linear_runs, "(rad/s)/m")
        assert_paper_size(fig)
        assert_clean(fig)


@pytest.fixture(scope="module", params=[(3, "step:-0.075"), (30, "random:9000")],
            ids=["3 steps", "30 steps"])
def design_walk(request):
    from robustwalk.walkspec import walk

    steps, terrain = request.param
    return walk(model="design", controller="rw", terrain=terrain, steps=steps)


def test_walk_strip_course_and_fig_h8_layout(design_walk):
    from robustwalk.params import MabelParams
    from robustwalk.plotting import course_figure
    from studies.courses import course_title

    # the longest title a course gives: its modes, many of them, over several lines
    long_course = {"course": "two_up_one_down", "failure": "tripping", "outcome": "fell",
                   "mode_sequence": ["RW", "SU", "RW", "RE", "RL", "RC", "SD", "SD->RW"] * 3}
    run = design_walk.run
    figures = [design_walk.figure(title="design model, rw: a walk strip"),
               course_figure(run.trajectory, run.gait.theta_plus, run.gait.theta_minus,
                             run.terrain, course_title(long_course, "fsm", "detailed")),
               A.fig_h8(run.trajectory, run.terrain, MabelParams().symmetric(), "Fig. H.8")]
    for fig in figures:
        assert_paper_size(fig)
        assert_clean(fig)


def _attenuation_result(sequences: int, steps: int) -> dict:
    rng = np.random.default_rng(0)
    runs = []
    for seq in range(sequences):
        for name, scale in (("rw", 1.0), ("rw+outer", 0.7)):
            fell = seq % 7 == 3 and name == "rw"
            y = list(scale * 0.1 * rng.standard_normal(steps))
            runs.append({"sequence": seq, "controller": name,
                         "outcome": "fell" if fell else "completed", "section_missed": False,
                         "ratio": None if fell else float(20 * scale + rng.random()),
                         "y": y[:2] if fell else y})
    return {"controllers": {"rw": {}, "rw+outer": {}}, "runs": runs, "gamma_min": 29.8,
            "model": "detailed", "steps": steps, "lambda": 0.05}


@pytest.mark.parametrize("sequences,steps", [(1, 2), (2000, 20)])
def test_attenuation_figure_layout(sequences, steps):
    from studies.attenuation_figure import attenuation_figure

    fig = attenuation_figure(_attenuation_result(sequences, steps))
    assert_paper_size(fig)
    assert_clean(fig)


@pytest.mark.parametrize("changes,steps", [((0.03,), 2), ((-0.05, -0.03, -0.02, 0.02, 0.03,
                                                             0.05), 12)])
def test_single_changes_figure_layout(changes, steps):
    from studies import single_changes

    k = list(range(steps))
    decay = 0.76 ** np.arange(steps)
    responses = []
    for h in changes:
        y = (10 * h * decay)[:, None]
        u = np.radians(np.column_stack([50 * h * decay] * 2))
        responses.append(single_changes.Response(h, k, u, y, 0.9 * u, 0.8 * y, 1.3 * y,
                                                 "completed"))
    fig = single_changes.figure(responses, {"variant": None})
    assert_paper_size(fig)
    assert_clean(fig)


def _fall_rows(runs: int, failures: int) -> tuple[list[dict], dict]:
    rng = np.random.default_rng(1)
    causes = ("falling_back", "tripping", "slipping")
    rows = []
    for run in range(runs):
        for _step in range(12):
            rows.append({"kind": "survived", "cause": None,
                         "height_change_m": float(rng.choice([-0.04, 0.0, 0.05])),
                         "streak_change_m": float(rng.uniform(-0.2, 0.2)),
                         "hip_rate_start_mps": float(rng.uniform(0.9, 1.7)),
                         "td_liftoffs": int(rng.integers(0, 7))})
        if run < failures:
            rows.append({"kind": "fall", "cause": causes[run % 3],
                         "height_change_m": float(rng.uniform(-0.065, 0.065)),
                         "streak_change_m": float(rng.uniform(-0.2, 0.2)),
                         "hip_rate_start_mps": float(rng.uniform(0.9, 1.7)),
                         "td_liftoffs": int(rng.integers(0, 3))})
    count = {c: sum(1 for r in rows if r["cause"] == c) for c in causes}
    return rows, {"causes": count, "failures": failures, "runs": runs}


@pytest.mark.parametrize("runs,failures", [(1, 0), (1, 1), (2000, 600)])
def test_falls_figure_layout(runs, failures):
    from studies.falls_figure import falls_figure

    rows, analysis = _fall_rows(runs, failures)
    fig = falls_figure(rows, analysis, "Why rw fails: App. H.4 terrains, detailed model")
    assert_paper_size(fig)
    legend = [t.get_text() for leg in fig.legends for t in leg.get_texts()]
    assert not [t for t in legend if t.endswith("(0)")]  # nothing empty named
    assert_clean(fig)


def test_a_quick_note_keeps_the_layout_clean(study_summary):
    from robustwalk.figure_style import mark_quick

    fig = A.failure_figure(study_summary(SUMMARIES["2000 terrains"]), CONTROLLERS, "Fig. H.10")
    mark_quick(fig, "1 terrain per controller")
    assert "quick: 1 terrain per controller" in [t.get_text() for t in fig.texts]
    assert_clean(fig)


# --- the rules, each caught -----------------------------------------------------------------

def _figure():
    with S.paper_style():
        fig = S.paper_figure("one", 2.5)
        ax = fig.subplots()
        ax.plot([0, 1, 2], [0, 50, 100], "o-", label="data")
        ax.set_xlabel("time (s)")
        ax.set_ylabel("rate (%)")
        ax.set_ylim(0, 100)
    return fig


def test_a_clean_figure_passes():
    assert_clean(_figure())


def test_the_rules_catch_each_defect():
    fig = _figure()  # today's Figs. H.9-H.10: a figure title printed over the panel titles
    fig.axes[0].set_title("(b) rw", loc="center")
    fig.set_layout_engine(None)
    fig.suptitle("Fig. H.9 on the robot", y=fig.axes[0].get_position().y1 + 0.01, va="bottom")
    assert any("overlaps title '(b) rw'" in d for d in layout_defects(fig))
    fig = _figure()
    fig.text(1.02, 0.5, "outside")
    assert "figure text 'outside' leaves the figure" in layout_defects(fig)
    fig = _figure()
    fig.axes[0].legend(loc="center")  # over the point (1, 50)
    assert "legend 'data' covers line 'data'" in layout_defects(fig)
    fig = _figure()
    fig.axes[0].set_xlabel("")
    assert any("x axis of" in d and "has no label" in d for d in layout_defects(fig))
    fig = _figure()
    fig.axes[0].set_xlabel("time")
    assert "x label 'time' has no unit" in layout_defects(fig)
    fig = _figure()
    fig.axes[0].set_ylim(0, 130)  # today's Figs. H.9-H.10
    assert "y label 'rate (%)': the axis runs to 130 %" in layout_defects(fig)
    fig = _figure()
    fig.axes[0].text(0.5, 50, "a note")
    fig.axes[0].text(0.55, 50, "a note too")
    assert "text 'a note' overlaps text 'a note too'" in layout_defects(fig)


def test_units_and_categories():
    assert has_unit("failure rate (%)") and has_unit(r"$\gamma$ ((rad/s)/m)")
    assert has_unit("phase $s$ (1)") and not has_unit("s") and not has_unit("q_Bsp_st")
    with S.paper_style():
        fig = S.paper_figure("one", 2.5)
        ax = fig.subplots()
        ax.bar([0, 1], [1, 2])
        ax.set_xticks([0, 1], ["rw", "rw+outer"])  # categories: no label needed
        ax.set_ylabel("failures (runs)")
    assert_clean(fig)


def test_the_index_page_shows_every_figure_with_its_caption_command_data_and_check():
    from studies.figure_index import Entry, index_html

    page = index_html([Entry("a/fig.png", "a/fig.pdf", "Fig. A: <the> caption", "python -m x",
                             ("a/data.json",)),
                       Entry("b/g.png", "b/g.pdf", "Fig. B", "python -m y", (),
                             ("x label 'time' has no unit",))],
                      title="every figure", made_by="python -m studies.figures --out D",
                      failed=[{"figure": "courses", "error": "boom"}])
    assert page.count("<figure ") == 2
    assert '<img src="a/fig.png"' in page and '<a href="a/fig.pdf">' in page
    assert "Fig. A: &lt;the&gt; caption" in page  # escaped
    assert "<code>python -m x</code>" in page and '<a href="a/data.json">' in page
    assert "no layout defect" in page and "x label &#x27;time&#x27; has no unit" in page
    assert "courses: boom" in page

"""App. H's result figures drawn from the robot: Fig. H.8 (an H.4 terrain with the hip's and
the toes' paths of a walk over it) and Figs. H.9-H.10 (failure rates with their Wilson 95 %
intervals, split by the causes of the failures, per controller, from a
``studies.random_terrain`` summary). Each function returns a matplotlib Figure in the paper
style (``robustwalk.figure_style``; the caller saves and closes it); ``studies.figures`` makes
them with the rest."""
from __future__ import annotations

import numpy as np

from robustwalk import figure_style as S
from robustwalk.controllers.fsm_logic import Mode
from robustwalk.simulator.outcomes import SUMMARY_CAUSES, FailureCause

#: Figs. H.9-H.10's causes (App. H.4) and the rest as other, labelled and coloured by the one
#: paper style
CAUSES = SUMMARY_CAUSES
CAUSE_LABELS = {**S.CAUSE_LABELS, FailureCause.OTHER: "other (stall, forward fall)"}
CAUSE_COLOURS = S.CAUSE_COLOURS
#: a bar segment is labelled with its count when it is at least this tall (pt)
SEGMENT_LABEL_PT = 9.0


def elevated_steps(traj) -> set[int]:
    """The steps (indices of ``traj.step``) in which the controller's mode became RE."""
    t = np.asarray(traj.t)
    steps = set()
    for e in traj.mode_changes:
        if e["mode"] == Mode.RE and t.size:
            i = min(int(np.searchsorted(t, float(e["t"]))), t.size - 1)
            steps.add(int(traj.step[i]))
    return steps


@S.in_paper_style
def fig_h8(traj, terrain, params, title: str = ""):
    """Fig. H.8 with the robot on it, two columns wide: (a) the hip's height over the walk,
    on its own scale; (b) the terrain's profile with each step's swing-toe path and the stance
    toe at each step's start, against x (m), heights in cm so the 1.5-6.5 cm risers show (the
    vertical scale is stretched). A step in which the controller entered RE (App. F's rapid
    elevation) has its swing-toe path in its own colour: the tall arc is the reflex."""
    from robustwalk import layout as L
    from robustwalk.plotting import swing_toe_paths, terrain_outline
    from robustwalk.simulator.analysis import stance_toe_x

    P = L.pack(params, "left")
    packs = {"left": L.pack(params, first="left"), "right": L.pack(params, first="right")}
    hip = traj.q[:, [L.HIP_X, L.HIP_Y]]
    fig = S.paper_figure("two", 3.4)
    ax_top, ax = fig.subplots(2, 1, sharex=True, gridspec_kw={"height_ratios": [1, 1.5]})
    x0, x1 = min(-0.2, float(hip[:, 0].min()) - 0.3), float(hip[:, 0].max()) + 0.4
    gx, gy = terrain_outline(terrain, x0, x1)
    ax_top.plot(hip[:, 0], 100 * hip[:, 1], color=S.BLACK, label="hip")
    ax.plot(gx, 100 * gy, color=S.PART_COLOURS["ground"], lw=1.4, label="ground")
    elevated = elevated_steps(traj)
    labelled = set()
    walked = [k for k in range(int(traj.step.max()) + 1) if np.any(traj.step == k)]
    for k, path in zip(walked, swing_toe_paths(traj, P)):  # one path per step walked
        label = "swing toe, rapid elevation" if k in elevated else "swing toe"
        ax.plot(path[:, 0], 100 * path[:, 1], lw=1.0 if k in elevated else 0.7,
                color=S.PURPLE if k in elevated else S.VERMILLION,
                label=None if label in labelled else label)
        labelled.add(label)
    starts = [int(np.flatnonzero(traj.step == k)[0]) for k in walked]
    toes = np.array([[stance_toe_x(traj, i, packs), terrain.height(stance_toe_x(traj, i, packs))]
                     for i in starts])
    if toes.size:
        ax.plot(toes[:, 0], 100 * toes[:, 1], "o", ms=3, color=S.BLUE,
                label="stance toe at each step's start")
    ax_top.set_ylabel("hip height (cm)")
    ax_top.set_title("(a) the hip")
    ax.set_ylabel("height (cm)")
    ax.set_xlabel("x (m)")
    ax.set_title("(b) the ground and the toes (vertical scale stretched)")
    ax.set_xlim(x0, x1)
    handles, labels = [], []
    for a in (ax_top, ax):
        h, lab = a.get_legend_handles_labels()
        handles += h
        labels += lab
    fig.legend(handles, labels, loc="outside lower center", ncol=len(labels))
    fig.suptitle(title or "an H.4 terrain and a walk over it")
    return fig


def _rates(summary: dict, controllers) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    entries = [summary["controllers"][c] for c in controllers]
    rate = np.array([100 * e["failure_rate"] for e in entries])
    lo = np.array([100 * e["ci95"]["failure_rate"][0] for e in entries])
    hi = np.array([100 * e["ci95"]["failure_rate"][1] for e in entries])
    return rate, lo, hi


def cause_counts(summary: dict, controller: str) -> dict:
    """A controller's failures by Fig. H.9's causes (stalls and numerical ends as other)."""
    counts = summary["controllers"][controller]["counts"]
    return {"falling_back": counts["falling_back"], "tripping": counts["tripping"],
            "slipping": counts["slipping"],
            "other": counts["other"] + counts.get("stalled", 0) + counts.get("numerical", 0)}


def tick_name(controller: str, width: int = 9) -> str:
    """A controller's name on a tick: a long one broken before its last "+"
    ("rw+outer\n+fsm"), so four fit in a column."""
    head, plus, tail = controller.rpartition("+")
    return f"{head}\n+{tail}" if plus and len(controller) > width else controller


@S.in_paper_style
def failure_figure(summary: dict, controllers, title: str = ""):
    """Figs. H.9-H.10, one column wide: each controller's failure rate (%) as a bar split by
    the causes of its failures (each segment tall enough carries its count), and beside it the
    Wilson 95 % interval of the rate (a capped whisker through a dot, so an interval over a
    zero bar does not read as a bar). The tick label gives the rate and failures of runs. Only
    causes that occurred are in the legend; if no controller failed the panel is a line of
    text. ``summary``: ``studies.random_terrain``'s summary.json."""
    controllers = list(controllers)
    n = len(controllers)
    fig = S.paper_figure("one", 2.9)
    ax = fig.subplots()
    rate, lo, hi = _rates(summary, controllers)
    counts = [summary["controllers"][c]["counts"] for c in controllers]
    by_cause = [cause_counts(summary, c) for c in controllers]
    present = [k for k in CAUSES if any(b[k] for b in by_cause)]
    x = np.arange(n)
    runs = sorted({c["runs"] for c in counts})
    if not present:
        ax.set_axis_off()
        ax.text(0.5, 0.5, f"no failure: {', '.join(controllers)} completed all "
                f"{S.plural(runs[0], 'terrain') if len(runs) == 1 else 'their terrains'}",
                ha="center", va="center", transform=ax.transAxes, wrap=True)
        fig.suptitle(title or "failures on the H.4 terrains, by cause")
        return fig
    top = S.percent_axis(ax, float(np.max(hi)), headroom=1.08)
    bottom, segments = np.zeros(n), []
    for cause in present:
        share = np.array([100 * b[cause] / c["runs"] for b, c in zip(by_cause, counts)])
        ax.bar(x, share, 0.55, bottom=bottom, color=CAUSE_COLOURS[cause],
               label=CAUSE_LABELS[cause])
        segments += [(xi, b0, h, b[cause]) for xi, b0, h, b in zip(x, bottom, share, by_cause)]
        bottom += share
    whisker = [np.clip(rate - lo, 0, None), np.clip(hi - rate, 0, None)]  # no rounding below 0
    ax.errorbar(x + 0.38, rate, yerr=whisker, fmt="o", ms=2.5, mfc="white", color=S.BLACK,
                lw=0.8, capsize=2.0, clip_on=False, label="Wilson 95 % interval")
    ax.set_xticks(x, [f"{tick_name(c)}\n{r:.1f} %\n{k['failures']}/{k['runs']}"
                      for c, r, k in zip(controllers, rate, counts)])
    ax.set_xlim(-0.5, n - 0.5 + 0.2)
    ax.set_ylabel("failure rate (%)")
    fig.legend(loc="outside lower center", ncol=2)
    fig.suptitle(title or "failures on the H.4 terrains, by cause")
    fig.draw_without_rendering()  # the laid-out axes' height decides which counts fit
    pt_per_pct = ax.bbox.height * 72.0 / fig.dpi / top
    for xi, b0, h, count in segments:
        if h * pt_per_pct >= SEGMENT_LABEL_PT:
            ax.text(xi, b0 + h / 2, str(count), ha="center", va="center", fontsize=S.NOTE_PT,
                    color="white")
    return fig

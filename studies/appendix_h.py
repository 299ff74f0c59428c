"""App. H's result figures drawn from the robot: Fig. H.8 (an H.4 terrain with the hip's and
the toes' paths of a walk over it) and Figs. H.9-H.10 (failure rates with their Wilson 95 %
intervals, and the causes of the failures, per controller, from a ``studies.random_terrain``
summary). Each function returns a matplotlib Figure sized for a paper (the caller saves and
closes it); ``studies.figures`` makes them with the rest."""
from __future__ import annotations

import numpy as np

from robustwalk.controllers.fsm_logic import Mode
from robustwalk.simulator.outcomes import SUMMARY_CAUSES, FailureCause
from studies import style

#: Figs. H.9-H.10's causes (App. H.4) and the rest as other, labelled and coloured by the one
#: study style (``studies.style``)
CAUSES = SUMMARY_CAUSES
CAUSE_LABELS = {**style.CAUSE_LABELS, FailureCause.OTHER: "other (stall, forward fall)"}
CAUSE_COLOURS = style.CAUSE_COLOURS
#: a paper column's width (in)
WIDTH = 6.5


def _plt():
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def elevated_steps(traj) -> set[int]:
    """The steps (indices of ``traj.step``) in which the controller's mode became RE."""
    t = np.asarray(traj.t)
    steps = set()
    for e in traj.mode_changes:
        if e["mode"] == Mode.RE and t.size:
            i = min(int(np.searchsorted(t, float(e["t"]))), t.size - 1)
            steps.add(int(traj.step[i]))
    return steps


def fig_h8(traj, terrain, params, title: str = ""):
    """Fig. H.8 with the robot on it: the terrain's profile, the hip's path and each step's
    swing-toe path and stance-toe position, against x (m); the heights in cm, so the 1.5-6.5 cm
    risers can be seen (the vertical scale is stretched, the axes say by how much). A step in
    which the controller entered RE (App. F's rapid elevation) has its swing-toe path in its
    own colour: the tall arc is the reflex, not the gait."""
    from robustwalk import layout as L
    from robustwalk.plotting import swing_toe_paths, terrain_outline
    from robustwalk.simulator.analysis import stance_toe_x

    plt = _plt()
    P = L.pack(params, "left")
    packs = {"left": L.pack(params, first="left"), "right": L.pack(params, first="right")}
    hip = traj.q[:, [L.HIP_X, L.HIP_Y]]
    fig, (ax_top, ax) = plt.subplots(2, 1, figsize=(WIDTH, 4.2), sharex=True,
                                     gridspec_kw={"height_ratios": [1, 1.6], "hspace": 0.08})
    x0, x1 = min(-0.2, float(hip[:, 0].min()) - 0.3), float(hip[:, 0].max()) + 0.4
    gx, gy = terrain_outline(terrain, x0, x1)
    for a in (ax_top, ax):
        a.plot(gx, 100 * gy, color="0.3", lw=1.4, label="ground")
    ax_top.plot(hip[:, 0], 100 * hip[:, 1], color="k", lw=1.0, label="hip")
    elevated = elevated_steps(traj)
    labelled = set()
    walked = [k for k in range(int(traj.step.max()) + 1) if np.any(traj.step == k)]
    for k, path in zip(walked, swing_toe_paths(traj, P)):  # one path per step walked
        label = "swing toe, rapid elevation" if k in elevated else "swing toe"
        ax.plot(path[:, 0], 100 * path[:, 1], lw=0.7 if k not in elevated else 1.0,
                color="tab:purple" if k in elevated else "tab:red",
                label=None if label in labelled else label)
        labelled.add(label)
    starts = [int(np.flatnonzero(traj.step == k)[0]) for k in walked]
    toes = np.array([[stance_toe_x(traj, i, packs), terrain.height(stance_toe_x(traj, i, packs))]
                     for i in starts])
    if toes.size:
        ax.plot(toes[:, 0], 100 * toes[:, 1], "o", ms=3, color="tab:blue",
                label="stance toe at each step's start")
    ax_top.set_ylabel("height (cm)")
    ax.set_ylabel("height (cm)")
    ax.set_xlabel("x (m)")
    ax_top.legend(loc="lower left", bbox_to_anchor=(0.0, 1.0), fontsize=7, ncol=2,
                  frameon=False, borderaxespad=0.1)
    ax.legend(loc="upper left", bbox_to_anchor=(0.0, -0.22), fontsize=7, ncol=4, frameon=False,
              borderaxespad=0.1)
    ax.set_xlim(x0, x1)
    fig.suptitle(title or "an H.4 terrain and a walk over it", fontsize=9, y=1.0)
    return fig


def _rates(summary: dict, controllers) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    entries = [summary["controllers"][c] for c in controllers]
    rate = np.array([100 * e["failure_rate"] for e in entries])
    lo = np.array([100 * e["ci95"]["failure_rate"][0] for e in entries])
    hi = np.array([100 * e["ci95"]["failure_rate"][1] for e in entries])
    return rate, rate - lo, hi - rate


def failure_figure(summary: dict, controllers, title: str = ""):
    """Figs. H.9-H.10: (a) each controller's failure rate (%) with its Wilson 95 % interval,
    the bar split by cause; then one pie per controller of its failures' causes, with counts.
    ``summary``: ``studies.random_terrain``'s summary.json."""
    plt = _plt()
    controllers = list(controllers)
    n = len(controllers)
    fig = plt.figure(figsize=(WIDTH, 2.9))
    grid = fig.add_gridspec(1, 1 + n, width_ratios=[1.6] + [1.0] * n, wspace=0.35)
    ax = fig.add_subplot(grid[0])
    rate, err_lo, err_hi = _rates(summary, controllers)
    x = np.arange(n)
    bottom = np.zeros(n)
    for cause in CAUSES:
        share = np.array([100 * (summary["controllers"][c][cause] or 0.0) for c in controllers])
        ax.bar(x, share, 0.6, bottom=bottom, color=CAUSE_COLOURS[cause],
               label=CAUSE_LABELS[cause])
        bottom += share
    ax.errorbar(x, rate, yerr=[err_lo, err_hi], fmt="none", ecolor="k", capsize=4, lw=1,
                label="Wilson 95 %")
    runs = [summary["controllers"][c]["counts"]["runs"] for c in controllers]
    for xi, r, hi, c in zip(x, rate, err_hi, controllers):
        fails = summary["controllers"][c]["counts"]["failures"]
        ax.text(xi, r + hi + 1.0, f"{r:.1f} %\n({fails})",
                ha="center", va="bottom", fontsize=7)
    ax.set_xticks(x, controllers, fontsize=8, rotation=25, ha="right")
    ax.set_ylabel("failure rate (%)")
    ax.set_ylim(0, max(5.0, float(np.max(rate + err_hi)) * 1.3))
    ax.set_title(f"(a) {runs[0]} terrains" if len(set(runs)) == 1 else "(a)", fontsize=9)
    handles, labels = ax.get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=len(labels), fontsize=7,
               frameon=False, bbox_to_anchor=(0.5, -0.2))
    letters = "bcdefgh"
    for j, c in enumerate(controllers):
        pax = fig.add_subplot(grid[1 + j])
        counts = summary["controllers"][c]["counts"]
        grouped = {"falling_back": counts["falling_back"], "tripping": counts["tripping"],
                   "slipping": counts["slipping"],
                   "other": counts["other"] + counts["stalled"] + counts["numerical"]}
        present = [k for k in CAUSES if grouped[k] > 0]
        if present:
            pax.pie([grouped[k] for k in present], colors=[CAUSE_COLOURS[k] for k in present],
                    labels=[str(grouped[k]) for k in present], labeldistance=0.6,
                    textprops={"fontsize": 7}, startangle=90, counterclock=False)
        else:
            pax.text(0.5, 0.5, "no failure", ha="center", va="center", fontsize=8,
                     transform=pax.transAxes)
            pax.axis("off")
        pax.set_title(f"({letters[j]}) {c}\n{counts['failures']} failures", fontsize=8)
    fig.suptitle(title or "failures on the H.4 terrains, by cause", fontsize=9)
    return fig

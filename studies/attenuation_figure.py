"""The attenuation figure of ``studies.attenuation``, in the paper style: each run's
||y||_2/||w||_2 against gamma_min, and y(k) of the completed runs as a median with its 10-90 %
band (or, with fewer than :data:`BAND_MIN_RUNS` runs, each run's own line)."""

from __future__ import annotations

import numpy as np

from robustwalk import figure_style as S
from robustwalk.simulator.outcomes import Outcome

#: a 10-90 % band is drawn from at least this many runs; fewer are drawn one line each
BAND_MIN_RUNS = 5


def y_band(runs: list[dict], low: float = 10.0, high: float = 90.0):
    """Per step k: the median and the ``low``-``high`` percentiles of y(k) over ``runs`` (each
    with its list ``y``; a run with fewer steps counts where it has them); (k, median, lo, hi,
    how many runs at k)."""
    n = max((len(r["y"]) for r in runs), default=0)
    table = np.full((len(runs), n), np.nan)
    for i, r in enumerate(runs):
        table[i, :len(r["y"])] = np.asarray(r["y"], float)
    have = np.sum(np.isfinite(table), axis=0)
    cols = [table[np.isfinite(table[:, k]), k] for k in range(n)]
    med = np.array([np.median(c) for c in cols])
    lo = np.array([np.percentile(c, low) for c in cols])
    hi = np.array([np.percentile(c, high) for c in cols])
    return np.arange(n), med, lo, hi, have


@S.in_paper_style
def attenuation_figure(result: dict):
    """Two columns wide. (a) ||y||_2/||w||_2 of each run per controller (falls marked at
    zero), gamma_min dashed; (b) y(k) of the completed runs per controller: the median with
    its 10-90 % band (one line per run would be a thicket at 50 runs), or each run's line
    when there are fewer than :data:`BAND_MIN_RUNS`."""
    from matplotlib.ticker import MaxNLocator

    from poincare.regression import GAMMA_UNIT

    names = list(result["controllers"])
    fig = S.paper_figure("two", 2.7)
    ax1, ax2 = fig.subplots(1, 2)
    for name in names:
        mine = [r for r in result["runs"] if r["controller"] == name]
        c, m = S.controller_colour(name), S.controller_marker(name)
        ok = [(r["sequence"], r["ratio"]) for r in mine
              if r["outcome"] == Outcome.COMPLETED and not r["section_missed"]
              and r["ratio"] is not None]
        if ok:
            ax1.plot(*zip(*ok), m, ms=3, mfc="none", mew=0.7, color=c, label=f"{name}")
        fell = [r["sequence"] for r in mine if r["outcome"] != Outcome.COMPLETED]
        if fell:
            ax1.plot(fell, [0.0] * len(fell), "x", ms=4, color=c, clip_on=False,
                     label=f"{name}: fell")
        done = [r for r in mine if r["outcome"] == Outcome.COMPLETED and not r["section_missed"]]
        if len(done) >= BAND_MIN_RUNS:
            k, med, lo, hi, _ = y_band(done)
            ax2.fill_between(k, lo, hi, color=c, alpha=0.2, lw=0)
            ax2.plot(k, med, color=c, marker=m, ms=2.5,
                     label=f"{name}: median, 10-90 % of {S.plural(len(done), 'run')}")
        for j, r in enumerate(done if len(done) < BAND_MIN_RUNS else []):
            ax2.plot(np.arange(len(r["y"])), r["y"], color=c, marker=m, ms=2.5, lw=0.8,
                     label=f"{name}: each of {S.plural(len(done), 'run')}" if j == 0 else None)
    if result.get("gamma_min") is not None:
        ax1.axhline(result["gamma_min"], color=S.GREY, ls="--", lw=0.8,
                    label=r"$\gamma_{\min}$ of the design")
    ax1.set_ylim(bottom=0.0)
    ax1.set_xlabel("height sequence (index)")
    ax1.set_ylabel(fr"$\|y\|_2 / \|w\|_2$ ({GAMMA_UNIT})")
    ax1.set_title("(a) each run's gain")
    ax2.axhline(0.0, color=S.BLACK, lw=0.5)
    ax2.set_xlabel("step $k$ (steps)")
    ax2.set_ylabel(r"$y(k) = \eta(k+1) - \eta^*$ (rad/s)")
    ax2.set_title("(b) the output of the completed runs")
    for ax in (ax1, ax2):  # sequences and steps are counted
        ax.xaxis.set_major_locator(MaxNLocator(integer=True, steps=[1, 2, 5, 10]))
    handles, labels = ax1.get_legend_handles_labels()
    more = ax2.get_legend_handles_labels()
    fig.legend(handles + more[0], labels + more[1], loc="outside lower center", ncol=3)
    runs = len({r["sequence"] for r in result["runs"]})
    fig.suptitle(f"Attenuation on the robot ({result['model']} model): "
                 f"{S.plural(runs, 'random height sequence')} of {result['steps']} steps, "
                 fr"$|w| \leq$ {100 * result['lambda']:g} cm")
    return fig

"""The attenuation figure of ``studies.attenuation``: each run's ||y||_2/||w||_2 against
gamma_min, and y(k) of the completed runs as a median with its 10-90 % band."""

from __future__ import annotations

import numpy as np

from robustwalk.simulator.outcomes import Outcome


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


def attenuation_figure(result: dict):
    """Left: ||y||_2/||w||_2 of each run per controller (falls marked at the axis), gamma_min
    dashed; right: y(k) of the completed runs per controller, median with its 10-90 % band
    (one line per run would be a thicket at 50 runs)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import MaxNLocator

    from poincare.regression import GAMMA_UNIT

    names = list(result["controllers"])
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 3.8))
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for j, name in enumerate(names):
        mine = [r for r in result["runs"] if r["controller"] == name]
        c = colours[j % len(colours)]
        ok = [(r["sequence"], r["ratio"]) for r in mine
              if r["outcome"] == Outcome.COMPLETED and not r["section_missed"]
              and r["ratio"] is not None]
        if ok:
            ax1.plot(*zip(*ok), ".", ms=5, color=c, label=f"{name}")
        fell = [r["sequence"] for r in mine if r["outcome"] != Outcome.COMPLETED]
        if fell:
            ax1.plot(fell, [0.0] * len(fell), "x", color=c, label=f"{name}: fell")
        done = [r for r in mine if r["outcome"] == Outcome.COMPLETED and not r["section_missed"]]
        if done:
            k, med, lo, hi, _ = y_band(done)
            ax2.fill_between(k, lo, hi, color=c, alpha=0.2, lw=0)
            ax2.plot(k, med, color=c, lw=1.4, marker=".", ms=4,
                     label=f"{name}: median, 10-90 % of {len(done)} run"
                           + ("s" if len(done) != 1 else ""))
    if result.get("gamma_min") is not None:
        ax1.axhline(result["gamma_min"], color="k", ls="--", label=r"$\gamma_{min}$")
    ax1.set_ylim(bottom=0.0)
    ax1.set_xlabel("sequence")
    ax1.set_ylabel(fr"$\|y\|_2 / \|w\|_2$ ({GAMMA_UNIT})")
    ax1.set_title(f"{result['model']} model, {result['steps']} steps, "
                  fr"$\lambda$ = {100 * result['lambda']:g} cm", fontsize=9)
    ax1.legend(fontsize=7)
    ax2.axhline(0.0, color="k", lw=0.5)
    ax2.set_xlabel("step k")
    ax2.set_ylabel(r"$y(k) = \eta(k+1) - \eta^*$ (rad/s)")
    ax2.set_title("y(k) of the completed runs", fontsize=9)
    ax2.legend(fontsize=7)
    for ax in (ax1, ax2):  # sequences and steps are counted
        ax.xaxis.set_major_locator(MaxNLocator(integer=True, steps=[1, 2, 5, 10]))
    fig.tight_layout()
    return fig

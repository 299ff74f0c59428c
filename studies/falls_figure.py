"""The fall figure of ``studies.falls``: where the runs fail, the speed at each step and the
touchdown bounces, one column wide, causes in the study style (``studies.style``)."""

from __future__ import annotations

import numpy as np

from studies.style import CAUSE_COLOURS, CAUSE_LABELS


#: the figure's width: one column of a two-column paper (in)
COLUMN_WIDTH_IN = 3.4


def _bin_positions(changes_m) -> np.ndarray:
    """Panel (a)'s x of each height change: the flat bar at 0, a drop in (-k-1, -k] cm at
    -k-1, a rise in [k, k+1) cm at k+1 (a gap either side of flat)."""
    cm = 100.0 * np.asarray(changes_m, float)
    return np.where(cm < 0.0, -np.floor(-cm) - 1.0, np.where(cm > 0.0, np.floor(cm) + 1.0, 0.0))


def _room_for_legend(ax, tallest: float, gap: float = 0.04) -> None:
    """Raise ``ax``'s upper y-limit until its legend (placed in axes coordinates, so it stays
    where it is) sits above bars up to ``tallest``: the legend never hides a bar."""
    ax.figure.canvas.draw()
    box = ax.get_legend().get_window_extent().transformed(ax.transAxes.inverted())
    bottom = max(box.y0 - gap, 0.2)  # the share of the axes' height under the legend
    ax.set_ylim(0.0, max(tallest, 1.0) / bottom)  # at least one count or per cent high


def falls_figure(rows: list[dict], analysis: dict, title: str = ""):
    """The fall figure (a matplotlib Figure; the caller saves and closes it), one column wide:
    (a) failures per cause against the fall step's ground-height change, in 1 cm bins;
    (b) the hip speed at each step's start against the summed height change of the same-sign
    streak the step is in, survived steps grey, fall steps coloured by cause;
    (c) the new stance toe's lift-offs in the 100 ms after touchdown, the share of landings
    with each count, on survived steps (flat, drop, rise) and on fall steps."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    falls = [r for r in rows if r["kind"] == "fall"]
    survived = [r for r in rows if r["kind"] == "survived"]
    causes = [c for c, n in analysis["causes"].items() if n]
    with plt.rc_context({"font.size": 7.5, "axes.titlesize": 7.5, "axes.labelsize": 7.5,
                         "legend.fontsize": 6.5, "xtick.labelsize": 7, "ytick.labelsize": 7,
                         "axes.spines.top": False, "axes.spines.right": False}):
        fig, (ax_a, ax_b, ax_c) = plt.subplots(3, 1, figsize=(COLUMN_WIDTH_IN, 7.4),
                                               gridspec_kw={"hspace": 0.62})
        # (a) failures against the fall step's height change
        positions = _bin_positions([f["height_change_m"] for f in falls])
        lo = min(-5.0, float(positions.min()) if positions.size else 0.0)
        hi = max(5.0, float(positions.max()) if positions.size else 0.0)
        bars = np.arange(lo, hi + 1.0)
        bottom = np.zeros(bars.size)
        for cause in causes:
            pos = positions[[f["cause"] == cause for f in falls]]
            counts = np.array([np.sum(pos == b) for b in bars], float)
            ax_a.bar(bars, counts, bottom=bottom, width=0.8, color=CAUSE_COLOURS.get(cause, "0.5"),
                     label=f"{CAUSE_LABELS.get(cause, cause)} ({int(counts.sum())})",
                     edgecolor="white", linewidth=0.4)
            bottom += counts
        # ticks at the bins' outer edges (cm), and "flat" under the flat bar
        ticks = [b - 0.5 for b in bars if b < 0] + [0.0] + [b + 0.5 for b in bars if b > 0]
        labels = ([f"\u2212{int(-b)}" for b in bars if b < 0] + ["flat"]
                  + [f"{int(b)}" for b in bars if b > 0])
        ax_a.set_xticks(ticks)
        ax_a.set_xticklabels(labels)
        ax_a.set_xlim(lo - 0.7, hi + 0.7)
        ax_a.set_xlabel("ground-height change of the fall step (cm; < 0 drop, > 0 rise)")
        ax_a.set_ylabel("failures")
        ax_a.yaxis.get_major_locator().set_params(integer=True)
        summary = f"{analysis['failures']} of {analysis['runs']} runs failed"
        if causes:
            ax_a.legend(loc="upper right", frameon=False, title=summary, title_fontsize=6.5)
            _room_for_legend(ax_a, float(bottom.max()))
        else:  # nothing failed: no bars to label
            ax_a.text(0.98, 0.95, summary, transform=ax_a.transAxes, ha="right", va="top",
                      fontsize=6.5)
        ax_a.set_title("(a) where the runs fail", loc="left")
        # (b) speed against the height accumulated by the streak of same-sign terrain steps
        x = [100.0 * r["streak_change_m"] for r in survived]
        y = [r["hip_rate_start_mps"] for r in survived]
        ax_b.scatter(x, y, s=3, color="0.7", linewidths=0, label=f"survived ({len(survived)})",
                     zorder=1)
        for cause in causes:
            mine = [f for f in falls if f["cause"] == cause]
            ax_b.scatter([100.0 * f["streak_change_m"] for f in mine],
                         [f["hip_rate_start_mps"] for f in mine], s=9, marker="o",
                         color=CAUSE_COLOURS.get(cause, "0.3"), edgecolors="white",
                         linewidths=0.3, label=f"fall step, {CAUSE_LABELS.get(cause, cause)} "
                         f"({len(mine)})", zorder=2)
        ax_b.axvline(0.0, color="0.5", linewidth=0.5, zorder=0)
        ax_b.set_xlabel("height change summed over the streak of same-sign\n"
                        "terrain steps the step is in (cm; < 0 drops)")
        ax_b.set_ylabel("hip speed at the step start (m/s)")
        ax_b.legend(loc="upper right", frameon=False, markerscale=1.6, handletextpad=0.2)
        ax_b.set_title("(b) speed at each step", loc="left")
        # (c) lift-offs of the new stance toe after touchdown
        groups = [("survived, flat", [r for r in survived if r["height_change_m"] == 0.0]),
                  ("survived, drop", [r for r in survived if r["height_change_m"] < 0.0]),
                  ("survived, rise", [r for r in survived if r["height_change_m"] > 0.0]),
                  ("fall step", falls)]
        values = [[r["td_liftoffs"] for r in g if r["td_liftoffs"] is not None] for _, g in groups]
        top = max([max(v) for v in values if v] + [1])
        counts = np.arange(0, min(top, 5) + 1)
        width = 0.8 / len(groups)
        shades = ("0.82", "0.62", "0.42", "black")  # black: not a cause's colour
        tallest = 0.0
        for j, ((label, _), v) in enumerate(zip(groups, values)):
            v = np.minimum(np.array(v, int), counts[-1])
            share = [100.0 * np.mean(v == c) if v.size else 0.0 for c in counts]
            tallest = max([tallest] + share)
            ax_c.bar(counts + (j - (len(groups) - 1) / 2) * width, share, width=width,
                     color=shades[j], label=f"{label} ({v.size})", linewidth=0)
        ax_c.set_xticks(counts)
        ax_c.set_xticklabels([str(c) for c in counts[:-1]] + [f"{counts[-1]}+"
                             if top > counts[-1] else str(counts[-1])])
        ax_c.set_xlabel("lift-offs of the new stance toe in the 100 ms after touchdown")
        ax_c.set_ylabel("landings (%)")
        ax_c.legend(loc="upper center", frameon=False, ncol=2)
        _room_for_legend(ax_c, tallest)
        ax_c.set_title("(c) touchdown bounces", loc="left")
        if title:
            fig.suptitle(title, fontsize=7.5, y=0.985)
        fig.subplots_adjust(top=0.93 if title else 0.97)
    return fig

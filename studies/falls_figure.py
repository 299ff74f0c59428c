"""The fall figure of ``studies.falls``, two columns wide in the paper style: where the runs
fail, the speed at each step and the touchdown bounces, causes in the style's colours."""

from __future__ import annotations

import numpy as np

from robustwalk import figure_style as S
from robustwalk.figure_style import CAUSE_COLOURS, CAUSE_LABELS


def _bin_positions(changes_m) -> np.ndarray:
    """Panel (a)'s x of each height change: the flat bar at 0, a drop in (-k-1, -k] cm at
    -k-1, a rise in [k, k+1) cm at k+1 (a gap either side of flat)."""
    cm = 100.0 * np.asarray(changes_m, float)
    return np.where(cm < 0.0, -np.floor(-cm) - 1.0, np.where(cm > 0.0, np.floor(cm) + 1.0, 0.0))


@S.in_paper_style
def falls_figure(rows: list[dict], analysis: dict, title: str = ""):
    """The fall figure (a matplotlib Figure; the caller saves and closes it):
    (a) failures per cause against the fall step's ground-height change, in 1 cm bins (a
    line of text if none failed);
    (b) the hip speed at each step's start against the summed height change of the same-sign
    streak the step is in, survived steps grey, fall steps coloured by cause;
    (c) the new stance toe's lift-offs in the 100 ms after touchdown, the share of landings
    with each count, on survived steps (flat, drop, rise) and on fall steps.
    One legend under the panels names only what is drawn."""
    falls = [r for r in rows if r["kind"] == "fall"]
    survived = [r for r in rows if r["kind"] == "survived"]
    causes = [c for c, n in analysis["causes"].items() if n]
    fig = S.paper_figure("two", 2.9)
    ax_a, ax_b, ax_c = fig.subplots(1, 3)
    summary = f"{analysis['failures']} of {S.plural(analysis['runs'], 'run')} failed"
    # (a) failures against the fall step's height change
    if falls:
        positions = _bin_positions([f["height_change_m"] for f in falls])
        lo = min(-5.0, float(positions.min()))
        hi = max(5.0, float(positions.max()))
        bars = np.arange(lo, hi + 1.0)
        bottom = np.zeros(bars.size)
        for cause in causes:
            pos = positions[[f["cause"] == cause for f in falls]]
            counts = np.array([np.sum(pos == b) for b in bars], float)
            ax_a.bar(bars, counts, bottom=bottom, width=0.8,
                     color=CAUSE_COLOURS.get(cause, S.GREY),
                     label=f"{CAUSE_LABELS.get(cause, cause)} ({int(counts.sum())})",
                     edgecolor="white", linewidth=0.4)
            bottom += counts
        # ticks at the bins' outer edges (cm), "0" under the flat bar, every other one named
        ticks = [b - 0.5 for b in bars if b < 0] + [0.0] + [b + 0.5 for b in bars if b > 0]
        values = [-int(-b) for b in bars if b < 0] + [0] + [int(b) for b in bars if b > 0]
        ax_a.set_xticks(ticks, [f"{v:d}".replace("-", "\u2212") if v % 2 == 0 else ""
                                for v in values])
        ax_a.set_xlim(lo - 0.7, hi + 0.7)
        ax_a.set_ylim(0.0, max(1.0, float(bottom.max())) * 1.1)
        ax_a.set_xlabel("height change of the fall step (cm)")
        ax_a.set_ylabel("failures (runs)")
        ax_a.yaxis.get_major_locator().set_params(integer=True)
        ax_a.set_title(f"(a) where: {summary}")
    else:
        ax_a.set_axis_off()
        ax_a.text(0.5, 0.5, f"(a) no failure:\n{summary}", transform=ax_a.transAxes,
                  ha="center", va="center")
    # (b) speed against the height accumulated by the streak of same-sign terrain steps
    ax_b.scatter([100.0 * r["streak_change_m"] for r in survived],
                 [r["hip_rate_start_mps"] for r in survived], s=3, color="0.7", linewidths=0,
                 label=f"survived step ({len(survived)})", zorder=1)
    for cause in causes:
        mine = [f for f in falls if f["cause"] == cause]
        ax_b.scatter([100.0 * f["streak_change_m"] for f in mine],
                     [f["hip_rate_start_mps"] for f in mine], s=9, marker="o",
                     color=CAUSE_COLOURS.get(cause, S.GREY), edgecolors="white",
                     linewidths=0.3, zorder=2)
    ax_b.axvline(0.0, color="0.5", linewidth=0.5, zorder=0)
    ax_b.set_xlabel("height change of the step's streak (cm)")
    ax_b.set_ylabel("hip speed at the step's start (m/s)")
    ax_b.set_title("(b) speed at each step (falls by cause)")
    # (c) lift-offs of the new stance toe after touchdown
    groups = [("survived, flat", [r for r in survived if r["height_change_m"] == 0.0]),
              ("survived, drop", [r for r in survived if r["height_change_m"] < 0.0]),
              ("survived, rise", [r for r in survived if r["height_change_m"] > 0.0]),
              ("fall step", falls)]
    shades = ("0.82", "0.62", "0.42", S.BLACK)  # black: not a cause's colour
    values = [[r["td_liftoffs"] for r in g if r["td_liftoffs"] is not None] for _, g in groups]
    drawn = [(label, shade, v) for (label, _), shade, v in zip(groups, shades, values) if v]
    top = max([max(v) for v in values if v] + [1])
    counts = np.arange(0, min(top, 5) + 1)
    width = 0.8 / max(len(drawn), 1)
    tallest = 0.0
    for j, (label, shade, v) in enumerate(drawn):
        v = np.minimum(np.array(v, int), counts[-1])
        share = [100.0 * np.mean(v == c) for c in counts]
        tallest = max([tallest] + share)
        ax_c.bar(counts + (j - (len(drawn) - 1) / 2) * width, share, width=width, color=shade,
                 label=f"landings: {label} ({v.size})", linewidth=0)
    ax_c.set_xticks(counts, [str(c) for c in counts[:-1]]
                    + [f"{counts[-1]}+" if top > counts[-1] else str(counts[-1])])
    ax_c.set_xlabel("toe lift-offs in 100 ms (count)")
    ax_c.set_ylabel("landings (%)")
    S.percent_axis(ax_c, tallest, headroom=1.05)
    ax_c.set_title("(c) bounces after touchdown")
    handles, labels = [], []
    for ax in (ax_a, ax_b, ax_c):
        h, lab = ax.get_legend_handles_labels()
        handles += h
        labels += lab
    if handles:
        fig.legend(handles, labels, loc="outside lower center", ncol=4)
    if title:
        fig.suptitle(title)
    return fig

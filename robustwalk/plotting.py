"""Figures of a walk, in the paper style (``robustwalk.figure_style``): a stick-figure strip
and, against time, the torso's pitch, the phase variable s (5.4), the stance spring's
deflection and the stance toe's normal force (the kind of panels of Figs. 5.8-5.9), with the
steps and their controller modes marked; and a blind course's figure (Figs. 6.11, 7.8)."""

from __future__ import annotations

import math

import numpy as np

from robustwalk import figure_style as S
from robustwalk import layout as L
from robustwalk.bezier import phase_series, theta_of


def stick_points(q: np.ndarray, P: np.ndarray) -> dict:
    """Hip, torso top, knees and toes (world frame) of one relabelled configuration."""
    from robustwalk.kinematics import knee, toe_position

    q = np.ascontiguousarray(q, float)
    hip = q[[L.HIP_X, L.HIP_Y]]
    qt = q[L.TORSO]
    top = hip + 0.5 * np.array([-math.sin(qt), math.cos(qt)])
    return {"hip": hip, "top": top,
            "knee": [knee(q, P, 0), knee(q, P, 1)],
            "toe": [toe_position(q, P, 0), toe_position(q, P, 1)]}


def terrain_outline(terrain, x0: float, x1: float) -> tuple[np.ndarray, np.ndarray]:
    """The ground's outline over [x0, x1]: flat tops joined by vertical risers."""
    xs, ys = [x0], [terrain.height(x0)]
    for xr in terrain.x_starts[1:]:
        if x0 < xr < x1:
            xs += [xr, xr]
            ys += [terrain.height(np.nextafter(xr, -np.inf)), terrain.height(xr)]
    xs.append(x1)
    ys.append(terrain.height(x1))
    return np.array(xs), np.array(ys)


#: the hip travel (m) between two stick figures of a walk strip: closer ones overlap (the
#: figure is about 0.3 m wide at mid-stance)
STICK_SPACING = 0.3
#: line styles of the outer loop's inputs u_1, u_2, ... in one panel: the rows of K may be
#: equal, so the later inputs are drawn thinner and dashed on top of the earlier ones and
#: every input shows
INPUT_STYLES = (dict(lw=2.2, ls="-"), dict(lw=1.0, ls="--"), dict(lw=0.8, ls=":"))


def input_style(i: int) -> dict:
    """The line style of input ``i`` (0-based) of :data:`INPUT_STYLES`."""
    return dict(INPUT_STYLES[min(i, len(INPUT_STYLES) - 1)])


def stick_samples(hip_x: np.ndarray, spacing: float = STICK_SPACING,
                  max_figures: int = 40) -> list[int]:
    """The samples a walk strip draws: the first, then each at which the hip has moved at
    least ``spacing`` m on from the last one drawn (a fall that stops the hip adds no more),
    at most ``max_figures``, and the last sample, which takes the place of the one before it
    when the hip has moved less than half ``spacing`` between them (the two would overlap)."""
    if len(hip_x) == 0:
        return []
    if len(hip_x) > 1 and np.ptp(hip_x) / max(1, max_figures - 1) > spacing:
        spacing = float(np.ptp(hip_x)) / (max_figures - 1)
    picked, last = [0], float(hip_x[0])
    for i in range(1, len(hip_x)):
        if abs(float(hip_x[i]) - last) >= spacing:
            picked.append(i)
            last = float(hip_x[i])
    if picked[-1] != len(hip_x) - 1:
        if len(picked) > 1 and abs(float(hip_x[-1]) - float(hip_x[picked[-1]])) < spacing / 2:
            picked.pop()
        picked.append(len(hip_x) - 1)
    return picked


def _draw_stick(ax, q, P, lw: float = 1.0, ls: str = "-") -> list[np.ndarray]:
    """One stick figure (torso, stance leg, swing leg) in the style's part colours; returns
    its points."""
    pts = stick_points(q, P)
    ax.plot(*np.array([pts["hip"], pts["top"]]).T, color=S.PART_COLOURS["torso"], lw=1.6 * lw,
            ls=ls)
    out = [pts["top"]]
    for leg, part in ((0, "stance leg"), (1, "swing leg")):
        line = np.array([pts["hip"], pts["knee"][leg], pts["toe"][leg]])
        ax.plot(*line.T, color=S.PART_COLOURS[part], lw=lw, ls=ls, alpha=0.85)
        out += list(line)
    return out


def _strip_legend(ax, extra=()) -> None:
    """The strip's legend, above it: the parts, then ``extra`` (handle, label) pairs."""
    from matplotlib.lines import Line2D

    items = [(Line2D([], [], color=S.PART_COLOURS["torso"], lw=1.6), "torso"),
             (Line2D([], [], color=S.PART_COLOURS["stance leg"]), "stance leg"),
             (Line2D([], [], color=S.PART_COLOURS["swing leg"]), "swing leg"),
             (Line2D([], [], color=S.PART_COLOURS["ground"], lw=1.2), "ground"),
             (Line2D([], [], color=S.BLACK, ls="--"), "last sample"), *extra]
    ax.legend([h for h, _ in items], [lab for _, lab in items], loc="lower center",
              bbox_to_anchor=(0.5, 1.0), ncol=min(len(items), 4), borderaxespad=0.2)


def _step_marks(axes, starts, modes, every: bool, width_in: float) -> None:
    """Each step's start as a grey line in every time panel, and its controller mode written
    at the top of the first panel: every step's on short walks, else where the mode changes;
    a tag that would run into the one before it is left out."""
    ax0 = axes[0]
    x0, x1 = ax0.get_xlim()
    per_char = (x1 - x0) * 0.62 * S.SMALL_PT / 72.0 / max(width_in, 1e-9)
    last_end = -np.inf
    for k, ts in enumerate(starts):
        for a in axes:
            a.axvline(ts, color="0.75", lw=0.5, zorder=0)
        if k >= len(modes):
            continue
        changed = k == 0 or modes[k] != modes[k - 1]
        if (every or changed) and ts > last_end:
            ax0.text(ts, 0.97, f" {modes[k]}", transform=ax0.get_xaxis_transform(),
                     fontsize=S.SMALL_PT, va="top", ha="left", color=S.GREEN)
            last_end = ts + per_char * (len(str(modes[k])) + 2)


def _fit_strip(ax, xs, ys, ground, height_in: float) -> None:
    """The strip's axes fitted to the points and the ground under them, to scale; about one
    x tick per half inch of the strip's width (``height_in`` tall)."""
    x0, x1 = min(xs) - 0.15, max(xs) + 0.15
    gx, gy = terrain_outline(ground, x0, x1)
    ax.plot(gx, gy, color=S.PART_COLOURS["ground"], lw=1.2)
    ax.set_xlim(x0, x1)
    y0, y1 = min(min(ys), gy.min()) - 0.05, max(ys) + 0.05
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal", adjustable="box")
    ax.set_anchor("S")  # a long walk's flat strip sits on the panels, the room above stays blank
    from matplotlib.ticker import MaxNLocator

    width_in = height_in * (x1 - x0) / (y1 - y0)
    ax.xaxis.set_major_locator(MaxNLocator(int(np.clip(width_in / 0.5, 2, 7))))
    ax.yaxis.set_major_locator(MaxNLocator(3))
    ax.set_xlabel("x (m)", labelpad=1)
    ax.set_ylabel("y (m)")


@S.in_paper_style
def walk_figure(traj, theta_plus: float, theta_minus: float, terrain=None, title: str = "",
                max_figures: int = 40, steps_walked: int | None = None):
    """The walk's figure, two columns wide (a matplotlib Figure; the caller saves and closes
    it): a stick-figure strip drawn to scale over the ground (one figure every
    :data:`STICK_SPACING` m of hip travel, :func:`stick_samples`; the last sample dashed),
    then the time panels, sharing their time axis, with each step's start marked and its
    controller mode written at the top of the first panel. Angles are in degrees.
    ``steps_walked`` (default: all the trajectory's step starts) limits the modes written."""
    from matplotlib.lines import Line2D
    from matplotlib.ticker import MaxNLocator

    from robustwalk.params import MabelParams
    from robustwalk.terrain import flat

    P = L.pack(MabelParams().symmetric(), "left")
    ground = terrain if terrain is not None else flat()
    t, q = traj.t, traj.q
    starts = list(traj.step_start_times)
    modes = list(traj.step_modes)[:steps_walked]
    fig = S.paper_figure("two", 6.4)
    grid = fig.add_gridspec(5, 1, height_ratios=[1.7, 1, 1, 1, 1])
    fig.suptitle(title or "walk")
    ax = fig.add_subplot(grid[0])
    n = len(t)
    if n:
        picked = stick_samples(q[:, L.HIP_X], max_figures=max_figures)
        pts = []
        for j, k in enumerate(picked):
            last = j == len(picked) - 1 and len(picked) > 1
            pts += _draw_stick(ax, q[k], P, ls="--" if last else "-")
        pts = np.array(pts)
        _fit_strip(ax, pts[:, 0], pts[:, 1], ground, 1.3)
    _strip_legend(ax, [(Line2D([], [], color="0.75", lw=0.5),
                        "step start (mode at the top of (a))")])
    series = [
        (np.degrees(q[:, L.TORSO]) if n else [], "(a) torso pitch", "torso pitch (deg)"),
        (phase_series(theta_of(q[:, L.LA], q[:, L.TORSO]), theta_plus, theta_minus)
         if n else [], "(b) phase variable $s$ (5.4)", "$s$ (1)"),
        (np.degrees(q[:, L.BSP]) if n else [], "(c) stance spring deflection",
         "deflection (deg)"),
        (traj.grf[:, 1] if n else [], "(d) stance toe's normal force", "force (N)"),
    ]
    axes = []
    for i, (y, panel, label) in enumerate(series):
        a = fig.add_subplot(grid[1 + i], sharex=axes[0] if axes else None)
        axes.append(a)
        a.plot(t, y, color=S.BLUE, lw=0.9)
        a.set_ylabel(label)
        a.set_title(panel, fontsize=S.SMALL_PT, pad=2)
        a.yaxis.set_major_locator(MaxNLocator(nbins=4))
        if i == len(series) - 1:
            a.set_xlabel("time (s)")
        else:
            a.tick_params(labelbottom=False)
    if n:
        axes[0].set_xlim(float(t[0]), float(t[-1]))
    _step_marks(axes, starts, modes, len(starts) <= 12, 0.9 * S.TWO_COLUMN_IN)
    return fig


def swing_toe_paths(traj, P: np.ndarray) -> list[np.ndarray]:
    """The swing toe's path (world frame, (n, 2)) in each step, from the relabelled record."""
    from robustwalk.kinematics import toe_position

    paths = []
    for k in range(int(traj.step.max()) + 1 if len(traj.t) else 0):
        sel = np.flatnonzero(traj.step == k)
        if sel.size:
            paths.append(np.array([toe_position(np.ascontiguousarray(traj.q[i], float), P, 1)
                                   for i in sel]))
    return paths


def mode_series(traj) -> tuple[list[float], list[str]]:
    """The controller's mode against time as (change times, modes): the mode at t = 0, then
    every "mode" event (the simulator notes changes inside a step as well)."""
    times = [0.0] + [float(e["t"]) for e in traj.mode_changes]
    modes = [traj.step_modes[0] if traj.step_modes else "--"] + [str(e["mode"])
                                                               for e in traj.mode_changes]
    return times, modes


@S.in_paper_style
def course_figure(traj, theta_plus: float, theta_minus: float, terrain, title: str = "",
                  steps_walked: int | None = None):
    """A blind course's figure, like Figs. 6.11 and 7.8, two columns wide (a matplotlib
    Figure; the caller saves and closes it): a stick figure at the start of each step with the
    stance toe marked and every step's swing-toe path drawn over the ground, to scale; then,
    against time, the torso's pitch, the phase s (5.4) and the controller's mode, with each
    step's start marked. The configuration at the last sample (the end of the walk, or where
    a fall ended) is drawn dashed."""
    from matplotlib.lines import Line2D

    from robustwalk.controllers.fsm_logic import MODES
    from robustwalk.params import MabelParams

    P = L.pack(MabelParams().symmetric(), "left")
    t, q = traj.t, traj.q
    starts = list(traj.step_start_times)
    n_steps = len(starts) if steps_walked is None else steps_walked
    fig = S.paper_figure("two", 5.6)
    grid = fig.add_gridspec(4, 1, height_ratios=[1.8, 1, 1, 1])
    fig.suptitle(title or "course")
    ax = fig.add_subplot(grid[0])
    pts = [np.zeros(2)]
    for path in swing_toe_paths(traj, P):
        ax.plot(path[:, 0], path[:, 1], color=S.PART_COLOURS["swing-toe path"], lw=0.7)
        pts += list(path[[int(np.argmin(path[:, 0])), int(np.argmax(path[:, 0])),
                          int(np.argmax(path[:, 1]))]])
    # each step's first sample, and the last one (where a fall ended), drawn dashed
    shown = [min(int(np.searchsorted(traj.step, k)), len(t) - 1)
             for k in range(min(n_steps, len(starts)))] + ([len(t) - 1] if len(t) else [])
    for j, i in enumerate(shown):
        last = j == len(shown) - 1
        pts += _draw_stick(ax, q[i], P, lw=0.8, ls="--" if last else "-")
        if not last:  # a step's stance toe
            ax.plot(*stick_points(q[i], P)["toe"][0], "o", mfc=S.BLACK, mec=S.BLACK, ms=2.5)
    pts = np.array(pts)
    _fit_strip(ax, pts[:, 0], pts[:, 1], terrain, 1.3)
    _strip_legend(ax, [(Line2D([], [], color=S.PART_COLOURS["swing-toe path"], lw=0.7),
                        "swing-toe path"),
                       (Line2D([], [], ls="", marker="o", mfc=S.BLACK, mec=S.BLACK, ms=2.5),
                        "stance toe at a step's start"),
                       (Line2D([], [], color="0.75", lw=0.5), "step start")])
    times, modes = mode_series(traj)
    order = list(MODES) + sorted(set(modes) - set(MODES))
    t_end = float(t[-1]) if len(t) else 0.0
    mode_t = np.array(times + [t_end])
    mode_y = [order.index(m) for m in modes]
    axes = []
    panels = (("(a) torso pitch", "torso pitch (deg)"),
              ("(b) phase variable $s$ (5.4)", "$s$ (1)"),
              ("(c) the controller's mode: " + ", ".join(
                  f"{m} {S.MODE_NAMES[m]}" for m in MODES), "mode"))
    for i, (panel, label) in enumerate(panels):
        a = fig.add_subplot(grid[1 + i], sharex=axes[0] if axes else None)
        axes.append(a)
        if i == 0:
            a.plot(t, np.degrees(q[:, L.TORSO]), color=S.BLUE, lw=0.9)
        elif i == 1:
            a.plot(t, phase_series(theta_of(q[:, L.LA], q[:, L.TORSO]), theta_plus,
                                   theta_minus), color=S.BLUE, lw=0.9)
        else:
            a.stairs(mode_y, mode_t, baseline=None, lw=1.2, color=S.BLUE)
            a.set_yticks(range(len(order)), order)
            a.set_ylim(-0.5, len(order) - 0.5)
        a.set_ylabel(label)
        a.set_title(panel, fontsize=S.SMALL_PT, pad=2)
        for ts in starts[:n_steps + 1]:
            a.axvline(ts, color="0.75", lw=0.5, zorder=0)
        if i == len(panels) - 1:
            a.set_xlabel("time (s)")
        else:
            a.tick_params(labelbottom=False)
    if len(t):
        axes[0].set_xlim(float(t[0]), float(t[-1]))
    return fig

"""Figures of a walk: a stick-figure strip and, against time, the torso angle, the phase
variable s (5.4), the stance spring deflection q_Bsp_st and the stance toe's normal force (the
kind of panels of Figs. 5.8-5.9), with the steps and their controller modes marked."""

from __future__ import annotations

import math

import numpy as np

from robustwalk import layout as L
from robustwalk.bezier import phase_series, theta_of


def _agg():
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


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
    at most ``max_figures``, and the last sample."""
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
        picked.append(len(hip_x) - 1)
    return picked


def walk_figure(traj, theta_plus: float, theta_minus: float, terrain=None, title: str = "",
                max_figures: int = 40, steps_walked: int | None = None):
    """The walk's figure (a matplotlib Figure; the caller saves and closes it): a stick-figure
    strip drawn to scale over the ground (one figure every :data:`STICK_SPACING` m of hip
    travel, :func:`stick_samples`), then the time panels, sharing their time axis, with
    each step's start marked and its controller mode written at the top of the first panel.
    ``steps_walked`` (default: all the trajectory's step starts) limits the modes written."""
    from matplotlib.lines import Line2D
    from matplotlib.ticker import MaxNLocator

    from robustwalk.params import MabelParams
    from robustwalk.terrain import flat

    plt = _agg()
    P = L.pack(MabelParams().symmetric(), "left")
    ground = terrain if terrain is not None else flat()
    t, q = traj.t, traj.q
    starts = list(traj.step_start_times)
    modes = list(traj.step_modes)[:steps_walked]
    fig = plt.figure(figsize=(11, 9.5))
    strip = fig.add_gridspec(1, 1, top=0.90, bottom=0.60, left=0.09, right=0.97)
    # 0.22 of a panel between panels: more than one tick label high, so the lowest label of a
    # panel and the highest of the one below never meet, wherever the ticks fall
    panels = fig.add_gridspec(4, 1, hspace=0.22, top=0.53, bottom=0.07, left=0.09, right=0.97)
    fig.suptitle(title or "walk")
    ax = fig.add_subplot(strip[0])
    c_torso, c_st, c_sw, c_ground = "k", "tab:blue", "tab:red", "0.35"
    n = len(t)
    if n:
        xs_all, ys_all = [], []
        for k in stick_samples(q[:, L.HIP_X], max_figures=max_figures):
            pts = stick_points(q[k], P)
            ax.plot(*np.array([pts["hip"], pts["top"]]).T, color=c_torso, lw=2)
            for leg, col in ((0, c_st), (1, c_sw)):
                line = np.array([pts["hip"], pts["knee"][leg], pts["toe"][leg]])
                ax.plot(*line.T, color=col, lw=1.2, alpha=0.8)
                xs_all += list(line[:, 0])
                ys_all += list(line[:, 1])
            xs_all.append(pts["top"][0])
            ys_all.append(pts["top"][1])
        # the walk's own extent, to scale: the axes box takes the shape of the data
        x0, x1 = min(xs_all) - 0.15, max(xs_all) + 0.15
        gx, gy = terrain_outline(ground, x0, x1)
        ax.plot(gx, gy, color=c_ground, lw=1.2)
        ax.set_xlim(x0, x1)
        ax.set_ylim(min(min(ys_all), gy.min()) - 0.05, max(ys_all) + 0.05)
    ax.set_aspect("equal", adjustable="box")
    ax.set_anchor("S")  # a long walk's flat strip sits on the panels, the room above stays blank
    ax.xaxis.set_major_locator(MaxNLocator(7))  # a short walk's narrow strip keeps few ticks
    ax.set_xlabel("x (m)", labelpad=1)
    ax.set_ylabel("y (m)")
    ax.legend([Line2D([], [], color=c, lw=w) for c, w in
               ((c_torso, 2), (c_st, 1.2), (c_sw, 1.2), (c_ground, 1.2))],
              ["torso", "stance leg", "swing leg", "ground"], loc="lower left",
              bbox_to_anchor=(0.0, 1.0), ncol=4, frameon=False, fontsize=8,
              borderaxespad=0.2)
    series = [
        (np.degrees(q[:, L.TORSO]) if n else [], "torso q_T (deg)"),
        (phase_series(theta_of(q[:, L.LA], q[:, L.TORSO]), theta_plus, theta_minus)
         if n else [], "s"),
        (q[:, L.BSP] if n else [], "q_Bsp_st (rad)"),
        (traj.grf[:, 1] if n else [], "F_n stance (N)"),
    ]
    first = None
    for i, (y, label) in enumerate(series):
        a = fig.add_subplot(panels[i], sharex=first)
        first = first or a
        a.plot(t, y, lw=1)
        a.set_ylabel(label)
        # few ticks, the top one dropped: a panel's largest label does not reach the next one
        a.yaxis.set_major_locator(MaxNLocator(nbins=4, prune="upper"))
        for k, ts in enumerate(starts):
            a.axvline(ts, color="0.7", lw=0.6)
            # every step's mode on short walks; on long ones only where the mode changes,
            # so the labels stay readable; inside the panel, clear of the strip above
            changed = k == 0 or (k < len(modes) and modes[k] != modes[k - 1])
            if i == 0 and k < len(modes) and (len(starts) <= 20 or changed):
                a.text(ts, 0.96, f" {modes[k]}", transform=a.get_xaxis_transform(),
                       fontsize=7, va="top", ha="left", color="tab:green")
        if i == len(series) - 1:
            a.set_xlabel("t (s)")
        else:
            a.tick_params(labelbottom=False)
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


def course_figure(traj, theta_plus: float, theta_minus: float, terrain, title: str = "",
                  steps_walked: int | None = None):
    """A blind course's figure, like Figs. 6.11 and 7.8 (a matplotlib Figure; the caller saves
    and closes it): a stick figure at the start of each step with the stance toe circled and
    every step's swing-toe path drawn over the ground, to scale; then, against time, the torso
    angle q_T, the phase s (5.4) and the controller's mode, with each step's start marked.
    The configuration at the last sample (the end of the walk, or where a fall ended) is
    drawn dashed."""
    from robustwalk.controllers.fsm_logic import MODES
    from robustwalk.params import MabelParams

    plt = _agg()
    P = L.pack(MabelParams().symmetric(), "left")
    t, q = traj.t, traj.q
    starts = list(traj.step_start_times)
    n_steps = len(starts) if steps_walked is None else steps_walked
    fig = plt.figure(figsize=(11, 8.5))
    strip = fig.add_gridspec(1, 1, top=0.91, bottom=0.58, left=0.09, right=0.97)
    panels = fig.add_gridspec(3, 1, hspace=0.12, top=0.50, bottom=0.07, left=0.09, right=0.97)
    fig.suptitle(title or "course", fontsize=10)
    ax = fig.add_subplot(strip[0])
    xs_all, ys_all = [0.0], [0.0]
    for path in swing_toe_paths(traj, P):
        ax.plot(path[:, 0], path[:, 1], color="k", lw=0.8)
        xs_all += [path[:, 0].min(), path[:, 0].max()]
        ys_all.append(path[:, 1].max())
    # each step's first sample, and the last one (where a fall ended), drawn dashed
    shown = [min(int(np.searchsorted(traj.step, k)), len(t) - 1)
             for k in range(min(n_steps, len(starts)))] + ([len(t) - 1] if len(t) else [])
    for j, i in enumerate(shown):
        pts = stick_points(q[i], P)
        style = dict(ls="--" if j == len(shown) - 1 else "-")
        ax.plot(*np.array([pts["hip"], pts["top"]]).T, color="tab:gray", lw=1.5, **style)
        for leg, col in ((0, "tab:blue"), (1, "tab:red")):
            ax.plot(*np.array([pts["hip"], pts["knee"][leg], pts["toe"][leg]]).T, color=col,
                    lw=1.0, alpha=0.7, **style)
        if j < len(shown) - 1:  # a step's stance toe
            ax.plot(*pts["toe"][0], "o", mfc="k", mec="k", ms=4)
        xs_all += [pts["top"][0], pts["hip"][0]]
        ys_all.append(pts["top"][1])
    x0, x1 = min(xs_all) - 0.15, max(xs_all) + 0.15
    gx, gy = terrain_outline(terrain, x0, x1)
    ax.plot(gx, gy, color="0.35", lw=1.5)
    ax.set_xlim(x0, x1)
    ax.set_ylim(min(min(ys_all), gy.min()) - 0.05, max(ys_all) + 0.05)
    ax.set_aspect("equal", adjustable="box")
    ax.set_anchor("S")
    ax.set_xlabel("x (m)", labelpad=1)
    ax.set_ylabel("y (m)")
    from matplotlib.lines import Line2D

    ax.legend([Line2D([], [], color="k", lw=0.8), Line2D([], [], color="tab:gray", lw=1.5),
               Line2D([], [], color="tab:blue", lw=1.0), Line2D([], [], color="tab:red", lw=1.0),
               Line2D([], [], ls="", marker="o", mfc="k", mec="k", ms=4),
               Line2D([], [], color="tab:gray", lw=1.5, ls="--"),
               Line2D([], [], color="0.35", lw=1.5)],
              ["swing-toe path", "torso", "stance leg", "swing leg", "stance toe",
               "last sample", "ground"], loc="lower left", bbox_to_anchor=(0.0, 1.0), ncol=7,
              frameon=False, fontsize=7, borderaxespad=0.2)
    times, modes = mode_series(traj)
    order = list(MODES) + sorted(set(modes) - set(MODES))
    t_end = float(t[-1]) if len(t) else 0.0
    mode_t = np.array(times + [t_end])
    mode_y = [order.index(m) for m in modes]
    first = None
    for i, label in enumerate(("torso q_T (deg)", "s", "mode")):
        a = fig.add_subplot(panels[i], sharex=first)
        first = first or a
        if i == 0:
            a.plot(t, np.degrees(q[:, L.TORSO]), lw=1)
        elif i == 1:
            a.plot(t, phase_series(theta_of(q[:, L.LA], q[:, L.TORSO]), theta_plus,
                                   theta_minus), lw=1)
        else:
            a.stairs(mode_y, mode_t, baseline=None, lw=1.5)
            a.set_yticks(range(len(order)), order)
            a.set_ylim(-0.5, len(order) - 0.5)
        a.set_ylabel(label)
        for ts in starts[:n_steps + 1]:
            a.axvline(ts, color="0.7", lw=0.6, ls="--")
        if i == 2:
            a.set_xlabel("t (s)")
        else:
            a.tick_params(labelbottom=False)
    return fig

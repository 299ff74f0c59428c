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


def walk_figure(traj, theta_plus: float, theta_minus: float, terrain=None, title: str = "",
                max_figures: int = 40):
    """The walk's figure (a matplotlib Figure; the caller saves and closes it)."""
    from robustwalk.params import MabelParams

    plt = _agg()
    P = L.pack(MabelParams().symmetric(), "left")
    t, q = traj.t, traj.q
    starts = list(traj.step_start_times)
    modes = list(traj.step_modes)
    fig = plt.figure(figsize=(11, 9))
    gs = fig.add_gridspec(5, 1, height_ratios=[2.2, 1, 1, 1, 1], hspace=0.35)
    ax = fig.add_subplot(gs[0])
    n = len(t)
    if n:
        every = max(1, int(math.ceil(n / max_figures)))
        for k in range(0, n, every):
            pts = stick_points(q[k], P)
            c_st, c_sw = "tab:blue", "tab:red"
            ax.plot(*np.array([pts["hip"], pts["top"]]).T, color="k", lw=2)
            for leg, col in ((0, c_st), (1, c_sw)):
                ax.plot(*np.array([pts["hip"], pts["knee"][leg], pts["toe"][leg]]).T,
                        color=col, lw=1.2, alpha=0.8)
        x0, x1 = q[:, L.HIP_X].min() - 0.6, q[:, L.HIP_X].max() + 0.6
        if terrain is not None:
            xs = np.linspace(x0, x1, 800)
            ax.plot(xs, [terrain.height(x) for x in xs], color="0.3", lw=1)
        else:
            ax.axhline(0.0, color="0.3", lw=1)
        ax.set_xlim(x0, x1)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(title or "walk (stance leg blue, swing leg red)")
    series = [
        (np.degrees(q[:, L.TORSO]) if n else [], "torso q_T (deg)"),
        (phase_series(theta_of(q[:, L.LA], q[:, L.TORSO]), theta_plus, theta_minus)
         if n else [], "s"),
        (q[:, L.BSP] if n else [], "q_Bsp_st (rad)"),
        (traj.grf[:, 1] if n else [], "F_n stance (N)"),
    ]
    for i, (y, label) in enumerate(series):
        a = fig.add_subplot(gs[i + 1])
        a.plot(t, y, lw=1)
        a.set_ylabel(label)
        for k, ts in enumerate(starts):
            a.axvline(ts, color="0.7", lw=0.6)
            # every step's mode on short walks; on long ones only where the mode changes,
            # so the labels stay readable
            changed = k == 0 or (k < len(modes) and modes[k] != modes[k - 1])
            if i == 0 and k < len(modes) and (len(starts) <= 20 or changed):
                a.text(ts, 1.0, modes[k], transform=a.get_xaxis_transform(), fontsize=7,
                       va="bottom", ha="left", color="tab:green")
        if i == len(series) - 1:
            a.set_xlabel("t (s)")
    return fig

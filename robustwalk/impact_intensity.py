"""Impact intensity of each landing (Sec. 5.1, Fig. 5.4): the impulse of the landing toe's
vertical contact force, I_F in N s.

The thesis's I_F ([77], with the rigid impact model of [52]) "represents, roughly speaking, the
integral of the contact force over the duration of the contact event"; only the vertical
component is shown. MABEL measured 13 N s on flat ground and 47 N s on the step after a 6.35 cm
step-down, when the shin's fuse broke (baseline controller); the step-down controller on the
detailed model gave 20.1 N s after a 20 cm step-down. So a number here well above the flat
figure marks a landing the real leg may not survive.

Two figures per landing, ``intensity_Ns`` the headline (the thesis's definition) and
``window_Ns`` ours:

**I_F, the thesis's definition** (``intensity_Ns``; [77] with the rigid impact model of [52]
applied to measured states): on the design model (rigid impact (3.11)) the impact is an
impulse and I_F its vertical component, the ``impulse`` the impact map
(``models.design.impact``) solves for and the simulator's ``impact`` event records. On the
detailed model, the vertical impulse of that impact map evaluated at the reading of the last
sample before the touchdown (:func:`rigid_estimate`; through (3.28): cable stretch dropped,
the stance toe taken as pinned where it is, the landing spring held at rest as (3.11) holds
it). It needs only the pre-impact state, as the experimental estimate did: the kind of
estimate the robot's 13 N s came from.

**The momentum window, ours** (``window_Ns``; detailed model, compliant ground
(3.22)-(3.26)): what the compliant leg and ground deliver, which may be less or more than the
rigid estimate. The landing toe strikes, bounces and rings. Measured on flat ground with rw
(docs/model.md, "Impact intensity"): a first pulse of
about 4.3 kN for 11-12 ms (the old stance toe unloads in its first 6-7 ms), 20 ms with both toes
in the air, a second pulse (2.9 kN, 12 ms), a third (2 kN, 14 ms), and from about 65 ms on the
toe stays down, its force ringing about the weight at the leg spring's ~60 Hz. I_F is

    I_F = integral over [t_td, t_td + W] of (F_land(t) - max(W_g - F_other(t), 0)) dt,
    W = ``IMPACT_WINDOW`` = 0.1 s,

(``window_Ns``) with F_land the landing toe's vertical ground force, F_other the other toe's, t_td
the
touchdown that began the step (the last one located before the relabelling, as
``studies.random_terrain.touchdown_contact`` reads it) and W_g the robot's weight on the hip's
vertical coordinate (links plus the boom's share: the constant G of the hip-y row of (3.15),
612.6 N for MABEL). In words: the landing toe's vertical impulse beyond the share of the
weight that the other toe does not carry. Why:

* the window: 100 ms covers the bounces (the toe is down for good after about 65 ms) with a
  margin, and never reaches the next landing (the simulator's shortest step is 0.1 s); it is the
  window in which ``studies.random_terrain`` counts the bounces;
* the weight: the gross integral over 100 ms (about 80 N s on flat ground) is mostly weight
  support, which a rigid impact, an instantaneous event, has none of. Taking all of W_g W off
  the landing toe would charge it for weight the trailing toe still carries (with the baseline
  controller it unloads in 7 ms, then comes down again for about 25 ms: its landings would come
  out near 4 N s, one of them negative); taking off only what the other toe leaves uncarried
  does not. While the
  other toe carries less than the weight (every landing measured) the definition is the
  robot's vertical momentum change over the window: by the hip-y row of (3.15) (translating
  the hip translates every body, so only external forces enter),
  ``I_F = p_y(t_td + W) - p_y(t_td)`` with p_y = (D(q) dq)_{hip y} (:func:`vertical_momentum`),
  which is what the rigid impact (3.11) gives instantaneously (its vertical impulse is the
  jump of p_y). It is at least the downward momentum the landing arrests, -p_y(t_td) (16-18
  N s on flat ground), plus the upward momentum the robot has 0.1 s later (the stance's rise).
  Shorter windows cut the second and third pulses off, longer ones take in the stance leg's
  gait force.

The force is the 1 ms record (``Trajectory.grf``), integrated by the trapezoidal rule (exact for
the piecewise-linear interpolant of the samples) from the touchdown instant, where it is zero,
to t_td + W, interpolated there. Its pulses last 11-14 ms, so 1 ms resolves them: the momentum
identity holds to 0.1 N s per sample (``tests/test_impact_intensity.py``), and the figures do
not move when the integration step is divided by 4 (docs/model.md). A landing whose window the
run did not reach the end of (the run's last landing of a completed walk) has no
``window_Ns`` (None). ``peak_N`` is the largest recorded sample of F_land in the window.
"""

from __future__ import annotations

import math

import numpy as np

#: s, the detailed model's contact-event window after a touchdown (see the module docstring)
IMPACT_WINDOW = 0.1


def window_integral(t, f, t0: float, t1: float) -> float:
    """Integral over [t0, t1] of the piecewise-linear interpolant of the samples (t, f) (t
    increasing), i.e. the trapezoidal rule with the ends interpolated. [t0, t1] must lie within
    [t[0], t[-1]]."""
    t = np.asarray(t, float)
    f = np.asarray(f, float)
    if not (t[0] - 1e-12 <= t0 <= t1 <= t[-1] + 1e-12):
        raise ValueError(f"window [{t0}, {t1}] is outside the samples [{t[0]}, {t[-1]}]")
    inner = (t > t0) & (t < t1)
    tt = np.concatenate(([t0], t[inner], [t1]))
    ff = np.concatenate(([np.interp(t0, t, f)], f[inner], [np.interp(t1, t, f)]))
    return float(np.sum(0.5 * (ff[1:] + ff[:-1]) * np.diff(tt)))


def contact_impulse(t, f, t_touch: float, window: float = IMPACT_WINDOW,
                    support=0.0) -> tuple[float, float] | None:
    """(impulse, peak) of a contact force record: the integral over [t_touch, t_touch +
    window] of f - support, f being zero at the touchdown instant t_touch and the samples
    (t, f) after it linearly interpolated; and the largest sample of f in (t_touch, t_touch +
    window]. ``support`` is a constant (N) or one value per sample (interpolated likewise).
    None if the samples end before the window does."""
    t = np.asarray(t, float)
    f = np.asarray(f, float)
    t_end = t_touch + window
    if len(t) == 0 or t[0] > t_touch or t[-1] < t_end - 1e-12:
        return None
    t_end = min(t_end, t[-1])
    after = t > t_touch
    tt = np.concatenate(([t_touch], t[after]))
    ff = np.concatenate(([0.0], f[after]))
    gross = window_integral(tt, ff, t_touch, t_end)
    if np.ndim(support) == 0:
        held = float(support) * (t_end - t_touch)
    else:
        held = window_integral(t, np.asarray(support, float), t_touch, t_end)
    inside = after & (t <= t_end + 1e-12)
    peak = float(f[inside].max()) if inside.any() else 0.0
    return gross - held, peak


def hip_weight(params=None) -> float:
    """W_g (N): the generalised gravity force on the hip's vertical coordinate, the robot's
    weight plus the boom's share at the hip (``models.rigid_body``)."""
    from robustwalk import layout as L
    from robustwalk.params import MabelParams

    P = L.pack(params if params is not None else MabelParams())
    return float(P[L.G_GRAVITY] * (params_mass(P) + P[L.G_BOOM_WEIGHT]))


def params_mass(P) -> float:
    """Total link mass (kg) of a packed parameter vector (``layout.pack``)."""
    from robustwalk import layout as L

    total = P[L.G_TORSO_M]
    for leg in range(2):
        off = L.GLOBAL_SIZE + L.LEG_SIZE * leg
        for moff in (L.L_TH, L.L_SH, L.L_CSP, L.L_CSH):
            total += P[off + moff]
    return float(total)


def vertical_momentum(traj, params=None) -> np.ndarray:
    """p_y (N s) at every recorded sample of a detailed-model trajectory: the generalised
    momentum of the hip's vertical coordinate, (D(q) dq)_{hip y} of (3.15), the robot's
    vertical momentum with the boom's inertia at the hip. Its rate is the sum of the vertical
    contact forces minus :func:`hip_weight`."""
    from robustwalk import layout as L
    from robustwalk.models.rigid_body import mass_matrix_and_bias
    from robustwalk.params import MabelParams

    params = params if params is not None else MabelParams()
    packs = (L.pack(params, first="left"), L.pack(params, first="right"))
    zero = np.zeros(L.N_DETAILED)
    out = np.empty(len(traj.t))
    for i in range(len(traj.t)):
        M, _ = mass_matrix_and_bias(traj.q[i], zero, packs[int(traj.stance[i])])
        out[i] = float(M[L.HIP_Y] @ traj.dq[i])
    return out


def _landing_touchdown(traj, k: int) -> float | None:
    """The touchdown that began step k (the last located before its relabelling)."""
    t_start = traj.step_start_times[k]
    landings = [e["t"] for e in traj.events if e["kind"] == "touchdown" and e["t"] <= t_start]
    return max(landings) if landings else None


def toe_vertical_force(traj, leg: int) -> np.ndarray:
    """The vertical ground force (N) on physical leg ``leg``'s toe (0 left, 1 right) at every
    sample: the stance columns while it is the stance leg, the swing columns otherwise."""
    own = traj.stance == leg
    return np.where(own, traj.grf[:, 1], traj.grf[:, 3])


def rigid_estimate(q_hat, dq_hat, stance: str, params=None) -> float:
    """The thesis's estimator of I_F ([77] with [52]): the vertical impulse (N s) of the rigid
    impact map (3.11) at a detailed-model reading (relabelled coordinates (3.27), stance leg
    ``stance``), read as a design state through (3.28) with the stance toe pinned where it
    is."""
    from robustwalk import layout as L
    from robustwalk.kinematics import toe_position
    from robustwalk.models import design as D
    from robustwalk.params import MabelParams

    P = L.pack(params if params is not None else MabelParams(), first=stance)
    chart = D.DesignChart(P)
    q_hat = np.asarray(q_hat, float)
    anchor = np.asarray(toe_position(q_hat, P, 0), float)  # leg block 0: the stance leg
    x = L.to_design(q_hat, np.asarray(dq_hat, float))
    _, _, impulse, _ = D.impact(x, chart.P, chart.T, chart.A, chart.c, chart.R, anchor)
    return float(impulse[1])


def landing_intensities(traj, params=None, window: float = IMPACT_WINDOW) -> list[dict]:
    """One record per landing that began a step (steps 1..``traj.steps``): ``step``, ``t`` (the
    touchdown or impact time), ``leg`` (0 left, 1 right), ``intensity_Ns`` (I_F by the
    thesis's definition, :func:`rigid_estimate`; on the design model the impact's own
    impulse; None where no reading before the touchdown was located or the impact map is
    singular), ``window_Ns`` (ours: the landing toe's impulse over ``window`` beyond the
    weight the other toe leaves uncarried, the module docstring; None if the run ended inside
    the window), ``peak_N`` (detailed model; None on the design model's rigid impact) and
    ``gross_Ns`` (the window's integral of F_land itself, weight support included)."""
    from robustwalk.models import ModelName

    out = []
    if traj.model == ModelName.DESIGN:
        impacts = traj.events_of("impact")
        for k in range(1, traj.steps + 1):
            ev = impacts[k - 1] if k - 1 < len(impacts) else None
            value = float(ev["impulse"][1]) if ev is not None else None
            out.append({"step": k, "t": None if ev is None else float(ev["t"]),
                        "leg": int(traj.stance[min(int(np.searchsorted(traj.step, k)),
                                                   len(traj.t) - 1)]),
                        "intensity_Ns": value, "window_Ns": value, "peak_N": None,
                        "gross_Ns": value})
        return out
    weight = hip_weight(params)
    for k in range(1, traj.steps + 1):
        first = min(int(np.searchsorted(traj.step, k)), len(traj.t) - 1)
        leg = int(traj.stance[first])  # the physical leg that landed and began step k
        t_td = _landing_touchdown(traj, k)
        rec = {"step": k, "t": t_td, "leg": leg, "intensity_Ns": None, "window_Ns": None,
               "peak_N": None, "gross_Ns": None}
        if t_td is not None:
            support = np.maximum(weight - toe_vertical_force(traj, 1 - leg), 0.0)
            own = toe_vertical_force(traj, leg)
            got = contact_impulse(traj.t, own, t_td, window, support)
            if got is not None:
                rec["window_Ns"], rec["peak_N"] = got
                rec["gross_Ns"] = contact_impulse(traj.t, own, t_td, window)[0]
            before = int(np.searchsorted(traj.t, t_td)) - 1  # the last sample before it
            if before >= 0:
                stance = "left" if traj.stance[before] == 0 else "right"
                try:
                    rec["intensity_Ns"] = rigid_estimate(traj.q[before], traj.dq[before],
                                                         stance, params)
                except (ArithmeticError, np.linalg.LinAlgError):
                    pass
        out.append(rec)
    return out


def summary(values) -> dict:
    """mean, sd (n - 1) and n of the values that are not None."""
    v = [float(x) for x in values if x is not None and math.isfinite(x)]
    n = len(v)
    return {"mean": float(np.mean(v)) if n else None,
            "sd": float(np.std(v, ddof=1)) if n > 1 else None, "n": n}

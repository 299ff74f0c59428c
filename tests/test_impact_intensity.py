"""Impact intensity I_F (``robustwalk.impact_intensity``, Fig. 5.4): the integral on known force
records, and on a flat walk of the detailed model against the momentum the landing arrests."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from robustwalk import impact_intensity as I
import studies.per_step as per_step

H = 1e-3  # the 1 ms record


def test_window_integral_is_exact_on_piecewise_linear_records():
    t = np.arange(0.0, 0.05 + H / 2, H)
    f = np.interp(t, [0.0, 0.004, 0.012, 0.05], [0.0, 3000.0, 0.0, 0.0])  # a triangle
    assert I.window_integral(t, f, 0.0, 0.05) == pytest.approx(0.5 * 3000.0 * 0.012, rel=1e-12)
    # ends inside sample intervals are interpolated: the triangle's rising side from 1 to 3 ms
    assert I.window_integral(t, f, 0.001, 0.003) == pytest.approx(
        0.5 * (750.0 + 2250.0) * 0.002, rel=1e-12)
    with pytest.raises(ValueError):
        I.window_integral(t, f, -0.001, 0.01)


def test_half_sine_pulse_plus_weight():
    """A touchdown between two samples, a half-sine pulse A sin(pi s / tau) for s in [0, tau]
    (s the time since the touchdown) and the weight taken over linearly in the first 5 ms:
    I_F = 2 A tau / pi - w (5 ms) / 2, the pulse plus the weight ramp's shortfall."""
    A, tau, w, ramp = 4000.0, 0.012, 612.6, 0.005
    t_td = 0.2003

    def force(t):
        s = t - t_td
        pulse = np.where((s >= 0.0) & (s <= tau), A * np.sin(np.pi * np.clip(s, 0, tau) / tau), 0.0)
        return pulse + w * np.clip(s / ramp, 0.0, 1.0)

    expected = 2.0 * A * tau / math.pi - w * ramp / 2.0
    # finely sampled: the trapezoidal rule converges to the integral (error ~ h^2)
    fine = np.arange(0.0, 0.5, 1e-6)
    got, peak = I.contact_impulse(fine, force(fine), t_td, 0.1, support=w)
    assert got == pytest.approx(expected, abs=1e-4)
    assert peak == pytest.approx(A + w * 1.0, rel=1e-6)  # the peak is past the ramp (6 ms)
    # the 1 ms record: within 1 % of the pulse (the trapezoid's (pi h/tau)^2/12 ~ 0.6 %)
    coarse = np.arange(0.0, 0.5, H)
    got, _ = I.contact_impulse(coarse, force(coarse), t_td, 0.1, support=w)
    assert got == pytest.approx(expected, abs=0.01 * 2.0 * A * tau / math.pi + w * H)
    # a record that ends inside the window has no intensity
    assert I.contact_impulse(coarse[coarse < 0.25], force(coarse[coarse < 0.25]), t_td) is None


def test_hip_weight_is_robot_plus_boom_share():
    robot = 40.8953 + 2 * (3.2818 + 1.5007 + 1.8987 + 1.6987)  # Table 4.5, 57.66 kg
    boom_share = 7.2575 * 1.48494153 / 2.25  # m_boom r_com / R at the hip (Sec. 3.1.1)
    assert I.hip_weight() == pytest.approx(9.81 * (robot + boom_share), rel=1e-6)


def _python_path_walk(model, steps):
    """``walk`` on the simulator's Python path (SimOptions.compiled False: the same run,
    without compiling the sample loop for the controller's kernel, about 15 s a process)."""
    from robustwalk.simulator import SimOptions
    from robustwalk.walkspec import walk

    done = walk(model=model, controller="rw", terrain="flat", steps=steps,
                options=SimOptions(compiled=False))
    result, traj = done.summary, done.trajectory
    assert result["outcome"] == "completed"
    return result, traj


@pytest.fixture(scope="module")
def flat_walk():
    return _python_path_walk("detailed", 5)


def test_flat_walk_intensities_and_the_momentum_they_arrest(flat_walk):
    result, traj = flat_walk
    landings = I.landing_intensities(traj)
    assert [r["step"] for r in landings] == list(range(1, traj.steps + 1))
    # the last landing of a completed walk is where the run stops: no window, no value; the
    # thesis's estimator needs only the reading before the touchdown
    assert landings[-1]["window_Ns"] is None and landings[-1]["intensity_Ns"] is not None
    values = [r["window_Ns"] for r in landings[:-1]]
    assert all(v > 0.0 for v in values)
    # step to step alike (measured 20.5-22.9 N s, alternating legs of the asymmetric robot)
    assert max(values) - min(values) < 0.2 * np.mean(values)
    p = I.vertical_momentum(traj)
    weight = I.hip_weight()
    for r in landings[:-1]:
        t_td, leg = r["t"], r["leg"]
        a = int(np.searchsorted(traj.t, t_td)) - 1  # the last sample before the touchdown
        b = int(np.searchsorted(traj.t, t_td + I.IMPACT_WINDOW))  # the first at or after its end
        own = I.toe_vertical_force(traj, leg)
        other = I.toe_vertical_force(traj, 1 - leg)
        assert other[a:b + 1].max() < weight  # so the window is the momentum change (docstring)
        # the momentum balance of the hip-y row of (3.15) on the 1 ms record: the contact
        # impulse of both toes less the weight's is the change of p_y, to 0.5 N s
        contact = I.window_integral(traj.t, own + other, traj.t[a], traj.t[b])
        dp = p[b] - p[a]
        assert contact - weight * (traj.t[b] - traj.t[a]) == pytest.approx(dp, abs=0.5)
        # I_F over [t_td, t_td + W] against dp over the samples around it: they differ by at
        # most the partial sample periods at the two ends (< 1 ms x 1 kN)
        assert r["window_Ns"] == pytest.approx(dp, abs=1.0)
        # the order the physics says: the landing arrests the downward momentum it meets,
        # -p_y before the touchdown (16-18 N s), and the robot rises 0.1 s later: at least
        # that momentum, less than twice it
        arrested = -p[a]
        assert 15.0 < arrested < 20.0
        assert arrested < r["window_Ns"] < 2.0 * arrested
        assert 2000.0 < r["peak_N"] < 10000.0
        # I_F by the thesis's definition, the rigid impact map at the reading before the
        # touchdown: an instantaneous impulse, at least the momentum it arrests, and less than
        # the window, which adds the stance's rise (measured 18-19 N s against 21-23)
        assert arrested < r["intensity_Ns"] < r["window_Ns"]
    assert result["impact_intensity_window_Ns"] == values + [None]
    assert result["impact_intensity_Ns"] == [r["intensity_Ns"] for r in landings]
    assert len(result["impact_peak_force_N"]) == result["steps"]
    assert result["impact_window_s"] == I.IMPACT_WINDOW


def test_walk_json_has_one_intensity_per_landing_design_model():
    result, traj = _python_path_walk("design", 4)
    out = json.loads(json.dumps({k: result[k] for k in ("impact_intensity_Ns",
                                                        "impact_peak_force_N", "impact_window_s")}))
    assert len(out["impact_intensity_Ns"]) == result["steps"] == 4
    # the rigid impact's vertical impulse (3.11), the impact event's: 18.2 N s on flat ground
    assert out["impact_intensity_Ns"] == [e["impulse"][1] for e in traj.events_of("impact")]
    assert all(10.0 < v < 30.0 for v in out["impact_intensity_Ns"])
    assert out["impact_peak_force_N"] == [None] * 4 and out["impact_window_s"] is None


def test_random_terrain_per_step_record_carries_it(flat_walk):
    from robustwalk.params import MabelParams
    from robustwalk.terrain import flat

    result, traj = flat_walk
    rec = per_step.step_records(traj, flat(), MabelParams(), traj.steps, len(traj.t) - 1)
    assert rec["td_impact_ns"][0] is None  # step 0 is the stored start, not a landing
    for col, key in (("td_impact_ns", "impact_intensity_Ns"),
                     ("td_impact_window_ns", "impact_intensity_window_Ns")):
        assert rec[col][1:] == [None if v is None else round(v, 2) for v in result[key]]

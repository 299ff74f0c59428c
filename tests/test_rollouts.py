"""Two-step rollouts of the outer loop (poincare.rollouts, App. H.2.3): determinism, joblib
independence, the cache, the nominal rollout, falls, and the output eta (H.10)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from poincare import rollouts as R
from robustwalk.params import SAMPLE_PERIOD


def _collect(n, seed, tmp_path, **kw):
    kw.setdefault("model", "design")
    kw.setdefault("n_jobs", 1)
    return R.collect(n, seed, cache_dir=tmp_path, progress=False, **kw)


def _assert_same(a, b):
    for name in R.Dataset.ARRAYS:
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    assert a.fell == b.fell and a.fallen == b.fallen


def test_same_seed_same_data(tmp_path):
    one = _collect(6, 11, tmp_path / "a")
    again = _collect(6, 11, tmp_path / "b")
    _assert_same(one, again)
    assert len(one.xi_k) + one.n_fell == 6
    assert one.xi_k.shape[1] == R.N_STATE == one.xi_next.shape[1]
    # xi(k+1) carries u(k) and w(k) as its v and d (H.11)
    np.testing.assert_array_equal(one.xi_next[:, R.N_SECTION:R.N_SECTION + 2], one.u_k)
    np.testing.assert_array_equal(one.xi_next[:, -1], one.w_k)


@pytest.mark.slow
def test_n_jobs_does_not_change_the_data(tmp_path):
    # (slow: two loky workers start and load the compiled dynamics)
    _assert_same(_collect(6, 11, tmp_path / "a"), _collect(6, 11, tmp_path / "b", n_jobs=2))


def test_cache_returns_the_data_without_simulating(tmp_path, monkeypatch):
    first = _collect(4, 5, tmp_path)
    assert len(list(tmp_path.glob("*.npz"))) == 1

    def refuse(*args, **kw):
        raise AssertionError("simulated on a cache hit")

    monkeypatch.setattr(R, "rollout", refuse)
    monkeypatch.setattr(R, "simulate_rollout", refuse)
    second = _collect(4, 5, tmp_path)
    _assert_same(first, second)
    assert second.key == first.key
    # anything that changes the data changes the key
    def key(**kw):
        return R.cache_key(4, 5, **{"model": "design", "rollout_lambda": 0.05, "u_box": 0.05,
                                    "delay": 0.1, **kw})

    assert key() != key(rollout_lambda=0.04)
    assert key() != key(model="detailed")


def test_fallen_rollouts_are_counted_not_returned(tmp_path):
    # 15 cm rises and drops: beyond what rw walks on the design model
    data = _collect(6, 2, tmp_path, rollout_lambda=0.15)
    assert data.n_fell > 0
    assert len(data.xi_k) + data.n_fell == 6
    fallen = [i for i, _ in data.fallen]
    assert sorted(fallen + data.index.tolist()) == list(range(6))
    for i, cause in data.fallen:
        assert cause in R.FAILURES
        assert R.rollout(np.random.SeedSequence(2).spawn(6)[i], model="design",
                         rollout_lambda=0.15).failure == cause
    assert set(data.fell) >= set(R.FAILURES)
    assert np.all(np.isfinite(data.xi_next)) and np.all(np.isfinite(data.eta_next))


def test_eta_is_dtheta_plus_half_dq_T_of_the_section_reading():
    tr, _ = R.simulate_rollout(np.zeros(2), 0.0, np.zeros(2), 0.0, model="design", delay=0.0)
    s = tr.step_start_readings[2]
    # theta = pi - q_LA_st - q_T (5.5): dtheta = -dq_LA_st - dq_T
    dtheta = -s.dq[0] - s.dq[10]
    assert R.eta_of(s.q, s.dq) == pytest.approx(dtheta + 0.5 * s.dq[10], abs=1e-12)
    r = R.rollout(0, model="design", rollout_lambda=0.0, u_box=0.0, delay=0.0, perturbation=0.0)
    assert r.eta_next == pytest.approx(dtheta + 0.5 * s.dq[10], abs=1e-12)


def test_section_reading_is_the_first_sample_at_or_after_the_delay():
    tr, _ = R.simulate_rollout(np.zeros(2), 0.0, np.zeros(2), 0.0, model="design", delay=0.1)
    assert tr.outcome == "completed" and tr.steps == 2
    # the run walks on into its last step to the section sample and ends there
    assert 0.1 <= tr.t[-1] - tr.step_start_times[2] < 0.1 + SAMPLE_PERIOD
    q, dq = R.section_reading(tr, 1, 0.1)
    i = int(np.flatnonzero(tr.t >= tr.step_start_times[1] + 0.1 - 1e-9)[0])
    np.testing.assert_array_equal(q, tr.q[i])
    np.testing.assert_array_equal(R.section_state(q, dq)[:6], tr.q[i, R.SECTION_INDICES])


@pytest.mark.parametrize("delay", [0.0, 0.1])
def test_speed_u_is_the_mean_hip_speed_of_the_step_u_acts_in(delay):
    """u(k) acts from step 1 at delay 0, from step 2 with a delay; on the design model's
    nominal rollout that step's speed is the gait's mean hip speed (near its fixed point), and
    a faster update (alpha^2 > 0 lengthens nothing, the step is shorter) changes it."""
    assert R.acting_step(delay) == (1 if delay == 0.0 else 2)
    tr, _ = R.simulate_rollout(np.zeros(2), 0.0, np.zeros(2), 0.0, model="design", delay=delay,
                               speed=True)
    k = R.acting_step(delay)
    speed = R.step_speed(tr, k)
    gait = R.stored_gait()
    assert speed == pytest.approx(gait.figures["mean_hip_speed"], rel=0.02)
    # the speed is hip travel over duration: a step of the orbit covers one step length
    duration = tr.step_start_times[k + 1] - tr.step_start_times[k]
    assert speed * duration == pytest.approx(gait.figures["step_length"], rel=0.03)
    assert R.step_speed(tr, len(tr.step_start_times) - 1) is None  # a step that did not end
    moved, _ = R.simulate_rollout(np.zeros(2), 0.0, np.array([0.05, 0.05]), 0.0, model="design",
                                  delay=delay, speed=True)
    assert abs(R.step_speed(moved, k) - speed) > 1e-3
    # without speed a delayed rollout ends at its section and records none; its sections are
    # the same numbers either way
    r, r_speed = R.rollout(4, model="design", delay=delay), R.rollout(4, model="design",
                                                                      delay=delay, speed=True)
    assert (r.speed_u is None) == (delay > 0.0) and r_speed.speed_u is not None
    np.testing.assert_array_equal(r.x_next, r_speed.x_next)
    assert R.cache_key(5, 0, model="design", rollout_lambda=0.02, u_box=0.05, delay=delay) != \
        R.cache_key(5, 0, model="design", rollout_lambda=0.02, u_box=0.05, delay=delay, speed=True)


def test_design_model_nominal_rollout_maps_near_itself():
    """u = v = 0, d = w = 0 and no start perturbation on the design model: the gait's fixed
    point, walked by the 1 ms controller (not the exact impact-sampled map), stays within a
    few mrad of x+*, the orbit's reading after 20 flat steps, and both legs' x+* agree (the
    design model is symmetric)."""
    for delay in (0.0, 0.1):
        r = R.rollout(0, model="design", rollout_lambda=0.0, u_box=0.0, delay=delay,
                      perturbation=0.0)
        x_star = np.array(R.nominal_sections("design", delay))
        assert r.stances == (1, 0)
        np.testing.assert_allclose(x_star[0], x_star[1], atol=0.01)
        for x, ref in ((r.x_plus, x_star[1]), (r.x_next, x_star[0])):
            dx = x - ref
            assert np.abs(dx[[0, 2, 3, 5]]).max() < 2e-3  # q_LA_st, q_LS_st, q_LA_sw, q_T (rad)
            assert np.abs(dx[[1, 4]]).max() < 0.05  # motor rad (31.42 per rad of leg shape)
            assert np.abs(dx[[6, 8, 9, 11]]).max() < 0.02  # link rates, rad/s
            assert np.abs(dx[[7, 10]]).max() < 0.2  # motor rad/s
        assert abs(r.eta_next - R.eta_of(np.zeros(13), _rates(x_star[0]))) < 1e-3


def _rates(x_plus):
    dq = np.zeros(13)
    dq[R.SECTION_INDICES] = x_plus[6:]
    return dq


def test_detailed_model_orbit_is_period_two_and_each_leg_has_its_x_star():
    """On the detailed model the measured robot's legs differ (Table 4.2), so the orbit
    alternates: the two legs' x+* differ by about 0.18 motor rad in the swing leg-shape motor
    and 2.6 motor rad/s in its rate. The first two steps from the gait's start (the design
    orbit mapped by (3.28)) are within the transient of their leg's x+*."""
    x_star = np.array(R.nominal_sections("detailed", 0.15))
    assert abs(x_star[0, 4] - x_star[1, 4]) > 0.1 and abs(x_star[0, 10] - x_star[1, 10]) > 1.0
    r = R.rollout(0, model="detailed", rollout_lambda=0.0, u_box=0.0, delay=0.15, perturbation=0.0)
    assert r.failure is None and r.stances == (1, 0)
    for x, ref in ((r.x_plus, x_star[1]), (r.x_next, x_star[0])):
        dx = x - ref
        assert np.abs(dx[[0, 2, 3, 5]]).max() < 0.02
        assert np.abs(dx[[1, 4]]).max() < 0.3
        assert np.abs(dx[6:]).max() < 2.5
    assert abs(r.eta_next - R.eta_of(np.zeros(13), _rates(x_star[0]))) < 0.05
    assert math.isclose(r.d, 0.0) and math.isclose(r.w, 0.0)


def test_walked_height_changes_are_the_drawn_ones():
    r = R.rollout(3, model="design", rollout_lambda=0.02, u_box=0.02)
    assert r.failure is None
    rng = np.random.default_rng(np.random.SeedSequence(3))
    v = rng.uniform(-0.02, 0.02, 2)
    d = rng.uniform(-0.02, 0.02)
    u = rng.uniform(-0.02, 0.02, 2)
    w = rng.uniform(-0.02, 0.02)
    np.testing.assert_array_equal(r.v, v)
    np.testing.assert_array_equal(r.u, u)
    assert r.d == pytest.approx(d, abs=1e-12) and r.w == pytest.approx(w, abs=1e-12)


def test_updates_are_causal_for_the_section():
    """With a delayed section, u(k) first acts after x+(k) is read; v acts before it. With the
    section at the relabelling, v acts in the step before it and u in the step after."""
    zero = np.zeros(2)
    push = np.array([0.03, -0.03])
    for delay in (0.0, 0.1):
        def sections(v, u):
            tr, _ = R.simulate_rollout(v, 0.0, u, 0.0, model="design", delay=delay)
            return [R.section_state(*R.section_reading(tr, k, delay)) for k in (1, 2)]

        nominal = sections(zero, zero)
        with_v = sections(push, zero)
        with_u = sections(zero, push)
        assert np.abs(with_v[0] - nominal[0]).max() > 1e-3
        np.testing.assert_array_equal(with_u[0], nominal[0])
        assert np.abs(with_u[1] - nominal[1]).max() > 1e-3


def test_after_last_step_must_be_a_finite_time():
    from robustwalk.gait.start import design_start
    from robustwalk.simulator import DesignModel, simulate

    gait = R.stored_gait()
    for bad in (-0.1, math.inf, math.nan):
        with pytest.raises(ValueError):
            simulate(DesignModel(), R.make_controller("rw", gait), design_start(gait), steps=1,
                     after_last_step=bad)


def test_the_start_is_the_fixed_point_plus_the_drawn_perturbation():
    """The start's perturbation is drawn after every other draw, uniform in
    +/- perturbation * START_SCALES, and added to the gait's fixed point (design coordinates);
    the spring pulley, on its hard stop on the orbit, is never moved."""
    gait = R.stored_gait()
    offset = 0.5 * R.START_SCALES
    state = R.start_state("design", offset)
    np.testing.assert_allclose(state.x, np.asarray(gait.fixed_point) + offset, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(R.start_state("design", None).x, gait.fixed_point)
    assert R.START_SCALES[2] == 0.0 and R.START_SCALES[8] == 0.0
    rng = np.random.default_rng(np.random.SeedSequence(5))
    rng.uniform(-1, 1, 2), rng.uniform(-1, 1), rng.uniform(-1, 1, 2), rng.uniform(-1, 1)
    rng.uniform(-1, 1, 2)
    drawn = 2.0 * R.START_SCALES * rng.uniform(-1.0, 1.0, R.N_SECTION)
    assert np.all(np.abs(drawn) <= 2.0 * R.START_SCALES)
    seen = {}
    real = R.simulate_rollout

    def spy(*args, offset=None, **kw):
        seen["offset"] = offset
        return real(*args, offset=offset, **kw)

    R.simulate_rollout = spy
    try:
        R.rollout(np.random.SeedSequence(5), model="design", perturbation=2.0)
    finally:
        R.simulate_rollout = real
    np.testing.assert_array_equal(seen["offset"], drawn)

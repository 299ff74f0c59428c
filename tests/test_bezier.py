"""Bezier polynomials (degree 5) and the phase variable (5.4)-(5.5)."""

import math

import numpy as np
import pytest

from robustwalk.bezier import bezier, bezier_d, bezier_dd, evaluate, phase, theta_of

RNG = np.random.default_rng(3)
ALPHAS = [RNG.normal(size=6) * 3.0 for _ in range(5)]


@pytest.mark.parametrize("a", ALPHAS)
def test_endpoint_identities(a):
    M = 5
    assert bezier(a, 0.0) == pytest.approx(a[0], abs=1e-12)
    assert bezier(a, 1.0) == pytest.approx(a[-1], abs=1e-12)
    assert bezier_d(a, 0.0) == pytest.approx(M * (a[1] - a[0]), abs=1e-11)
    assert bezier_d(a, 1.0) == pytest.approx(M * (a[5] - a[4]), abs=1e-11)
    assert bezier_dd(a, 0.0) == pytest.approx(M * (M - 1) * (a[2] - 2 * a[1] + a[0]), abs=1e-10)
    assert bezier_dd(a, 1.0) == pytest.approx(M * (M - 1) * (a[5] - 2 * a[4] + a[3]), abs=1e-10)


@pytest.mark.parametrize("a", ALPHAS)
def test_derivatives_match_finite_differences(a):
    h = 1e-5
    for s in np.linspace(0.05, 0.95, 7):
        fd1 = (bezier(a, s + h) - bezier(a, s - h)) / (2 * h)
        fd2 = (bezier(a, s + h) - 2 * bezier(a, s) + bezier(a, s - h)) / h**2
        assert bezier_d(a, s) == pytest.approx(fd1, rel=1e-7, abs=1e-7)
        assert bezier_dd(a, s) == pytest.approx(fd2, rel=1e-4, abs=1e-4)


def test_power_basis_and_constants():
    # b(s) for alpha_k = k/5 is s exactly (linear precision); constants stay constant
    s = np.linspace(0, 1, 11)
    assert np.allclose(evaluate(np.arange(6) / 5.0, s)[0], s, atol=1e-14)
    assert np.allclose(evaluate(np.full(6, 2.5), s)[0], 2.5, atol=1e-14)
    # against the explicit Bernstein sum
    a = ALPHAS[0]
    for si in s:
        ref = sum(a[k] * math.comb(5, k) * si**k * (1 - si) ** (5 - k) for k in range(6))
        assert bezier(a, si) == pytest.approx(ref, abs=1e-12)


def test_phase_monotone_and_clipped():
    th_p, th_m = -0.23, 0.22
    thetas = np.linspace(-0.5, 0.5, 401)
    s = np.array([phase(t, th_p, th_m)[0] for t in thetas])
    ds = np.array([phase(t, th_p, th_m)[1] for t in thetas])
    assert np.all(np.diff(s) >= 0.0)
    inside = (thetas >= th_p) & (thetas <= th_m)
    assert np.all(np.diff(s[inside]) > 0.0)
    assert np.all(s[thetas <= th_p] == 0.0) and np.all(s[thetas >= th_m] == 1.0)
    assert np.all(ds[~inside] == 0.0)
    assert np.allclose(ds[inside], 1.0 / (th_m - th_p))
    # on the boundary: s clipped value, inside derivative
    assert phase(th_p, th_p, th_m) == (0.0, pytest.approx(1.0 / (th_m - th_p)))
    assert phase(th_p + 0.3 * (th_m - th_p), th_p, th_m)[0] == pytest.approx(0.3)


def test_theta_definition():
    # (5.5): theta = pi - q_LA_st - q_T; stance leg straight down with upright torso: 0
    assert theta_of(math.pi, 0.0) == pytest.approx(0.0)
    assert theta_of(math.pi + 0.2, -0.1) == pytest.approx(-0.1)

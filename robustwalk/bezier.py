"""Bezier polynomials and the phase variable of the virtual constraints (5.1)-(5.5).

A Bezier polynomial of degree M with coefficients alpha_0..alpha_M (M = 5 in the thesis, six
coefficients per output, Fig. 5.1) is

    b(s) = sum_k alpha_k M! / (k! (M-k)!) s^k (1-s)^(M-k),   0 <= s <= 1,

with the endpoint identities b(0) = alpha_0, b(1) = alpha_M, b'(0) = M (alpha_1 - alpha_0),
b'(1) = M (alpha_M - alpha_{M-1}), b''(0) = M (M-1) (alpha_2 - 2 alpha_1 + alpha_0). The
derivative of a Bezier polynomial is the Bezier polynomial of degree M-1 of the scaled
differences M (alpha_{k+1} - alpha_k), which is how the derivatives are evaluated here.

The phase variable (5.4) is the normalised stance-leg angle theta (5.5),
``theta = pi - q_LA_st - q_T`` (this module is its one definition; a stance leg straight down
under an upright torso is theta = 0, and theta grows as the hip passes over the stance toe),
``s = (theta - theta_plus) / (theta_minus - theta_plus)`` clipped to [0, 1]; its derivative
with respect to theta is zero where it is clipped (strictly outside [theta+, theta-]; on the
boundary the inside derivative is used, so that right after an impact, at theta = theta+, the
output rates are those of the constraint).

This module is the one home of theta, s and the Bezier basis: the controllers' outputs, the
gait's impact-compatible coefficients and orbit metrics, and the walk figures all call it.
The scalar functions are numba-compiled so that controller kernels can call them.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

DEGREE = 5
N_COEFF = DEGREE + 1


@nb.njit(cache=True)
def _binomial(n, k):
    r = 1.0
    for i in range(1, k + 1):
        r = r * (n - k + i) / i
    return r


@nb.njit(cache=True)
def bezier(alpha, s):
    """b(s) for coefficients ``alpha`` (any degree len(alpha) - 1)."""
    m = alpha.shape[0] - 1
    if m == 0:
        return alpha[0]
    out = 0.0
    for k in range(m + 1):
        out += alpha[k] * _binomial(m, k) * s**k * (1.0 - s) ** (m - k)
    return out


@nb.njit(cache=True)
def bezier_d(alpha, s):
    """b'(s) = d b / d s."""
    m = alpha.shape[0] - 1
    if m == 0:
        return 0.0
    d = np.empty(m)
    for k in range(m):
        d[k] = m * (alpha[k + 1] - alpha[k])
    return bezier(d, s)


@nb.njit(cache=True)
def bezier_dd(alpha, s):
    """b''(s) = d^2 b / d s^2."""
    m = alpha.shape[0] - 1
    if m <= 1:
        return 0.0
    d = np.empty(m - 1)
    for k in range(m - 1):
        d[k] = m * (m - 1) * (alpha[k + 2] - 2.0 * alpha[k + 1] + alpha[k])
    return bezier(d, s)


@nb.njit(cache=True)
def bezier_all(alpha, s):
    """(b, b', b'') at s."""
    return bezier(alpha, s), bezier_d(alpha, s), bezier_dd(alpha, s)


@nb.njit(cache=True)
def theta_of(q_la_st, q_t):
    """(5.5): theta = pi - q_LA_st - q_T (scalars, or arrays of samples)."""
    return math.pi - q_la_st - q_t


@nb.njit(cache=True)
def theta_rate_of(dq_la_st, dq_t):
    """d theta / dt = -(dq_LA_st + dq_T), the rate of (5.5)."""
    return -(dq_la_st + dq_t)


@nb.njit(cache=True)
def phase(theta, theta_plus, theta_minus):
    """(5.4): s and ds/dtheta (zero where s is clipped to 0 or 1)."""
    span = theta_minus - theta_plus
    s = (theta - theta_plus) / span
    if s < 0.0:
        return 0.0, 0.0
    if s > 1.0:
        return 1.0, 0.0
    return s, 1.0 / span  # at theta = theta+/- exactly: the one-sided (inside) derivative


@nb.njit(cache=True)
def phase_series(theta, theta_plus, theta_minus):
    """s (5.4) of every sample of an array of theta (5.5)."""
    out = np.empty(theta.shape[0])
    for i in range(theta.shape[0]):
        out[i] = phase(theta[i], theta_plus, theta_minus)[0]
    return out


def start_coefficients(value, rate, s_rate, degree=DEGREE):
    """(alpha_0, alpha_1) of a Bezier output that starts at ``value`` with time derivative
    ``rate`` when s moves at ``s_rate`` (ds/dt): the endpoint identities b(0) = alpha_0 and
    b'(0) = M (alpha_1 - alpha_0), with db/dt = b'(s) ds/dt."""
    return value, value + rate / (degree * s_rate)


def basis_matrix(s, degree=DEGREE):
    """The Bernstein basis of (5.3) at the points ``s``: an (len(s), degree + 1) matrix whose
    row i holds C(M, k) s_i^k (1 - s_i)^(M - k), k = 0..M. Column k is the Bezier polynomial
    of the k-th unit coefficient vector, so the basis is :func:`bezier`'s own."""
    s = np.atleast_1d(np.asarray(s, float))
    unit = np.eye(degree + 1)
    return np.array([[bezier(unit[k], float(si)) for k in range(degree + 1)] for si in s])


def evaluate(alpha, s):
    """Vectorised b(s) for plotting and checks: ``alpha`` (n_out, M+1) or (M+1,), ``s`` array."""
    alpha = np.atleast_2d(np.asarray(alpha, float))
    s = np.atleast_1d(np.asarray(s, float))
    out = np.array([[bezier(a, float(si)) for si in s] for a in alpha])
    return out

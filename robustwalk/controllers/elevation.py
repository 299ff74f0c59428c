"""Rapid elevation of the swing leg (Sec. 6.2.2, App. F): the swing leg-shape motor's
virtual constraint after an early trip.

When an early trip is detected at phase ``s0`` ((6.15): a shin or toe switch closes with
``s < s_early`` or the swing leg not advanced enough), the desired evolution of the swing
leg-shape motor, ``h^d_mLS_sw(s, alpha)`` of (5.3) (row 2 of the 4 x 6 coefficient matrix,
``ROW_MLS_SW``), is replaced from ``s0`` on by the same degree-5 Bezier polynomial with
modified coefficients ``alpha~``, which bends the swing knee so that the leg is 15 cm
shorter at ``s0`` and the foot clears a 10 cm obstacle.

The equations, as printed (thesis numbering, coefficients ``alpha_1..alpha_6``):

(F.1)  ``chi' = arccos(cos(chi) - 0.15)``. ``chi`` is the current (swing) leg-shape angle
       ``q_LS_sw`` (rad), ``chi'`` the leg shape of a leg 0.15 m shorter: the virtual leg is
       ``2 l cos(q_LS)`` long with thigh = shin = l = 0.5 m (``kinematics``), so
       ``cos(chi') = cos(chi) - 0.15 m / (2 l)``.
(F.2)  ``chi'_qmLS = gamma_LS->mLS chi'``, the desired motor leg-shape angle (motor rad),
       ``gamma_LS->mLS = 31.42`` ((2.4), ``params.Transmission.ls_to_mls``).
(F.3)  ``h(s0, alpha~) = h(s0, alpha^) + c h(s0, 1^) = chi'_qmLS``, with
       for ``s0 > 0.5``:  ``alpha~ = [a1, a2, c, c, a5, a6]``,
                          ``alpha^ = [a1, a2, 0, 0, a5, a6]``, ``1^ = [0, 0, 1, 1, 0, 0]``;
       for ``s0 <= 0.5``: ``alpha~ = [a1, c, c, 0.6 c, a5, a6]``,
                          ``alpha^ = [a1, 0, 0, 0, a5, a6]``, ``1^ = [0, 1, 1, 0.6, 0, 0]``
       (the Bezier polynomial is linear in its coefficients, so (F.3) is an identity, and
       ``alpha~ = alpha^ + c 1^``).
(F.4)  ``c = (chi'_qmLS - h(s0, alpha^)) / h(s0, 1^)``; ``c = 30`` for ``s0 < 0.15``
       (``h(s0, 1^)`` vanishes at ``s0 = 0``).

Choices, where the text leaves something open (each with its reason):

* Indexing: the thesis's ``alpha_1..alpha_6`` are ``alpha[0]..alpha[5]`` here (``bezier``).
* ``chi`` is the swing leg's *measured* leg shape at the trip ("the current leg shape
  angle"), an argument. When it is not given, the leg shape the nominal constraint prescribes
  at ``s0`` is used, ``chi = h(s0, alpha) / gamma_LS->mLS`` (perfect tracking, swing spring at
  rest: (2.4) without its ``q_Bsp / gamma_LS->Bsp`` term, which (F.2) also leaves out).
* ``alpha`` is the row in force when the trip happens (after the step's 7.3.1.3 raise and the
  App. H update), since (F.3) keeps that polynomial's ``a1, a2, a5, a6``.
* Units: ``c = 30`` is in the unit of the coefficients, motor rad. Read so, it continues
  (F.4): on the stored gait (F.4) gives c = 30.8 at s0 = 0.15 (and the coefficients it
  replaces are about 18 motor rad); read as degrees it would straighten the knee.
* For ``s0 < 0.15`` the ``s0 <= 0.5`` pattern is used with ``c = 30`` (0.15 < 0.5: the
  pattern follows ``s0``; only (F.4)'s value is replaced), so there (F.3) does not hold:
  ``h(s0, alpha~) = h(s0, alpha^) + 30 h(s0, 1^)``. ``s0 = 0.15`` uses (F.4) ("for
  ``s0 < 0.15``"); ``s0 = 0.5`` uses the ``s0 <= 0.5`` pattern, as printed.
* "Smoothly join with the original" is at ``s = 1``: ``a5, a6`` are kept, so ``b(1)`` and
  ``b'(1) = 5 (a6 - a5)`` are the original's (the end of the step, and the continuation past
  ``s = 1`` up to ``s_extend``, ``outputs.outputs``, are unchanged). At ``s0`` the desired
  value *jumps* from ``h(s0, alpha)`` to ``chi'_qmLS`` (for s0 >= 0.15): that step in the
  reference is the rapid repositioning of the leg-shape motor; it is not a C1 joint there
  (nor could it be: (F.3) fixes the value at ``s0`` to ``chi'_qmLS``, not to ``h(s0, alpha)``).
* ``s0 = 1``: ``h(1, 1^) = 0`` for both patterns, (F.4) is undefined and no step is left:
  refused (ValueError). Near 1, ``c`` grows like ``1 / (1 - s0)^2`` (``h(s0, 1^) = 10 s0^2
  (1 - s0)^2`` for ``s0 > 0.5``); the thesis gives no cap and none is added. With (6.15)'s
  ``s < s_early = 0.66`` (our ``s_early``) c is at most 36.8 on the stored gait.

No re-parameterisation of s: ``alpha~`` is a Bezier polynomial in the same phase (5.4). The
kernel evaluates it unchanged once row ``ROW_MLS_SW`` of the controller's coefficients
(``params[K_ALPHA + 6 * ROW_MLS_SW : K_ALPHA + 6 * (ROW_MLS_SW + 1)]``, the view
``controller.alpha[ROW_MLS_SW]``) is overwritten with ``alpha~`` at the trip event, in
Python, from ``s0`` on for the rest of the step (``b``, ``b'``, ``b''`` all follow). Nothing
here runs per sample; :func:`elevated_output` is the kernel's evaluation, for checks.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from robustwalk.bezier import N_COEFF, bezier, bezier_d
from robustwalk.params import Transmission

#: (F.1): the leg is shortened by 0.15 m (the leg length is 2 l cos(q_LS), 2 l = 1 m)
SHORTEN = 0.15
#: (F.2): gamma_LS->mLS of (2.4)
GAMMA_LS_MLS = Transmission().ls_to_mls
#: App. F: c for s0 below S_C_FIXED (motor rad)
C_FIXED = 30.0
S_C_FIXED = 0.15
#: App. F: above S_SPLIT the middle two coefficients are modified, at or below it a2..a4
S_SPLIT = 0.5
#: App. F: alpha_4 = 0.6 c for s0 <= 0.5
A4_FACTOR = 0.6


@dataclass(frozen=True)
class Elevation:
    """The modified constraint of one trip: ``alpha_tilde`` replaces the row from ``s0``."""

    s0: float
    alpha: np.ndarray  # the row in force at the trip (6, motor rad)
    alpha_tilde: np.ndarray  # (F.3)'s modified coefficients (6, motor rad)
    c: float  # (F.4), or C_FIXED
    chi: float  # the leg shape at the trip (rad)
    chi_prime: float  # (F.1) (rad)
    target: float  # (F.2) chi'_qmLS (motor rad)
    early: bool  # True: the s0 <= 0.5 pattern
    fixed_c: bool  # True: c = 30 (s0 < 0.15), (F.3) not imposed


def _check_s0(s0) -> float:
    try:
        s0 = float(s0)
    except (TypeError, ValueError):
        raise ValueError(f"s0 must be a number, got {s0!r}") from None
    if not math.isfinite(s0) or not 0.0 <= s0 <= 1.0:
        raise ValueError(f"s0 must be in [0, 1], got {s0!r}")
    if s0 == 1.0:
        raise ValueError("s0 = 1: h(1, 1^) = 0, so (F.4) is undefined, and no step is left")
    return s0


def _check_alpha(alpha) -> np.ndarray:
    a = np.array(alpha, dtype=float)
    if a.shape != (N_COEFF,):
        raise ValueError(f"the swing leg-shape coefficients are {N_COEFF} numbers, got shape "
                         f"{a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError("the swing leg-shape coefficients must be finite")
    return a


def shortened_leg_shape(chi: float, shorten: float = SHORTEN) -> float:
    """(F.1): ``chi' = arccos(cos(chi) - shorten)``, the leg shape (rad) of a leg ``shorten``
    metres shorter than at leg shape ``chi`` (leg length 2 l cos(q_LS), 2 l = 1 m)."""
    chi = float(chi)
    arg = math.cos(chi) - shorten
    if not math.isfinite(arg) or not -1.0 <= arg <= 1.0:
        raise ValueError(f"(F.1) has no leg shape for chi = {chi!r} rad shortened by {shorten!r} m")
    return math.acos(arg)


def elevated_motor_target(chi: float, gamma: float = GAMMA_LS_MLS,
                          shorten: float = SHORTEN) -> float:
    """(F.2): ``chi'_qmLS = gamma_LS->mLS chi'`` (motor rad)."""
    return gamma * shortened_leg_shape(chi, shorten)


def patterns(s0: float) -> tuple[np.ndarray, np.ndarray]:
    """The keep-mask of ``alpha^`` and ``1^`` of (F.3) for phase ``s0``:
    ``alpha^ = mask * alpha`` and ``alpha~ = alpha^ + c 1^``."""
    s0 = _check_s0(s0)
    if s0 > S_SPLIT:
        return np.array([1.0, 1.0, 0.0, 0.0, 1.0, 1.0]), np.array([0.0, 0.0, 1.0, 1.0, 0.0, 0.0])
    return (np.array([1.0, 0.0, 0.0, 0.0, 1.0, 1.0]),
            np.array([0.0, 1.0, 1.0, A4_FACTOR, 0.0, 0.0]))


def elevation(alpha, s0: float, chi: float | None = None, *, gamma: float = GAMMA_LS_MLS,
              shorten: float = SHORTEN, c_fixed: float = C_FIXED,
              s_c_fixed: float = S_C_FIXED) -> Elevation:
    """(F.1)-(F.4): the modified coefficients of the swing leg-shape row ``alpha`` (6, motor
    rad) for a trip at phase ``s0`` in [0, 1), the swing leg shape being ``chi`` (rad; default
    ``h(s0, alpha) / gamma``, see the module docstring)."""
    a = _check_alpha(alpha)
    s0 = _check_s0(s0)
    if chi is None:
        chi = float(bezier(a, s0)) / gamma
    elif not math.isfinite(float(chi)):
        raise ValueError(f"chi must be finite, got {chi!r}")
    chi = float(chi)
    chi_p = shortened_leg_shape(chi, shorten)
    target = elevated_motor_target(chi, gamma, shorten)
    keep, one = patterns(s0)
    a_hat = keep * a
    fixed = s0 < s_c_fixed
    if fixed:
        c = float(c_fixed)
    else:
        c = (target - float(bezier(a_hat, s0))) / float(bezier(one, s0))  # (F.4)
    a_tilde = a_hat + c * one
    return Elevation(s0=s0, alpha=a, alpha_tilde=a_tilde, c=c, chi=chi, chi_prime=chi_p,
                     target=target, early=s0 <= S_SPLIT, fixed_c=fixed)


def elevated_output(alpha_tilde, s, s_extend: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """Value and ds-derivative of a row at phases ``s`` as the kernel evaluates it
    (``outputs.outputs``): ``b(s)``, ``b'(s)`` on [0, 1]; past 1 the tangent
    ``b(1) + b'(1)(s - 1)`` with slope ``b'(1)`` up to ``s_extend``, held (slope 0) beyond.
    Below 0 the phase is clipped to 0 (slope 0), as (5.4)."""
    a = _check_alpha(alpha_tilde)
    s = np.atleast_1d(np.asarray(s, dtype=float))
    if not np.all(np.isfinite(s)):
        raise ValueError("s must be finite")
    if not s_extend >= 1.0:
        raise ValueError(f"s_extend must be at least 1, got {s_extend!r}")
    val = np.empty(s.shape)
    der = np.empty(s.shape)
    b1, d1 = float(bezier(a, 1.0)), float(bezier_d(a, 1.0))
    for i, si in enumerate(s):
        if si < 0.0:
            val[i], der[i] = float(bezier(a, 0.0)), 0.0
        elif si <= 1.0:
            val[i], der[i] = float(bezier(a, si)), float(bezier_d(a, si))
        elif si < s_extend:
            val[i], der[i] = b1 + d1 * (si - 1.0), d1
        else:
            val[i], der[i] = b1 + d1 * (s_extend - 1.0), 0.0
    return val, der


def switched_output(elev: Elevation, s, s_extend: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """The swing leg-shape reference over a step with a trip: the original row for
    ``s < s0``, ``alpha~`` from ``s0`` on (value and ds-derivative)."""
    s = np.atleast_1d(np.asarray(s, dtype=float))
    v0, d0 = elevated_output(elev.alpha, s, s_extend)
    v1, d1 = elevated_output(elev.alpha_tilde, s, s_extend)
    after = s >= elev.s0
    return np.where(after, v1, v0), np.where(after, d1, d0)

"""A step's numbers, and the one way to set them: every controller that walks a step with
numbers of its own (the finite-state machine's modes, the step-down and transition steps, the
harnesses that switch controllers at a step) loads them with :func:`load_step_numbers`.

A step's numbers (:class:`StepNumbers`) are the 4 x 6 Bezier coefficients of the outputs
(rows ``outputs.OUTPUT_NAMES``) and the virtual compliance (5.7). They are loaded at the start
of a step, before the regular-walking controller's event-based modifications of that step
(7.3: the scuff raise, the softening), which ``start_of_step`` adds to what was loaded.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from robustwalk.bezier import N_COEFF
from robustwalk.controllers import outputs as O


@dataclass(frozen=True)
class StepNumbers:
    """The 4 x 6 Bezier coefficients (rows mLS_st, LA_sw, mLS_sw, T; rad and motor rad, read
    only) and the virtual compliance (5.7): k_vc before gamma_vc and the 7.3.2 softening
    (N m/rad at the motor), k_vd (N m s/rad), q_mLS_vr (motor rad)."""

    alpha: np.ndarray = field(repr=False)
    k_vc: float
    k_vd: float
    q_mls_vr: float

    @classmethod
    def of(cls, controller) -> "StepNumbers":
        """The numbers a controller walks its steps with (a freshly built one: its own)."""
        a = np.array(controller.alpha_nominal, float).reshape(O.N_OUT, N_COEFF)
        a.setflags(write=False)
        return cls(a, float(controller.k_vc_nominal), float(controller.params[O.K_KVD]),
                   float(controller.params[O.K_QVR]))


def load_step_numbers(controller, numbers: StepNumbers, mode: str | None = None) -> None:
    """Set ``controller``'s numbers for the step that begins (and the steps after it, until
    the next load): its nominal coefficients and compliance, and the law's coefficients and
    compliance in use, so that the step's event-based modifications apply to them; ``mode``,
    if given, is the mode the step is recorded in."""
    controller.alpha_nominal = np.array(numbers.alpha, float)
    controller.k_vc_nominal = numbers.k_vc
    p = controller.params  # in place: the simulator holds this array
    p[O.K_ALPHA:O.K_ALPHA + O.N_OUT * N_COEFF] = controller.alpha_nominal.ravel()
    p[O.K_KVC] = numbers.k_vc
    p[O.K_KVD] = numbers.k_vd
    p[O.K_QVR] = numbers.q_mls_vr
    if mode is not None:
        controller.mode = mode

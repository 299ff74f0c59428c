"""The controller's own model of the robot: the design model (3.1)-(3.9) in control-affine
form, ``M_s ddq_s = f0 + B_s u`` (Sec. 5.1.1: the virtual constraints may be imposed by any
feedback that drives the outputs to zero; computed torque on this model is one).

This is the one place where the controllers touch a model, and only through its public
control-affine function :func:`robustwalk.models.design.affine_dynamics`. The model's constant
arrays (the packed parameters P and the chart matrices T, A, c, R) are flattened into one
float64 block so that they can travel inside a compiled controller's ``params`` vector.

``M_s``, ``f0`` and ``B_s`` do not depend on where the stance toe is (the dynamics are
invariant under horizontal translation and gravity's gradient does not depend on height), so
the anchor is taken at the origin; ``tests/test_controllers.py`` checks this.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from robustwalk import layout as L
from robustwalk.models.design import DesignChart, affine_dynamics
from robustwalk.params import MabelParams

_NP = L.P_SIZE
_NT = L.N_DETAILED * 8
_NA = 7 * 8
_NC = 7
_NR = 6 * 8
MODEL_SIZE = _NP + _NT + _NA + _NC + _NR


def model_block(params: MabelParams | None = None, stance: str = "left") -> np.ndarray:
    """The flattened controller model: nominal symmetric robot unless ``params`` is given."""
    params = params if params is not None else MabelParams().symmetric()
    chart = DesignChart(L.pack(params, first=stance))
    return np.concatenate([chart.P, chart.T.ravel(), chart.A.ravel(), chart.c, chart.R.ravel()])


@nb.njit(cache=True)
def _unflatten(mb, o, rows, cols):
    """A C-ordered (rows x cols) copy of mb[o:o + rows*cols], filled element by element: a
    reshaped slice is typed with a non-contiguous layout, which slows every function it is
    passed to about threefold."""
    out = np.empty((rows, cols))
    for i in range(rows):
        for j in range(cols):
            out[i, j] = mb[o + cols * i + j]
    return out


@nb.njit(cache=True)
def affine(x, mb):
    """(M_s, f0, B_s) of the controller's model at design state x (12), model block mb."""
    o = 0
    P = _unflatten(mb, o, 1, _NP)[0]
    o += _NP
    T = _unflatten(mb, o, L.N_DETAILED, 8)
    o += _NT
    A = _unflatten(mb, o, 7, 8)
    o += _NA
    c = _unflatten(mb, o, 1, _NC)[0]
    o += _NC
    R = _unflatten(mb, o, 6, 8)
    return affine_dynamics(x, P, T, A, c, R, np.zeros(2))

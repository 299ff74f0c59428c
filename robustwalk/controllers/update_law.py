"""The step-to-step update of rw's virtual constraints (App. H.2.2): control polynomials
(H.4)-(H.6) added to the three outputs (q_LA_sw, q_mLS_sw, q_T), parameterised by
u(k) = [alpha^1(k), alpha^2(k)] in radians (H.7), set at each impact and held for the step.

(H.6) as printed: alpha^1 multiplies the rows (LA_sw, mLS_sw, T) = ([-1 -1 0 0 0 0], 0,
[1 1 0 0 0 0]) and alpha^2 the rows ([0 0 -0.3 -0.7 1 1], 0, [0 0 0.3 0.7 1 1]). The text
says both leave the absolute swing-leg angle q_T + q_LA_sw unchanged (the torso and the
swing leg moved by the same amount in opposite directions); alpha^1's rows do, alpha^2's as
printed do not (the sum would end the step at 2 alpha^2). We read the last two entries of
alpha^2's q_LA_sw row as a sign slip: [0 0 -0.3 -0.7 -1 -1], the mirror of the torso row, as
for alpha^1. Bezier polynomials are linear in their coefficients, so the rows' sum being zero
makes the absolute swing-leg angle's desired evolution unchanged at every s.
"""

from __future__ import annotations

import numpy as np

#: (H.6) with the sign-slip reading (module docstring): PATTERNS[j] is the (3, 6) coefficient
#: pattern of u_j, rows (q_LA_sw, q_mLS_sw, q_T) as in (H.2)
PATTERNS = np.array([
    [[-1.0, -1.0, 0.0, 0.0, 0.0, 0.0],
     [0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
     [1.0, 1.0, 0.0, 0.0, 0.0, 0.0]],
    [[0.0, 0.0, -0.3, -0.7, -1.0, -1.0],
     [0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
     [0.0, 0.0, 0.3, 0.7, 1.0, 1.0]],
])
#: the rows of the controller's 4 x 6 alpha (mLS_st, LA_sw, mLS_sw, T) the patterns add to
ROWS = (1, 2, 3)
#: u's size (H.7)
N_INPUTS = 2


def control_coefficients(u) -> np.ndarray:
    """alpha^ctrl(k) of (H.6): the (3, 6) Bezier coefficients of h^ctrl (H.5) for
    u = [alpha^1, alpha^2] (rad)."""
    u = np.asarray(u, float)
    if u.shape != (N_INPUTS,) or not np.all(np.isfinite(u)):
        raise ValueError(f"u must be two finite numbers (rad), not {u!r}")
    return u[0] * PATTERNS[0] + u[1] * PATTERNS[1]

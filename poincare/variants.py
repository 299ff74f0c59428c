"""What an outer-loop design regulates, reads and moves: the choices Theorem H.1 is not told
about but the map it is solved on is (App. H.2.3; docs/outer_loop.md "Variants").

A :class:`Variant` fixes

* ``delay``: the section, s into the step (:mod:`poincare.rollouts`). 0 is the thesis's: x+(k)
  read at the relabelling, u(k) decided there and acting in step k. With a delay, x+(k) is read
  inside step k and u(k), decided at the start of step k + 1, acts in step k + 1.
* ``outputs``/``weights``: the rows of y (:data:`poincare.regression.OUTPUTS`): eta (H.10) and
  the speed of the step u(k) acts in (rad/s per m/s), whose D term lets the LMIs see what u does
  to the step it acts in.
* ``inputs``: which of (alpha^1, alpha^2) the loop moves (0-based); the others are held at 0.
* ``rollout_lambda``/``u_box``: the range of the rollouts' d, w (m) and of their u, v (rad):
  where the map is fitted (``poincare.rollouts``; the design's W is the design's own).
* ``landing``: full information at a delayed section. u(k) is decided at the landing that
  begins step k + 1, when that landing's height change w(k) is already estimated from the
  encoders (``kinematics.height_change_estimate``), so it is made part of the state the gain
  reads: zeta(k) = (z(k), w(k)), and

      zeta(k+1) = [A Bw; 0 0] zeta(k) + [B; 0] u(k) + [0; 1] w(k+1),
      y(k) = [C E] zeta(k) + D u(k),

  the same fitted map, with w entering the state one step before it reaches x+. Theorem H.1
  is unchanged: this is still state feedback on a linear map. (At delay 0 the landing that
  began step k is d(k), already in xi(k).)

:func:`design_matrices` turns a fitted map into the matrices of the map file for a variant;
the controller (``controllers.outer``) reads ``inputs`` and ``section.landing`` back from the
design JSON.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from poincare.regression import OUTPUTS, FittedMap
from poincare.rollouts import DEFAULT_U_BOX, DESIGN_DELAY, ROLLOUT_LAMBDA

#: eta's rad/s per m/s of step speed in the ``speed`` row, chosen so the two rows weigh alike:
#: on the detailed model a 5 cm drop moves eta at the next section by about 0.66 rad/s
#: (``studies.single_changes``) and the speed of the step after it by about 0.33 m/s (the
#: fitted row's landing coefficient, -6.6 m/s per m); at 10 the speed row set gamma alone
#: (139 against eta's 23, docs/outer_loop.md "Variants")
SPEED_WEIGHT = 2.0


@dataclass(frozen=True)
class Variant:
    """The section, the regulated outputs, the inputs moved and the information used."""

    delay: float = DESIGN_DELAY
    outputs: tuple = ("eta",)
    weights: tuple = (1.0,)
    inputs: tuple = (0, 1)
    landing: bool = False
    rollout_lambda: float = ROLLOUT_LAMBDA
    u_box: float = DEFAULT_U_BOX

    def __post_init__(self):
        if not (np.isfinite(self.delay) and self.delay >= 0.0):
            raise ValueError(f"delay must be a number >= 0 (s), not {self.delay!r}")
        if not self.outputs or any(o not in OUTPUTS for o in self.outputs) \
                or len(set(self.outputs)) != len(self.outputs):
            raise ValueError(f"outputs must be distinct names of {', '.join(OUTPUTS)}")
        if len(self.weights) != len(self.outputs) or not all(w > 0 for w in self.weights):
            raise ValueError("give one positive weight per output")
        if not self.inputs or any(i not in (0, 1) for i in self.inputs) \
                or list(self.inputs) != sorted(set(self.inputs)):
            raise ValueError("inputs must be 0 (alpha^1), 1 (alpha^2) or both, in order")
        if not (self.rollout_lambda > 0.0 and self.u_box > 0.0):
            raise ValueError("rollout_lambda and u_box must be > 0")
        if self.landing and self.delay == 0.0:
            raise ValueError("landing needs a delayed section: at delay 0 the landing is d(k)")

    def record(self) -> dict:
        """As the design JSON's ``variant``."""
        out = asdict(self)
        out["outputs"], out["weights"] = list(self.outputs), list(self.weights)
        out["inputs"] = list(self.inputs)
        return out


#: the thesis's choices with the section 0.15 s in (the design shipped before the variants: it
#: made the robot fall more than rw, docs/outer_loop.md "Variants")
ETA = Variant(delay=0.15)
#: what ``python -m robustwalk.design`` designs by default: the section ``DESIGN_DELAY`` in,
#: the landing's estimate read at the decision (docs/outer_loop.md "Variants")
DEFAULT_VARIANT = Variant(landing=True)


def parse_outputs(text: str, speed_weight: float = SPEED_WEIGHT) -> tuple[tuple, tuple]:
    """``"eta"``, ``"speed"`` or ``"eta+speed"`` -> (outputs, weights): eta weighs 1, speed
    ``speed_weight`` (rad/s per m/s)."""
    names = tuple(text.split("+"))
    if not names or any(n not in OUTPUTS for n in names) or len(set(names)) != len(names):
        raise ValueError(f"outputs must be '+'-joined names of {', '.join(OUTPUTS)}, not {text!r}")
    return names, tuple(1.0 if n == "eta" else float(speed_weight) for n in names)


def design_matrices(fitted: FittedMap, variant: Variant) -> dict:
    """A, B, Bw, C, D, E and the state labels of the map the variant's gain is designed on."""
    cols = list(variant.inputs)
    A, B, Bw = fitted.A, fitted.B[:, cols], fitted.Bw
    C, D, E = fitted.C, fitted.D[:, cols], fitted.E
    labels = list(fitted.state_labels)
    if variant.landing:
        n = A.shape[0]
        A = np.block([[A, Bw], [np.zeros((1, n + 1))]])
        B = np.vstack([B, np.zeros((1, B.shape[1]))])
        Bw = np.vstack([np.zeros((n, 1)), np.ones((1, 1))])
        C, E = np.hstack([C, E]), np.zeros_like(E)
        labels.append("w (landing estimate)")
    return {"A": A, "B": B, "Bw": Bw, "C": C, "D": D, "E": E, "state_labels": labels}

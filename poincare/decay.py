"""The dominant eigenvalue of the walking robot's Poincare map, measured without a fit: the
decay of a perturbation along a flat walk (a check of :mod:`poincare.regression`).

From a perturbed start (:func:`poincare.rollouts.start_state`) the robot walks flat ground
under rw; eta (H.10) is read at each step's section. Near the fixed point the slowest mode
dominates, eta(k) ~ eta*(k) + a lambda^k, where eta* may alternate between the legs (the
measured robot is asymmetric, Table 4.2's left and right legs). Two-step differences remove
both: D(k) = eta(k+2) - eta(k) = a lambda^k (lambda^2 - 1), so D(k+2) = lambda^2 D(k), and
lambda^2 is estimated by least squares over the walk. This is the power method on the real
map: it needs no linear model, and it sees only the dominant real eigenvalue (the gait's is
real: ``gait --check``).
"""

from __future__ import annotations

import numpy as np

from poincare.rollouts import (DESIGN_DELAY, START_SCALES, section_reading, start_state,
                               stored_gait)
from robustwalk.controllers.registry import make_controller
from robustwalk.models import ModelName, MODELS
from robustwalk.controllers.outer_section import eta_of
from robustwalk.simulator import DesignModel, DetailedModel, simulate
from robustwalk.terrain import flat
from robustwalk.simulator.outcomes import Outcome


def section_etas(model: str, offset, steps: int = 16, delay: float = DESIGN_DELAY) -> np.ndarray:
    """eta at the section of steps 1..steps of an rw walk on flat ground from the fixed point
    plus ``offset`` (design coordinates)."""
    if model not in MODELS:
        raise ValueError(f"model must be one of {', '.join(MODELS)}, not {model!r}")
    sim = DetailedModel() if model == ModelName.DETAILED else DesignModel()
    ctrl = make_controller("rw", stored_gait(), model=model)
    tr = simulate(sim, ctrl, start_state(model, offset), terrain=flat(), steps=steps,
                  after_last_step=delay)
    if tr.outcome != Outcome.COMPLETED:
        raise RuntimeError(f"the flat walk from the perturbed start fell ({tr.failure})")
    return np.array([eta_of(*section_reading(tr, k, delay)) for k in range(1, steps + 1)])


def dominant_eigenvalue(model: str = "detailed", *, walks: int = 4, steps: int = 16,
                        size: float = 2.0, seed: int = 0, delay: float = DESIGN_DELAY) -> dict:
    """lambda from the two-step decay of eta over ``walks`` flat walks from starts perturbed
    uniformly in +/- size * START_SCALES (see the module docstring); with each walk's own
    estimate, to show the spread."""
    rng = np.random.default_rng(seed)
    num = den = 0.0
    per_walk = []
    for _ in range(walks):
        eta = section_etas(model, size * START_SCALES * rng.uniform(-1.0, 1.0, len(START_SCALES)),
                           steps, delay)
        diff = eta[2:] - eta[:-2]
        a, b = diff[:-2], diff[2:]
        num, den = num + float(a @ b), den + float(a @ a)
        per_walk.append(float(np.sqrt(max(a @ b / (a @ a), 0.0))))
    return {"model": model, "eigenvalue": float(np.sqrt(max(num / den, 0.0))),
            "per_walk": per_walk, "walks": walks, "steps": steps, "size": size, "delay": delay}

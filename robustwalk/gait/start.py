"""Where a walk starts: the stored gait's post-impact state on the design model, and the
matching state (3.28) of the detailed model, standing on the terrain.

The gait's fixed point has its stance toe at the origin. On a terrain the robot starts with
that toe at x = 0 on the ground there, whatever the ground's height: the design state's anchor
is the toe's position, and the detailed state follows it through (3.28) (the hip is placed from
the anchor). Shifting the start keeps the orbit's shape; nothing else changes with height.
"""

from __future__ import annotations

import numpy as np

from robustwalk import layout as L
from robustwalk.controllers.regular import RegularWalking
from robustwalk.gait.record import Gait
from robustwalk.gait.section import StepFailed, design_model
from robustwalk.models import ModelName, design as D
from robustwalk.params import SAMPLE_PERIOD
from robustwalk.simulator import (DesignState, DetailedState, SimOptions,
                                  design_to_detailed_state, simulate)
from robustwalk.terrain import Terrain, flat
from robustwalk.simulator.outcomes import Outcome


def design_start(gait: Gait, terrain: Terrain | None = None) -> DesignState:
    """The design model on the gait's fixed point (a post-impact state), its stance toe at
    x = 0 on ``terrain`` (flat ground at 0 by default)."""
    ground = terrain if terrain is not None else flat()
    return DesignState(np.array(gait.fixed_point, float), np.array([0.0, ground.height(0.0)]))


def detailed_start(gait: Gait, terrain: Terrain | None = None, lift: float = 1.0e-3,
                   ground_sink: float = 6.0e-4) -> tuple[DetailedState, float]:
    """A detailed-model state (3.28) on the gait, standing on ``terrain`` like
    :func:`design_start`, and the design-model time it took: the design model is walked from
    the fixed point, one sample period at a time, until the new swing toe is ``lift`` above
    the ground under it (the design impact leaves it a few mm below, see
    ``models.design.advance``; a compliant ground would kick it), then mapped to the detailed
    model with the hip lowered by the stance toe's static ground penetration."""
    ground = terrain if terrain is not None else flat()
    model = design_model()
    chart = model.chart("left")
    ctrl = RegularWalking(gait)
    state = design_start(gait, ground)
    t = 0.0
    for _ in range(100):
        p, _ = D.swing_toe(state.x, chart.P, chart.A, chart.c, state.anchor)
        if p[1] - ground.height(p[0]) >= lift:
            break
        tr = simulate(model, ctrl, state, terrain=ground, duration=SAMPLE_PERIOD,
                      options=SimOptions(record=False))
        if tr.outcome != Outcome.COMPLETED or tr.steps:
            raise StepFailed("could not lift the swing toe")
        state = tr.final_state
        t += SAMPLE_PERIOD
    det = design_to_detailed_state(state, model)
    det.x[L.HIP_Y] -= ground_sink
    return det, t


def model_and_start(model: str, gait: Gait, terrain: Terrain | None = None):
    """The simulator's model named ``model`` ("design" or "detailed", ``models.MODELS``) and
    where a walk of ``gait`` on it starts on ``terrain``: (DesignModel(), :func:`design_start`)
    or (DetailedModel(), :func:`detailed_start`'s state)."""
    from robustwalk.simulator import DesignModel, DetailedModel

    if model == ModelName.DESIGN:
        return DesignModel(), design_start(gait, terrain)
    if model == ModelName.DETAILED:
        return DetailedModel(), detailed_start(gait, terrain)[0]
    raise ValueError(f"model must be 'design' or 'detailed', not {model!r}")

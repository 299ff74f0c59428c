"""Where a walk starts: the stored gait's post-impact state on the design model, and the
matching state (3.28) of the detailed model."""

from __future__ import annotations

import numpy as np

from robustwalk import layout as L
from robustwalk.controllers.regular import RegularWalking
from robustwalk.gait.record import Gait
from robustwalk.gait.section import StepFailed, design_model
from robustwalk.models import design as D
from robustwalk.params import SAMPLE_PERIOD
from robustwalk.simulator import (DesignState, DetailedState, SimOptions,
                                  design_to_detailed_state, simulate)


def design_start(gait: Gait) -> DesignState:
    """The design model on the gait's fixed point (a post-impact state), stance toe at x = 0."""
    return DesignState(np.array(gait.fixed_point, float))


def detailed_start(gait: Gait, lift: float = 1.0e-3,
                   ground_sink: float = 6.0e-4) -> tuple[DetailedState, float]:
    """A detailed-model state (3.28) on the gait, and the design-model time it took: the
    design model is walked from the fixed point, one sample period at a time, until the new
    swing toe is ``lift`` above the ground (the design impact leaves it a few mm below, see
    ``models.design.advance``; a compliant ground would kick it), then mapped to the detailed
    model with the hip lowered by the stance toe's static ground penetration."""
    model = design_model()
    chart = model.chart("left")
    ctrl = RegularWalking(gait)
    state = design_start(gait)
    t = 0.0
    for _ in range(100):
        p, _ = D.swing_toe(state.x, chart.P, chart.A, chart.c, state.anchor)
        if p[1] >= lift:
            break
        tr = simulate(model, ctrl, state, duration=SAMPLE_PERIOD,
                      options=SimOptions(record=False))
        if tr.outcome != "completed" or tr.steps:
            raise StepFailed("could not lift the swing toe")
        state = tr.final_state
        t += SAMPLE_PERIOD
    det = design_to_detailed_state(state, model)
    det.x[L.HIP_Y] -= ground_sink
    return det, t

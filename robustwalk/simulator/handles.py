"""The models as the simulator runs them, and their states: a :class:`DesignModel` or a
:class:`DetailedModel` (parameters bound), a :class:`DesignState` or a :class:`DetailedState`.
Each model hands the driver its adapter (:mod:`robustwalk.simulator.adapters`)."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from robustwalk import layout as L
from robustwalk.models import design as D
from robustwalk.models import impact_map as IM
from robustwalk.params import MabelParams


class DesignModel:
    """The simplified design model (3.1)-(3.13); symmetric nominal parameters by default."""

    name = "design"

    def __init__(self, params: MabelParams | None = None, landing_spring: str = "locked"):
        self.params = params if params is not None else MabelParams().symmetric()
        if landing_spring not in IM.LANDING_SPRINGS:
            raise ValueError(f"unknown landing_spring {landing_spring!r}: expected one of "
                             f"{', '.join(IM.LANDING_SPRINGS)}")
        #: the landing leg's spring through every impact (``models.impact_map.LANDING_SPRINGS``)
        self.landing_spring = landing_spring

    def chart(self, stance: str) -> D.DesignChart:
        return D.DesignChart(L.pack(self.params, first=stance))


class DetailedModel:
    """The detailed model (3.14)-(3.26); the measured, asymmetric robot by default."""

    name = "detailed"

    def __init__(self, params: MabelParams | None = None):
        self.params = params if params is not None else MabelParams()
        self.P = L.pack(self.params, first="left")


@dataclass
class DesignState:
    """A design-model state (3.1) with its stance-toe anchor and which leg is in stance."""

    x: np.ndarray  # (12,) q_s, dq_s
    anchor: np.ndarray = field(default_factory=lambda: np.zeros(2))
    stance: str = "left"
    #: the swing toe starts below the ground, on a level the terrain does not have: a step
    #: walked on its switching surface S^H alone (3.12), the ground H above the level it takes
    #: off from (the reflex designs). It is not judged against that ground until it has risen
    #: above it; it then lands on it. Only the first step of a run.
    swing_below_surface: bool = False


@dataclass
class DetailedState:
    """A detailed-model state (3.14) in left/right order, bristles included (28,)."""

    x: np.ndarray
    stance: str = "left"


def design_to_detailed_state(state: DesignState, model: DesignModel) -> DetailedState:
    """(3.28): start the detailed model where the design model is."""
    chart = model.chart(state.stance)
    q_hat, dq_hat = D.to_detailed(state.x, chart, state.anchor)
    return DetailedState(L.from_design(q_hat, dq_hat, state.stance), state.stance)

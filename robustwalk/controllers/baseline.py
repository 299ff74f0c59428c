"""The baseline controller of Sec. 5.1: four virtual constraints (5.2) on q_mLS_st, q_LA_sw,
q_mLS_sw and q_T, imposed by computed torque or by the feedforward + PD law (5.6)."""

from __future__ import annotations

from robustwalk.controllers.base import VirtualConstraintController
from robustwalk.controllers.fsm_logic import Mode


class Baseline(VirtualConstraintController):
    """Four outputs (5.2); every motor tracks a Bezier constraint (5.3)."""

    kind = 0
    mode = Mode.RW

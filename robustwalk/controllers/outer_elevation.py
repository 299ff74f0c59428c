"""The outer loop with the trip reflex's rapid elevation, App. H.5: ``rw+outer+re``.

H.5 adds to rw + outer loop (H.4, :class:`~robustwalk.controllers.outer.OuterLoopWalking`)
"a rapid-elevation strategy of the swing leg of the tripping reflex controller introduced in
Chapter VI", and nothing else: no step-down or step-up controller, no rapid lowering, no
recovery step. So this controller is the finite-state machine of Fig. 7.2
(:class:`~robustwalk.controllers.fsm.FsmWalking`, the one owner of the trip reading) with two
modes walked, RW and RE:

* an early contact that the machine reads as an early trip ((6.15), confirmed as a block by
  ``fsm_logic`` choice (i): the graze test) switches the swing leg-shape row to App. F's from
  the phase reached (``controllers.elevation``), the rest of the step (the outer loop's
  update included) unchanged;
* every other decision of the machine is mapped to RW: an impact the machine would send to SD,
  SU or RC starts an RW step (rw's numbers, the outer loop's next update), and a late trip
  (6.5), which would be RL, changes nothing (rw does not react to it either);
* every step's numbers are rw's ("RW" for every step mode), the outer loop's update u(k) is
  added at each step's start exactly as in rw+outer;
* ``fsm_logic`` choice (j) is on: a shin closure with the whole swing shin behind the stance
  toe (the trailing shin on the riser just climbed) is no trip. Measured on the 2-6.5 cm
  training terrains ``random:1000``-``1199``: 42 falls of 200 with the thesis's (6.15)
  reading, 37 with (j) (``fsm_logic``, choice (j)); ``thresholds`` with
  ``trailing_shin=False`` walks the thesis's reading.

The landings are the machine's: a touchdown ends a step when the landing gate G of
``fsm_logic`` holds (s >= s_early and q_abs >= q_early), in RE when s >= s_early (choice (h)).
rw's own gate reads s alone; on H.4 ground rw's landings have q_abs at least 1 deg above
q_early (``fsm_logic`` choice (e)), so where no trip is read the two walk the same steps (a
test holds this controller to rw+outer on flat ground, bit for bit).
"""

from __future__ import annotations

from robustwalk.controllers import fsm_logic as FL
from robustwalk.controllers.fsm import FsmWalking
from robustwalk.controllers.outer import OuterLoopWalking
from robustwalk.controllers.regular import RegularWalking

#: the modes this controller walks (H.5: rapid elevation and nothing else)
WALKED_MODES = ("RW", "RE")
#: the guard logged for a decision of the machine that this controller does not walk
NOT_WALKED = "not walked (H.5: rapid elevation only)"


def restricted(state: FL.FsmState, arc: FL.Arc, current: FL.FsmState,
               modes=WALKED_MODES) -> tuple[FL.FsmState, FL.Arc]:
    """The machine's decision (``state``, ``arc``) taken from ``current`` as a machine that
    walks only ``modes`` takes it: a target outside them is RW after an impact and the current
    mode after a contact (pure)."""
    if state.mode in modes:
        return state, arc
    if arc.kind == "impact":
        return FL.FsmState("RW"), FL.Arc(arc.source, arc.kind, f"{arc.guard}; {NOT_WALKED}",
                                          "RW")
    return current, FL.Arc(arc.source, arc.kind, f"{arc.guard}; {NOT_WALKED}", current.mode)


class OuterLoopElevation(OuterLoopWalking, FsmWalking):
    """rw + outer loop + rapid elevation (App. H.5; module docstring). ``design``: the outer
    loop's design (``controllers.outer``); ``thresholds``: the machine's
    (``fsm_logic.Thresholds``, default for the gait with choice (j) on). Other options are
    rw's."""

    def __init__(self, gait, design, *, thresholds: FL.Thresholds | None = None, **kw):
        if thresholds is None:
            thresholds = FL.Thresholds.for_gait(gait.theta_plus, gait.theta_minus,
                                                trailing_shin=True)
        rw = RegularWalking(gait, **kw)
        super().__init__(gait, design, thresholds=thresholds,
                         step_controllers={m: rw for m in FL.STEP_MODES}, transition=False,
                         sd_schedule=False, su_schedule=False, **kw)

    def walked(self, state: FL.FsmState, arc: FL.Arc) -> tuple[FL.FsmState, FL.Arc]:
        return restricted(state, arc, self.fsm)


__all__ = ["OuterLoopElevation", "restricted", "WALKED_MODES", "NOT_WALKED"]

"""The outer loop with the trip reflex's rapid elevation, App. H.5: ``rw+outer+re``.

H.5 adds to rw + outer loop (H.4) "a rapid-elevation strategy of the swing leg of the
tripping reflex controller introduced in Chapter VI", and nothing else: no step-down or step-up
controller, no rapid lowering, no recovery step. So this controller is the outer loop
(:class:`~robustwalk.controllers.outer.OuterLoop`, a wrapper) around the finite-state machine
of Fig. 7.2 (:class:`~robustwalk.controllers.fsm.FsmWalking`, the one owner of the trip
reading) with two modes walked, RW and RE (:func:`elevation_only_fsm`):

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
  toe (the trailing shin on the riser just climbed) is no trip (chosen on training terrains:
  docs/controllers.md, "rw+outer+re"); ``thresholds`` with ``trailing_shin=False`` walks the
  thesis's reading.

The landings are the machine's: a touchdown ends a step when the landing gate G of
``fsm_logic`` holds (s >= s_early and q_abs >= q_early), in RE when s >= s_early (choice (h)).
rw's own gate reads s alone; on H.4 ground rw's landings have q_abs at least 1 deg above
q_early (``fsm_logic`` choice (e)), so where no trip is read the two walk the same steps (a
test holds this controller to rw+outer on flat ground, bit for bit).
"""

from __future__ import annotations

from robustwalk.controllers import fsm_logic as FL
from robustwalk.controllers.fsm_logic import Mode
from robustwalk.controllers import fsm
from robustwalk.controllers.fsm import FsmWalking
from robustwalk.controllers.outer import OuterLoop
from robustwalk.controllers.regular import RegularWalking

#: the modes this controller walks (H.5: rapid elevation and nothing else)
WALKED_MODES = (Mode.RW, Mode.RE)
#: why a decision of the machine is not walked (the transition log says so)
WALKED_WHY = "H.5: rapid elevation only"
#: the guard logged for a decision of the machine that this controller does not walk
NOT_WALKED = f"{fsm.NOT_WALKED} ({WALKED_WHY})"


def restricted(state: FL.FsmState, arc: FL.Arc,
               current: FL.FsmState) -> tuple[FL.FsmState, FL.Arc]:
    """The machine's decision taken from ``current`` as this controller takes it
    (``fsm.restricted`` to :data:`WALKED_MODES`; pure)."""
    return fsm.restricted(state, arc, current, WALKED_MODES, WALKED_WHY)


def elevation_only_fsm(gait, *, thresholds: FL.Thresholds | None = None, **kw) -> FsmWalking:
    """The fsm of Fig. 7.2 walking RW and RE alone (module docstring): every step mode's
    numbers rw's, no transition, no schedules; ``thresholds`` default for the gait with choice
    (j) on. Other options are rw's."""
    if thresholds is None:
        thresholds = FL.Thresholds.for_gait(gait.theta_plus, gait.theta_minus,
                                            trailing_shin=True)
    rw = RegularWalking(gait, **kw)
    return FsmWalking(gait, thresholds=thresholds,
                      step_controllers={m: rw for m in FL.STEP_MODES}, transition=False,
                      sd_schedule=False, su_schedule=False,
                      walked_modes=WALKED_MODES, walked_why=WALKED_WHY, **kw)


def outer_loop_elevation(gait, design=None, *, thresholds: FL.Thresholds | None = None,
                         **kw) -> OuterLoop:
    """``rw+outer+re`` (App. H.5): the outer loop around :func:`elevation_only_fsm`."""
    return OuterLoop(elevation_only_fsm(gait, thresholds=thresholds, **kw), design,
                     robot=kw.get("params"))


__all__ = ["outer_loop_elevation", "elevation_only_fsm", "restricted", "WALKED_MODES",
           "NOT_WALKED"]

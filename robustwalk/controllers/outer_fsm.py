"""The outer loop over the whole reflex machine: ``rw+outer+fsm``.

The outer loop of App. H (:class:`~robustwalk.controllers.outer.OuterLoop`, a wrapper) around
the finite-state machine of Fig. 7.2 (:class:`~robustwalk.controllers.fsm.FsmWalking`) with its
default reflexes (``fsm.DEFAULT_THETAS``) and every mode walked. The thesis stops at RE (H.5)
and names "the proper combination of these" controllers as the next work (end of Ch. VI); this
is ours.

**Which steps u(k) acts in** (:data:`UPDATE_RULES`). The design's map was regressed on rw's
steps (``poincare.rollouts``), and x+* is rw's fixed point; a reflex step walks other numbers,
so neither its update nor its section is what the map describes:

* ``"every"``: u(k) is added to every step's own coefficients, whatever its mode (the
  wrapper's default);
* ``"rw"``: u(k) acts only in steps that begin in RW; in an SD, SU, RC or transition (SD->RW)
  step u = 0 is in force, and is v of the next section;
* ``"rw-skip"``: as ``"rw"``, and the section read in a reflex step is not used either: the
  step after it walks u = 0.

A trip inside a step (RE, RL) changes the swing row only; the u of that step stays.
The rule is chosen on training terrains only (docs/outer_loop.md, "rw+outer+fsm").
"""

from __future__ import annotations

from robustwalk.controllers.fsm import DEFAULT_THETAS, TRANSITION_MODE, FsmWalking
from robustwalk.controllers.fsm_logic import Mode
from robustwalk.controllers.outer import OuterLoop

#: the step modes of a reflex (the ones that begin at an impact and are not RW)
REFLEX_STEP_MODES = (Mode.SD, Mode.SU, Mode.RC, TRANSITION_MODE)
#: rule -> (update_modes, skip_after) of the wrapper (module docstring)
UPDATE_RULES = {"every": (None, None),
                "rw": ((Mode.RW,), None),
                "rw-skip": ((Mode.RW,), REFLEX_STEP_MODES)}
#: chosen on the training terrains ``random:1000``-``1199`` at 2-6.5 cm (200 walks each): the
#: loop around the fsm fell 53 times with "every", 63 with "rw-skip", 69 with "rw"
DEFAULT_RULE = "every"


def outer_loop_fsm(gait, design=None, *, rule: str = DEFAULT_RULE,
                   thetas: str = DEFAULT_THETAS, **kw) -> OuterLoop:
    """``rw+outer+fsm``: the outer loop (``design``, default the shipped one) around the fsm
    with the reflex set ``thetas``, u(k) acting in the steps :data:`UPDATE_RULES` ``rule``
    names. Other options are the fsm's."""
    if rule not in UPDATE_RULES:
        raise ValueError(f"unknown update rule {rule!r}: expected one of "
                         f"{', '.join(UPDATE_RULES)}")
    update_modes, skip_after = UPDATE_RULES[rule]
    return OuterLoop(FsmWalking(gait, thetas=thetas, **kw), design, robot=kw.get("params"),
                     update_modes=update_modes, skip_after=skip_after)


__all__ = ["outer_loop_fsm", "UPDATE_RULES", "DEFAULT_RULE", "REFLEX_STEP_MODES"]

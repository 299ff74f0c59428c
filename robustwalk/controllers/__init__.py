"""Controllers: Bezier virtual constraints (Sec. 5.1), the virtual compliance (5.7), the
regular-walking controller (7.1), the reflexes and the finite-state machine (Chs. V-VII) and the
outer loop (App. H), one per module; :func:`make_controller` builds one by name
(:mod:`robustwalk.controllers.registry`).

Importing the package loads no controller: the interface the simulator calls
(:mod:`robustwalk.controllers.interface`) comes without them, and so does the kernel cache's
view of what the simulator's compiled code depends on.
"""

#: the controllers that need nothing but the gait and the package's stored designs
CONTROLLERS = ("baseline", "rw", "rw-clamped", "fsm")
#: the controllers with an outer loop (App. H): they take a design (``gain``); ``rw+outer+re``
#: adds the trip reflex's rapid elevation (App. H.5)
OUTER_LOOP_CONTROLLERS = ("rw+outer", "rw+outer+re")
#: every name :func:`make_controller` knows
ALL_CONTROLLERS = CONTROLLERS + OUTER_LOOP_CONTROLLERS


def make_controller(name: str, gait, **kw):
    """:func:`robustwalk.controllers.registry.make_controller` (loaded on first use)."""
    from robustwalk.controllers.registry import make_controller as make

    return make(name, gait, **kw)


__all__ = ["CONTROLLERS", "OUTER_LOOP_CONTROLLERS", "ALL_CONTROLLERS", "make_controller"]

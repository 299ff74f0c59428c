"""Controllers: Bezier virtual constraints (Sec. 5.1), the virtual compliance (5.7), the
regular-walking controller (7.1), the reflexes and the finite-state machine (Chs. V-VII) and the
outer loop (App. H). :func:`make_controller` builds one by name.

The interface the simulator calls (:mod:`robustwalk.controllers.interface`) is importable
without the controllers themselves: the names below load on first use.
"""
from importlib import import_module

_HOME = {
    "Baseline": "baseline", "RegularWalking": "regular", "FsmWalking": "fsm",
    "OuterLoopWalking": "outer", "CONTROLLERS": "registry",
    "OUTER_LOOP_CONTROLLERS": "registry", "ALL_CONTROLLERS": "registry",
    "make_controller": "registry",
}

__all__ = list(_HOME)


def __getattr__(name: str):
    if name in _HOME:
        return getattr(import_module(f".{_HOME[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

"""The controllers by name, one table: :data:`REGISTRY` maps each command-line name to how it
is built (like scipy's ``METHODS``), and :func:`make_controller` is the one place a name becomes
a controller object.

The outer loop is a wrapper (``controllers.outer.OuterLoop``), not a subclass: ``rw+outer`` is
it around rw, ``rw+outer+re`` around the fsm restricted to RW and RE (App. H.5),
``rw+outer+fsm`` around the whole fsm (``controllers.outer_fsm``). On the detailed
model every controller walks the App. E / 7.3 modifications (``gamma_vc`` = 2.5 (E.1),
``detailed_mods``) and by default the feedforward + PD law (5.6); on the design model the
gait's law (computed torque).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

from robustwalk.controllers.baseline import Baseline
from robustwalk.controllers.fsm import FsmWalking
from robustwalk.controllers.outer import outer_loop_rw
from robustwalk.controllers.outer_elevation import outer_loop_elevation
from robustwalk.controllers.outer_fsm import outer_loop_fsm
from robustwalk.controllers.regular import GAMMA_VC_DETAILED, RegularWalking
from robustwalk.models import ModelName, MODELS


@dataclass(frozen=True)
class ControllerKind:
    """One entry of :data:`REGISTRY`: ``build(gait, **options)``, what it is, and what it takes
    beyond rw's options."""

    build: Callable
    summary: str
    takes_gain: bool = False  # the outer loop's design (``gain``)
    takes_thetas: bool = False  # the fsm's reflex parameter set (``thetas``)
    virtual_compliance: bool = True  # rw's options: gamma_vc and the 7.3 modifications


def _rw_clamped(gait, **kw):
    return RegularWalking(gait, s_extend=1.0, **kw)


def _outer(build):
    def with_design(gait, gain=None, **kw):
        return build(gait, gain, **kw)
    return with_design


REGISTRY: dict[str, ControllerKind] = {
    "baseline": ControllerKind(Baseline, "the four-output controller of Sec. 5.1",
                               virtual_compliance=False),
    "rw": ControllerKind(RegularWalking, "regular walking (7.1), its outputs continued along "
                                         "their tangent past s = 1"),
    "rw-clamped": ControllerKind(_rw_clamped, "the thesis's rw: (5.4) with s clamped at 1"),
    "fsm": ControllerKind(FsmWalking, "the finite-state machine of Ch. VII (RW, SD, SU, RE, RL, "
                                      "RC)", takes_thetas=True),
    "rw+outer": ControllerKind(_outer(outer_loop_rw), "the outer loop of App. H around rw",
                               takes_gain=True),
    "rw+outer+re": ControllerKind(_outer(outer_loop_elevation), "the outer loop around the fsm "
                                  "walking RW and RE alone (App. H.5)", takes_gain=True),
    "rw+outer+fsm": ControllerKind(_outer(outer_loop_fsm), "the outer loop around the whole fsm "
                                   "(u(k) added in every step)", takes_gain=True,
                                   takes_thetas=True),
}
#: every name :func:`make_controller` knows
ALL_CONTROLLERS = tuple(REGISTRY)
#: the controllers with an outer loop (App. H): they take a design (``gain``)
OUTER_LOOP_CONTROLLERS = tuple(n for n, k in REGISTRY.items() if k.takes_gain)
#: the controllers that need nothing but the gait and the package's stored files
CONTROLLERS = tuple(n for n, k in REGISTRY.items() if not k.takes_gain)


def takes_gain(name: str) -> bool:
    """Whether the controller ``name`` walks an outer-loop design (``gain``)."""
    return REGISTRY[name].takes_gain


def make_controller(name: str, gait, *, model: str = "design", sensing: str = "exact",
                    law: str | None = None, gain=None, **kw):
    """A controller by its command-line name (:data:`REGISTRY`) walking ``gait`` (a
    ``robustwalk.gait.Gait``) on the design or the detailed model. The outer-loop controllers
    take ``gain``: the design (an ``OuterDesign``, its record, or a path; default the shipped
    ``robustwalk/data/outer_design.json``); ``fsm`` takes ``thetas``; the others refuse them."""
    if model not in MODELS:
        raise ValueError(f"model must be 'design' or 'detailed', not {model!r}")
    kind = REGISTRY.get(name)
    if kind is None:
        raise ValueError(f"unknown controller {name!r}: expected one of "
                         f"{', '.join(ALL_CONTROLLERS)}")
    if gain is not None and not kind.takes_gain:
        raise ValueError(f"controller {name!r} takes no gain")
    if "thetas" in kw and not kind.takes_thetas:
        raise ValueError(f"controller {name!r} takes no thetas (the fsm's reflex parameters)")
    detailed = model == ModelName.DETAILED
    if law is None and detailed:
        # the feedforward + PD law (5.6), as on the robot: computed torque on the design model
        # fights the detailed model's cable stretch and compliant ground at touchdown
        law = "pd"
    if kind.virtual_compliance:
        kw.setdefault("gamma_vc", GAMMA_VC_DETAILED if detailed else 1.0)
        kw.setdefault("detailed_mods", detailed)
    if kind.takes_gain:
        kw["gain"] = gain
    return kind.build(gait, sensing=sensing, law=law, **kw)


__all__ = ["REGISTRY", "ControllerKind", "make_controller", "takes_gain", "ALL_CONTROLLERS",
           "CONTROLLERS", "OUTER_LOOP_CONTROLLERS"]

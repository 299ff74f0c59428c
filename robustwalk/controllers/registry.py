"""The controllers by name: :func:`make_controller`, the one place a command-line name
(``baseline``, ``rw``, ``fsm``, ``rw+outer``, ``rw+outer+re``) becomes a controller object."""

from __future__ import annotations

from robustwalk.controllers import ALL_CONTROLLERS, CONTROLLERS, OUTER_LOOP_CONTROLLERS  # noqa: F401
from robustwalk.controllers.baseline import Baseline
from robustwalk.controllers.fsm import FsmWalking
from robustwalk.controllers.outer import OuterLoopWalking, load_design
from robustwalk.controllers.outer_elevation import OuterLoopElevation
from robustwalk.controllers.regular import GAMMA_VC_DETAILED, RegularWalking
from robustwalk.models import MODELS



def make_controller(name: str, gait, *, model: str = "design", sensing: str = "exact",
                    law: str | None = None, gain=None, **kw):
    """A controller by its command-line name (``baseline``, ``rw``, ``rw-clamped``, ``fsm``,
    ``rw+outer`` or ``rw+outer+re``) walking ``gait`` (a ``robustwalk.gait.Gait``) on the design
    or the detailed model. ``rw+outer`` and ``rw+outer+re`` (App. H.5's rapid elevation added,
    ``controllers.outer_elevation``) take ``gain``: the design (a dict, or the path of the design JSON; default the package's
    ``robustwalk/data/outer_design.json``, see ``controllers.outer``); the others refuse one. On the detailed model the
    App. E / 7.3 modifications are switched on and the default law is the feedforward + PD law
    (5.6); on the design model it is the gait's (computed torque). ``rw-clamped`` is the thesis's
    rw: the outputs held at s = 1 past the end of the step ((5.4) with s clamped), where ``rw``
    continues them along their tangent to s = ``regular.S_EXTEND_RW``."""
    if model not in MODELS:
        raise ValueError(f"model must be 'design' or 'detailed', not {model!r}")
    detailed = model == "detailed"
    if law is None and detailed:
        # the feedforward + PD law (5.6), as on the robot: computed torque on the design model
        # fights the detailed model's cable stretch and compliant ground at touchdown
        law = "pd"
    if gain is not None and name not in OUTER_LOOP_CONTROLLERS:
        raise ValueError(f"controller {name!r} takes no gain")
    if "thetas" in kw and name != "fsm":
        raise ValueError(f"controller {name!r} takes no thetas (the fsm's reflex parameters)")
    if name == "baseline":
        return Baseline(gait, sensing=sensing, law=law, **kw)
    if name in ("rw", "rw-clamped"):
        if name == "rw-clamped":
            kw["s_extend"] = 1.0
        kw.setdefault("gamma_vc", GAMMA_VC_DETAILED if detailed else 1.0)
        kw.setdefault("detailed_mods", detailed)
        return RegularWalking(gait, sensing=sensing, law=law, **kw)
    if name == "fsm":
        kw.setdefault("gamma_vc", GAMMA_VC_DETAILED if detailed else 1.0)
        kw.setdefault("detailed_mods", detailed)
        return FsmWalking(gait, sensing=sensing, law=law, **kw)
    if name == "rw+outer":
        kw.setdefault("gamma_vc", GAMMA_VC_DETAILED if detailed else 1.0)
        kw.setdefault("detailed_mods", detailed)
        return OuterLoopWalking(gait, load_design(gain), sensing=sensing, law=law, **kw)
    if name == "rw+outer+re":
        kw.setdefault("gamma_vc", GAMMA_VC_DETAILED if detailed else 1.0)
        kw.setdefault("detailed_mods", detailed)
        return OuterLoopElevation(gait, load_design(gain), sensing=sensing, law=law, **kw)
    raise ValueError(f"unknown controller {name!r}: expected one of {', '.join(ALL_CONTROLLERS)}")



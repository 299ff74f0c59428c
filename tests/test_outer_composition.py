"""The outer loop is a wrapper over an inner controller (``controllers.outer.OuterLoop``), not a
subclass of it: the inner's capabilities are declared, the wrapper adds the outer loop's, and
with K = 0 the wrapper walks its inner bit for bit, whatever the inner is (rw, rw-clamped,
the whole fsm, the fsm restricted to RW and RE)."""

from __future__ import annotations

import numpy as np
import pytest

from robustwalk.controllers.baseline import Baseline
from robustwalk.controllers.interface import Capability
from robustwalk.controllers.outer import OuterLoop
from robustwalk.controllers.outer_design import OuterDesign
from robustwalk.controllers.outer_elevation import elevation_only_fsm
from robustwalk.controllers.registry import REGISTRY, make_controller
from robustwalk.gait import load_gait
from robustwalk.walkspec import WalkSpec, run_walk


@pytest.fixture(scope="module")
def gait():
    return load_gait()


def _inner(name, gait):
    return {"rw": lambda: make_controller("rw", gait),
            "rw-clamped": lambda: make_controller("rw-clamped", gait),
            "fsm": lambda: make_controller("fsm", gait),
            "fsm RW+RE": lambda: elevation_only_fsm(gait, gamma_vc=1.0)}[name]()


@pytest.mark.parametrize("inner", ["rw", "rw-clamped", "fsm", "fsm RW+RE"])
def test_with_zero_gain_the_wrapper_walks_its_inner_bit_for_bit(gait, zero_gain, inner):
    terrain = "random:9003:0.02:0.065"  # drops and rises: the fsm leaves RW on it
    spec = WalkSpec(model="design", terrain=terrain, steps=8)
    from robustwalk.gait.start import model_and_start
    from robustwalk.simulator import simulate

    def walk(ctrl):
        sim, start = model_and_start("design", gait, spec.ground())
        return simulate(sim, ctrl, start, terrain=spec.ground(), steps=spec.steps)

    alone = walk(_inner(inner, gait))
    wrapped_ctrl = OuterLoop(_inner(inner, gait), zero_gain)
    wrapped = walk(wrapped_ctrl)
    assert np.array_equal(alone.t, wrapped.t) and np.array_equal(alone.q, wrapped.q)
    assert np.array_equal(alone.u, wrapped.u) and alone.step_modes == wrapped.step_modes
    assert all(np.array_equal(u, np.zeros(2)) for u in wrapped_ctrl.applied)
    assert len(wrapped_ctrl.log) >= 1  # the sections were read all the same


def test_capabilities_are_declared_and_the_wrapper_adds_its_own(gait, zero_gain):
    rw, fsm = make_controller("rw", gait), make_controller("fsm", gait)
    assert rw.capabilities == {Capability.STEP_UPDATE}
    assert fsm.capabilities == {Capability.STEP_UPDATE, Capability.FSM}
    assert OuterLoop(fsm, zero_gain).capabilities == {Capability.STEP_UPDATE, Capability.FSM,
                                                      Capability.OUTER_LOOP}
    assert Capability.OUTER_LOOP in make_controller("rw+outer", gait).capabilities
    assert Capability.FSM in make_controller("rw+outer+re", gait).capabilities


def test_an_inner_without_a_step_update_is_refused(gait, zero_gain):
    with pytest.raises(ValueError, match="takes no step-to-step update"):
        OuterLoop(Baseline(gait), zero_gain)


def test_update_modes_keep_u_out_of_the_other_modes_steps(gait):
    """A loop over the fsm that acts in RW steps only: in a step of another mode (here SD, after
    the 20 cm drop) u = 0 is in force (and is the next section's v)."""
    spec = WalkSpec(model="design", terrain="course:stepdown20", steps=6, controller="fsm")
    from robustwalk.gait.start import model_and_start
    from robustwalk.simulator import simulate

    ctrl = OuterLoop(make_controller("fsm", gait), None, update_modes=("RW",))
    sim, start = model_and_start("design", gait, spec.ground())
    tr = simulate(sim, ctrl, start, terrain=spec.ground(), steps=spec.steps)
    modes = tr.step_modes
    assert "SD" in modes
    for k, u in enumerate(ctrl.applied[:len(modes)]):
        if modes[k] != "RW":
            assert np.array_equal(u, np.zeros(2)), (k, modes[k])


def test_the_registry_is_a_table_of_builders():
    assert set(REGISTRY) == {"baseline", "rw", "rw-clamped", "fsm", "rw+outer", "rw+outer+re",
                             "rw+outer+fsm"}
    assert [n for n, k in REGISTRY.items() if k.takes_gain] == ["rw+outer", "rw+outer+re",
                                                                "rw+outer+fsm"]
    assert [n for n, k in REGISTRY.items() if k.takes_thetas] == ["fsm", "rw+outer+fsm"]


def test_a_walk_spec_checks_every_field_once():
    with pytest.raises(ValueError, match="unknown model"):
        WalkSpec(model="toy")
    with pytest.raises(ValueError, match="unknown controller"):
        WalkSpec(controller="nope")
    with pytest.raises(ValueError, match="takes no gain"):
        WalkSpec(controller="rw", gain={"K": [[0.0]]})
    with pytest.raises(ValueError, match="takes no thetas"):
        WalkSpec(controller="rw", thetas="thesis")
    with pytest.raises(ValueError, match="dt or refine"):
        WalkSpec(dt=1e-4, refine=2)
    with pytest.raises(ValueError, match="steps"):
        WalkSpec(steps=0)
    with pytest.raises(ValueError, match="unknown terrain"):
        WalkSpec(terrain="bumpy")
    spec = WalkSpec(model="detailed", controller="rw+outer", refine=4)
    assert isinstance(spec.gain, OuterDesign)  # the design read once, when the spec is made
    assert spec.sim_options().substeps("detailed") == 4 * WalkSpec().options.substeps("detailed")


def test_walk_spec_runs_the_walk_it_describes(gait):
    a = run_walk(WalkSpec(model="design", controller="rw", terrain="step:-0.03", steps=4))
    b = run_walk(WalkSpec(model="design", controller="rw", terrain="step:-0.03", steps=4))
    assert a.trajectory.outcome == "completed" and a.trajectory.steps == 4
    assert np.array_equal(a.trajectory.q, b.trajectory.q)

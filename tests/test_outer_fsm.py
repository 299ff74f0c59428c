"""``rw+outer+fsm`` (``controllers.outer_fsm``): the outer loop around the whole fsm. With K = 0
it walks the fsm bit for bit on both models, whatever the update rule; each rule keeps u out of
the steps it names; the name is a registry entry that takes a design and a reflex set."""

from __future__ import annotations

import numpy as np
import pytest

from robustwalk.controllers.fsm_logic import Mode
from robustwalk.controllers.outer_fsm import REFLEX_STEP_MODES, UPDATE_RULES, outer_loop_fsm
from robustwalk.controllers.registry import REGISTRY, make_controller
from robustwalk.gait import load_gait
from robustwalk.walkspec import WalkSpec, run_walk


@pytest.fixture(scope="module")
def gait():
    return load_gait()


def _walk(model, controller, terrain, steps, **kw):
    return run_walk(WalkSpec(model=model, controller=controller, terrain=terrain, steps=steps,
                             **kw))


# a 20 cm drop (RW, SD, SD->RW) and a late trip over a 10 cm rise (RW, RC, SU) on the detailed
# model; on the design model rough ground on which the fsm enters SD
K0_CASES = [("design", "random:9003:0.02:0.065", 8), ("detailed", "course:stepdown20", 7),
            ("detailed", "course:stepup10_late", 6)]


@pytest.mark.parametrize("model,terrain,steps", K0_CASES)
def test_with_zero_gain_it_walks_the_fsm_bit_for_bit(zero_gain, model, terrain, steps):
    alone = _walk(model, "fsm", terrain, steps).trajectory
    assert set(alone.step_modes) & set(REFLEX_STEP_MODES)  # the case leaves RW
    for rule in UPDATE_RULES:
        done = _walk(model, "rw+outer+fsm", terrain, steps, gain=zero_gain,
                     controller_options={"rule": rule})
        tr = done.trajectory
        assert np.array_equal(alone.t, tr.t) and np.array_equal(alone.q, tr.q), rule
        assert np.array_equal(alone.u, tr.u) and alone.step_modes == tr.step_modes, rule
        assert all(not np.any(u) for u in done.controller.applied)


@pytest.mark.parametrize("rule", list(UPDATE_RULES))
def test_each_rule_keeps_u_out_of_the_steps_it_names(gait, rule):
    """The shipped design over the 20 cm drop (detailed model: RW, SD, SD->RW, RW): u = 0 in
    force in the reflex steps under "rw" and "rw-skip", and in the step after one under
    "rw-skip"; "every" updates some reflex step."""
    done = _walk("detailed", "rw+outer+fsm", "course:stepdown20", 7,
                 controller_options={"rule": rule})
    modes, applied = done.trajectory.step_modes, done.controller.applied
    assert Mode.SD in modes
    reflex = [k for k, m in enumerate(modes) if m in REFLEX_STEP_MODES]
    after = [k + 1 for k in reflex if k + 1 < len(modes) and modes[k + 1] not in
             REFLEX_STEP_MODES]
    if rule == "every":
        assert any(np.any(applied[k]) for k in reflex)
        return
    assert all(not np.any(applied[k]) for k in reflex)
    rw_steps = [k for k, m in enumerate(modes) if m == Mode.RW and k > 1 and k not in after]
    assert any(np.any(applied[k]) for k in rw_steps)  # the loop acts in RW steps
    if rule == "rw-skip":
        assert after and all(not np.any(applied[k]) for k in after)


def test_it_is_a_registry_entry_with_a_design_and_a_reflex_set(gait):
    kind = REGISTRY["rw+outer+fsm"]
    assert kind.takes_gain and kind.takes_thetas
    ctrl = make_controller("rw+outer+fsm", gait, model="detailed", thetas="thesis")
    assert ctrl.inner.thetas == "thesis" and ctrl.update_modes is None  # "every"
    assert outer_loop_fsm(gait, rule="rw").update_modes == {Mode.RW}
    with pytest.raises(ValueError, match="unknown update rule"):
        outer_loop_fsm(gait, rule="sometimes")


def test_gated_sends_small_height_changes_to_rw_and_keeps_the_rest():
    from robustwalk.controllers import fsm_logic as FL
    from robustwalk.controllers.fsm import gated

    floors = {Mode.SD: 0.08, Mode.SU: 0.08}
    sd = (FL.FsmState(Mode.SD), FL.Arc(Mode.RW, "impact", FL.SD_74, Mode.SD))
    state, arc = gated(*sd, -0.065, floors)
    assert state.mode == Mode.RW and arc.target == Mode.RW and "0.08" in arc.guard
    assert gated(*sd, -0.09, floors) == sd  # past the floor: the machine's own decision
    su = (FL.FsmState(Mode.SU), FL.Arc(Mode.RE, "impact", FL.SU_75, Mode.SU))
    assert gated(*su, 0.06, floors)[0].mode == Mode.RW
    assert gated(*su, 0.06, {Mode.SD: 0.08}) == su  # no floor on SU: Delta H, as Fig. 7.2
    rc = (FL.FsmState(Mode.RC), FL.Arc(Mode.RL, "impact", FL.RL_IMPACT, Mode.RC))
    assert gated(*rc, 0.0, floors) == rc  # a trip's recovery step is never gated


def test_reflex_from_takes_sd_and_su_only(gait):
    from robustwalk.controllers.fsm import FsmWalking

    with pytest.raises(ValueError, match="reflex_from takes SD and SU"):
        FsmWalking(gait, reflex_from={Mode.RC: 0.1})


def test_nu_after_widens_the_saturation_only_in_the_step_after_that_mode(gait):
    """H.5's remedy, "increase nu after a rapid elevation": with nu_after = {"RE": 1} the walk
    is rw+outer+re's bit for bit; with another factor the updates up to the elevation's step
    are the same, and the next step's is clipped at factor x nu (detailed model, a terrain
    with one RE)."""
    from robustwalk.controllers.outer import OuterLoop
    from robustwalk.controllers.outer_elevation import elevation_only_fsm

    terrain, steps = "random:9017:0.02:0.065", 10
    def walk(nu_after):
        def build(g, **kw):
            ctrl = make_controller("rw+outer+re", g, **kw)
            if nu_after is not None:
                ctrl.nu_after = nu_after
            return ctrl
        done = _walk("detailed", build, terrain, steps)
        return done.trajectory, done.controller

    plain, c0 = walk(None)
    same, c1 = walk({Mode.RE: 1.0})
    assert np.array_equal(plain.q, same.q) and np.array_equal(plain.u, same.u)
    # a factor below 1 narrows it (the shipped design's u after this RE is unsaturated)
    narrow, c3 = walk({Mode.RE: 0.01})
    assert c0.inner.elevations, "the terrain elevates"
    re_step = next(t["step"] for t in c0.inner.transitions if t["target"] == Mode.RE)
    nu = float(np.max(c0.nu))
    n = min(len(c0.applied), len(c3.applied))
    assert n > re_step + 1
    for k in range(re_step + 1):
        assert np.array_equal(c0.applied[k], c3.applied[k])
    assert all(np.all(np.abs(u) <= nu + 1e-12) for u in c0.applied)
    after = np.abs(c3.applied[re_step + 1])
    assert np.all(after <= 0.01 * nu + 1e-12)
    assert np.any(np.abs(c0.applied[re_step + 1]) > 0.01 * nu)  # so the factor acted
    with pytest.raises(ValueError, match="positive"):
        OuterLoop(elevation_only_fsm(gait), None, nu_after={Mode.RE: 0.0})

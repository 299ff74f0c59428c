"""The step-down controller Theta^SD (Sec. 5.2, (5.8)-(5.15)) and its design-model
optimisation (``robustwalk.reflexes.theta_sd``, package data ``robustwalk/data/step_down.json``)."""

import json

import numpy as np
import pytest

from robustwalk.controllers import outputs as O
from robustwalk.controllers.regular import RegularWalking
from robustwalk.controllers.elevation import GAMMA_LS_MLS
from robustwalk.controllers.outputs import ROW_MLS_SW
from robustwalk.controllers.step_down import (ALPHA_T_INDEX, RAISE_INDEX, STEP_DOWN_PATH,
                                              THETA_THESIS, BlindStepDown, StepDown,
                                              StepDownTransition, ThetaSD, load_theta,
                                              raised_swing_row, step_down_params,
                                              transition_params, transition_theta)
from robustwalk.gait import load_gait
from robustwalk.reflexes import surface
from robustwalk.reflexes import theta_sd as S
from robustwalk.gait.section import design_model
from robustwalk.simulator import DesignState, SimOptions, simulate
from robustwalk.terrain import flat


@pytest.fixture(scope="module")
def gait():
    return load_gait()


@pytest.fixture(scope="module")
def drop(gait):
    return S.drop(gait)


@pytest.fixture(scope="module")
def stored():
    with open(STEP_DOWN_PATH) as fh:
        return json.load(fh)


@pytest.fixture(scope="module")
def stored_drop(gait, stored):
    """x_s(t1) by the protocol the stored Theta^SD was optimised with."""
    return S.make_drop(gait, stored["settings"]["protocol"])


# --- Theta^SD ----------------------------------------------------------------------------------

def test_theta_has_the_seven_numbers_of_5_15():
    """(5.8): 4 torso coefficients (the 6 of a degree-5 row less its first and last) and the
    3 numbers of the virtual compliance (5.7); (5.15) as printed."""
    assert ALPHA_T_INDEX == (1, 2, 3, 4)
    assert THETA_THESIS.vector().tolist() == [0.1417, -0.2338, -0.7765, -0.0529, 2.1088,
                                              0.1297, 2.7028]
    th = ThetaSD.from_vector(THETA_THESIS.vector())
    assert th == THETA_THESIS and ThetaSD.from_dict(th.to_dict()) == th
    with pytest.raises(ValueError):
        ThetaSD((0.1, 0.2, 0.3), 1.0, 0.1, 2.7)
    with pytest.raises(AttributeError):
        th.k_vc = 3.0  # frozen


def test_with_rws_values_the_sd_controller_is_rw(gait):
    """The contract: Theta^SD = rw's values gives rw's params and, walked, rw's torques."""
    rw = RegularWalking(gait)
    sd = StepDown(gait, ThetaSD.of_gait(gait))
    assert sd.mode == "SD" and rw.mode == "RW"
    np.testing.assert_array_equal(sd.params, rw.params)
    runs = [simulate(design_model(), c, DesignState(np.array(gait.fixed_point)), terrain=flat(),
                     steps=2) for c in (rw, sd)]
    np.testing.assert_array_equal(runs[0].u, runs[1].u)
    np.testing.assert_array_equal(runs[0].q, runs[1].q)


def test_sd_changes_only_the_torso_middle_coefficients_and_the_compliance(gait):
    rw, sd = RegularWalking(gait), StepDown(gait, THETA_THESIS)
    diff = np.flatnonzero(sd.params != rw.params)
    torso = [O.K_ALPHA + 6 * 3 + k for k in ALPHA_T_INDEX]
    assert set(diff) <= set(torso) | {O.K_KVC, O.K_KVD, O.K_QVR}
    assert sd.alpha[3, 0] == rw.alpha[3, 0] and sd.alpha[3, 5] == rw.alpha[3, 5]


def test_the_blind_switch_walks_sd_only_after_a_drop(gait, drop):
    """On flat ground BlindStepDown is rw; after the 20 cm drop its step t1 is SD, switched in
    by the drop it estimates at the impact."""
    fixed = DesignState(np.array(gait.fixed_point))
    a = simulate(design_model(), BlindStepDown(gait, THETA_THESIS), fixed, terrain=flat(), steps=3)
    b = simulate(design_model(), RegularWalking(gait), fixed, terrain=flat(), steps=3)
    np.testing.assert_array_equal(a.u, b.u)
    assert set(a.step_modes) == {"RW"}
    c = BlindStepDown(gait, THETA_THESIS)
    tr = simulate(surface.reflex_model(), c, fixed, terrain=drop.terrain, steps=2,
                  options=surface.OPTIONS)
    assert tr.step_modes[:2] == ["RW", "SD"]
    assert c.estimates[1][1] == pytest.approx(S.H, abs=0.01)


# --- Sec. 5.3 (B) and (C) --------------------------------------------------------------------

def test_the_raised_swing_row_shortens_the_leg_by_the_drop(gait):
    """(B): at the raised coefficients the leg (2 l cos q_LS, 2 l = 1 m) is exactly the drop
    shorter; the first coefficient (the post-impact leg shape) and the last two (the landing)
    are rw's; no drop, no change."""
    row = np.array(gait.alpha, float).reshape(4, 6)[ROW_MLS_SW]
    for drop in (0.1, 0.2032):
        up = raised_swing_row(row, drop)
        k = list(RAISE_INDEX)
        np.testing.assert_allclose(np.cos(row[k] / GAMMA_LS_MLS) - np.cos(up[k] / GAMMA_LS_MLS),
                                   drop, atol=1e-12)
        assert np.all(up[k] > row[k])
        np.testing.assert_array_equal(np.delete(up, k), np.delete(row, k))
    np.testing.assert_array_equal(raised_swing_row(row, 0.0), row)
    np.testing.assert_array_equal(raised_swing_row(row, -0.1), row)
    assert step_down_params(THETA_THESIS, -0.2032).drop == pytest.approx(0.2032)
    assert step_down_params(THETA_THESIS, -0.04).drop == 0.0  # above -Delta H: no raise


def test_the_transition_leaves_like_sd_and_arrives_like_rw(gait):
    """(C): alpha_T,k weighs rw's value by k/5, so the first coefficients lean to SD's and the
    last to rw's; the compliance is halfway; with rw's values it is rw."""
    rw = ThetaSD.of_gait(gait)
    tr = transition_theta(gait, THETA_THESIS)
    w = np.array(ALPHA_T_INDEX) / 5.0
    np.testing.assert_allclose(tr.alpha_T, (1 - w) * np.array(THETA_THESIS.alpha_T)
                               + w * np.array(rw.alpha_T), atol=1e-14)
    np.testing.assert_allclose(tr.vector()[4:], 0.5 * (THETA_THESIS.vector()[4:]
                                                       + rw.vector()[4:]), atol=1e-14)
    assert transition_theta(gait, rw) == rw
    p = transition_params(gait, THETA_THESIS, -0.001)
    assert p.mode == "SD->RW" and p.drop == 0.0 and p.theta == tr
    c = StepDownTransition(gait, THETA_THESIS, height=-0.001)
    assert c.mode == "SD->RW"
    np.testing.assert_array_equal(c.alpha[3, list(ALPHA_T_INDEX)], tr.alpha_T)
    np.testing.assert_array_equal(c.alpha[:3], RegularWalking(gait).alpha[:3])


def test_step_down_with_a_drop_raises_only_the_swing_leg_shape_row(gait):
    sd, up = StepDown(gait, THETA_THESIS), StepDown(gait, THETA_THESIS, drop=0.2)
    diff = np.flatnonzero(up.params != sd.params)
    assert set(diff) == {O.K_ALPHA + 6 * ROW_MLS_SW + k for k in RAISE_INDEX}
    np.testing.assert_array_equal(up.alpha[ROW_MLS_SW],
                                  raised_swing_row(sd.alpha[ROW_MLS_SW], 0.2))
    sd.on_step(_reading(gait))  # the step's start restores the nominal (raised) rows
    up.on_step(_reading(gait))
    np.testing.assert_array_equal(up.alpha[ROW_MLS_SW],
                                  raised_swing_row(sd.alpha[ROW_MLS_SW], 0.2))


def _reading(gait):
    """A step's first reading with the legs straight (no 7.3 modification applies)."""
    from robustwalk.controllers.interface import Sensors

    return Sensors(t=0.0, q=np.zeros(13), dq=np.zeros(13), toe_switch=(True, False),
                   shin_switch=(False, False), stance="left", step=1, step_time=0.0)


def test_on_the_detailed_model_on_flat_ground_the_blind_switch_is_rw_bit_for_bit(gait):
    """No drop below -Delta H is seen on flat ground: BlindStepDown (with (B) and (C)) walks
    rw's torques and states exactly, step by step."""
    from robustwalk.controllers.registry import make_controller
    from robustwalk.controllers.regular import GAMMA_VC_DETAILED
    from robustwalk.gait.start import detailed_start
    from robustwalk.simulator import DetailedModel

    ground = flat()
    runs = []
    for c in (make_controller("rw", gait, model="detailed"),
              BlindStepDown(gait, THETA_THESIS, law="pd", gamma_vc=GAMMA_VC_DETAILED,
                            detailed_mods=True)):
        start, _ = detailed_start(gait, ground)
        runs.append(simulate(DetailedModel(), c, start, terrain=ground, steps=3))
    assert runs[0].outcome == runs[1].outcome == "completed"
    assert set(runs[1].step_modes) == {"RW"}
    np.testing.assert_array_equal(runs[0].u, runs[1].u)
    np.testing.assert_array_equal(runs[0].q, runs[1].q)


def test_from_the_detailed_models_landing_the_sd_step_is_walked_too(gait):
    """The protocol with x_s(t1) from the detailed model ((3.28) and the reflex rule's impact,
    as Sec. 6.2.1): the new stance toe on the lower tread, the spring free at the impact
    (a positive deflection rate), the SD step walked on S^H to its impact."""
    d = S.make_drop(gait, "detailed-landing")
    assert d.t1_state.anchor[1] == -0.20 and d.height == -0.20
    assert d.t1_state.x[6 + 2] > 0.0  # q_Bsp_st's rate (layout.S_BSP_ST)
    fig, tr = S.evaluate(gait, ThetaSD.of_gait(gait), d)
    assert fig["transient_samples"] >= 1 and tr.steps >= 0


# --- the stored optimum -------------------------------------------------------------------------

def test_the_stored_file_has_the_settings_and_the_figures(stored):
    assert stored["settings"]["H"] == -0.20 and stored["settings"]["mu_s"] == 0.5
    assert stored["settings"]["C"] == 200.0 and stored["settings"]["delta"] == 0.05
    assert stored["settings"]["gamma_qT_deg_s"] == 250.0
    assert [c["equation"] for c in stored["constraints"]] == ["(5.10)", "(5.11)", "(5.12)",
                                                              "(5.13)", "(5.14)", "ours",
                                                              "ours"]
    assert stored["feasible"] and all(c["met"] for c in stored["constraints"])
    assert stored["evaluations"] == sum(r["evaluations"] for r in stored["runs"])
    assert {r["start"] for r in stored["runs"]} == {"rw", "thesis"}
    for r in stored["runs"]:  # (5.7) a shock absorber
        assert r["theta"]["k_vc"] >= 0.0 and r["theta"]["k_vd"] >= 0.0


def test_the_stored_theta_re_evaluates_to_the_stored_figures(gait, stored_drop, stored):
    """Re-walked from the stored Theta^SD: the objective and every constraint as stored; the
    verdict (feasible or not) as stored."""
    assert stored["settings"]["protocol"] in S.PROTOCOLS
    assert stored["settings"]["landing_spring"] == "free"
    np.testing.assert_allclose(stored["t1"]["state"], stored_drop.t1_state.x, rtol=0, atol=1e-9)
    rep = S.report(gait, load_theta(), stored_drop)
    assert rep["feasible"] == stored["feasible"]
    assert rep["J_deg"] == pytest.approx(stored["objective"]["J_deg"], abs=1e-9)
    for got, want in zip(rep["constraints"], stored["constraints"]):
        assert got["name"] == want["name"]
        assert got["margin"] == pytest.approx(want["margin"], rel=1e-9, abs=1e-9)


@pytest.mark.slow
def test_re_running_the_optimisation_from_the_stored_start_heads_for_the_stored_result(
        gait, stored_drop, stored):
    """Held to what a budget-stopped search guarantees on any machine, not to its iterate
    (``reflexes.theta_search``, "Regeneration on another machine"): from the stored start,
    with the stored budget, COBYLA spends the budget and keeps a point better than the start
    whose J is within REGENERATED_J_RTOL of the stored optimum's, and which is feasible or
    near the infeasible stationary point that most last-bit-perturbed re-runs end at. It never
    converges from this start: it spends the budget, or (another BLAS kernel) its trust radius
    reaches TOL at that infeasible point."""
    from robustwalk.reflexes.theta_search import REGENERATED_J_RTOL, REGENERATED_MARGIN_FLOOR

    run = next(r for r in stored["runs"] if r["start"] == stored["start"])
    start = ThetaSD.from_dict(run["start_theta"])
    r = S.optimise_from(gait, start, maxfev=stored["maxfev_per_start"], d=stored_drop)
    assert not r["converged"] and r["evaluations"] <= stored["maxfev_per_start"]
    assert r["budget_spent"] or not r["feasible"]
    rep = S.report(gait, r["theta"], stored_drop)
    assert rep["J_deg"] == pytest.approx(stored["objective"]["J_deg"], rel=REGENERATED_J_RTOL)
    least = S.scaled_margins(rep["figures"]).min()
    assert least >= REGENERATED_MARGIN_FLOOR
    assert least > S.scaled_margins(S.report(gait, start, stored_drop)["figures"]).min()
    if rep["feasible"]:
        assert all(c["margin"] >= 0.0 for c in rep["constraints"])


def test_the_command_checks_the_stored_theta_and_refuses_a_bad_budget(capsys, stored):
    from robustwalk.reflexes.optimise_step_down import main

    assert main(["--check", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["feasible"] == stored["feasible"]
    assert out["protocol"] == stored["settings"]["protocol"]
    assert main(["--write", "--maxfev", "1"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "maxfev" in err
    assert main(["--check", "--protocol", "design"]) == 2  # --check uses the stored one
    assert capsys.readouterr().err.count("\n") == 1


def test_on_the_detailed_model_the_blind_20cm_step_down_needs_the_swing_raise(gait):
    """Sec. 5.3 on `course:stepdown20` (20.32 cm), walked blind with (5.15): without (B) the
    swing toe slides along the platform and the robot falls in the step after the drop; with
    (B) and (C) it walks SD, the transition and 5 rw steps more (the verdicts are the same at
    h/16, ``python -m studies.step_down_walks --factor 1,16``)."""
    from robustwalk.controllers.regular import GAMMA_VC_DETAILED
    from robustwalk.gait.start import detailed_start
    from robustwalk.simulator import DetailedModel
    from robustwalk.terrain import parse_terrain

    ground = parse_terrain("course:stepdown20")
    runs = {}
    for raise_swing in (False, True):
        c = BlindStepDown(gait, THETA_THESIS, law="pd", gamma_vc=GAMMA_VC_DETAILED,
                          detailed_mods=True, raise_swing=raise_swing)
        start, _ = detailed_start(gait, ground)
        runs[raise_swing] = (simulate(DetailedModel(), c, start, terrain=ground, steps=9), c)
    tr, c = runs[False]
    assert tr.outcome == "fell" and tr.step_modes[-1] == "SD"
    tr, c = runs[True]
    assert tr.outcome == "completed"
    k = tr.step_modes.index("SD")
    assert tr.step_modes[k:k + 3] == ["SD", "SD->RW", "RW"] and tr.steps - k >= 5
    assert c.estimates[k][1] == pytest.approx(-0.2032, abs=0.002)


@pytest.mark.slow
def test_the_blind_20cm_verdict_is_the_same_at_a_sixteenth_of_the_integration_step(gait):
    """The 20.32 cm walk with (5.15), (B) and (C) re-walked at h/16 (128 RK4 substeps per
    sample): the same verdict, modes and torso peak-to-peak of the SD step (within 0.1 deg)."""
    from robustwalk.controllers.regular import GAMMA_VC_DETAILED
    from robustwalk.gait.start import detailed_start
    from robustwalk.simulator import DetailedModel
    from robustwalk.terrain import parse_terrain

    ground = parse_terrain("course:stepdown20")
    runs = []
    for factor in (1, 16):
        c = BlindStepDown(gait, THETA_THESIS, law="pd", gamma_vc=GAMMA_VC_DETAILED,
                          detailed_mods=True)
        start, _ = detailed_start(gait, ground)
        opts = SimOptions(detailed_substeps=SimOptions().substeps("detailed") * factor)
        runs.append(simulate(DetailedModel(), c, start, terrain=ground, steps=9, options=opts))
    a, b = runs
    assert a.outcome == b.outcome == "completed" and a.step_modes == b.step_modes
    k = a.step_modes.index("SD")
    assert a.torso_p2p_deg()[k] == pytest.approx(b.torso_p2p_deg()[k], abs=0.1)

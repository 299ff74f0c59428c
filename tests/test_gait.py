"""The stored gait: a verified periodic orbit of the design model under ``rw``."""

import json

import numpy as np
import pytest

from lmi.cli import json_text
from robustwalk import layout as L
from robustwalk.gait import constraints as C
from robustwalk.gait import load_gait
from robustwalk.gait import section
from robustwalk.gait.__main__ import main as gait_main
from robustwalk.gait.metrics import orbit_figures


@pytest.fixture(scope="module")
def gait():
    return load_gait()


def test_stored_fixed_point_maps_to_itself(gait):
    z = section.section_of(gait.fixed_point)
    z1, tr = section.poincare(gait, z)
    assert np.max(np.abs(z1 - z)) < 1e-8
    # the section is post-impact: stance spring at rest
    assert gait.fixed_point[L.S_BSP_ST] == 0.0 and gait.fixed_point[6 + L.S_BSP_ST] == 0.0


def test_coefficients_are_impact_compatible(gait):
    g2 = section.compatible(gait, np.array(gait.fixed_point, float))
    assert g2.theta_plus == pytest.approx(gait.theta_plus, abs=1e-12)
    assert g2.theta_minus == pytest.approx(gait.theta_minus, abs=1e-12)
    assert np.allclose(g2.alpha[1:, :2], gait.alpha[1:, :2], atol=1e-12)


def test_jacobian_is_stable_and_insensitive_to_the_step(gait):
    z = section.section_of(gait.fixed_point)
    rho = []
    for h in (1e-5, 3e-5):
        J = section.map_jacobian(gait, z, h=h)
        rho.append(np.abs(np.linalg.eigvals(J)).max())
    assert max(rho) < 1.0
    assert abs(rho[0] - rho[1]) < 1e-3
    assert rho[0] == pytest.approx(gait.figures["spectral_radius"], abs=1e-3)


def test_stored_figures_and_constraints(gait):
    f = gait.figures
    for k in ("speed", "step_length", "period", "cost_of_transport", "eigenvalues",
              "spectral_radius", "fixed_point_residual"):
        assert k in f
    assert 0.9 <= f["speed"] <= 1.1
    assert f["speed"] == pytest.approx(f["step_length"] / f["period"], rel=1e-12)
    assert f["fixed_point_residual"] < 1e-8
    z = section.section_of(gait.fixed_point)
    _, tr = section.poincare(gait, z, record=True)
    fig = orbit_figures(gait, tr)
    assert fig["speed"] == pytest.approx(f["speed"], rel=1e-8)
    assert fig["max_friction_ratio"] <= C.FRICTION_LIMIT + 1e-6
    assert fig["min_normal_force"] >= C.MIN_NORMAL_FORCE
    assert fig["max_torque"] <= C.TORQUE_LIMIT + 1e-6
    assert fig["min_mid_step_clearance"] >= C.CLEARANCE - 1e-6
    assert fig["impulse"][1] > 0.0


def test_json_round_trip(gait, tmp_path):
    p = tmp_path / "g.json"
    p.write_text(json_text(gait.to_dict()))
    g2 = load_gait(p)
    assert np.array_equal(g2.alpha, gait.alpha) and np.array_equal(g2.fixed_point, gait.fixed_point)
    assert g2.theta_plus == gait.theta_plus and g2.vc == gait.vc


def test_newton_finds_the_fixed_point_from_a_perturbed_guess(gait):
    z = section.section_of(gait.fixed_point)
    dz = np.zeros_like(z)
    dz[[0, 4, 5, 9]] = (0.01, -0.01, 0.05, 0.1)
    # the coefficients follow z (impact-compatible), so the free parameters define the orbit
    z_star, res, _ = section.fixed_point(gait, z + dz)
    assert res < 1e-8
    assert np.allclose(z_star, z, atol=1e-6)


def test_check_cli(capsys):
    assert gait_main(["--check", "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    for k in ("spectral_radius", "eigenvalues", "speed", "step_length", "period",
              "fixed_point_residual"):
        assert k in r
    assert r["stable"] and r["constraints_satisfied"]
    assert gait_main(["--check", "--gait", "/nonexistent.json"]) == 2


def test_robustness_figures_walk_the_height_changes_and_count_a_fall(gait, monkeypatch):
    """The optimiser's robustness figure is the worst stance-toe |F_t/F_n| over the +/-2 cm
    walks from the orbit; a walk that falls (a 5 cm drop slips on the rigid design model)
    counts as FELL_FRICTION, above any limit."""
    from robustwalk.gait import robustness as Rb

    f = Rb.robustness_figures(gait, gait.fixed_point)
    walks = f["height_change_walks"]
    assert [w["height"] for w in walks] == list(Rb.ROBUSTNESS_HEIGHTS)
    assert all(w["outcome"] == "completed" for w in walks)
    assert f["height_change_friction"] == max(w["max_friction_ratio"] for w in walks)
    assert 0.0 < f["height_change_friction"] < C.HEIGHT_CHANGE_FRICTION
    monkeypatch.setattr(Rb, "ROBUSTNESS_HEIGHTS", (-0.05,))
    f = Rb.robustness_figures(gait, gait.fixed_point)
    assert f["height_change_walks"][0]["outcome"] == "fell"
    assert f["height_change_friction"] == Rb.FELL_FRICTION


def test_optimiser_constrains_the_spectral_radius_and_the_height_changes():
    names = [name for name, *_ in C.CONSTRAINTS]
    assert "spectral_radius" in names and "height_change_friction" in names
    figures = {"spectral_radius": 0.95, "height_change_friction": 0.5}
    m = {name: margin for name, margin, _ in C.CONSTRAINTS}
    assert m["spectral_radius"](figures) == pytest.approx(C.SPECTRAL_RADIUS_MAX - 0.95)
    assert m["height_change_friction"](figures) == pytest.approx(C.HEIGHT_CHANGE_FRICTION - 0.5)

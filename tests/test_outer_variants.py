"""Outer-loop variants (``poincare.variants``): the section, the outputs, the inputs moved and
the landing's estimate. Each with K = 0 walks as rw, bit for bit; a speed row with a known D
is what the regression returns; the landing's augmented map predicts what the fitted map does."""

import numpy as np
import pytest

from poincare.regression import FittedMap, fit
from poincare.rollouts import N_STATE, Dataset, section_reading
from poincare.variants import Variant, design_matrices, parse_outputs
from robustwalk.controllers.registry import make_controller
from robustwalk.controllers.outer import parse_design
from robustwalk.controllers.outer_section import section_state
from robustwalk.gait import load_gait
from robustwalk.gait.start import design_start, detailed_start
from robustwalk.simulator import DesignModel, DetailedModel, simulate
from robustwalk.terrain import parse_terrain

NU = np.radians(5.14)
TERRAIN = "step:-0.03"

#: (delay, inputs, landing): every combination the controller distinguishes
VARIANTS = [(0.15, [0, 1], False), (0.0, [0, 1], False), (0.15, [0, 1], True),
            (0.15, [1], False), (0.0, [1], False), (0.15, [1], True)]


@pytest.fixture(scope="module")
def gait():
    return load_gait()


def _walk(gait, model, ctrl, steps=4):
    ter = parse_terrain(TERRAIN)
    if model == "design":
        return simulate(DesignModel(), ctrl, design_start(gait, ter), terrain=ter, steps=steps)
    return simulate(DetailedModel(), ctrl, detailed_start(gait, ter)[0], terrain=ter, steps=steps)


@pytest.fixture(scope="module")
def reference(gait):
    """rw's walk per model, and its step-1 section reading at each delay (as x+*)."""
    cache = {}

    def get(model):
        if model not in cache:
            tr = _walk(gait, model, make_controller("rw", gait, model=model))
            cache[model] = (tr, {d: section_state(*section_reading(tr, 1, d)) for d in (0.0, 0.15)})
        return cache[model]
    return get


def _design(K, x_star, delay, inputs, landing):
    return {"K": np.asarray(K).tolist(), "nu_rad": float(NU), "inputs": list(inputs),
            "section": {"delay": delay, "x_star": np.asarray(x_star).tolist(),
                        "landing": landing}}


@pytest.mark.parametrize("model", ["design", "detailed"])
@pytest.mark.parametrize("delay, inputs, landing", VARIANTS)
def test_every_variant_with_zero_gain_is_rw_bit_for_bit(gait, reference, model, delay, inputs,
                                                       landing):
    ref, x_star = reference(model)
    K = np.zeros((len(inputs), N_STATE + landing))
    c = make_controller("rw+outer", gait, model=model,
                        gain=_design(K, x_star[delay], delay, inputs, landing))
    tr = _walk(gait, model, c)
    assert ref.outcome == tr.outcome == "completed"
    np.testing.assert_array_equal(tr.q, ref.q)
    np.testing.assert_array_equal(tr.dq, ref.dq)
    np.testing.assert_array_equal(tr.u, ref.u)
    assert len(c.log) >= 3 and all(np.array_equal(u, np.zeros(2)) for u in c.applied)


def test_landing_gain_reads_the_landing_that_begins_the_step_it_acts_in(gait, reference):
    """K only on the landing's column: u(k) = clip(K_w w(k)), w(k) the encoders' estimate at
    the start of the step u(k) acts in (-3 cm at the drop, 0 elsewhere); alpha^1 held at 0."""
    _, x_star = reference("design")
    K = np.zeros((1, N_STATE + 1))
    K[0, -1] = 1.0  # rad per m: -3 cm -> -0.03 rad, inside nu
    c = make_controller("rw+outer", gait, model="design",
                        gain=_design(K, x_star[0.15], 0.15, [1], True))
    _walk(gait, "design", c)
    for e in c.log:
        assert e["u"][0] == 0.0
        assert e["u"][1] == pytest.approx(e["w"], abs=1e-15)
    ws = [e["w"] for e in c.log]
    assert min(ws) == pytest.approx(-0.03, abs=0.005)  # the drop (design model: ~4 mm bias)
    assert sorted(ws)[1] > -0.01  # the other landings are flat


def test_parse_design_checks_the_variant_fields(reference):
    _, x_star = reference("design")
    ok = _design(np.zeros((1, N_STATE + 1)), x_star[0.15], 0.15, [1], True)
    d = parse_design(ok)
    assert d["inputs"] == [1] and d["landing"] is True and d["K"].shape == (1, N_STATE + 1)
    bad = [({"inputs": [1, 0]}, "inputs"), ({"inputs": [2]}, "inputs"),
           ({"K": np.zeros((2, N_STATE + 1)).tolist()}, "'K'"),
           ({"section": {**ok["section"], "landing": "yes"}}, "landing"),
           ({"section": {**ok["section"], "delay": 0.0}}, "landing")]
    for change, key in bad:
        with pytest.raises(ValueError, match=key):
            parse_design({**ok, **change})


def _synthetic(n=400, seed=3):
    """Rollout records whose step speed is exactly C xi + D u + E w + s*, small noise."""
    rng = np.random.default_rng(seed)
    xi, u, w = rng.normal(size=(n, N_STATE)), rng.uniform(-0.05, 0.05, (n, 2)), \
        rng.uniform(-0.02, 0.02, n)
    A = 0.5 * rng.normal(size=(N_STATE, N_STATE)) / np.sqrt(N_STATE)
    xi_next = xi @ A.T + u @ rng.normal(size=(2, N_STATE)) + np.outer(w, rng.normal(size=N_STATE))
    C, D, E = rng.normal(size=N_STATE) * 0.01, np.array([0.28, -0.11]), 1.7
    speed = 0.9 + xi @ C + u @ D + E * w + 1e-9 * rng.normal(size=n)
    data = Dataset(xi, u, w, xi_next, xi_next[:, 12] * -1.0, np.zeros((2, 12)), np.arange(n),
                   speed_u=speed)
    return data, C, D, E


def test_speed_row_with_a_known_D_is_what_the_regression_returns():
    data, C, D, E = _synthetic()
    f = fit(data, outputs=("eta", "speed"), weights=(1.0, 10.0))
    assert f.C.shape == (2, N_STATE) and f.D.shape == (2, 2) and f.E.shape == (2, 1)
    np.testing.assert_allclose(f.D[1], 10.0 * D, rtol=1e-6)
    np.testing.assert_allclose(f.E[1, 0], 10.0 * E, rtol=1e-6)
    np.testing.assert_allclose(f.C[1], 10.0 * C, atol=1e-6)
    np.testing.assert_array_equal(f.D[0], 0.0)  # eta is read before u(k) acts
    assert f.r2_outputs["speed"] > 0.999999
    only = fit(data, outputs=("speed",))
    np.testing.assert_allclose(only.D[0], D, rtol=1e-6)


def test_speed_row_without_speeds_is_refused():
    data, *_ = _synthetic()
    data.speed_u = None
    with pytest.raises(ValueError, match="speed"):
        fit(data, outputs=("eta", "speed"))


def test_landing_map_predicts_as_the_fitted_map_does():
    """zeta(k+1) = [A Bw; 0 0] zeta + [B; 0] u + [0; 1] w(k+1): its x part is the fitted map's
    A x + B u + Bw w(k), its last entry the new landing, and y keeps C x + D u + E w(k)."""
    rng = np.random.default_rng(0)
    n = 5
    f = FittedMap(rng.normal(size=(n, n)), rng.normal(size=(n, 2)), rng.normal(size=(n, 1)),
                  rng.normal(size=(2, n)), rng.normal(size=(2, 2)), rng.normal(size=(2, 1)),
                  np.zeros(n), np.ones(3), np.ones(n), 0.9, 0.1, 0.0, 10, 5,
                  state_labels=[f"x{i}" for i in range(n)])
    m = design_matrices(f, Variant(delay=0.15, inputs=(1,), landing=True))
    x, u, w, w_next = rng.normal(size=n), rng.normal(size=1), 0.02, -0.01
    zeta = np.append(x, w)
    nxt = m["A"] @ zeta + m["B"] @ u + m["Bw"][:, 0] * w_next
    np.testing.assert_allclose(nxt[:n], f.A @ x + f.B[:, 1] * u[0] + f.Bw[:, 0] * w)
    assert nxt[n] == w_next
    y = m["C"] @ zeta + m["D"] @ u + m["E"][:, 0] * w_next
    np.testing.assert_allclose(y, f.C @ x + f.D[:, 1] * u[0] + f.E[:, 0] * w)
    assert m["state_labels"][-1].startswith("w")


def test_variant_checks_and_outputs_text():
    assert parse_outputs("eta+speed", 10.0) == (("eta", "speed"), (1.0, 10.0))
    for bad in ("", "eta+eta", "torque"):
        with pytest.raises(ValueError):
            parse_outputs(bad)
    for kw in ({"delay": 0.0, "landing": True}, {"inputs": (1, 0)}, {"inputs": ()},
               {"outputs": ("eta",), "weights": (1.0, 2.0)}, {"delay": -0.1}):
        with pytest.raises(ValueError):
            Variant(**kw)

"""The power-method check of the Poincare map's dominant eigenvalue (poincare.decay)."""

import json

import numpy as np
import pytest

from poincare.decay import dominant_eigenvalue, section_etas
from robustwalk.gait import GAIT_PATH


def test_flat_decay_of_the_design_model_gives_the_gaits_dominant_eigenvalue():
    """Two different measurements of one map: the decay of a perturbation along simulated
    flat walks (1 ms controller, no linearisation) and the finite-difference Jacobian of the
    stored gait (``gait --check``); measured 0.876 against 0.870."""
    stored = json.loads(GAIT_PATH.read_text())
    reference = float(stored["spectral_radius"])
    measured = dominant_eigenvalue("design", walks=3, steps=14)
    assert measured["eigenvalue"] == pytest.approx(reference, abs=0.02)


def test_decay_estimate_is_exact_on_a_geometric_sequence():
    """D(k+2) = lambda^2 D(k) holds exactly for eta(k) = c_(k mod 2) + a lambda^k."""
    import poincare.decay as P

    k = np.arange(1, 17)
    eta = np.where(k % 2, 1.02, 0.99) + 0.1 * 0.7 ** k
    real = P.section_etas
    P.section_etas = lambda *a, **kw: eta
    try:
        assert P.dominant_eigenvalue("design", walks=2)["eigenvalue"] == pytest.approx(
            0.7, abs=1e-12
        )
    finally:
        P.section_etas = real


def test_an_unknown_model_is_refused():
    with pytest.raises(ValueError):
        section_etas("rigid", None)

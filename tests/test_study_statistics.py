"""The studies' statistics beyond one rate (``studies.statistics``): the exact McNemar test's
power, held to brute-force enumeration and hand-computed cases, and the mean first-passage
time's estimator, held to a synthetic geometric process with a known mean."""

import itertools
import math

import numpy as np
import pytest

from studies import statistics as S


def _enumerated_power(runs, p_ab, p_ba, alpha=0.05):
    """Every outcome of ``runs`` terrains (a fails only, b fails only, concordant), weighted
    by its probability, the test's decision taken by ``mcnemar_exact`` itself."""
    p_c = 1.0 - p_ab - p_ba
    power = 0.0
    for outcome in itertools.product((0, 1, 2), repeat=runs):
        b, c = outcome.count(0), outcome.count(1)
        w = p_ab ** b * p_ba ** c * p_c ** (runs - b - c)
        if S.mcnemar_exact(b, c) <= alpha:
            power += w
    return power


@pytest.mark.parametrize("runs, p_ab, p_ba", [(6, 0.3, 0.1), (8, 0.25, 0.05), (7, 0.5, 0.5),
                                              (9, 0.1, 0.1), (5, 0.6, 0.0)])
def test_power_is_the_enumerated_rejection_probability(runs, p_ab, p_ba):
    assert S.mcnemar_power(runs, p_ab, p_ba) == pytest.approx(
        _enumerated_power(runs, p_ab, p_ba), abs=1e-12)


def test_power_hand_computed_cases():
    # every terrain discordant one way: 5 give p = 2/32 > 0.05, 6 give 2/64 < 0.05
    assert S.mcnemar_power(5, 1.0, 0.0) == 0.0
    assert S.mcnemar_power(6, 1.0, 0.0) == pytest.approx(1.0, abs=1e-12)
    # 6 terrains, each discordant a's way with 1/2, else concordant: reject only if all 6 are
    assert S.mcnemar_power(6, 0.5, 0.0) == pytest.approx(0.5 ** 6, abs=1e-15)
    assert S.mcnemar_power(100, 0.0, 0.0) == 0.0


def test_rejection_bounds_are_the_exact_test():
    for d in range(0, 40):
        k = int(S.rejection_bounds([d], 0.05)[0])
        if k >= 0:
            assert S.mcnemar_exact(k, d - k) <= 0.05
        assert S.mcnemar_exact(k + 1, d - k - 1) > 0.05 or k + 1 > d // 2


def test_runs_for_power_reaches_it_and_one_doubling_less_does_not():
    n = S.runs_for_power(0.10, 0.03)
    assert S.mcnemar_power(n, 0.10, 0.03) >= 0.8
    assert S.mcnemar_power(n // 2, 0.10, 0.03) < 0.8
    assert S.runs_for_power(0.1, 0.1) is None


@pytest.mark.parametrize("bad", [(-1, 0.1, 0.1), (10, 0.7, 0.4), (10, -0.1, 0.1)])
def test_power_refuses_bad_input(bad):
    with pytest.raises(ValueError):
        S.mcnemar_power(*bad)


# -- mean first-passage time --------------------------------------------------------------------
def _geometric_walks(rng, p, walks, horizon):
    """Steps until a fall, each step failing with p, cut off at ``horizon`` steps."""
    t = rng.geometric(p, walks)
    return np.minimum(t, horizon), t <= horizon


def test_mfpt_of_a_synthetic_geometric_process():
    """MFPT 1/p = 50 steps, walks cut off at 120: the estimate is within 10 % of 50 and its
    interval covers 50; over 400 such studies the 95 % interval covers 50 in 93-97 %."""
    rng = np.random.default_rng(20261220)
    steps, fell = _geometric_walks(rng, 0.02, 2000, 120)
    est = S.first_passage(steps, fell)
    assert est["mfpt_steps"] == pytest.approx(50.0, rel=0.1)
    lo, hi = est["mfpt_interval"]
    assert lo < 50.0 < hi
    covered = 0
    for _ in range(400):
        e = S.first_passage(*_geometric_walks(rng, 0.02, 100, 120))
        covered += e["mfpt_interval"][0] <= 50.0 <= e["mfpt_interval"][1]
    assert 0.93 <= covered / 400 <= 0.97


def test_mfpt_counts_hand_computed():
    # falls after 3 and 5 steps, one walk cut off after 12: 2 falls in 20 steps
    est = S.first_passage([3, 5, 12], [True, True, False])
    assert (est["falls"], est["steps"]) == (2, 20)
    assert est["p_step"] == 0.1 and est["mfpt_steps"] == 10.0
    # no fall: the MFPT is at least the interval's lower end, with no upper end
    none = S.first_passage([30, 40], [False, False])
    assert none["mfpt_steps"] is None and none["mfpt_interval"][1] is None
    assert none["mfpt_interval"][0] == pytest.approx(1.0 / (1.0 - 0.025 ** (1 / 70)), rel=1e-9)


def test_mfpt_refuses_inconsistent_walks():
    with pytest.raises(ValueError):
        S.first_passage([0], [True])  # a fall takes at least one step
    with pytest.raises(ValueError):
        S.first_passage([3, 4], [True])
    assert math.isclose(S.first_passage([], [])["walks"], 0)


def test_relative_change_of_the_paired_failures():
    """The point estimate is the ratio of the two controllers' failures less 1, exactly; the
    interval holds it, narrows with the terrains, and is the same for the same seed. With no
    discordant terrain the two fail alike: every resampling gives 0."""
    from studies.statistics import relative_change

    r = relative_change(a_only=49, b_only=23, both=39, neither=189)
    assert r["change"] == pytest.approx(62 / 88 - 1)
    lo, hi = r["ci"]
    assert lo < r["change"] < hi < 0.0  # 49 / 23 on 300: fewer failures, not by chance
    assert relative_change(49, 23, 39, 189)["ci"] == r["ci"]
    wide = relative_change(a_only=5, b_only=2, both=4, neither=19)["ci"]
    assert wide[1] - wide[0] > hi - lo
    assert relative_change(0, 0, 10, 90)["ci"] == [0.0, 0.0]
    with pytest.raises(ValueError, match="failure of a"):
        relative_change(0, 3, 0, 10)

"""The statistics of failure rates the studies report: the Wilson score interval of one
controller's rate, the exact McNemar test of two controllers walked on the same terrains (and
every pair of a study's, :func:`paired`) with its power, the relative change of the failures
with its interval, and the mean first-passage time."""
from __future__ import annotations
from robustwalk.simulator.outcomes import Outcome

import math

import numpy as np

#: z of the two-sided 95 % normal quantile, for the Wilson interval
Z95 = 1.959963984540054


def wilson_interval(failures: int, runs: int, z: float = Z95) -> list[float] | None:
    """Wilson score interval of a binomial proportion ``failures / runs`` (None for no runs):
    ``(p + z^2/2n -/+ z sqrt(p(1-p)/n + z^2/4n^2)) / (1 + z^2/n)``."""
    if runs <= 0:
        return None
    p = failures / runs
    z2 = z * z
    centre = p + z2 / (2 * runs)
    half = z * math.sqrt(p * (1 - p) / runs + z2 / (4 * runs * runs))
    scale = 1 + z2 / runs
    return [max(0.0, (centre - half) / scale), min(1.0, (centre + half) / scale)]


def mcnemar_exact(b: int, c: int) -> float:
    """Two-sided p-value of the exact McNemar test on the discordant pairs of a paired
    comparison: ``b`` terrains on which the first controller fails and the second survives,
    ``c`` the other way round. Under the null hypothesis (same failure probability) each
    discordant pair goes either way with probability 1/2, so the p-value is that of the
    two-sided binomial test of b successes in b + c trials at 1/2 (``scipy.stats.binomtest``);
    1 with no discordant pair. Example: b = 7, c = 1 gives 2 (1 + 8) / 2^8 = 0.0703125."""
    if b < 0 or c < 0:
        raise ValueError(f"discordant counts must be >= 0, got {b}, {c}")
    if b + c == 0:
        return 1.0
    from scipy.stats import binomtest

    return float(min(1.0, binomtest(int(b), int(b + c), 0.5).pvalue))


def rejection_bounds(d, alpha: float):
    """For each count ``d`` of discordant pairs, the largest k with 2 P(B <= k) <= alpha,
    B ~ Binomial(d, 1/2): the exact two-sided McNemar test at level ``alpha`` rejects when the
    smaller of the two counts is at most k (-1: it cannot reject)."""
    import numpy as np
    from scipy.stats import binom

    d = np.asarray(d, int)
    k = binom.ppf(alpha / 2, d, 0.5)  # the smallest k with P(B <= k) >= alpha / 2
    return np.where(binom.cdf(k, d, 0.5) <= alpha / 2, k, k - 1).astype(int)


def mcnemar_power(runs: int, p_ab: float, p_ba: float, alpha: float = 0.05) -> float:
    """Power of the exact McNemar test (:func:`mcnemar_exact`) at level ``alpha`` on ``runs``
    paired terrains when a terrain is discordant one way (the first controller fails, the
    second survives) with probability ``p_ab`` and the other way with ``p_ba``: the number of
    discordant terrains d is Binomial(runs, p_ab + p_ba), and given d the first count is
    Binomial(d, p_ab / (p_ab + p_ba)); the power sums P(d) P(reject | d) over d (exact, no
    normal approximation). Example: every terrain discordant one way (p_ab = 1) gives 0 at
    5 runs (p = 2/32 > 0.05) and 1 at 6 (p = 2/64)."""
    import numpy as np
    from scipy.stats import binom

    if not (isinstance(runs, (int, np.integer)) and runs >= 0):
        raise ValueError(f"runs must be a non-negative integer, got {runs!r}")
    if not (0.0 <= p_ab <= 1.0 and 0.0 <= p_ba <= 1.0 and p_ab + p_ba <= 1.0):
        raise ValueError(f"p_ab, p_ba must be probabilities with p_ab + p_ba <= 1, got "
                         f"{p_ab}, {p_ba}")
    if not 0.0 < alpha < 1.0:
        raise ValueError(f"alpha must be in (0, 1), got {alpha}")
    q = p_ab + p_ba
    if q == 0.0:
        return 0.0
    share = p_ab / q
    d = np.arange(runs + 1)
    k = rejection_bounds(d, alpha)
    given_d = np.where(k >= 0, binom.cdf(k, d, share) + binom.sf(d - k - 1, d, share), 0.0)
    return float(min(1.0, np.sum(binom.pmf(d, runs, q) * given_d)))


def runs_for_power(p_ab: float, p_ba: float, power: float = 0.8, alpha: float = 0.05,
                   max_runs: int = 100_000) -> int | None:
    """Paired terrains at which :func:`mcnemar_power` reaches ``power`` (None if not within
    ``max_runs``, or the two rates are equal): the count bisection finds between the last
    doubling below and the first above. The test being discrete, the power wobbles by a few
    per cent from one count to the next, so a count a little smaller may reach it too."""
    if p_ab == p_ba:
        return None
    lo, hi = 0, 1
    while mcnemar_power(hi, p_ab, p_ba, alpha) < power:
        lo, hi = hi, 2 * hi
        if hi > max_runs:
            return None
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if mcnemar_power(mid, p_ab, p_ba, alpha) >= power:
            hi = mid
        else:
            lo = mid
    return hi


def first_passage(steps, fell, confidence: float = 0.95) -> dict:
    """Mean first-passage time (Byl and Tedrake 2009) from walks on long rough ground, each
    ending in a fall or cut off (censored) when its ground ran out.

    Model: a metastable walker fails on each step with the same probability p, so the steps
    until a fall are geometric with mean 1/p. A walk that fell on its n-th step contributes n
    trials and one failure, a censored walk of n steps n trials and none; the likelihood is
    p^F (1 - p)^(S - F) with F falls in S steps, so the estimate is p = F / S and the MFPT
    S / F steps. Interval: Clopper-Pearson on F of S trials (exact for the binomial that has
    this likelihood), inverted; with F = 0 the MFPT's upper end is infinite (None).

    ``steps`` (ints >= 1 for a fall, >= 0 censored) and ``fell`` (bools), one per walk."""
    from scipy.stats import beta

    steps = [int(n) for n in steps]
    fell = [bool(f) for f in fell]
    if len(steps) != len(fell):
        raise ValueError("steps and fell must have one entry per walk")
    if any(n < 0 for n in steps) or any(f and n < 1 for n, f in zip(steps, fell)):
        raise ValueError("steps must be >= 0, and >= 1 for a walk that fell")
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must be in (0, 1), got {confidence}")
    total, falls = sum(steps), sum(fell)
    out = {"walks": len(steps), "steps": total, "falls": falls, "confidence": confidence}
    if total == 0:
        return {**out, "p_step": None, "p_step_interval": None, "mfpt_steps": None,
                "mfpt_interval": None}
    a = 1.0 - confidence
    p_lo = 0.0 if falls == 0 else float(beta.ppf(a / 2, falls, total - falls + 1))
    p_hi = 1.0 if falls == total else float(beta.ppf(1 - a / 2, falls + 1, total - falls))
    p = falls / total
    return {**out, "p_step": p, "p_step_interval": [p_lo, p_hi],
            "mfpt_steps": (total / falls) if falls else None,
            "mfpt_interval": [1.0 / p_hi, (1.0 / p_lo) if p_lo > 0.0 else None]}


def relative_change(a_only: int, b_only: int, both: int, neither: int,
                    draws: int = 20000, seed: int = 0, confidence: float = 0.95) -> dict:
    """How much fewer (or more) failures b has than a on the same terrains, from the paired
    table: ``change`` = F_b / F_a - 1 with F_a = a_only + both, F_b = b_only + both (-0.3:
    30 % fewer), and its percentile interval from ``draws`` multinomial resamplings of the
    terrains' four cells (seeded; a resampling with F_a = 0 is left out)."""
    cells = np.array([a_only, b_only, both, neither], float)
    n = int(cells.sum())
    if n == 0 or a_only + both == 0:
        raise ValueError("a relative change needs a failure of a")
    rng = np.random.default_rng(seed)
    sample = rng.multinomial(n, cells / n, size=draws)
    fa, fb = sample[:, 0] + sample[:, 2], sample[:, 1] + sample[:, 2]
    ratio = fb[fa > 0] / fa[fa > 0] - 1.0
    tail = 50.0 * (1.0 - confidence)
    lo, hi = np.percentile(ratio, [tail, 100.0 - tail])
    return {"change": (b_only + both) / (a_only + both) - 1.0, "ci": [float(lo), float(hi)],
            "terrains": n, "draws": draws, "seed": seed}


def paired(records: list[dict], controllers: list[str]) -> list[dict]:
    """For each pair (a, b) of ``controllers`` (in the order given), over the terrains both
    walked (``records``: dicts with ``controller``, ``terrain_seed`` and ``outcome``): the
    discordant counts (``a_fails_b_survives``, ``b_fails_a_survives``), the concordant ones,
    the exact McNemar p-value (:func:`mcnemar_exact`), and the test's power at 5 % if the true
    discordance rates were the observed ones (:func:`mcnemar_power`), with the terrains that
    would give it 80 %
    (:func:`runs_for_power`; None for equal rates)."""
    fell = {(r["controller"], r["terrain_seed"]): r["outcome"] != Outcome.COMPLETED
            for r in records}
    out = []
    for i, a in enumerate(controllers):
        for b in controllers[i + 1:]:
            seeds = sorted({s for (c, s) in fell if c == a} & {s for (c, s) in fell if c == b})
            ab = sum(fell[(a, s)] and not fell[(b, s)] for s in seeds)
            ba = sum(fell[(b, s)] and not fell[(a, s)] for s in seeds)
            both = sum(fell[(a, s)] and fell[(b, s)] for s in seeds)
            n = len(seeds)
            rates = (ab / n, ba / n) if n else (0.0, 0.0)
            out.append({"a": a, "b": b, "terrains": n, "a_fails_b_survives": ab,
                        "b_fails_a_survives": ba, "both_fail": both,
                        "both_survive": n - ab - ba - both,
                        "mcnemar_exact_p": mcnemar_exact(ab, ba),
                        "power_at_observed": mcnemar_power(n, *rates) if n else None,
                        "terrains_for_80pct_power": runs_for_power(*rates) if n else None})
    return out


def paired_sentence(p: dict, alpha: float = 0.05) -> str:
    """One entry of :func:`paired` in words, with its counts: on how many terrains each
    controller failed where the other did not, on how many both or neither failed, what the
    exact McNemar test says at level ``alpha``, and how likely a study this size was to find
    a difference as large as the one seen."""
    a, b, n = p["a"], p["b"], p["terrains"]
    ab, ba = p["a_fails_b_survives"], p["b_fails_a_survives"]
    counts = (f"on the same {n} terrain{'s' if n != 1 else ''}, {a} failed where {b} did not "
              f"on {ab}, {b} where {a} did not on {ba}, both failed on {p['both_fail']} and "
              f"neither on {p['both_survive']}")
    if ab + ba == 0:
        return f"paired: {counts}; no terrain tells them apart (exact McNemar p = 1)."
    pv = p["mcnemar_exact_p"]
    if pv < alpha:
        verdict = (f"{b if ab > ba else a} fails less often (exact McNemar p = {pv:.2g}, "
                   f"below {alpha:g})")
    else:
        verdict = (f"no significant difference at the {100 * alpha:g} % level (exact McNemar "
                   f"p = {pv:.2g})")
    power, need = p.get("power_at_observed"), p.get("terrains_for_80pct_power")
    chance = ""
    if power is not None and ab != ba:
        chance = (f"; were the observed rates the true ones, {n} terrains would find the "
                  f"difference with probability {100 * power:.0f} %")
        if need is not None and power < 0.8:
            chance += f", {need} would find it with 80 %"
    return f"paired: {counts}; {verdict}{chance}."

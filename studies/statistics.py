"""The statistics of failure rates the studies report: the Wilson score interval of one
controller's rate and the exact McNemar test of two controllers walked on the same terrains."""
from __future__ import annotations

import math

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

"""A 95 % bootstrap confidence interval of a reach rate over training seeds and test poses.

A row's rate is the mean over its training seeds of the fraction of test poses each reached. Both are samples:
another seed trains another policy, another draw of poses tests it on others. The stratified bootstrap (as
rliable reports, Agarwal et al. 2021) resamples both: the seeds with replacement, then each drawn seed's poses
with replacement. A pose is reached or not, so resampling a seed's ``n`` poses is a binomial draw of ``n`` at
its own rate: the counts are all it needs.
"""
from __future__ import annotations

import numpy as np

from mirrorlab.core.errors import MirrorlabError

BOOTSTRAP_DRAWS = 10_000
"""resamples of the seeds and poses: the interval's ends move by about 0.1 point between generators"""


def bootstrap_interval(counts: list[tuple[int, int]], level: float = 0.95, draws: int = BOOTSTRAP_DRAWS,
                       seed: int = 0) -> tuple[float, float]:
    """(low, high): the ``level`` percentile interval of the mean reach rate, from ``counts`` = one
    (reached, attempted) pair per training seed, by resampling seeds and each seed's poses ``draws`` times.

    One seed gives the poses' interval alone (the seeds' spread cannot be seen from one)."""
    if not counts:
        raise MirrorlabError("bootstrap_interval needs the counts of at least one training seed")
    reached = np.array([r for r, _ in counts], dtype=np.int64)
    attempted = np.array([a for _, a in counts], dtype=np.int64)
    if (attempted < 1).any() or (reached < 0).any() or (reached > attempted).any():
        raise MirrorlabError(f"bootstrap_interval: each count is (reached, attempted) with 0 <= reached <= "
                             f"attempted and attempted >= 1 (got {counts})")
    rng = np.random.default_rng(seed)
    picked = rng.integers(len(counts), size=(draws, len(counts)))  # (draws, seeds): the seeds drawn
    rates = rng.binomial(attempted[picked], reached[picked] / attempted[picked]) / attempted[picked]
    low, high = np.quantile(rates.mean(axis=1), [(1 - level) / 2, (1 + level) / 2])
    return float(low), float(high)

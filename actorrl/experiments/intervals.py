"""Confidence intervals that stay inside the range of the quantity they cover.

:func:`bootstrap_mean` gives the seeded percentile-bootstrap interval of a mean over
seeds: every resampled mean is an average of observed values, so the interval lies within
``[min, max]`` of the data (a count's interval is never below 0). :func:`wilson` gives
the Wilson score interval of a proportion, which lies within ``[0, 1]``.
"""

from __future__ import annotations

from dataclasses import dataclass
from statistics import NormalDist

import numpy as np

LEVEL = 0.95
"""The confidence level of every interval in the figures."""

RESAMPLES = 10_000
"""Bootstrap resamples per interval."""

SEED = 0
"""Seed of the bootstrap's generator: the same data always get the same interval."""


@dataclass(frozen=True)
class Interval:
    """A point estimate with its interval ``[low, high]`` (arrays for curves;
    ``low`` and ``high`` are ``None`` when there is a single observation)."""

    estimate: np.ndarray
    low: np.ndarray | None
    high: np.ndarray | None


def bootstrap_mean(
    values: np.ndarray, *, resamples: int = RESAMPLES, seed: int = SEED, level: float = LEVEL
) -> Interval:
    """The mean of ``values`` over its first axis (the seeds) and its percentile-bootstrap
    interval at ``level``, pointwise for each remaining index (a curve's checkpoints).

    The ``n`` rows are resampled with replacement ``resamples`` times, as multinomial
    counts (one draw per resample, shared by every column, so a curve's interval comes
    from whole resampled runs); the interval is the ``(1 - level) / 2`` and
    ``(1 + level) / 2`` quantiles of the resampled means. One row: no interval.
    """
    x = np.asarray(values, dtype=float)
    if x.ndim == 0 or x.shape[0] == 0:
        raise ValueError("bootstrap_mean needs at least one value along the first axis")
    if not 0.0 < level < 1.0:
        raise ValueError(f"level must lie strictly between 0 and 1, got {level}")
    if resamples < 1:
        raise ValueError(f"resamples must be >= 1, got {resamples}")
    n = x.shape[0]
    mean = x.mean(axis=0)
    if n == 1:
        return Interval(mean, None, None)
    rng = np.random.default_rng(seed)
    counts = rng.multinomial(n, np.full(n, 1.0 / n), size=resamples)  # (resamples, n)
    flat = x.reshape(n, -1)
    means = counts @ flat / n  # (resamples, columns)
    tail = (1.0 - level) / 2.0
    low, high = np.quantile(means, [tail, 1.0 - tail], axis=0)
    # the quantiles are averages of data, so these clips only remove rounding (1 ulp)
    low = np.clip(low, flat.min(axis=0), flat.max(axis=0))
    high = np.clip(high, flat.min(axis=0), flat.max(axis=0))
    shape = x.shape[1:]
    return Interval(mean, low.reshape(shape), high.reshape(shape))


def wilson(successes: np.ndarray, trials: np.ndarray, *, level: float = LEVEL) -> Interval:
    """The proportion ``successes / trials`` and its Wilson score interval at ``level``,
    elementwise; ``trials`` must be positive and ``0 <= successes <= trials``."""
    k = np.asarray(successes, dtype=float)
    n = np.asarray(trials, dtype=float)
    if np.any(n <= 0):
        raise ValueError("wilson needs a positive number of trials")
    if np.any(k < 0) or np.any(k > n):
        raise ValueError("wilson needs 0 <= successes <= trials")
    if not 0.0 < level < 1.0:
        raise ValueError(f"level must lie strictly between 0 and 1, got {level}")
    z = NormalDist().inv_cdf((1.0 + level) / 2.0)
    z2 = z**2
    p = k / n
    centre = (p + z2 / (2 * n)) / (1 + z2 / n)
    half = z / (1 + z2 / n) * np.sqrt(p * (1 - p) / n + z2 / (4 * n**2))
    # the interval contains p and lies in [0, 1]: the bounds only remove rounding
    low = np.clip(np.minimum(centre - half, p), 0.0, 1.0)
    high = np.clip(np.maximum(centre + half, p), 0.0, 1.0)
    return Interval(p, low, high)

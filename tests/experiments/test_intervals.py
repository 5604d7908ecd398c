"""The figures' intervals: the seeded percentile bootstrap and the Wilson score interval."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy import stats

from actorrl.experiments.intervals import bootstrap_mean, wilson
from actorrl.experiments.summary import mean_ci


def exact_bootstrap_quantile(values: list[float], q: float) -> float:
    """The ``q`` quantile of the exact bootstrap distribution of the mean, by enumerating
    every multiset of ``n`` draws with its multinomial probability."""
    n = len(values)
    atoms: dict[float, float] = {}
    for counts in itertools.product(range(n + 1), repeat=n):
        if sum(counts) != n:
            continue
        probability = math.factorial(n) / math.prod(math.factorial(c) for c in counts) / n**n
        mean = sum(c * v for c, v in zip(counts, values, strict=True)) / n
        atoms[mean] = atoms.get(mean, 0.0) + probability
    cumulative = 0.0
    for mean in sorted(atoms):
        cumulative += atoms[mean]
        if cumulative >= q:
            return mean
    return max(atoms)


def test_bootstrap_matches_the_exact_bootstrap_distribution() -> None:
    values = [0.0, 1.0, 2.0, 3.5, 10.0]
    interval = bootstrap_mean(np.array(values))
    assert interval.estimate == pytest.approx(np.mean(values))
    # 10,000 resamples: the quantiles lie within the exact distribution's 2%..3% and
    # 97%..98% quantiles
    assert exact_bootstrap_quantile(values, 0.02) <= interval.low
    assert interval.low <= exact_bootstrap_quantile(values, 0.03)
    assert exact_bootstrap_quantile(values, 0.97) <= interval.high
    assert interval.high <= exact_bootstrap_quantile(values, 0.98)


def test_bootstrap_agrees_with_scipy_percentile_bootstrap() -> None:
    data = np.random.default_rng(3).normal(10.0, 2.0, size=25)
    ours = bootstrap_mean(data)
    theirs = stats.bootstrap((data,), np.mean, method="percentile", n_resamples=20_000,
                             random_state=np.random.default_rng(4)).confidence_interval
    width = theirs.high - theirs.low
    assert ours.low == pytest.approx(theirs.low, abs=0.05 * width)
    assert ours.high == pytest.approx(theirs.high, abs=0.05 * width)


def test_a_count_interval_stays_above_zero_where_the_t_interval_does_not() -> None:
    counts = [0.0, 0.0, 0.0, 10.0]
    mean, half = mean_ci(counts)
    assert mean - half < 0  # the old bars: below zero
    interval = bootstrap_mean(np.array(counts))
    assert interval.low == 0.0 and interval.high == 7.5 and interval.estimate == 2.5


def test_bootstrap_is_pointwise_over_curves_and_seeded() -> None:
    curves = np.random.default_rng(0).exponential(size=(7, 30)).cumsum(axis=1)
    interval = bootstrap_mean(curves)
    assert interval.low.shape == interval.high.shape == (30,)
    np.testing.assert_allclose(interval.estimate, curves.mean(axis=0))
    column = bootstrap_mean(curves[:, 11])
    assert interval.low[11] == pytest.approx(column.low, rel=1e-12)
    assert interval.high[11] == pytest.approx(column.high, rel=1e-12)
    again = bootstrap_mean(curves)
    assert np.array_equal(again.low, interval.low) and np.array_equal(again.high, interval.high)
    other = bootstrap_mean(curves, seed=1)
    assert not np.array_equal(other.low, interval.low)


def test_one_seed_has_no_interval() -> None:
    interval = bootstrap_mean(np.array([[1.0, 2.0]]))
    assert interval.low is None and interval.high is None
    np.testing.assert_array_equal(interval.estimate, [1.0, 2.0])


def test_bootstrap_rejects_bad_arguments() -> None:
    with pytest.raises(ValueError, match="at least one value"):
        bootstrap_mean(np.array([]))
    with pytest.raises(ValueError, match="level must lie strictly between 0 and 1"):
        bootstrap_mean(np.array([1.0, 2.0]), level=95)
    with pytest.raises(ValueError, match="resamples must be >= 1"):
        bootstrap_mean(np.array([1.0, 2.0]), resamples=0)


@settings(max_examples=60, deadline=None)
@given(arrays(np.float64, st.integers(2, 12),
              elements=st.floats(-1e6, 1e6, allow_nan=False, allow_infinity=False)))
def test_bootstrap_interval_lies_within_the_data(values: np.ndarray) -> None:
    interval = bootstrap_mean(values, resamples=500)
    assert values.min() <= interval.low <= interval.high <= values.max()


@pytest.mark.parametrize(("k", "n"), [(0, 10), (1, 10), (5, 10), (10, 10), (37, 1600),
                                      (799_000, 800_000)])
def test_wilson_matches_scipy(k: int, n: int) -> None:
    ours = wilson(np.array(k), np.array(n))
    theirs = stats.binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
    assert ours.estimate == k / n
    assert float(ours.low) == pytest.approx(theirs.low, abs=1e-12)
    assert float(ours.high) == pytest.approx(theirs.high, abs=1e-12)


@settings(max_examples=100, deadline=None)
@given(st.integers(1, 10**7).flatmap(lambda n: st.tuples(st.integers(0, n), st.just(n))))
def test_wilson_lies_in_the_unit_interval(pair: tuple[int, int]) -> None:
    k, n = pair
    interval = wilson(np.array(k), np.array(n))
    assert 0.0 <= interval.low <= interval.estimate <= interval.high <= 1.0


def test_wilson_rejects_bad_counts() -> None:
    with pytest.raises(ValueError, match="positive number of trials"):
        wilson(np.array([1]), np.array([0]))
    with pytest.raises(ValueError, match="0 <= successes <= trials"):
        wilson(np.array([3]), np.array([2]))

"""Confidence radii of Algorithm 2, term by term."""

from __future__ import annotations

import math

import numpy as np
import pytest

from actorrl.learn.bounds import confidence_bounds
from actorrl.learn.synchronize import synchronize


def test_radii_match_algorithm_2():
    rng = np.random.default_rng(3)
    counts = rng.integers(0, 9, size=(4, 3, 4))
    counts[1, 2] = 0  # an unvisited pair uses max(1, N) = 1
    reward_sums = rng.uniform(0, 1, size=(4, 3)) * counts.sum(axis=2)
    agents, total = 4, int(counts.sum())
    p_hat, r_tilde, d, eps = confidence_bounds(counts, reward_sums, agents, float(total))
    t = total / agents
    for s in range(4):
        for a in range(3):
            n = max(1, counts[s, a].sum())
            np.testing.assert_allclose(p_hat[s, a], counts[s, a] / n)
            assert r_tilde[s, a] == pytest.approx(
                reward_sums[s, a] / n + math.sqrt(7 * math.log(2 * agents * 4 * 3 * t) / (2 * n))
            )
            assert d[s, a] == pytest.approx(math.sqrt(14 * 4 * math.log(2 * agents * 3 * t) / n))
    assert eps == pytest.approx(1 / math.sqrt(agents * t))
    np.testing.assert_array_equal(p_hat[1, 2], 0.0)


def test_time_is_at_least_one_before_any_sample():
    counts = np.zeros((2, 2, 2), dtype=np.int64)
    _, r_tilde, d, eps = confidence_bounds(counts, np.zeros((2, 2)), 8, 0.0)
    assert eps == pytest.approx(1 / math.sqrt(8))
    np.testing.assert_allclose(r_tilde, math.sqrt(7 * math.log(2 * 8 * 4) / 2))
    np.testing.assert_allclose(d, math.sqrt(14 * 2 * math.log(2 * 8 * 2)))


def test_synchronize_prefers_the_pair_with_higher_reward_once_well_sampled():
    counts = np.zeros((1, 2, 1), dtype=np.int64)
    counts[0, :, 0] = 10_000
    reward_sums = np.array([[1_000.0, 9_000.0]])
    policy, iterations = synchronize(counts, reward_sums, 1, 20_000.0, 1000)
    assert iterations > 0
    assert policy[0] == 1

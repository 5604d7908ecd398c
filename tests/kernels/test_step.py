"""Sampling tables, environment steps and step durations."""

from __future__ import annotations

import numba as nb
import numpy as np
import pytest

from actorrl.kernels.step import (
    EXPONENTIAL,
    LOGNORMAL,
    draw_step,
    initial_state,
    sampling_table,
    step_duration,
)


def test_sampling_table_never_lands_on_zero_probability_states():
    p = np.array([0.3, 0.0, 0.7 - 1e-17, 0.0])
    cdf = sampling_table(p)
    assert cdf[-1] == 1.0 and cdf[2] == 1.0
    u = np.linspace(0, 1, 10_001)[:-1]
    picked = np.searchsorted(cdf, u, side="right")
    assert set(np.unique(picked)) == {0, 2}


@nb.njit(cache=True)
def _empirical(cdf, rewards, n, s, a):
    n_states = cdf.shape[2]
    freq = np.zeros(n_states)
    reward = 0.0
    for k in range(1, n + 1):
        s2, r = draw_step(cdf, rewards, True, 5, 3, k, s, a)
        freq[s2] += 1
        reward += r
    return freq / n, reward / n


def test_steps_follow_the_transition_law_and_bernoulli_rewards():
    p = np.array([[[0.2, 0.5, 0.3]]] * 3)
    rewards = np.full((3, 1), 0.25)
    freq, mean_reward = _empirical(sampling_table(p), rewards, 200_000, 1, 0)
    np.testing.assert_allclose(freq, [0.2, 0.5, 0.3], atol=0.005)
    assert mean_reward == pytest.approx(0.25, abs=0.005)


def test_deterministic_rewards_equal_their_mean():
    cdf = sampling_table(np.array([[[1.0]]]))
    assert draw_step(cdf, np.array([[0.37]]), False, 0, 0, 1, 0, 0) == (0, 0.37)


def test_initial_state_uses_the_initial_law():
    cdf = sampling_table(np.array([0.0, 1.0, 0.0]))
    assert {initial_state(cdf, seed, i) for seed in range(5) for i in range(10)} == {1}


@nb.njit(cache=True)
def _durations(kind, speed, sigma, n):
    out = np.empty(n)
    for k in range(n):
        out[k] = step_duration(kind, speed, sigma, 11, 2, k + 1)
    return out


@pytest.mark.parametrize("kind", [EXPONENTIAL, LOGNORMAL])
@pytest.mark.parametrize("speed", [0.5, 1.0, 4.0])
def test_step_durations_have_mean_one_over_speed(kind, speed):
    durations = _durations(kind, speed, 0.5, 200_000)
    assert np.all(durations > 0)
    assert durations.mean() == pytest.approx(1 / speed, rel=0.01)
    if kind == LOGNORMAL:
        assert np.log(durations).std() == pytest.approx(0.5, rel=0.02)

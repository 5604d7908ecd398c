"""One environment step and one step duration, compiled and shared by every engine."""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from actorrl.kernels.rng import DURATION, DURATION_2, NEXT_STATE, REWARD, step_key, uniform

CONSTANT = 0
EXPONENTIAL = 1
LOGNORMAL = 2


def sampling_table(probabilities: np.ndarray) -> np.ndarray:
    """Cumulative table for inverse-CDF sampling along the last axis.

    Entries from a row's last positive probability onward are exactly 1.0, so a draw
    ``u < 1`` never lands on a state of probability zero.
    """
    p = np.asarray(probabilities, dtype=np.float64)
    cdf = np.cumsum(p, axis=-1)
    positive = p > 0
    last = p.shape[-1] - 1 - np.argmax(positive[..., ::-1], axis=-1)
    tail = np.arange(p.shape[-1]) >= last[..., None]
    cdf[tail] = 1.0
    return np.ascontiguousarray(cdf)


@nb.njit(cache=True, inline="always")
def sample(cdf_row: np.ndarray, u: float) -> int:
    """Index of the first cumulative entry above ``u``."""
    return np.searchsorted(cdf_row, u, side="right")


@nb.njit(cache=True, inline="always")
def initial_state(initial_cdf: np.ndarray, seed: int, agent: int) -> int:
    """Agent ``agent``'s initial state: its step-0 draw."""
    return sample(initial_cdf, uniform(step_key(seed, agent, 0), NEXT_STATE))


@nb.njit(cache=True, inline="always")
def draw_step(
    cdf: np.ndarray,
    mean_rewards: np.ndarray,
    bernoulli: bool,
    seed: int,
    agent: int,
    step: int,
    s: int,
    a: int,
) -> tuple[int, float]:
    """Next state and reward of agent ``agent``'s ``step``-th step from ``(s, a)``."""
    key = step_key(seed, agent, step)
    s_next = sample(cdf[s, a], uniform(key, NEXT_STATE))
    r = mean_rewards[s, a]
    if bernoulli:
        r = 1.0 if uniform(key, REWARD) < r else 0.0
    return s_next, r


@nb.njit(cache=True, inline="always")
def step_duration(kind: int, speed: float, sigma: float, seed: int, agent: int, step: int) -> float:
    """Simulated duration of agent ``agent``'s ``step``-th step; its mean is ``1 / speed``."""
    if kind == CONSTANT:
        return 1.0 / speed
    key = step_key(seed, agent, step)
    u = uniform(key, DURATION)
    if kind == EXPONENTIAL:
        return -math.log1p(-u) / speed
    # Lognormal with mean 1/speed: exp(mu + sigma z), mu = -log(speed) - sigma^2 / 2.
    u2 = uniform(key, DURATION_2)
    z = math.sqrt(-2.0 * math.log1p(-u)) * math.cos(2.0 * math.pi * u2)
    return math.exp(-math.log(speed) - 0.5 * sigma * sigma + sigma * z)

"""One environment step and one random step duration, compiled and shared by every engine.

A step draws its next state from a :func:`step_table`: each pair's next states of positive
probability and their cumulative probabilities, in one flat array. The draw counts the
row's entries at or below its uniform, with no branch (rows are short in the MDPs people
simulate; a long row is bisected); it picks exactly the state that inverse-CDF sampling
over the dense row picks.
Constant durations need no draw: they are exact tick counts (:mod:`actorrl.runtime.clock`).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from actorrl.kernels.rng import DURATION, NEXT_STATE, REWARD, step_key, uniform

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


def step_table(transitions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(offsets, next_states, cdf)``: each pair's next states of positive probability, in
    increasing order, with their entries of :func:`sampling_table`, in one flat array
    (pair ``i = s A + a`` owns entries ``offsets[i]:offsets[i + 1]``)."""
    p = np.asarray(transitions, dtype=np.float64)
    dense = sampling_table(p)
    positive = p > 0
    offsets = np.zeros(p.shape[0] * p.shape[1] + 1, dtype=np.int64)
    offsets[1:] = np.cumsum(positive.sum(axis=-1).ravel())
    _, _, columns = np.nonzero(positive)  # row-major: pairs in order, states increasing
    return (offsets, np.ascontiguousarray(columns, dtype=np.int64),
            np.ascontiguousarray(dense[positive]))


SHORT_ROW = 16
"""Rows up to this long are searched by a branch-free count, longer ones by bisection."""


@nb.njit(cache=True, inline="always")
def sample(cdf_row: np.ndarray, u: float) -> int:
    """Index of the first cumulative entry above ``u``."""
    return int(np.searchsorted(cdf_row, u, side="right"))


@nb.njit(cache=True, inline="always")
def position(offsets: np.ndarray, cdf: np.ndarray, i: int, u: float) -> int:
    """The entry of pair ``i`` of a :func:`step_table` that inverse-CDF sampling picks for
    the uniform ``u``: the pair's first entry plus how many of its entries lie at or
    below ``u`` (a branch-free count over a short row, bisection over a long one)."""
    lo = offsets[i]
    hi = offsets[i + 1]
    if hi - lo > SHORT_ROW:
        return lo + np.searchsorted(cdf[lo:hi], u, side="right")
    m = lo
    for j in range(lo, hi):
        m += cdf[j] <= u
    return m


@nb.njit(cache=True)
def sample_row(offsets: np.ndarray, next_states: np.ndarray, cdf: np.ndarray, i: int,
               u: float) -> int:
    """The next state of pair ``i`` of a :func:`step_table` for the uniform ``u``, as
    :func:`draw_index` picks it (for tests and inspection)."""
    return next_states[position(offsets, cdf, i, u)]


@nb.njit(cache=True, inline="always")
def initial_state(initial_cdf: np.ndarray, seed: int, agent: int) -> int:
    """Agent ``agent``'s initial state: its step-0 draw."""
    return sample(initial_cdf, uniform(step_key(seed, agent, 0), NEXT_STATE))


@nb.njit(cache=True, inline="always")
def draw_index(
    offsets: np.ndarray,
    cdf: np.ndarray,
    mean_rewards: np.ndarray,
    bernoulli: bool,
    key: np.uint64,
    s: int,
    a: int,
) -> tuple[int, float]:
    """The :func:`step_table` entry of the next state, and the reward, of a step from
    ``(s, a)`` whose key (:func:`~actorrl.kernels.rng.key_of_step`) is ``key``."""
    j = position(offsets, cdf, s * mean_rewards.shape[1] + a, uniform(key, NEXT_STATE))
    r = mean_rewards[s, a]
    if bernoulli:
        r = 1.0 if uniform(key, REWARD) < r else 0.0
    return j, r


@nb.njit(cache=True, inline="always")
def draw_step(
    offsets: np.ndarray,
    next_states: np.ndarray,
    cdf: np.ndarray,
    mean_rewards: np.ndarray,
    bernoulli: bool,
    key: np.uint64,
    s: int,
    a: int,
) -> tuple[int, float]:
    """Next state and reward of a step from ``(s, a)`` whose key is ``key``."""
    j, r = draw_index(offsets, cdf, mean_rewards, bernoulli, key, s, a)
    return next_states[j], r


# Wichura's AS 241 (PPND16), the standard normal quantile to about 1e-16.
_A = (3.3871328727963666080, 1.3314166789178437745e2, 1.9715909503065514427e3,
      1.3731693765509461125e4, 4.5921953931549871457e4, 6.7265770927008700853e4,
      3.3430575583588128105e4, 2.5090809287301226727e3)
_B = (1.0, 4.2313330701600911252e1, 6.8718700749205790830e2, 5.3941960214247511077e3,
      2.1213794301586595867e4, 3.9307895800092710610e4, 2.8729085735721942674e4,
      5.2264952788528545610e3)
_C = (1.42343711074968357734, 4.63033784615654529590, 5.76949722146069140550,
      3.64784832476320460504, 1.27045825245236838258, 2.41780725177450611770e-1,
      2.27238449892691845833e-2, 7.74545014278341407640e-4)
_D = (1.0, 2.05319162663775882187, 1.67638483018380384940, 6.89767334985100004550e-1,
      1.48103976427480074590e-1, 1.51986665636164571966e-2, 5.47593808499534494600e-4,
      1.05075007164441684324e-9)
_E = (6.65790464350110377720, 5.46378491116411436990, 1.78482653991729133580,
      2.96560571828504891230e-1, 2.65321895265761230930e-2, 1.24266094738807843860e-3,
      2.71155556874348757815e-5, 2.01033439929228813265e-7)
_F = (1.0, 5.99832206555887937690e-1, 1.36929880922735805310e-1, 1.48753612908506148525e-2,
      7.86869131145613259100e-4, 1.84631831751005468180e-5, 1.42151175831644588870e-7,
      2.04426310338993978564e-15)


@nb.njit(cache=True, inline="always")
def _ratio(num, den, x: float) -> float:
    p = num[7]
    q = den[7]
    for k in range(6, -1, -1):
        p = p * x + num[k]
        q = q * x + den[k]
    return p / q


@nb.njit(cache=True)
def normal_quantile(u: float) -> float:
    """The standard normal quantile of ``u`` in (0, 1) (AS 241)."""
    q = u - 0.5
    if abs(q) <= 0.425:
        return q * _ratio(_A, _B, 0.180625 - q * q)
    r = math.sqrt(-math.log(u if q < 0.0 else 1.0 - u))
    z = _ratio(_C, _D, r - 1.6) if r <= 5.0 else _ratio(_E, _F, r - 5.0)
    return -z if q < 0.0 else z


@nb.njit(cache=True, inline="always")
def step_duration(kind: int, speed: float, sigma: float, seed: int, agent: int, step: int) -> float:
    """Random duration (``EXPONENTIAL`` or ``LOGNORMAL``) of agent ``agent``'s ``step``-th
    step; its mean is ``1 / speed``."""
    return duration_of_key(kind, speed, sigma, step_key(seed, agent, step))


@nb.njit(cache=True, inline="always")
def duration_of_key(kind: int, speed: float, sigma: float, key: np.uint64) -> float:
    """:func:`step_duration` of the step whose key is ``key``."""
    u = uniform(key, DURATION)
    if kind == EXPONENTIAL:
        return -math.log1p(-u) / speed
    # Lognormal with mean 1/speed: exp(sigma z - sigma^2 / 2) / speed, z = Phi^-1(u), where
    # u is moved to the middle of its 2^-53 cell so that it is never 0.
    z = normal_quantile(u + 5.551115123125783e-17)
    return math.exp(sigma * z - 0.5 * sigma * sigma) / speed

"""The ``bernstein`` learner: UCRL2-B's empirical-Bernstein confidence set.

Fruit, Pirotta and Lazaric (2020), "Improved analysis of UCRL2 with empirical Bernstein
inequality" (UCRL2-B). Per pair, with ``n = max(1, N(s, a))`` and
``l = log(18 S A n / delta)``, every next-state probability and the mean reward get an
empirical-Bernstein interval::

    beta_p(s, a, s') = 2 sqrt(p_hat (1 - p_hat) l / n) + 6 l / n
    lower = max(0, p_hat - beta_p),   upper = min(1, p_hat + beta_p)
    r_tilde = min(1, r_hat + 2 sqrt(v_hat l / n) + 6 l / n)

The transition set is the box ``[lower, upper]`` intersected with the simplex (EVI's
``BOX`` inner maximisation), the optimistic reward is capped at the reward bound 1.
``p_hat (1 - p_hat)`` is the empirical variance of the indicator of ``s'``. The engines
pool reward sums only, so ``v_hat = r_hat (1 - r_hat)``: the empirical variance itself
for Bernoulli rewards (every built-in environment), an upper bound on it for any reward
in [0, 1] (then the interval is conservative, never too narrow).

EVI stops at ``eps = 1 / sqrt(M t)`` (``t = max(1, total / M)``), UCRL2's precision at
``M = 1``. Parameter: ``delta`` in (0, 1), default 0.05.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from actorrl.learn.empirical import empirical_model, pooled_time
from actorrl.learn.evi import BOX, optimistic_iteration
from actorrl.learn.sparse import sparse_empirical_model
from actorrl.learn.sparse_box import sparse_box_iteration

PARAMETERS = {"delta": 0.05}


def check(params: dict[str, float]) -> None:
    """``delta`` must be a probability in (0, 1)."""
    check_delta("bernstein", params["delta"])


def check_delta(learner: str, delta: float) -> None:
    if not 0.0 < delta < 1.0:
        raise ValueError(
            f"learner {learner!r}: delta is the confidence level, a probability in (0, 1); "
            f"got {delta!r} (for example delta = 0.05)"
        )


@nb.njit(cache=True)
def bernstein_bounds(
    transition_counts: np.ndarray, reward_sums: np.ndarray, agents: int, total: float,
    delta: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """``(lower, upper, r_tilde, eps)``: per-entry bounds (S, A, S) and optimistic rewards."""
    n_states, n_actions, _ = transition_counts.shape
    p_hat, r_hat, n = empirical_model(transition_counts, reward_sums)
    lower = np.empty(p_hat.shape)
    upper = np.empty(p_hat.shape)
    r_tilde = np.empty((n_states, n_actions))
    for s in range(n_states):
        for a in range(n_actions):
            m = n[s, a]
            log_term = math.log(18.0 * n_states * n_actions * m / delta)
            for s2 in range(n_states):
                lower[s, a, s2], upper[s, a, s2] = _interval(p_hat[s, a, s2], log_term, m)
            r_tilde[s, a] = _optimistic_reward(r_hat[s, a], log_term, m)
    return lower, upper, r_tilde, 1.0 / math.sqrt(pooled_time(agents, total))


@nb.njit(cache=True)
def sparse_bernstein_bounds(
    indptr: np.ndarray, counts: np.ndarray, reward_sums: np.ndarray, agents: int,
    total: float, delta: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, float]:
    """:func:`bernstein_bounds` on a :func:`~actorrl.learn.sparse.support`: ``(lower_nz,
    upper_nz, upper0, r_tilde, eps)``, the bounds of the non-zeros and, per pair, the
    upper bound ``upper0`` of every next state without a sample (its lower bound is 0)."""
    n_states, n_actions = reward_sums.shape
    p_nz, r_hat, n = sparse_empirical_model(indptr, counts, reward_sums)
    lower = np.empty(p_nz.shape)
    upper = np.empty(p_nz.shape)
    upper0 = np.empty((n_states, n_actions))
    r_tilde = np.empty((n_states, n_actions))
    for s in range(n_states):
        for a in range(n_actions):
            i = s * n_actions + a
            m = n[s, a]
            log_term = math.log(18.0 * n_states * n_actions * m / delta)
            for j in range(indptr[i], indptr[i + 1]):
                lower[j], upper[j] = _interval(p_nz[j], log_term, m)
            upper0[s, a] = _interval(0.0, log_term, m)[1]
            r_tilde[s, a] = _optimistic_reward(r_hat[s, a], log_term, m)
    return lower, upper, upper0, r_tilde, 1.0 / math.sqrt(pooled_time(agents, total))


@nb.njit(cache=True, inline="always")
def _interval(p: float, log_term: float, m: float) -> tuple[float, float]:
    """The empirical-Bernstein interval ``[lower, upper]`` of a probability ``p_hat``."""
    beta = 2.0 * math.sqrt(p * (1.0 - p) * log_term / m) + 6.0 * log_term / m
    return max(0.0, p - beta), min(1.0, p + beta)


@nb.njit(cache=True, inline="always")
def _optimistic_reward(r: float, log_term: float, m: float) -> float:
    variance = max(0.0, r * (1.0 - r))
    return min(1.0, r + 2.0 * math.sqrt(variance * log_term / m) + 6.0 * log_term / m)


@nb.njit(cache=True)
def synchronize(
    transition_counts: np.ndarray, reward_sums: np.ndarray, agents: int, total: float,
    max_iter: int, delta: float,
) -> tuple[np.ndarray, int]:
    """``(policy, evi_iterations)`` for the optimistic MDP of the Bernstein set."""
    lower, upper, r_tilde, eps = bernstein_bounds(
        transition_counts, reward_sums, agents, total, delta
    )
    policy, iterations, _ = optimistic_iteration(
        BOX, lower, np.empty((0, 0)), lower, upper, r_tilde, eps, max_iter
    )
    return policy, iterations


@nb.njit(cache=True)
def sparse_synchronize(
    indptr: np.ndarray, next_states: np.ndarray, counts: np.ndarray,
    reward_sums: np.ndarray, agents: int, total: float, max_iter: int, delta: float,
) -> tuple[np.ndarray, int]:
    """:func:`synchronize` from the pooled counts' non-zeros
    (:func:`~actorrl.learn.sparse.support`): the same policy and iteration count."""
    lower, upper, upper0, r_tilde, eps = sparse_bernstein_bounds(
        indptr, counts, reward_sums, agents, total, delta
    )
    policy, iterations, _ = sparse_box_iteration(
        indptr, next_states, lower, upper, upper0, r_tilde, eps, max_iter
    )
    return policy, iterations

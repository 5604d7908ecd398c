"""The ``kl`` learner: KL-UCRL's confidence set (transitions in a KL ball).

Filippi, Cappé and Garivier (2010), "Optimism in reinforcement learning and
Kullback-Leibler divergence". With ``n = max(1, N(s, a))``, ``T = max(2, M t)`` the
number of samples pooled (``t = max(1, total / M)``; ``T >= 2`` because ``log log``
is undefined below) and ``L = log T``::

    B   = log(2 e S^2 A L / delta)
    C_P = S (B + log(B + 1/L) (1 + 1 / (B + 1/L)))
    C_R = sqrt(log(4 S A L / delta) / 1.99)
    plausible laws:  KL(p_hat(s, a) || p) <= C_P / n
    r_tilde        = r_hat + C_R / sqrt(n)

The inner maximisation over the KL ball is :mod:`actorrl.learn.klball` (EVI's ``KL``
kind); EVI stops at ``eps = 1 / sqrt(M t)``. At ``M = 1``, ``T`` is the time step of
the single-agent algorithm. Parameter: ``delta`` in (0, 1), default 0.05.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from actorrl.learn.bernstein import check_delta
from actorrl.learn.empirical import empirical_model, pooled_time
from actorrl.learn.evi import KL, kl_iteration, optimistic_iteration
from actorrl.learn.sparse import sparse_empirical_model

PARAMETERS = {"delta": 0.05}


def check(params: dict[str, float]) -> None:
    """``delta`` must be a probability in (0, 1)."""
    check_delta("kl", params["delta"])


@nb.njit(cache=True)
def kl_bounds(
    transition_counts: np.ndarray, reward_sums: np.ndarray, agents: int, total: float,
    delta: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """``(p_hat, r_tilde, kl_radius, eps)`` of the KL-UCRL confidence set."""
    p_hat, r_hat, n = empirical_model(transition_counts, reward_sums)
    r_tilde, radius, eps = _radii(r_hat, n, agents, total, delta)
    return p_hat, r_tilde, radius, eps


@nb.njit(cache=True)
def _radii(r_hat: np.ndarray, n: np.ndarray, agents: int, total: float, delta: float
           ) -> tuple[np.ndarray, np.ndarray, float]:
    """``(r_tilde, kl_radius, eps)`` from the empirical rewards and ``n = max(1, N)``."""
    n_states, n_actions = r_hat.shape
    mt = pooled_time(agents, total)
    log_t = math.log(max(2.0, mt))
    b = math.log(2.0 * math.e * n_states * n_states * n_actions * log_t / delta)
    c_p = n_states * (b + math.log(b + 1.0 / log_t) * (1.0 + 1.0 / (b + 1.0 / log_t)))
    c_r = math.sqrt(math.log(4.0 * n_states * n_actions * log_t / delta) / 1.99)
    radius = np.empty((n_states, n_actions))
    r_tilde = np.empty((n_states, n_actions))
    for s in range(n_states):
        for a in range(n_actions):
            radius[s, a] = c_p / n[s, a]
            r_tilde[s, a] = r_hat[s, a] + c_r / math.sqrt(n[s, a])
    return r_tilde, radius, 1.0 / math.sqrt(mt)


@nb.njit(cache=True)
def synchronize(
    transition_counts: np.ndarray, reward_sums: np.ndarray, agents: int, total: float,
    max_iter: int, delta: float,
) -> tuple[np.ndarray, int]:
    """``(policy, evi_iterations)`` for the optimistic MDP of the KL set."""
    p_hat, r_tilde, radius, eps = kl_bounds(transition_counts, reward_sums, agents, total, delta)
    none = np.empty((0, 0, 0))
    policy, iterations, _ = optimistic_iteration(
        KL, p_hat, radius, none, none, r_tilde, eps, max_iter
    )
    return policy, iterations


@nb.njit(cache=True)
def sparse_synchronize(
    indptr: np.ndarray, next_states: np.ndarray, counts: np.ndarray,
    reward_sums: np.ndarray, agents: int, total: float, max_iter: int, delta: float,
) -> tuple[np.ndarray, int]:
    """:func:`synchronize` from the pooled counts' non-zeros
    (:func:`~actorrl.learn.sparse.support`): the same policy and iteration count."""
    p_nz, r_hat, n = sparse_empirical_model(indptr, counts, reward_sums)
    r_tilde, radius, eps = _radii(r_hat, n, agents, total, delta)
    policy, iterations, _ = kl_iteration(indptr, next_states, p_nz, radius, r_tilde, eps,
                                         max_iter)
    return policy, iterations

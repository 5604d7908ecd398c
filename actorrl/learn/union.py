"""The ``union`` learner: dist-UCRL's confidence set before it is loosened.

The paper's appendix (the lemma bounding the probability that the plausible set misses
the true MDP) takes, for a pair with ``n`` samples and ``M t`` samples in all, the
L1 concentration of the empirical law (Weissman et al. 2003, the ``2^S`` bound)
``P(||p_hat - p||_1 >= e) <= 2^S exp(-n e^2 / 2)`` and Hoeffding's inequality for the
mean reward, each at level ``1 / (20 S A (M t)^7)`` and ``1 / (60 S A (M t)^7)``, then a
union bound over the sample counts, the pairs and the two events
(``P(M not in the set) <= 1 / (15 (M t)^6)``). Its radii are::

    d(s, a)   = sqrt( 2 / n * log(2^S * 20 S A (M t)^7) )
    r_tilde   = r_hat + sqrt( log(120 S A (M t)^7) / (2 n) )

which the paper then bounds by ``sqrt(14 S log(2 A M t) / n)`` and
``sqrt(7 log(2 S A M t) / (2 n))`` (the ``paper`` learner). Here ``n = max(1, N(s, a))``,
``t = max(1, total / M)``; EVI with L1 sets and ``eps = 1 / sqrt(M t)``, as the paper.
No parameters: the confidence level is the paper's, a function of ``M t``.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from actorrl.learn.empirical import empirical_model, pooled_time
from actorrl.learn.evi import extended_value_iteration
from actorrl.learn.sparse import sparse_empirical_model, sparse_extended_value_iteration


@nb.njit(cache=True)
def union_bounds(
    transition_counts: np.ndarray, reward_sums: np.ndarray, agents: int, total: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """``(p_hat, r_tilde, d, eps)`` of the union-bound confidence set."""
    p_hat, r_hat, n = empirical_model(transition_counts, reward_sums)
    r_tilde, d, eps = _radii(r_hat, n, agents, total)
    return p_hat, r_tilde, d, eps


@nb.njit(cache=True)
def _radii(r_hat: np.ndarray, n: np.ndarray, agents: int, total: float
           ) -> tuple[np.ndarray, np.ndarray, float]:
    """``(r_tilde, d, eps)`` from the empirical rewards and ``n = max(1, N)``."""
    n_states, n_actions = r_hat.shape
    mt = pooled_time(agents, total)
    log_p = n_states * math.log(2.0) + math.log(20.0 * n_states * n_actions) + 7.0 * math.log(mt)
    log_r = math.log(120.0 * n_states * n_actions) + 7.0 * math.log(mt)
    d = np.empty((n_states, n_actions))
    r_tilde = np.empty((n_states, n_actions))
    for s in range(n_states):
        for a in range(n_actions):
            d[s, a] = math.sqrt(2.0 * log_p / n[s, a])
            r_tilde[s, a] = r_hat[s, a] + math.sqrt(log_r / (2.0 * n[s, a]))
    return r_tilde, d, 1.0 / math.sqrt(mt)


@nb.njit(cache=True)
def synchronize(
    transition_counts: np.ndarray, reward_sums: np.ndarray, agents: int, total: float,
    max_iter: int,
) -> tuple[np.ndarray, int]:
    """``(policy, evi_iterations)`` for the optimistic MDP of the union-bound set."""
    p_hat, r_tilde, d, eps = union_bounds(transition_counts, reward_sums, agents, total)
    policy, iterations, _ = extended_value_iteration(p_hat, d, r_tilde, eps, max_iter)
    return policy, iterations


@nb.njit(cache=True)
def sparse_synchronize(indptr: np.ndarray, next_states: np.ndarray, counts: np.ndarray,
                       reward_sums: np.ndarray, agents: int, total: float, max_iter: int
                       ) -> tuple[np.ndarray, int]:
    """:func:`synchronize` from the pooled counts' non-zeros
    (:func:`~actorrl.learn.sparse.support`): the same policy and iteration count."""
    p_nz, r_hat, n = sparse_empirical_model(indptr, counts, reward_sums)
    r_tilde, d, eps = _radii(r_hat, n, agents, total)
    policy, iterations, _ = sparse_extended_value_iteration(indptr, next_states, p_nz, d,
                                                            r_tilde, eps, max_iter)
    return policy, iterations

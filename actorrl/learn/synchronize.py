"""SYNCHRONIZE (Algorithm 2): aggregated counts in, the next epoch's policy out."""

from __future__ import annotations

import numba as nb
import numpy as np

from actorrl.learn.bounds import confidence_bounds
from actorrl.learn.evi import extended_value_iteration


@nb.njit(cache=True)
def synchronize(
    transition_counts: np.ndarray,
    reward_sums: np.ndarray,
    agents: int,
    total: float,
    max_iter: int,
) -> tuple[np.ndarray, int]:
    """``(policy, evi_iterations)`` for the optimistic MDP of the aggregated data."""
    p_hat, r_tilde, d, eps = confidence_bounds(transition_counts, reward_sums, agents, total)
    policy, iterations, _ = extended_value_iteration(p_hat, d, r_tilde, eps, max_iter)
    return policy, iterations

"""dist-UCRL's EVI stays bit for bit what it is: policy, iteration count and the bytes of ``u``.

The values were recorded with the L1-only EVI that preceded ``optimistic_iteration`` and
re-recorded once when a ball of radius >= 2 (the whole simplex) began to return ``max u``
without summing ``p . u``: that moved ``u`` by at most 1.8e-15 on three of these cases
and left every policy and iteration count as it was.
"""

from __future__ import annotations

import hashlib

import numpy as np
import pytest

from actorrl.envs import gridworld, riverswim
from actorrl.learn.bounds import confidence_bounds
from actorrl.learn.evi import extended_value_iteration


def deterministic_counts(mdp, scale):
    """Counts without a random generator: pair (s, a) visited ``(7 s + 3 a + 1) scale // 10``
    times, split in proportion to the true law (rounded down), rewards likewise."""
    n_states, n_actions = mdp.n_states, mdp.n_actions
    visits = (7 * np.arange(n_states)[:, None] + 3 * np.arange(n_actions)[None, :] + 1)
    visits = visits * scale // 10
    counts = np.floor(mdp.transitions * visits[:, :, None]).astype(np.int64)
    rewards = np.floor(mdp.rewards * counts.sum(axis=2))
    return counts, rewards


GOLDEN = [  # env, scale, agents, iterations, digest, policy
    ("riverswim", 3, 1, 2, "11ea17fe90415fcf",
     [0, 0, 0, 0, 0, 1]),
    ("riverswim", 1000, 4, 7, "81feb83d36d6e933",
     [0, 0, 0, 0, 1, 1]),
    ("riverswim", 100000, 16, 32, "61c0790eb2333b2e",
     [0, 0, 0, 1, 1, 1]),
    ("gridworld", 3, 1, 2, "856d1c03aeabb3d0",
     [0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0]),
    ("gridworld", 1000, 4, 9, "b500bf4240d60d33",
     [0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 2, 3, 3, 1, 0, 0, 3, 0]),
    ("gridworld", 100000, 16, 20, "65190426dcca953b",
     [0, 2, 2, 2, 2, 0, 0, 1, 2, 0, 1, 0, 3, 3, 3, 1, 0, 0, 3, 0]),
]


@pytest.mark.parametrize(("env", "scale", "agents", "iterations", "digest", "policy"), GOLDEN)
def test_evi_is_bit_identical_to_the_recorded_values(env, scale, agents, iterations, digest,
                                                    policy):
    mdp = riverswim(6) if env == "riverswim" else gridworld()
    counts, rewards = deterministic_counts(mdp, scale)
    p_hat, r_tilde, d, eps = confidence_bounds(counts, rewards, agents, float(counts.sum()))
    got_policy, got_iterations, u = extended_value_iteration(p_hat, d, r_tilde, eps, 100_000)
    assert got_policy.tolist() == policy
    assert got_iterations == iterations
    assert hashlib.sha256(u.tobytes()).hexdigest()[:16] == digest

"""Generated pooled counts, for the tests of the sparse synchronisations."""

from __future__ import annotations

import numpy as np
from hypothesis import strategies as st

from actorrl.envs import garnet, gridworld, riverswim


@st.composite
def pooled_counts(draw):
    """Counts on an MDP's support (or anywhere), few or many, and reward sums."""
    mdp = draw(st.sampled_from([riverswim(6), gridworld(), garnet(12, 3, 2, seed=4),
                                garnet(30, 2, 3, seed=5)]))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    scale = draw(st.sampled_from([0, 1, 3, 50, 10_000]))
    anywhere = draw(st.booleans())
    allowed = np.ones(mdp.transitions.shape, bool) if anywhere else mdp.transitions > 0
    keep = allowed & (rng.random(allowed.shape) < draw(st.floats(0.0, 1.0)))
    counts = np.where(keep, rng.integers(0, scale + 1, allowed.shape), 0).astype(np.int64)
    visits = counts.sum(axis=2)
    sums = np.floor(rng.random(visits.shape) * (visits + 1))  # Bernoulli reward sums
    agents = draw(st.sampled_from([1, 4, 16]))
    return counts, sums, agents, float(counts.sum())
